"""The loop as equations: the plant, the controller, the Padé approximant of the delay,
the Padé closed loop and its Routh-Hurwitz stability.

Imports only :mod:`optune.errors` (and numpy/scipy): everything above builds on it.
"""

from .controller import PID, Structure
from .loop import (
    LoopSS,
    characteristic_polynomial,
    is_minimum_phase,
    loop_tf,
    loop_zeros,
    p_gain_stability_interval,
    pade_loop,
    routh_table_p_gain,
)
from .pade import MAX_ORDER, PadeSS, check_order, pade_coefficients, pade_ss, pade_tf
from .plant import BENCHMARK_PLANTS, FOPTD, PAPER_PLANT, default_horizon
from .stability import (
    hurwitz_margins,
    is_hurwitz,
    rhp_roots_by_routh,
    routh_array,
    routh_first_column,
)

__all__ = [
    "BENCHMARK_PLANTS", "FOPTD", "LoopSS", "MAX_ORDER", "PAPER_PLANT", "PID", "PadeSS",
    "Structure", "characteristic_polynomial", "check_order", "default_horizon",
    "hurwitz_margins", "is_hurwitz", "is_minimum_phase", "loop_tf", "loop_zeros",
    "p_gain_stability_interval", "pade_coefficients", "pade_loop", "pade_ss", "pade_tf",
    "rhp_roots_by_routh", "routh_array", "routh_first_column", "routh_table_p_gain",
]
