# beexp train: train the DQN that picks alpha at every decision (thesis §4.4).
# Examples:  beexp train method=model train.episodes=3000
#            beexp train -m ablation=dueling_per_coverage,dueling_per_shannon,per_coverage,dueling_coverage
defaults:
  - train_schema
  - env: default
  - method: model
  - ablation: dueling_per_coverage
  - _self_

seed: 0
progress: true
store:
  root: runs

hydra:
  job:
    name: train
    chdir: false
  run:
    dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/train-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.ablation}
