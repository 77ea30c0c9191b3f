"""optune.tuning."""
