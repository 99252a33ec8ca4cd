# A new synthetic classroom layout (large rooms, rows of desks) for every episode seed.
layout: classroom
