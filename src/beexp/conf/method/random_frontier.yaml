# A uniformly random reachable candidate.
scorers: [random]
policy: constant
