# The reachable candidate nearest the robot in straight-line distance (not path length).
scorers: [nearest_euclidean]
