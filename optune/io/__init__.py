"""optune.io."""
