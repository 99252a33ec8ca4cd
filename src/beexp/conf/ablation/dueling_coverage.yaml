# Thesis §5.3.2: dueling head + uniform replay, coverage-shaped reward.
dueling: true
prioritized: false
reward_mode: coverage
