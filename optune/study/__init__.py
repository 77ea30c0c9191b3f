"""optune.study."""
