# The fixed furnished office: two crossing corridors, eight rooms, 14 solid furniture blocks
# (the default map before simulation version 2).
layout: fixed
fixed_map: furnished
