# beexp eval: run `episodes` paired episodes of one method into the result store.
# Examples:  beexp eval method=alpha_0.2
#            beexp eval -m method=alpha_0.2,alpha_5.0,nearest_frontier hydra/launcher=joblib
defaults:
  - eval_schema
  - env: default
  - method: alpha_0.2
  - ablation: dueling_per_coverage
  - _self_

episodes: 500
seed: 0
workers: 1
checkpoint: null
progress: true
store:
  root: runs

hydra:
  job:
    name: eval
    chdir: false
  run:
    dir: outputs/eval/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/eval-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.method}
