# Thesis §5.3.2: plain head + prioritized replay, coverage-shaped reward.
dueling: false
prioritized: true
reward_mode: coverage
