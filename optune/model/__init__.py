"""optune.model."""
