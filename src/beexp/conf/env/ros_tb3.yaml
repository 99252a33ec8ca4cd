# A real SLAM map shipped in the package: the TurtleBot3 world arena (ROBOTIS, Apache-2.0;
# a 5.3 m x 5.8 m hexagon with nine pillars, scanned at 0.05 m; src/beexp/data/maps/README.md).
#   beexp eval env=ros_tb3 method=alpha_0.2
#   beexp eval env=ros_tb3 env.observation=window method=model
# layout: file and the area budget: from ros.yaml.
defaults:
  - ros
  - _self_

map_path: pkg://beexp/data/maps/turtlebot3_world.yaml
