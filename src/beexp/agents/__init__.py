"""The learned α policy (thesis §4.4): network, replay, TD update, checkpoints, training loop."""
