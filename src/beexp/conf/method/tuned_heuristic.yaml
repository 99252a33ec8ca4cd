# The heuristics' tuned knob (docs/scorers.md, "Tuned heuristic"): of the grid
# alpha x length power, and nearest, the scorer of fewest mean steps on the learners'
# validation episodes of the default map (seeds 0-4, env.starts=train; results/tuned/default.csv):
# information gain / path length^2, Prelec alpha = 0.5.
scorers: ["behavioral:0.5/m^2.0"]
