"""Navigation: how the robot gets to a candidate (thesis §3.5, §4.3.4, Eq. 3.14).

| module | job |
| --- | --- |
| :mod:`~beexp.sim.navigation.distance` | distance transform, cells within a radius |
| :mod:`~beexp.sim.navigation.costmap` | the costmap (Eq. 3.14), kept from the changes |
| :mod:`~beexp.sim.navigation.planning` | Dijkstra, A*, path lengths (the searches' interface) |
| :mod:`~beexp.sim.navigation.search` | the numba kernels of the shortest-path searches |
| :mod:`~beexp.sim.navigation.motion` | motion steps along a path, re-planning, progress |
"""
