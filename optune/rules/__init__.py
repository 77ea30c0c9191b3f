"""The classic tuning rules for FOPTD plants and their rows in a comparison."""

from .classic import (
    BASELINE_RULES,
    BaselineRule,
    amigo,
    applicable,
    baseline,
    baselines_for,
    cohen_coon,
    imc_pi,
    itae_lopez,
    itae_rovira,
    simc_pi,
    simc_pid,
    simc_smooth,
    simc_tight,
    tyreus_luyben,
    zn_exact,
    zn_pade,
)
from .rows import BaselineRow, baseline_row, baseline_rows, verified_baselines

__all__ = [
    "BASELINE_RULES", "BaselineRow", "BaselineRule", "amigo", "applicable", "baseline",
    "baseline_row", "baseline_rows", "baselines_for", "cohen_coon", "imc_pi", "itae_lopez",
    "itae_rovira", "simc_pi", "simc_pid", "simc_smooth", "simc_tight", "tyreus_luyben",
    "verified_baselines", "zn_exact", "zn_pade",
]
