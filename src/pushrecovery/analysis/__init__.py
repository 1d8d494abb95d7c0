"""Studies built on many simulations: parameter sweeps and balance maps."""
