# @package env
# Odometry alone (docs/noise.md, "Pose uncertainty"): the pose error a random walk of sigma 2 cm
# per axis and 0.02 rad (1.1 degrees) after 1 m driven, growing with the square root of the
# distance, unbounded (assumed round values, not from a data sheet).
odometry_noise_m: 0.02
odometry_noise_rad: 0.02
