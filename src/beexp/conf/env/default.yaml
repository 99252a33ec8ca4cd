# The default world: the fixed open office (thin walls, no furniture; docs/calibration.md) for
# every episode. Every key of beexp.sim.settings.EnvConfig may be set here or on the command line
# (env.p_free=0.25).
layout: fixed
fixed_map: open
