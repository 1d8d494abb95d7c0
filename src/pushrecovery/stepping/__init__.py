"""Feet motion strategy (paper §4): state machine, which leg steps, foot targets and the
capture point they serve, swing trajectories."""
