# Thesis §5.3.2: dueling head + prioritized replay, Shannon-entropy reward (Eq. 4.2).
dueling: true
prioritized: true
reward_mode: shannon
