# A real ROS map_server map (or a PNG/PGM image):
#   beexp eval env=ros env.map_path=/path/to/map.yaml
layout: file
map_path: null
