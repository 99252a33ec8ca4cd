# A learned choice among three scorers (docs/generalisation.md): the thesis' two risk attitudes and the
# nearest frontier, picked by a DQN at every decision.
scorers: [behavioral:0.2, behavioral:5.0, nearest]
policy: model
