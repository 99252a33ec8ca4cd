# @package env
# The thesis' robot: it knows its pose (the settings' defaults; docs/noise.md).
{}
