# A real laser map shipped in the package: a hall of about 14 m x 10 m with a side room, from
# MRPT's UWB range-only localization demo (BSD-3-Clause; src/beexp/data/maps/README.md).
#   beexp eval env=ros_hall method=alpha_0.2
#   beexp eval env=ros_hall env.observation=window method=model
layout: file
map_path: pkg://beexp/data/maps/mrpt_uwb_hall.yaml
# A budget that grows with the map (issue #14): 5.4 motion steps per m² of observable area,
# the thesis map's 500 steps for its 92.4 m²; never below max_steps.
max_steps_per_m2: 5.4
