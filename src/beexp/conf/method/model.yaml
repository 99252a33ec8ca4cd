# The learned risk attitude: a DQN picks alpha in {0.2, 5.0} at every decision (thesis §4.4).
scorers: [behavioral:0.2, behavioral:5.0]
policy: model
