"""optune: optimal PID tuning for dead-time processes, verified on the exact delay.

The public API, by the layer it comes from (``docs/architecture.md``)::

    model     FOPTD, SOPTD, IPTD, RationalPlant, PID, half_rule, pade_loop, pade_tf, ...
    spec      TuneSpec, Constraints, Uncertainty
    analysis  simulate, simulate_pade, step_metrics, step_info, frequency_metrics, verify, ...
    identification  fit_foptd, fit_soptd, fit_iptd, fit_model (models from step tests)
    rules     the classic tunings (zn_exact, simc_pid, amigo, ...), baseline_rows
    tuning    tune, TuneResult, SolverCache, global_search
    io        load_config, tune_config
    errors    OptuneError, ParameterError, ConfigError, InfeasibleSpecError, SolverError

Importing optune does not change the host process; :func:`limit_threads` caps the BLAS
and OpenMP pools at one thread (what the command line does), see :mod:`optune.threads`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .errors import (
    ConfigError,
    DataError,
    InfeasibleSpecError,
    OptuneError,
    ParameterError,
    SolverError,
)
from .lazy import attach
from .threads import limit_threads

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .analysis import (
        FrequencyMetrics,
        Metrics,
        Response,
        Verification,
        frequency_metrics,
        simulate,
        simulate_pade,
        step_info,
        step_metrics,
        ultimate_point,
        verify,
    )
    from .identification import (
        FOPTDFit,
        IPTDFit,
        SOPTDFit,
        fit_foptd,
        fit_iptd,
        fit_model,
        fit_soptd,
    )
    from .io import TuneConfig, load_config, tune_config
    from .model import (
        FOPTD,
        IPTD,
        PAPER_PLANT,
        PID,
        SOPTD,
        RationalPlant,
        Structure,
        half_rule,
        p_gain_stability_interval,
        pade_coefficients,
        pade_loop,
        pade_ss,
        pade_tf,
    )
    from .rules import (
        BASELINE_RULES,
        amigo,
        baseline,
        baseline_rows,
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
    from .spec import Constraints, TuneSpec, Uncertainty
    from .tuning import SolverCache, TuneResult, global_search, tune

__getattr__, __dir__, _exports = attach(__name__, __file__)
from .version import __version__

__all__ = [
    # model
    "FOPTD", "SOPTD", "IPTD", "RationalPlant", "PAPER_PLANT", "PID", "Structure", "half_rule",
    "pade_loop",
    "p_gain_stability_interval",
    "pade_coefficients", "pade_ss", "pade_tf",
    # spec
    "TuneSpec", "Constraints", "Uncertainty",
    # analysis
    "Response", "Metrics", "FrequencyMetrics", "Verification", "simulate", "simulate_pade",
    "step_metrics", "step_info", "frequency_metrics", "ultimate_point", "verify",
    # identification
    "fit_foptd", "FOPTDFit", "fit_soptd", "SOPTDFit", "fit_iptd", "IPTDFit", "fit_model",
    # rules
    "BASELINE_RULES", "baseline", "baselines_for", "baseline_rows", "zn_pade", "zn_exact",
    "imc_pi", "simc", "simc_pi", "simc_tight", "simc_smooth", "simc_pid", "amigo", "cohen_coon",
    "tyreus_luyben", "itae_rovira", "itae_lopez",
    # tuning
    "tune", "TuneResult", "SolverCache", "global_search",
    # io
    "TuneConfig", "load_config", "tune_config",
    # errors
    "OptuneError", "ParameterError", "ConfigError", "DataError", "InfeasibleSpecError",
    "SolverError",
    # process
    "limit_threads", "__version__",
]
