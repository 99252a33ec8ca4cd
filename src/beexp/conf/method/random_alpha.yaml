# A uniformly random alpha from the model's action set at every decision (thesis §5.1.1).
scorers: [behavioral:0.2, behavioral:5.0]
policy: uniform
