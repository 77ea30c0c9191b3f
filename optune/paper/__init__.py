"""optune.paper."""
