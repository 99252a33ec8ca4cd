# A new synthetic layout for every episode seed, office or classroom drawn with equal
# probability (training on mixed layouts).
layout: random
