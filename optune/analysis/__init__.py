"""optune.analysis."""
