# A 30 m x 30 m generated office floor shipped in the package as a ROS map_server map
# (300 x 300 cells at 0.1 m; scripts/make_floor_map.py, src/beexp/data/maps/README.md).
#   beexp eval env=ros_floor method=alpha_0.2
#   beexp eval env=ros_floor env.observation=window method=model checkpoint=PATH
# layout: file and the area budget: from ros.yaml.
defaults:
  - ros
  - _self_

map_path: pkg://beexp/data/maps/generated_floor.yaml
