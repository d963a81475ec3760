"""Studies that answer one question with a trained policy and rollouts; each runs as `python -m`."""
