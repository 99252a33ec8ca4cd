# beexp figures: the tables and figures of thesis §5 from the result store, into `out`.
# Examples:  beexp figures
#            beexp figures store.root=runs out=analysis reference=alpha_0.2
#            beexp figures snapshot.method=alpha_5.0 snapshot.episode=3
# Every key is described in beexp.analysis.config.FiguresSchema.
defaults:
  - figures_schema
  - _self_

store:
  root: runs
out: analysis
reference: null
methods: null
runs: null
env_label: null
seed: 0
bounds: null
formats: [png, pdf]
dpi: 150
bootstrap:
  resamples: 10000
  confidence: 0.95
paired:
  metrics: [steps]
composition:
  bin_steps: 10
  target_alpha: null
  confidence: 0.95
agreement:
  method: null
training:
  window: 50
snapshot:
  enabled: true
  method: null
  episode: 0
  checkpoint: null
  frame_ms: 250
  gif_scale: 0.5
