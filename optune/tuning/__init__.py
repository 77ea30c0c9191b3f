"""The optimiser: the CasADi/IPOPT NLP on the Padé loop, the multi-start, the exact-delay
polish, the choice of the answer, and an independent global search to check it; the
deployed controller's NLP and tuner (:mod:`.deployed_nlp`, :mod:`.deployed`: sampled,
saturating), which :func:`tune` runs for a spec with a sample time (``TuneSpec.deployed``).

The only package that imports CasADi.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .pipeline import tune
    from .reference import GlobalOptimum, global_search
    from .result import (
        RobustBaseline,
        RobustResult,
        RobustRound,
        SkippedStart,
        StartOutcome,
        TuneResult,
        register_renderers,
    )
    from .solver import SolverCache

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = ["GlobalOptimum", "RobustBaseline", "RobustResult", "RobustRound", "SkippedStart",
           "SolverCache", "StartOutcome", "TuneResult", "global_search", "register_renderers",
           "tune"]
