"""The learner (thesis §4.4): Q-network, replay buffer, Double-DQN update, greedy policy,
checkpoints and the shipped model. The training loop that drives it is
:mod:`beexp.experiment.train`."""
