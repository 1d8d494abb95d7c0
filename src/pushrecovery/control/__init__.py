"""Controllers: joint PD, Jacobian-transpose terms, and the standing controller."""
