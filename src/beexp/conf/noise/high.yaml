# @package env
# A poor sensor or hard surfaces (docs/noise.md, "Presets"): sigma 3 cm + 3 % of the range, the
# accuracy Hokuyo URG-04LX's data sheet states beyond 1 m (3 % of the measurement); beams lost
# 10 %, false returns 2 %, max-range returns 5 % (assumed: glass, black and shiny surfaces).
range_noise_m: 0.03
range_noise_per_m: 0.03
beam_dropout: 0.1
spurious_returns: 0.02
lost_returns: 0.05
