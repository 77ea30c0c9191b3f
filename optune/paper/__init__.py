"""The seed paper (Enwerem & Okoro), reproduced number by number.

``reproduction`` computes (:func:`reproduce`, the figures), ``records`` holds the results
(:class:`PaperReproduction` and its rows), ``comparisons`` sets every printed number
beside optune's and ``report`` renders the text (:func:`format_report`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .reproduction import PAPER_CITATION, PaperReproduction, format_report, reproduce

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = ["PAPER_CITATION", "PaperReproduction", "format_report", "reproduce"]
