"""The classic tuning rules (for FOPTD plants, SIMC for every model class, and each rule for
any plant, maybe on its half-rule model) and their rows in a comparison."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .classic import (
        BASELINE_RULES,
        HALF_RULE,
        BaselineRule,
        amigo,
        applicable,
        baseline,
        baseline_skips,
        baselines_for,
        cohen_coon,
        imc_pi,
        itae_lopez,
        itae_rovira,
        simc,
        simc_pi,
        simc_pid,
        simc_smooth,
        simc_tight,
        tyreus_luyben,
        zn_exact,
        zn_pade,
    )
    from .rows import BaselineRow, baseline_row, baseline_rows, verified_baselines

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = [
    "BASELINE_RULES", "HALF_RULE", "BaselineRow", "BaselineRule", "amigo", "applicable",
    "baseline", "baseline_row", "baseline_rows", "baseline_skips", "baselines_for",
    "cohen_coon", "imc_pi", "itae_lopez", "itae_rovira", "simc", "simc_pi", "simc_pid",
    "simc_smooth", "simc_tight", "tyreus_luyben", "verified_baselines", "zn_exact", "zn_pade",
]
