"""The exact-delay ground truth: simulation with the exact delay, step metrics, the exact
frequency response, and the verdict on a specification.

Never imports CasADi or the tuner: this is what every gain optune reports is checked
against.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .budget import SimulationSize, check_spec_work, check_work, simulation_size
    from .envelope import Envelope, set_envelope
    from .frequency import (
        FrequencyMetrics,
        LoopFrequencyResponse,
        UltimatePoint,
        common_frequency_grid,
        frequency_grid,
        frequency_metrics,
        loop_frequency_responses,
        loop_response,
        nyquist_encirclements,
        ultimate_point,
    )
    from .metrics import Metrics, integral_criteria, integrals, step_info, step_metrics
    from .robust import PlantCheck, PlantSet, RobustVerification, screen_set, verify_set
    from .simulation import (
        Response,
        Sensitivity,
        simulate,
        simulate_pade,
        simulate_sensitivity,
        steady_state,
    )
    from .verification import (
        OVERSHOOT_TOL_PCT,
        RELATIVE_TOL,
        Verification,
        model_metrics,
        objective_of,
        precheck,
        steady_state_control,
        verify,
    )

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = [
    "Envelope", "screen_set", "set_envelope",
    "PlantCheck", "PlantSet", "RobustVerification", "verify_set", "precheck",
    "FrequencyMetrics", "LoopFrequencyResponse", "Metrics", "OVERSHOOT_TOL_PCT",
    "RELATIVE_TOL", "Response", "Sensitivity", "SimulationSize", "UltimatePoint",
    "Verification", "check_spec_work", "check_work", "common_frequency_grid", "frequency_grid",
    "frequency_metrics", "integral_criteria", "integrals", "loop_frequency_responses",
    "loop_response", "model_metrics", "nyquist_encirclements", "objective_of", "simulate",
    "simulate_pade", "simulate_sensitivity", "simulation_size", "steady_state",
    "steady_state_control", "step_info", "step_metrics", "ultimate_point", "verify",
]
