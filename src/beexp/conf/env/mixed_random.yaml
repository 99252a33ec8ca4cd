# A new synthetic layout for every episode seed, office or classroom drawn with equal
# probability (issue #14: training on mixed layouts).
layout: random
