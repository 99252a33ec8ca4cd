# A real laser map shipped in the package: a hall of about 14 m x 10 m with a side room, from
# MRPT's UWB range-only localization demo (BSD-3-Clause; src/beexp/data/maps/README.md).
#   beexp eval env=ros_hall method=alpha_0.2
#   beexp eval env=ros_hall env.observation=window method=model
# layout: file and the area budget: from ros.yaml.
defaults:
  - ros
  - _self_

map_path: pkg://beexp/data/maps/mrpt_uwb_hall.yaml
