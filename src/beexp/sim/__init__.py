"""The simulator (thesis Ch. 3–4): the pipeline of one decision, map → sense → frontiers →
information gain → plan → act, and the gymnasium env that runs it. Each stage is a package.

| package or module | stage | thesis |
| --- | --- | --- |
| :mod:`~beexp.sim.maps` | ground truths, their reachable cells, an env's maps and starts | §5.1 |
| :mod:`~beexp.sim.perception` | LiDAR rays and scans, the log-odds belief, classes | Eq. 3.1–3.7 |
| :mod:`~beexp.sim.candidates` | frontier cells, clusters, candidates and their features | §4.3.1 |
| :mod:`~beexp.sim.scoring` | cell entropies, information gain, utilities | Eq. 3.10–4.6 |
| :mod:`~beexp.sim.navigation` | costmap, shortest paths, motion and re-planning | §3.5, Eq. 3.14 |
| :mod:`~beexp.sim.decision` | the prepared decision, a scorer's choice, failed goals | Eq. 4.7 |
| :mod:`~beexp.sim.records` | what a decision reports (``info["decision"]``) | — |
| :mod:`~beexp.sim.env` | the gymnasium env: one step is one decision | §4.3–4.4 |
| :mod:`~beexp.sim.settings` | every env setting (:class:`EnvConfig`), the reward | Eq. 4.1–4.2 |
| :mod:`~beexp.sim.setting_checks` | the settings' types and physical ranges | — |
| :mod:`~beexp.sim.budget` | the memory an env needs, checked before it is built | — |
| :mod:`~beexp.sim.observation` | what a policy sees: the whole map, a window, or nothing | §4.4 |
| :mod:`~beexp.sim.render` | ground truth, belief and frontiers as pictures | Fig. 2.1 |
| :mod:`~beexp.sim.plain` | the env on the plain (non-numba) kernel twins | — |

Nothing here imports pandas, torch, Hydra or any layer above (checked by the import
contracts in ``pyproject.toml``).
"""
