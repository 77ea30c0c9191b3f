"""The seed paper (Enwerem & Okoro), reproduced number by number.

``reproduction`` computes (:func:`reproduce`, the figures), ``records`` holds the results
(:class:`PaperReproduction` and its rows), ``comparisons`` sets every printed number
beside optune's and ``report`` renders the text (:func:`format_report`).
"""

from .reproduction import PAPER_CITATION, PaperReproduction, format_report, reproduce

__all__ = ["PAPER_CITATION", "PaperReproduction", "format_report", "reproduce"]
