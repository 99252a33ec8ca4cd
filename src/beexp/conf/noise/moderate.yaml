# @package env
# A hobby-class 2-D LiDAR (docs/noise.md, "Presets"): range error sigma 2 cm + 1 % of the range,
# as RPLIDAR A1's data sheet states its accuracy (1 % of the range within 3 m); beams lost,
# false and max-range returns a few in a hundred (assumed, not from a data sheet).
range_noise_m: 0.02
range_noise_per_m: 0.01
beam_dropout: 0.02
spurious_returns: 0.005
lost_returns: 0.01
