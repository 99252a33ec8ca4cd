"""Perception: what the robot's scans make of the world (thesis §3.2, Eq. 3.1–3.7).

| module | job |
| --- | --- |
| :mod:`~beexp.sim.perception.rays` | the LiDAR's ray trie and the visible cells from a cell |
| :mod:`~beexp.sim.perception.sensing` | LiDAR scans, the log-odds update, map entropy |
| :mod:`~beexp.sim.perception.belief` | the belief's classes free / unknown / occupied (Eq. 3.5) |
| :mod:`~beexp.sim.perception.memo` | entropies memoised by log-odds value |
"""
