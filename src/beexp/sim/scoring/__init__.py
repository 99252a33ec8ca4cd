"""Scoring: how the candidates are ranked (thesis §3.3, Eq. 3.10–3.13, 4.3, 4.6).

| module | job |
| --- | --- |
| :mod:`~beexp.sim.scoring.entropy` | Shannon, Rényi and behavioral entropy of a cell |
| :mod:`~beexp.sim.scoring.information` | a candidate's information gain over its visible set |
| :mod:`~beexp.sim.scoring.scorers` | a scorer's utility per candidate |
"""
