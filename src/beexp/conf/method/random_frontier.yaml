# A uniformly random reachable candidate.
scorers: [random]
