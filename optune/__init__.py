"""optune: optimal PID tuning for FOPTD processes, verified on the exact delay."""

from __future__ import annotations

import os as _os

# optune's matrices are tiny (3 to 20 states): multithreaded BLAS only adds overhead, and
# on a loaded 2-core machine its spinning threads made one simulation 10x slower. Limit
# BLAS and OpenMP to one thread: through the environment for every library loaded from
# now on (numpy if it is not loaded yet; CasADi's IPOPT plugin, whose MUMPS runs OpenMP
# threads that doubled the CPU time of a solve for no gain in wall time), through
# threadpoolctl for the pools numpy and scipy already hold. Set
# OPTUNE_KEEP_BLAS_THREADS=1 to opt out.
_LIMIT_BLAS = not _os.environ.get("OPTUNE_KEEP_BLAS_THREADS")
if _LIMIT_BLAS:
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        _os.environ.setdefault(_var, "1")

from importlib.metadata import PackageNotFoundError, version

from .model.controller import PID, Structure
from .errors import (
    ConfigError,
    InfeasibleSpecError,
    OptuneError,
    ParameterError,
    SolverError,
)
from .analysis.frequency import FrequencyMetrics, frequency_metrics, ultimate_point
from .model.loop import p_gain_stability_interval, pade_loop
from .analysis.metrics import Metrics, step_metrics
from .model.pade import pade_coefficients, pade_ss, pade_tf
from .model.plant import FOPTD, PAPER_PLANT
from .analysis.simulation import Response, simulate, simulate_pade

if _LIMIT_BLAS:
    # numpy (and scipy, loaded by the modules above) may have been imported before us
    # with their own BLAS thread pools: limit every pool loaded by now
    import scipy.linalg as _scipy_linalg  # noqa: F401  (loads scipy's BLAS)
    from threadpoolctl import threadpool_limits as _threadpool_limits

    _threadpool_limits(1)

try:
    __version__ = version("optune")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = [
    "FOPTD", "PAPER_PLANT", "PID", "Structure", "Response", "Metrics", "FrequencyMetrics",
    "simulate", "simulate_pade", "step_metrics", "frequency_metrics", "ultimate_point",
    "pade_loop", "p_gain_stability_interval", "pade_coefficients", "pade_ss", "pade_tf",
    "OptuneError", "ParameterError", "ConfigError", "InfeasibleSpecError", "SolverError",
    "__version__",
]
