# The sample office shipped in the package: a 12 m x 9 m ROS map_server map (six rooms off a
# corridor, 1 m doors; src/beexp/data/maps/README.md), found inside the installed package.
#   beexp eval env=ros_sample method=alpha_0.2
# layout: file and the area budget: from ros.yaml.
defaults:
  - ros
  - _self_

map_path: pkg://beexp/data/maps/sample_office.yaml
