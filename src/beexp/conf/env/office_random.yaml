# A new synthetic office layout for every episode seed.
layout: office
