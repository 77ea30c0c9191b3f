"""The simulators' time grids: the nodes of a delay interval (uniform at the target step,
graded near its start), the default steps, and the checks of the arguments that set them
(``horizon``, ``step``). How the simulators use them: :mod:`optune.analysis.simulation`
("Grids"); what they cost: :mod:`optune.analysis.budget`."""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import ParameterError
from ..model.plants import Plant, default_horizon, time_scales

__all__ = ["PLANT_TYPES", "GRADED_SPAN", "BLOCK_STEPS", "real_number", "check_horizon",
           "check_step", "uniform_count", "interval_nodes", "default_step", "graded_scale"]


#: What the simulators accept as ``plant`` (for the messages).
PLANT_TYPES = "an FOPTD, SOPTD, IPTD or RationalPlant"


def real_number(value: object) -> float | None:
    """``float(value)`` for a real number (int, float, numpy scalar; not bool or str), else None."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    return float(value)


def check_horizon(plant: Plant, horizon: object) -> float:
    """The horizon in seconds: :func:`default_horizon` for None, else a finite real > 0."""
    if horizon is None:
        return default_horizon(plant)
    h = real_number(horizon)
    if h is None or not (h > 0.0 and math.isfinite(h)):
        raise ParameterError(f"horizon: must be a finite number > 0 s, got {horizon!r}")
    return h


def check_step(step: object) -> float | None:
    """None (the default grid) or a finite real step > 0 s."""
    if step is None:
        return None
    h = real_number(step)
    if h is None or not (h > 0.0 and math.isfinite(h)):
        raise ParameterError(f"step: must be > 0 s and finite, got {step!r}")
    return h


#: The graded nodes of a delay interval reach this many times the fast time constant.
#: The filter's kick returns once per delay interval, each time convolved with the
#: filter once more (generation j ~ t^(j-1) e^(-t/tf), scaled by rho^j, rho = -kd k/tau),
#: so the fast transient at an interval start decays only like e^(-(1-|rho|) t/tf):
#: 30 tf (e^-30 for one generation) left it unresolved for tf << step (an error growing
#: like step^2/tf: 0.04 at tf = 1e-7, ~400 at tf = 1e-9 on the paper's tuned PID);
#: 300 tf resolves it for |rho| <= 0.9.
GRADED_SPAN = 300.0


def uniform_count(theta: float, h: float) -> int:
    """Uniform steps of a delay interval at the target step ``h`` (at least 8)."""
    return max(8, math.ceil(theta / h))


def interval_nodes(theta: float, fast: float, h: float) -> np.ndarray:
    """Node offsets in [0, theta]: uniform step <= h, plus a geometric refinement (ratio
    2^(1/4)) from fast/4 up to :data:`GRADED_SPAN` fast, so the derivative filter's (or
    the plant's) fast transients (time constant ``fast``) are resolved until they have
    died out."""
    m = uniform_count(theta, h)
    uni = np.linspace(0.0, theta, m + 1)
    graded = []
    s = fast / 4.0
    top = min(GRADED_SPAN * fast, theta)
    while s < top:
        graded.append(s)
        s *= 2.0 ** 0.25
    nodes = np.unique(np.concatenate([uni, graded]))
    # drop near-duplicates (a graded node that falls on a uniform one up to rounding);
    # graded nodes are >= fast/21 apart, so the tolerance stays below that
    tol = min(1e-9 * theta, 1e-3 * fast)
    keep = np.concatenate([[True], np.diff(nodes) > tol])
    keep[-1] = True
    nodes = nodes[keep]
    if nodes.size > 2 and nodes[-1] - nodes[-2] <= tol:
        nodes = np.delete(nodes, -2)
    return nodes


#: Steps per block of a long delay interval (:class:`_BlockedLoop`).
BLOCK_STEPS = 64


def default_step(plant: Plant, horizon: float, step: float | None) -> float:
    """The target step of the exact-delay grid: ``step``, or min(theta, T)/30 with T the
    plant's fastest time scale (:func:`~optune.model.plants.time_scales`; tau for the
    FOPTD) and at most max(horizon, theta)/400 (>= 400 steps over a horizon; a horizon
    shorter than theta, where y = 0 throughout, does not refine every delay interval
    further)."""
    if step is None:
        fast = time_scales(plant)[0]
        return float(min(min(plant.theta, fast) / 30.0, max(horizon, plant.theta) / 400.0))
    h = check_step(step)
    assert h is not None
    return h


def graded_scale(plant: Plant, tf: float | None, step: float) -> float:
    """The time constant the graded nodes resolve: the filter's ``tf`` (None: no filter),
    the plant's fastest time scale (:func:`~optune.model.plants.time_scales`; tau for
    the FOPTD) or the step, whichever is smallest."""
    fast = time_scales(plant)[0]
    return min(tf if tf is not None else fast, fast, step)
