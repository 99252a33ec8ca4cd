# Thesis §5.3.2: dueling head + prioritized replay, coverage-shaped reward (Eq. 4.1).
dueling: true
prioritized: true
reward_mode: coverage
