# @package env
# The thesis' exact LiDAR: no noise (the settings' defaults; docs/noise.md).
{}
