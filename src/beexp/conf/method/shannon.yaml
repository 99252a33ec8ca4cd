# Greedy Shannon information gain per metre (thesis §5.1.1; numerically alpha = 1).
scorers: [shannon]
