# The reachable candidate with the shortest planned path.
scorers: [nearest]
