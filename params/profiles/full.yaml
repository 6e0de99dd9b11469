# The thesis's settings: every run's `full:` block as it stands (no overrides).
