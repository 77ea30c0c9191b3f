"""The seed paper (Enwerem & Okoro), reproduced number by number."""

from .reproduction import PaperReproduction, format_report, reproduce

__all__ = ["PaperReproduction", "format_report", "reproduce"]
