"""Plots and videos, drawn from recorded state only (never inside the control loop)."""
