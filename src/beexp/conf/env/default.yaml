# The fixed office map of thesis Fig. 5.1 for every episode; every key of beexp.env.EnvConfig
# may be set here or on the command line (env.p_free=0.25).
layout: fixed
