# The default world: the fixed open office (thin walls, no furniture; docs/calibration.md) for
# every episode, as env=office_open. Every key of beexp.sim.settings.EnvConfig may be set here or
# on the command line (env.p_free=0.25).
defaults:
  - office_open
  - _self_
