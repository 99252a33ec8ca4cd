# @package env
# The odometry drift of pose=odometry with a SLAM back end's corrections (docs/noise.md, "Pose
# uncertainty"): the error never beyond 0.1 m (one cell) and 0.05 rad (2.9 degrees) (assumed).
odometry_noise_m: 0.02
odometry_noise_rad: 0.02
pose_error_max_m: 0.1
pose_error_max_rad: 0.05
