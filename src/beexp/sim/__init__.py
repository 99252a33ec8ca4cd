"""The simulator (thesis Ch. 3–4): the pipeline of one decision, map → sense → frontiers →
information gain → plan → act, and the gymnasium env that runs it.

| module | stage | thesis |
| --- | --- | --- |
| :mod:`~beexp.sim.maps` | ground-truth grids: fixed offices, generators, ROS maps | §5.1 |
| :mod:`~beexp.sim.rays` | the LiDAR's ray trie and the visible cells from a cell | §3.2, §4.3.2 |
| :mod:`~beexp.sim.sensing` | LiDAR scans, log-odds belief, map entropy | Eq. 3.1–3.7 |
| :mod:`~beexp.sim.belief` | belief classes free / unknown / occupied | §4.3.1, Eq. 3.5 |
| :mod:`~beexp.sim.frontiers` | frontier cells, clusters, candidates | §4.3.1 |
| :mod:`~beexp.sim.frontier_tracking` | an episode's frontier kept from the changed cells | §4.3.1 |
| :mod:`~beexp.sim.entropy` | Shannon/Rényi/behavioral entropy of a cell | Eq. 3.10–3.13 |
| :mod:`~beexp.sim.information` | a candidate's information gain | Eq. 4.3, 4.6 |
| :mod:`~beexp.sim.scorers` | a scorer's utility per candidate; the choice | Eq. 4.6–4.7 |
| :mod:`~beexp.sim.distance` | distance transform, cells within a radius | Eq. 3.14 |
| :mod:`~beexp.sim.costmap` | costmap | §3.5, Eq. 3.14 |
| :mod:`~beexp.sim.planning` | Dijkstra, A*, path lengths | §3.5 |
| :mod:`~beexp.sim.search` | the numba kernels of the shortest-path searches | §3.5 |
| :mod:`~beexp.sim.motion` | motion steps along a path, re-planning, progress | §3.5, §4.3.4, §5.1 |
| :mod:`~beexp.sim.memo` | entropies memoised by log-odds value | — |
| :mod:`~beexp.sim.settings` | every env setting (:class:`EnvConfig`), validated | §5.1 |
| :mod:`~beexp.sim.setting_checks` | the settings' types and physical ranges | — |
| :mod:`~beexp.sim.budget` | the memory an env needs, checked before it is built | — |
| :mod:`~beexp.sim.world` | a ground truth with its reachable and observable cells | §5.1.1 |
| :mod:`~beexp.sim.candidate_features` | what a frontier-choosing policy sees of a decision | §4.3 |
| :mod:`~beexp.sim.env` | choose (Eq. 4.6–4.7), reward (Eq. 4.1–4.2) | §4.3–4.4 |
| :mod:`~beexp.sim.render` | ground truth, belief and frontiers as pictures | Fig. 2.1 |
| :mod:`~beexp.sim.plain` | the env on the plain (non-numba) kernel twins | — |

Nothing here imports pandas, torch, Hydra or any layer above (checked by the import
contracts in ``pyproject.toml``).
"""
