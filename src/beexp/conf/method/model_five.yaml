# A learned risk attitude over five Prelec alphas (docs/generalisation.md): the DQN picks alpha in
# {0.2, 0.5, 1.0, 2.0, 5.0} at every decision; 1.0 is Shannon's ranking (thesis Eq. 3.7).
scorers: [behavioral:0.2, behavioral:0.5, behavioral:1.0, behavioral:2.0, behavioral:5.0]
policy: model
