# The fixed open office: side rooms off a shared corridor, 1-cell walls, no furniture (the
# default world; docs/calibration.md).
layout: fixed
fixed_map: open
