"""The loop as equations: the plant, the controller, the Padé approximant of the delay,
the Padé closed loop and its Routh-Hurwitz stability.

Imports only :mod:`optune.errors` (and numpy/scipy): everything above builds on it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .controller import DERIVATIVES, PID, Structure, derivative_kind, feedback_polynomials
    from .forms import TIME_UNITS, Forms, proportional_band, repeats_per_minute, time_in
    from .loop import (
        NUMPY,
        Arithmetic,
        LoopMatrices,
        LoopSS,
        characteristic_coefficients,
        characteristic_polynomial,
        is_minimum_phase,
        loop_matrices,
        loop_tf,
        loop_zeros,
        p_gain_stability_interval,
        pade_loop,
        routh_table_p_gain,
    )
    from .pade import MAX_ORDER, PadeSS, check_order, pade_coefficients, pade_ss, pade_tf
    from .plants import (
        BENCHMARK_PLANTS,
        FOPTD,
        IPTD,
        KINDS,
        PAPER_PLANT,
        SOPTD,
        Plant,
        PlantBox,
        RationalPlant,
        as_foptd,
        as_plant,
        default_horizon,
        is_plant,
        plant_kind,
        time_scales,
    )
    from .realisation import Realisation, proper_realisation
    from .reduction import Reduction, cancel_zero, half_rule, half_rule_reduction
    from .stability import (
        hurwitz_margins,
        is_hurwitz,
        rhp_roots_by_routh,
        routh_array,
        routh_first_column,
        routh_rows,
    )

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = [
    "BENCHMARK_PLANTS", "DERIVATIVES", "FOPTD", "MAX_ORDER", "NUMPY", "PAPER_PLANT", "PID",
    "PlantBox",
    "Arithmetic", "LoopMatrices", "LoopSS", "PadeSS", "Structure", "as_foptd",
    "characteristic_coefficients", "characteristic_polynomial", "check_order",
    "default_horizon", "derivative_kind", "feedback_polynomials", "hurwitz_margins",
    "is_hurwitz", "is_minimum_phase", "loop_matrices", "loop_tf", "loop_zeros",
    "p_gain_stability_interval", "pade_coefficients", "pade_loop", "pade_ss", "pade_tf",
    "rhp_roots_by_routh", "routh_array", "routh_first_column", "routh_rows",
    "routh_table_p_gain",
    # the plant hierarchy beyond the FOPTD (optune.model.plants, optune.model.realisation)
    "IPTD", "KINDS", "SOPTD", "Plant", "RationalPlant", "Realisation", "as_plant", "is_plant",
    "plant_kind", "proper_realisation", "time_scales",
    # Skogestad's half rule (optune.model.reduction)
    "Reduction", "cancel_zero", "half_rule", "half_rule_reduction",
    # the industrial forms (optune.model.forms)
    "TIME_UNITS", "Forms", "proportional_band", "repeats_per_minute", "time_in",
]
