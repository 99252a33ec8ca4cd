# A real ROS map_server map (or a PNG/PGM image):
#   beexp eval env=ros env.map_path=/path/to/map.yaml
layout: file
# A budget that grows with the map: 5.4 motion steps per m² of observable area,
# the thesis map's 500 steps for its 92.4 m²; never below max_steps.
max_steps_per_m2: 5.4
