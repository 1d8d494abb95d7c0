"""Files: configuration (TOML), trajectories (CSV), summaries (JSON), run folders."""
