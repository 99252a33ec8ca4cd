# A learned frontier choice: a DQN scores every frontier candidate of a decision from metric,
# size-free features (the candidate table, docs/frontier-policy.md) and drives to the best.
# Its actions are the rows of the table; a row without a candidate plays the nearest frontier.
scorers: [nearest]
policy: model
observation: candidates
