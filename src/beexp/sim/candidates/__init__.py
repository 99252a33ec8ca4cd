"""Candidates: where the robot may go next (thesis §4.3.1).

| module | job |
| --- | --- |
| :mod:`~beexp.sim.candidates.frontiers` | frontier cells, clusters, candidates |
| :mod:`~beexp.sim.candidates.frontier_tracking` | an episode's frontier kept from the changes |
| :mod:`~beexp.sim.candidates.features` | what a frontier-choosing policy sees of a candidate |
"""
