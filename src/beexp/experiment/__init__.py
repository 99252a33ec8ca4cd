"""The experiment layer: configs, methods, episodes, eval and training jobs, the result store.

| module | what |
| --- | --- |
| :mod:`~beexp.experiment.config` | Hydra structured schemas of ``beexp eval`` / ``beexp train`` |
| :mod:`~beexp.experiment.methods` | a method = scorers (actions) + policy; its policy object |
| :mod:`~beexp.experiment.rollout` | one episode of a method through the env, summarised |
| :mod:`~beexp.experiment.seeds` | the episode, training and validation seed streams |
| :mod:`~beexp.experiment.runner` | ``beexp eval``: paired episodes into the store |
| :mod:`~beexp.experiment.train_job` | a validated ``beexp train`` job and its run id |
| :mod:`~beexp.experiment.train` | ``beexp train``: the DQN loop, its table and checkpoints |
| :mod:`~beexp.experiment.policy_source` | which checkpoint ``method=model`` uses, and its label |
| :mod:`~beexp.experiment.schema` | the store's table schemas |
| :mod:`~beexp.experiment.store` | the Parquet result store: layout, chunks, locks, reads |
| :mod:`~beexp.experiment.provenance` | versions, git commit, the runs row |
| :mod:`~beexp.experiment.progress` | progress bars (terminal only) and the per-job log line |

It uses the simulator (:mod:`beexp.sim`) and the learner (:mod:`beexp.agents`); the analysis
and the CLI sit above it.
"""
