# Greedy Renyi information gain per metre, order gamma = 2 (the thesis does not give its gamma).
scorers: [renyi:2.0]
