# beexp train: train the DQN that picks alpha at every decision (thesis §4.4).
# Examples:  beexp train method=model train.episodes=3000
#            beexp train -m ablation=dueling_per_coverage,dueling_per_shannon,per_coverage,dueling_coverage
defaults:
  - train_schema
  - env: default
  - noise: none  # the LiDAR's noise (docs/noise.md): none, moderate, high
  - pose: known  # the pose uncertainty (docs/noise.md): known, odometry, slam
  - method: model
  - ablation: dueling_per_coverage
  - _self_

# seed, progress, tensorboard, store.root and train.*: the defaults of
# beexp.experiment.config.TrainSchema (beexp train --cfg job prints them).

hydra:
  job:
    name: train
    chdir: false
  run:
    dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/train-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.ablation}
  help:
    app_name: beexp train
    header: |
      beexp train: train the DQN that picks the Prelec alpha at every decision (thesis §4.4)
      under one ablation, with a greedy validation that keeps the best checkpoint. The same
      command again resumes the run from its latest checkpoint. Needs torch (beexp[train]).
    footer: |
      More: docs/train.md. Hydra's own flags and config groups: beexp train --hydra-help.
    template: |
      ${hydra.help.header}
      Usage: beexp train [-m] [--cfg job] [--config-dir DIR] [key=value ...]

      Examples:
        beexp train method=model                              3000 episodes, dueling + PER
        beexp train method=model ablation=dueling_per_shannon train.episodes=600
        beexp train -m ablation=dueling_per_coverage,dueling_per_shannon,per_coverage,dueling_coverage
        beexp train --cfg job train.lr=3e-4                   print the config, run nothing
        beexp eval method=model                               evaluate the newest best.pt

      Flags:
        -m, --multirun      one job per combination of the comma-separated values
        --cfg job           print the composed config and exit (--cfg hydra|all, --resolve)
        --config-dir DIR    also read DIR/method/*.yaml, DIR/env/*.yaml (your own configs)
        -sc install=bash    print the shell completion: eval "$$(beexp -sc install=bash)"
        -h, --help          this text

      Results: the training table and a runs row in the store (store.root, runs/);
      checkpoints latest.pt and best.pt in runs/checkpoints/RUN_ID/. The job's config and
      its log (train.log, with the summary) go to hydra.run.dir, outputs/train/DATE_TIME/;
      a sweep's jobs to outputs/train-multirun/DATE_TIME/N_ABLATION/. progress=true draws a
      bar on a terminal only.

      == Config groups (group=option) ==
      $APP_CONFIG_GROUPS

      == Config (override any key: key=value) ==
      $CONFIG
      ${hydra.help.footer}
