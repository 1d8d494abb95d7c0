"""Feet motion strategy (paper §4): state machine, foot targets, swing trajectories."""
