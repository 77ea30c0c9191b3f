"""optune.rules."""
