# The sample office shipped in the package: a 12 m x 9 m ROS map_server map (six rooms off a
# corridor, 1 m doors; src/beexp/data/maps/README.md), found inside the installed package.
#   beexp eval env=ros_sample method=alpha_0.2
layout: file
map_path: pkg://beexp/data/maps/sample_office.yaml
# A budget that grows with the map (issue #14): 5.4 motion steps per m² of observable area,
# the thesis map's 500 steps for its 92.4 m²; never below max_steps.
max_steps_per_m2: 5.4
