"""The experiment layer: configs, methods, episodes, eval and training jobs, the result store.

| module | what |
| --- | --- |
| :mod:`~beexp.experiment.config` | Hydra structured schemas of ``beexp eval`` / ``beexp train`` |
| :mod:`~beexp.experiment.methods` | a method = scorers (actions) + policy; its policy object |
| :mod:`~beexp.experiment.rollout` | one episode of a method through the env, summarised |
| :mod:`~beexp.experiment.seeds` | the episode, training and validation seed streams |
| :mod:`~beexp.experiment.eval_job` | a validated ``beexp eval`` job and its run id |
| :mod:`~beexp.experiment.runner` | ``beexp eval``: paired episodes into the store |
| :mod:`~beexp.experiment.workers` | the processes that play an eval job's episodes |
| :mod:`~beexp.experiment.episode_rows` | an episode's rows of the store's tables |
| :mod:`~beexp.experiment.train_job` | a validated ``beexp train`` job and its run id |
| :mod:`~beexp.experiment.train` | ``beexp train``: the DQN loop, its table and checkpoints |
| :mod:`~beexp.experiment.model_source` | which checkpoint ``method=model`` uses, and its label |
| :mod:`~beexp.experiment.schema` | the store's table schemas |
| :mod:`~beexp.experiment.store` | the Parquet result store: layout, chunks, locks, reads |
| :mod:`~beexp.experiment.provenance` | versions, git commit, the runs row |
| :mod:`~beexp.experiment.progress` | progress bars (terminal only) and the per-job log line |
| :mod:`~beexp.experiment.tune` | the heuristics' (α, length power) tuned on validation episodes |
| :mod:`~beexp.experiment.tensorboard` | training curves as TensorBoard scalars |

It uses the simulator (:mod:`beexp.sim`) and the learner (:mod:`beexp.agents`); the analysis
and the CLI sit above it.
"""
