# beexp eval: run `episodes` paired episodes of one method into the result store.
# Examples:  beexp eval method=alpha_0.2
#            beexp eval -m method=alpha_0.2,alpha_5.0,nearest_frontier hydra/launcher=joblib
defaults:
  - eval_schema
  - env: default
  - noise: none  # the LiDAR's noise (docs/noise.md): none, moderate, high
  - pose: known  # the pose uncertainty (docs/noise.md): known, odometry, slam
  - method: alpha_0.2
  - ablation: null  # method=model: ablation=NAME picks its newest training run
  - _self_

# episodes, seed, workers, checkpoint, progress, store.root: the defaults of
# beexp.experiment.config.EvalSchema (beexp eval --cfg job prints them).

hydra:
  job:
    name: eval
    chdir: false
  run:
    dir: outputs/eval/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/eval-multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.method}
  help:
    app_name: beexp eval
    header: |
      beexp eval: run `episodes` paired episodes of one method into the Parquet result store.
      Episode i has the same map and start for every method and every `workers`; the same
      command again resumes the job (only missing episodes run). Every job of the command
      line is composed and checked before anything runs.
    footer: |
      More: docs/eval.md. Hydra's own flags and config groups: beexp eval --hydra-help.
    template: |
      ${hydra.help.header}
      Usage: beexp eval [-m] [--cfg job] [--config-dir DIR] [key=value ...]

      Examples:
        beexp eval method=alpha_0.2                           500 episodes into runs/
        beexp eval -m method=alpha_0.2,alpha_5.0 episodes=100 workers=2
        beexp eval -m method=alpha_0.2,alpha_5.0,nearest_frontier hydra/launcher=joblib
        beexp eval env=ros env.map_path=my_map.yaml method=shannon episodes=50
        beexp eval method=model checkpoint=runs/checkpoints/RUN_ID/best.pt
        beexp eval --cfg job method=shannon                   print the config, run nothing

      Flags:
        -m, --multirun      one job per combination of the comma-separated values
        --cfg job           print the composed config and exit (--cfg hydra|all, --resolve)
        --config-dir DIR    also read DIR/method/*.yaml, DIR/env/*.yaml (your own configs)
        -sc install=bash    print the shell completion: eval "$$(beexp -sc install=bash)"
        -h, --help          this text

      Results: the store in store.root (runs/): tables runs, episodes, decisions, steps
      (read them with pandas.read_parquet("runs/episodes")). The job's config and its log
      (eval.log, with the summary) go to hydra.run.dir, outputs/eval/DATE_TIME/; a sweep's
      jobs to outputs/eval-multirun/DATE_TIME/N_METHOD/. progress=true draws a bar on a
      terminal only.

      == Config groups (group=option) ==
      $APP_CONFIG_GROUPS

      == Config (override any key: key=value) ==
      $CONFIG
      ${hydra.help.footer}
