"""The simulation work budget: what a simulation costs, and the limit it must stay under.

The work of a simulation is known before anything is allocated: the delay intervals
times the nodes per interval (exact delay) or horizon/step (the uniform grid of the
Padé and delay-free paths). :func:`simulation_size` predicts it and its memory,
:func:`check_work` refuses a simulation above :data:`MAX_SAMPLES` time nodes with a
one-line :class:`~optune.errors.ParameterError` that names the limit and a horizon or
step under it (or the plant, when one delay interval alone needs more at the default
step: theta/T above ~33 000); every simulator calls it first. On the Padé model's grid a
derivative filter is resolved down to horizon/MAX_SAMPLES at most (the filter of tf =
kd/(N kp) goes to 0 with kd): the grid is refused only when the plant's own time scales
need more samples.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import ParameterError
from ..model.controller import PID
from ..model.pade import check_order
from ..model.plants import Plant, is_plant, time_scales
from ..spec import AUTO_ORDERS, TuneSpec
from .grid import (
    BLOCK_STEPS,
    GRADED_SPAN,
    PLANT_TYPES,
    check_horizon,
    check_step,
    default_step,
    graded_scale,
    interval_nodes,
    real_number,
)

__all__ = ["MAX_SAMPLES", "DENSE_INTERVAL_NODES", "SimulationSize", "simulation_size",
           "check_spec_work", "check_work", "dense_interval", "lti_step", "predict_work"]


#: Largest number of time nodes one simulation may compute (``simulate``,
#: ``simulate_sensitivity``, ``simulate_pade``). Measured peak memory per node: exact delay
#: ~60 bytes plus ~70 per sensitivity column (<= 0.28 GB at the limit with three gains,
#: plus ~170 bytes per node in :func:`optune.analysis.metrics.step_metrics`; a long delay
#: interval marched in blocks <= 0.25 GB at the limit with three gains, all of it one
#: interval); the uniform grid of
#: the Padé/LTI path ~50 + 25 nz bytes for nz loop states (<= 0.41 GB for Padé(12) with a
#: filtered PID). The paper case (horizon 10 s) uses ~1.8e3 nodes, a 300 s horizon on it
#: 5.4e4, and the tuner simulates hundreds of times per call, so one simulation stays
#: well below a second and a few hundred MB.
MAX_SAMPLES = 1_000_000

#: Largest number of nodes in one delay interval for the dense interval operators (an
#: FOPTD; fewer for a plant with more states, at the same memory: :func:`dense_interval`); a
#: longer interval is marched in blocks (:class:`_BlockedLoop`), whose memory grows only
#: linearly with the nodes, so the only limit on a long delay interval is
#: :data:`MAX_SAMPLES`. The dense operators are (3 n) x (2 n) and (3 n) x (3 n) for n
#: nodes (3 = the FOPTD's states plus I and F; nz for a plant with nz - 2 states): peak
#: memory ~312 n^2 bytes while they are built and ~(200 + 96 g) n^2 bytes while the loop
#: is marched with g sensitivity columns (measured), i.e. 0.3-0.5 GB at n = 1000, and
#: their construction takes O(n^3) time (1.5 s at n = 1000). The default step
#: min(theta, tau)/30 gives ~30 max(1, theta/tau) + 41 nodes: up to theta/tau = 31.9 an
#: FOPTD is marched with dense operators (the grid and the numbers it has always had).
#: With nz states the build grows to ~(312 + 168 (nz - 3)) n^2 bytes; :func:`dense_interval`
#: keeps it at the FOPTD's 0.31 GB (n <= 806 for nz = 4, 563 for nz = 7).
DENSE_INTERVAL_NODES = 1_000

#: Upper bound of the graded nodes :func:`interval_nodes` adds to an interval
#: (fast/4 .. GRADED_SPAN fast at ratio 2^(1/4): ceil(4 log2(1200)) = 41).
_GRADED_MAX = math.ceil(4.0 * math.log2(4.0 * GRADED_SPAN))
#: Measured memory models (bytes), see :data:`MAX_SAMPLES` and :data:`DENSE_INTERVAL_NODES`.
_BYTES_PER_SAMPLE, _BYTES_PER_SAMPLE_GAIN = 64, 72
_BYTES_PER_NODE2_BUILD, _BYTES_PER_NODE2_MARCH, _BYTES_PER_NODE2_GAIN = 312, 200, 96
#: ... and the build's growth per state beyond the FOPTD's nz = 3 (measured 448 at
#: nz = 4, 953 at nz = 7).
_BYTES_PER_NODE2_STATE = 168
#: The blocked march (:class:`_BlockedLoop`), measured (upper bounds): bytes per node
#: computed, per node of one delay interval (its grid and the input data of the interval
#: being marched) and per distinct block and state (its operators), each plus so much per
#: sensitivity column.
_BLOCKED_BYTES_PER_SAMPLE, _BLOCKED_BYTES_PER_SAMPLE_GAIN = 40, 24
_BLOCKED_BYTES_PER_NODE, _BLOCKED_BYTES_PER_NODE_GAIN = 64, 32
_BLOCKED_BYTES_PER_PART_STATE, _BLOCKED_BYTES_PER_PART_STATE_GAIN = 200_000, 50_000
_LTI_BYTES_PER_SAMPLE, _LTI_BYTES_PER_STATE = 48, 24


class SimulationSize(NamedTuple):
    """The predicted work of one simulation (see :func:`simulation_size`).

    Attributes
    ----------
    samples : int
        Time nodes the simulator computes and stores (exact delay: delay intervals x
        nodes per interval; the response keeps those up to the horizon plus an end
        node, so ``len(resp.t) <= samples + 1``; LTI/Padé grid: ``len(resp.t)``).
    nbytes : int
        Estimated peak memory in bytes (measured models; the dense interval operators
        and the sensitivity columns included).
    interval_nodes : int
        Nodes per delay interval of the exact-delay grid (0 on the uniform LTI grid).
    """

    samples: int
    nbytes: int
    interval_nodes: int


def _count(x: float) -> int:
    """A (possibly astronomically large) non-negative count as an int."""
    return int(min(x, 1e300))


def _exact_nodes(plant: Plant, pid: PID | None, step: float) -> tuple[float, bool]:
    """Nodes per delay interval at ``step`` and whether that count is exact.

    Exact (from :func:`interval_nodes` itself) for a given ``pid``; an upper bound
    (uniform + :data:`_GRADED_MAX`) for ``pid=None``; a lower bound (the uniform nodes)
    when it is above :data:`MAX_SAMPLES` (not built).
    """
    theta = plant.theta
    m = max(8.0, math.ceil(theta / step)) if math.isfinite(theta / step) else math.inf
    if m > MAX_SAMPLES:
        return m + 1.0, False
    if pid is None:
        return m + 1.0 + _GRADED_MAX, False
    filt = pid.kd != 0.0 and pid.tf > 0.0
    return float(interval_nodes(theta, graded_scale(plant, pid.tf if filt else None, step),
                                step).size), True


def _build_bytes_per_node2(nz: int) -> int:
    """Peak bytes per (node per interval)^2 while the dense operators are built."""
    return _BYTES_PER_NODE2_BUILD + _BYTES_PER_NODE2_STATE * (nz - 3)


def dense_interval(n1: float, nz: int) -> bool:
    """True if a delay interval of ``n1`` nodes is marched with dense operators: at most
    :data:`DENSE_INTERVAL_NODES` nodes, and the operators of a plant with more states than
    the FOPTD's (``nz`` > 3) no larger than the FOPTD's at that limit."""
    return n1 <= DENSE_INTERVAL_NODES and \
        n1 * n1 * _build_bytes_per_node2(nz) <= _build_bytes_per_node2(3) * DENSE_INTERVAL_NODES**2


#: Upper bound of the distinct blocks of a :class:`_BlockedLoop`: the graded start of an
#: interval (at most GRADED_SPAN uniform steps plus the graded nodes), the block across
#: its end, the uniform blocks and the last, shorter one.
_BLOCK_PARTS_MAX = math.ceil((GRADED_SPAN + _GRADED_MAX) / BLOCK_STEPS) + 3


def lti_step(plant: Plant, pid: PID | None, A: np.ndarray | None, horizon: float,
             step: float | None, tf_min: float | None = None) -> float:
    """Step of the uniform grid of the Padé/LTI simulation (``step`` or the default).

    With T the plant's fastest time scale (:func:`~optune.model.plants.time_scales`; tau
    for the FOPTD), the default resolves min(T, theta)/30, a derivative filter (tf, at
    least T/3000 and, on the Padé model (theta > 0), at least horizon/(MAX_SAMPLES - 1):
    a filter faster than that is not resolved further, where the grid would otherwise
    exceed :data:`MAX_SAMPLES`) and, without a delay, the loop's fastest mode |lambda| of
    ``A`` (0.5/|lambda|, at least horizon/200000 s), with at least 400 steps.
    ``pid=None``: the smallest of these over all gains (|lambda| -> inf) and every filter
    tf >= ``tf_min`` (None: tf -> 0; inf: no filtered derivative).
    """
    if step is not None:
        return step
    fast = time_scales(plant)[0]
    h = (min(fast, plant.theta) if plant.theta > 0 else fast) / 30.0
    floor = fast / 3000.0
    if plant.theta > 0.0:
        # the largest step with at most MAX_SAMPLES samples (1e-12 above it for the rounding)
        floor = max(floor, horizon / (MAX_SAMPLES - 1) * (1.0 + 1e-12))
    if pid is None:
        tf = 0.0 if tf_min is None else tf_min
        if tf < math.inf:
            h = min(h, max(tf, floor))
    elif pid.kd != 0.0 and pid.tf > 0.0:
        h = min(h, max(pid.tf, floor))
    if plant.theta == 0.0:
        if pid is None:
            h = min(h, horizon / 200000.0)
        else:
            lam = float(np.max(np.abs(np.linalg.eigvals(A)))) if A is not None and A.size \
                else 0.0
            if lam > 0.0:
                h = min(h, max(0.5 / lam, horizon / 200000.0))
    return min(h, horizon / 400.0)


def _lti_samples(horizon: float, step: float) -> float:
    n = horizon / step
    return max(float(math.ceil(n)) if math.isfinite(n) else math.inf, 10.0) + 1.0


def _fmt_count(x: float) -> str:
    """A count with thousands separators, or in e-notation when it is huge."""
    return f"{x:,.0f}" if x < 1e7 else f"{x:.2g}"


def _fmt_up(x: float) -> str:
    """``x`` rounded *up* to 3 significant digits (a bound to stay above)."""
    q = 10.0 ** (math.floor(math.log10(x)) - 2)
    return f"{math.ceil(x / q * (1 - 1e-12)) * q:.3g}"


def _fmt_down(x: float) -> str:
    """``x`` rounded *down* to 4 significant digits (a bound to stay below)."""
    q = 10.0 ** (math.floor(math.log10(x)) - 3)
    return f"{math.floor(x / q * (1 + 1e-12)) * q:.4g}"


def predict_work(plant: Plant, pid: PID | None, horizon: float, step: float | None,
                 n_gains: int, pade_order: int | None, A: np.ndarray | None = None,
                 check: bool = False, tf_min: float | None = None, unit: str = "s"
                 ) -> SimulationSize:
    """:func:`simulation_size` on validated arguments; with ``check``, raise above a limit
    (the message's times labelled ``unit``)."""
    if pade_order is None and plant.theta > 0.0:
        return _exact_work(plant, pid, horizon, step, n_gains, check, unit)
    if A is None and pid is not None:
        from ..model.loop import pade_loop  # scipy.linalg: not for a bound over the gains

        A = pade_loop(plant, pid, pade_order or 1).A
    if A is not None:
        nz = A.shape[0]
    else:  # bound over the gains: delay states + plant + integral + filter
        nz = (pade_order or 0) * (plant.theta > 0.0) + plant.order + 2
    h = lti_step(plant, pid, A, horizon, step, tf_min)
    samples = _lti_samples(horizon, h)
    out = SimulationSize(_count(samples), _count(samples * (
        _LTI_BYTES_PER_SAMPLE + _LTI_BYTES_PER_STATE * nz)), 0)
    if check and samples > MAX_SAMPLES:
        need = f"needs {samples:.2g} samples, above the limit of {MAX_SAMPLES:,}"
        h_min = horizon / (MAX_SAMPLES - 2)
        if step is not None and _lti_samples(
                horizon, lti_step(plant, pid, A, horizon, None, tf_min)) <= MAX_SAMPLES:
            raise ParameterError(f"step: {h:.3g} {unit} over a horizon of {horizon:g} {unit} "
                                 f"{need}; use a step >= {_fmt_up(h_min)} {unit}")
        raise ParameterError(
            f"horizon: {horizon:g} {unit} at a step of {h:.3g} {unit} {need}; use a horizon "
            f"<= {_fmt_down((MAX_SAMPLES - 2) * h)} {unit} or a step >= {_fmt_up(h_min)} {unit}")
    return out


def _exact_work(plant: Plant, pid: PID | None, horizon: float, step: float | None,
                n_gains: int, check: bool, unit: str = "s") -> SimulationSize:
    theta = plant.theta
    h = default_step(plant, horizon, step)
    n1, _ = _exact_nodes(plant, pid, h)
    ratio = horizon / theta
    n_int = float(math.ceil(ratio - 1e-12)) if math.isfinite(ratio) else math.inf
    samples = n_int * n1
    # nz = n + 2 states: both grow with nz (measured for nz = 3, 4 and 7; upper bounds)
    nz = plant.order + 2
    if dense_interval(n1, nz):
        node_bytes = n1 * n1 * max(_build_bytes_per_node2(nz), (
            _BYTES_PER_NODE2_MARCH + _BYTES_PER_NODE2_GAIN * n_gains) * (nz / 3.0))
        nbytes = node_bytes + samples * (_BYTES_PER_SAMPLE + _BYTES_PER_SAMPLE_GAIN * n_gains)
    else:
        node_bytes = _BLOCK_PARTS_MAX * nz * (
            _BLOCKED_BYTES_PER_PART_STATE + _BLOCKED_BYTES_PER_PART_STATE_GAIN * n_gains) \
            + n1 * (_BLOCKED_BYTES_PER_NODE + _BLOCKED_BYTES_PER_NODE_GAIN * n_gains)
        nbytes = node_bytes + samples * (_BLOCKED_BYTES_PER_SAMPLE
                                         + _BLOCKED_BYTES_PER_SAMPLE_GAIN * n_gains)
    out = SimulationSize(_count(samples), _count(nbytes), _count(n1))
    if not check or samples <= MAX_SAMPLES:
        return out
    # a step that fits: at most MAX_SAMPLES / n_int nodes per interval, graded included
    m_max = (math.floor(MAX_SAMPLES / n_int) - 1 - _GRADED_MAX if n_int <= MAX_SAMPLES
             else 0)
    larger = f"a step >= {_fmt_up(theta / m_max)} {unit}" if m_max >= 8 else ""
    if n1 > MAX_SAMPLES:
        # one delay interval alone is too long: no horizon helps
        need = (f"needs {_fmt_count(n1)} nodes per delay interval of {theta:g} {unit}, above "
                f"the limit of {MAX_SAMPLES:,} samples")
        if step is not None:
            raise ParameterError(f"step: {h:.3g} {unit} {need}; use "
                                 f"{larger or 'a larger step'}")
        fast = time_scales(plant)[0]
        T = plant.time_scale_symbol
        which = "" if T != "T" else f" (T = {fast:g} {unit}, its fastest time scale)"
        r_max = (MAX_SAMPLES - 1 - _GRADED_MAX) / 30.0
        raise ParameterError(
            f"plant: theta/{T} = {theta / fast:.3g}{which} at the default step {T}/30 = "
            f"{h:.3g} {unit} {need}; use theta/{T} <= {r_max:.4g}"
            + (f" or, calling the simulator, {larger}" if larger else ""))
    need = (f"needs {samples:.2g} samples ({n_int:.3g} delay intervals of {n1:.0f} "
            f"nodes), above the limit of {MAX_SAMPLES:,}")
    h_max = _fmt_down(math.floor(MAX_SAMPLES / n1) * theta)
    if step is not None and n_int * _exact_nodes(
            plant, pid, default_step(plant, horizon, None))[0] <= MAX_SAMPLES:
        raise ParameterError(f"step: {h:.3g} {unit} over a horizon of {horizon:g} {unit} "
                             f"{need}; use {larger or 'the default step'}")
    short = ""
    fast = time_scales(plant)[0]
    if step is None and theta < fast:
        # a delay shorter than the plant's fastest time scale: its intervals are many, each
        # of about the same nodes; a longer delay has fewer (or none: theta = 0)
        short = (f", or a delay >= {_fmt_up(horizon * n1 / MAX_SAMPLES)} {unit}; a delay of "
                 f"{theta:g} {unit} against the plant's {fast:g} {unit} may be negligible "
                 "(delay 0 simulates without delay intervals)")
    raise ParameterError(f"horizon: {horizon:g} {unit} at a step of {h:.3g} {unit} {need}; use "
                         f"a horizon <= {h_max} {unit}" + (f" or {larger}" if larger else "")
                         + short)


def _gain_count(n_gains: object) -> int:
    if isinstance(n_gains, bool) or not isinstance(n_gains, (int, np.integer)) \
            or not 0 <= n_gains <= 3:
        raise ParameterError(f"n_gains: must be an integer 0..3, got {n_gains!r}")
    return int(n_gains)


def simulation_size(
    plant: Plant,
    pid: PID | None,
    horizon: float | None = None,
    *,
    step: float | None = None,
    n_gains: int = 0,
    pade_order: int | None = None,
    tf_min: float | None = None,
) -> SimulationSize:
    """Predict the work of one simulation before anything is allocated.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    pid : PID or None
        The controller. The exact-delay grid depends on it only through tf (a filtered
        derivative adds at most 41 graded nodes per delay interval), the uniform grid of
        the Padé model through tf, and the θ = 0 grid through tf and the loop's fastest
        mode; ``None`` gives a bound valid for every PID whose filter is ``tf_min`` or
        slower.
    horizon : float, optional
        End time in seconds (default :func:`default_horizon`).
    step : float, optional
        The ``step`` that would be passed to the simulator (None = its default).
    n_gains : int
        Sensitivity columns (0..3; ``len(gains)`` of :func:`simulate_sensitivity`).
        Ignored on the uniform LTI grid.
    pade_order : int, optional
        None: :func:`simulate` / :func:`simulate_sensitivity` (the exact delay; the
        uniform LTI grid for θ = 0); an order 1..12: :func:`simulate_pade`.
    tf_min : float, optional
        With ``pid=None``: the smallest derivative-filter time constant (s) of the PIDs
        the bound covers; ``math.inf`` for PIDs without a filtered derivative (P, PI, or
        kd = 0), None (the default) for any filter tf > 0. Ignored with a ``pid``.

    Returns
    -------
    SimulationSize
        ``(samples, nbytes, interval_nodes)``; compare with :data:`MAX_SAMPLES`, or call
        :func:`check_work`.

    Raises
    ------
    ParameterError
        If an argument is not allowed (wrong type, horizon or step not a finite number
        > 0, n_gains not 0..3, pade_order not 1..12, tf_min not a number >= 0).
    """
    _check_size_args(plant, pid, pade_order)
    return predict_work(plant, pid, check_horizon(plant, horizon), check_step(step),
                        _gain_count(n_gains), pade_order, tf_min=_tf_min(tf_min))


def check_work(
    plant: Plant,
    pid: PID | None,
    horizon: float | None = None,
    *,
    step: float | None = None,
    n_gains: int = 0,
    pade_order: int | None = None,
    tf_min: float | None = None,
    time_unit: str = "s",
) -> SimulationSize:
    """:func:`simulation_size`, refusing a simulation above the work limit.

    The simulators call this before allocating; a caller that simulates many times
    (a tuner) can call it once up front with ``pid=None`` (a bound over all gains, and
    with ``tf_min`` over the filters its PIDs may have).
    Arguments as :func:`simulation_size`; ``time_unit`` labels the times of a refusal (the
    problem's unit, :attr:`optune.TuneSpec.time_unit`; the simulator itself has none).

    Returns
    -------
    SimulationSize

    Raises
    ------
    ParameterError
        If an argument is not allowed, or if the simulation would need more than
        :data:`MAX_SAMPLES` time nodes (naming ``horizon``, or ``step`` when the default
        step would fit, or ``plant`` when one delay interval alone would need more at
        the default step). The one-line message gives the limit and a horizon or step
        that stays under it.
    """
    _check_size_args(plant, pid, pade_order)
    return predict_work(plant, pid, check_horizon(plant, horizon), check_step(step),
                        _gain_count(n_gains), pade_order, check=True, tf_min=_tf_min(tf_min),
                        unit=str(time_unit))


def _tf_min(tf_min: object) -> float | None:
    """None, or a real number >= 0 (inf allowed)."""
    if tf_min is None:
        return None
    x = real_number(tf_min)
    if x is None or not x >= 0.0:
        raise ParameterError(f"tf_min: must be a number >= 0 s (inf: no filter), got "
                             f"{tf_min!r}")
    return x


def _check_size_args(plant: Plant, pid: PID | None, pade_order: int | None) -> None:
    if not is_plant(plant):
        raise ParameterError(f"plant: must be {PLANT_TYPES}, got {type(plant).__name__}")
    if pid is not None and not isinstance(pid, PID):
        raise ParameterError(f"pid: must be a PID or None, got {type(pid).__name__}")
    if pade_order is not None:
        check_order(pade_order)


def check_spec_work(plant: Plant, spec: TuneSpec) -> None:
    """Refuse (ParameterError) a horizon whose simulations exceed the simulator's limits:
    the exact delay with every gain's sensitivity (the polish) and the Padé loops of the
    orders the tuner may use (the highest automatic one, or the spec's).

    The bound is over every controller the spec's tuner may simulate
    (:meth:`~optune.spec.TuneSpec.pid_from`): any gains, and the spec's derivative filter:
    none for a P or PI (or kd = 0), the given ``tf``, or any tf > 0 for tf = kd/(N kp),
    which goes to 0 with kd (the Padé model's grid then stops refining at its sample
    limit, :func:`~optune.analysis.simulation.simulate_pade`).
    """
    H = spec.horizon_for(plant)
    tf_min = math.inf if not spec.structure.has_d else spec.tf
    unit = spec.time_unit
    check_work(plant, None, H, n_gains=len(spec.gain_names), tf_min=tf_min, time_unit=unit)
    if plant.theta > 0.0:
        check_work(plant, None, H, pade_order=max(AUTO_ORDERS) if spec.pade_order == "auto"
                   else int(spec.pade_order), tf_min=tf_min, time_unit=unit)
