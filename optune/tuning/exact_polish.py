"""Local refinement of PID gains on the exact-delay loop (the tuner's last stage).

The Padé NLP (:mod:`optune.tuning.nlp`) finds the basin; this stage moves the gains to the
optimum of the *exact* delay, where the Padé model's errors (a missed overshoot peak
after 2 theta, the filter kick's ringing) no longer count. It runs SLSQP on the
exact-delay simulator:

- with **exact gradients** (default): the gains enter the loop only through the
  controller's output map, so :func:`optune.analysis.simulation.simulate_sensitivity` gives the
  exact derivatives of the discretised response at a few times the cost of one
  simulation. Constraints: the overshoot of the largest step peak in each of a fixed
  set of blocks of steps (the peak of the Hermite interpolant on the step, the one the
  verification's metrics see), the K smallest |1 + L(j w)| on a
  frequency grid 10 times finer than the NLP's, the K largest |u| samples and the
  derivative-time bound. The objective is the trapezoid rule of the criterion on the
  simulator's nodes (|e| smoothed as sqrt(e^2 + eps^2) - eps).
- with **finite differences** where the exact gradient does not exist or is not coded:
  settling- and rise-time limits (crossing times are not smooth in the gains),
  tf = kd/(N kp) (the filter moves with the gains) and theta = 0.

On a biproper plant the loop's high-frequency gain is bounded as in the NLP
(:func:`feedthrough_row`): past |L(j inf)| = 1 the delayed loop is neutral and unstable.

Either way the result is only a proposal: :func:`optune.tuning.tune` keeps it only if
the independent verification accepts it and it improves the objective.

References
----------
.. [1] D. Kraft, "A software package for sequential quadratic programming", DFVLR-FB
       88-28, 1988 (SLSQP).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from types import MappingProxyType
from typing import overload

import numpy as np
from scipy.optimize import minimize

from ..analysis import hermite
from ..analysis.budget import dense_interval
from ..analysis.frequency import FrequencyMetrics, frequency_metrics
from ..analysis.metrics import Metrics, integral_criteria, step_metrics
from ..analysis.simulation import (
    Response,
    Sensitivity,
    simulate,
    simulate_sensitivity,
    simulation_size,
    steady_input,
)
from ..errors import ParameterError
from ..model.controller import PID
from ..model.plants import Plant
from ..spec import TuneSpec
from .feedthrough import FEEDTHROUGH_MAX, loop_feedthrough
from .nlp import FINE_MIN, MS_GRID
from .scaling import Scaling

__all__ = ["N_PEAK_SAMPLES", "N_PEAK_BLOCKS", "BLOCK_SAMPLES_MAX", "N_MS_SAMPLES",
    "N_U_SAMPLES", "MAX_ITER_EXACT", "MAX_ITER_FD", "SCALE_FLOOR", "AT_LOWER", "RESTART_STATUSES",
    "SLSQP_RESTARTS", "ABS_EPS", "OVERSHOOT_SLACK", "POLISH_ROWS", "PolishResult", "PolishRows",
    "EXACT_FILTER_N", "KD_FLOOR", "exact_gradients_available", "feedthrough_row", "polish"]


#: Overshoot: the step peaks constrained (the largest ones) by the finite-difference
#: polish, and blocks of steps (the largest peak of each) by the exact one.
N_PEAK_SAMPLES = 400
N_PEAK_BLOCKS = 256
#: ... and at least one block per this many steps: on a long horizon 256 blocks would
#: leave a few blocks (each a non-smooth max) for the whole transient.
BLOCK_SAMPLES_MAX = 8
#: |1 + L| samples (the smallest) and |u| samples (the largest) constrained.
N_MS_SAMPLES = 64
N_U_SAMPLES = 32
#: SLSQP iteration caps: exact gradients converge in tens; finite differences are slower.
MAX_ITER_EXACT = 100
MAX_ITER_FD = 40
#: The |scale| of a start gain on its lower bound (within AT_LOWER times it), as a
#: fraction of its upper bound; any other non-zero start gain is its own scale.
SCALE_FLOOR = 1e-3
AT_LOWER = 10.0
#: SLSQP statuses after which the polish restarts from where it stopped (4: inequality
#: constraints incompatible, 8: positive directional derivative in the line search), and
#: how many times at most.
RESTART_STATUSES = (4, 8)
SLSQP_RESTARTS = 2
#: |e| smoothing of IAE/ITAE in the exact-gradient objective (times the step's scale).
ABS_EPS = 1e-6
#: Overshoot the polish allows above the bound, as a fraction of y_final: rounding-level
#: (1e-9, a millionth of the verification's 1e-3 percentage points), so that a settled
#: tail, y = y_final to 1e-16, is strictly feasible: exactly at a zero-overshoot bound its
#: rounding noise makes every late block "active", with noise for a Jacobian, and SLSQP
#: stalls ("inequality constraints incompatible") on long horizons.
OVERSHOOT_SLACK = 1e-9


@dataclass(frozen=True)
class PolishResult:
    """Outcome of one polish run."""

    pid: PID
    message: str
    converged: bool
    iterations: int
    gradients: str   # "exact" or "finite differences"


#: Exact gradients for tf = kd/(N kp) too (the chain rule through tf,
#: :func:`~optune.analysis.simulation.simulate_sensitivity` with ``filter_n``). Off: the
#: polish of such a filter stays on finite differences, whose optimum the shipped results
#: hold (issue 22: the exact polish moves it by more than the golden files' 1e-9, see
#: docs/benchmarks.md).
EXACT_FILTER_N = False
#: ... and then kd >= KD_FLOOR x its upper bound (tf > 0 everywhere).
KD_FLOOR = 1e-9


def _n_filter(spec: TuneSpec) -> bool:
    """True for a derivative with tf = kd/(N kp) (the filter moves with the gains)."""
    return spec.structure.has_d and spec.tf is None


def exact_gradients_available(plant: Plant, spec: TuneSpec) -> bool:
    """True if the polish can use exact gradients for ``spec`` on ``plant``: a delay, a
    fixed derivative filter (or none; or tf = kd/(N kp) with :data:`EXACT_FILTER_N`) and
    only constraints with exact rows (:data:`POLISH_ROWS`)."""
    return (plant.theta > 0.0
            and all(POLISH_ROWS[c.key].exact for c, _ in spec.constraints.given())
            and not (_n_filter(spec) and not EXACT_FILTER_N))


def _n_filter_exact(plant: Plant, pid0: PID, spec: TuneSpec, horizon: float) -> bool:
    """The exact gradients of tf = kd/(N kp) at ``pid0``: a derivative (kd > 0, so that
    tf > 0) and a delay interval the tf sensitivity can march densely (twice the
    states, :func:`~optune.analysis.budget.dense_interval`)."""
    if pid0.kd <= 0.0 or pid0.kp == 0.0:
        return False
    n1 = simulation_size(plant, pid0, horizon).interval_nodes
    return dense_interval(n1, 2 * (plant.order + 2))


def feedthrough_row(plant: Plant, spec: TuneSpec) -> np.ndarray | None:
    """The loop's high-frequency gain L(j inf) as a row a, a @ gains (plant units, in
    ``spec.gain_names``' order), as the NLP bounds it (:func:`~optune.tuning.nlp.
    loop_feedthrough`; with tf = kd/(N kp) its value for kd > 0); None for a strictly
    proper plant."""
    D = float(plant.realisation().D)
    if D == 0.0:
        return None
    st = spec.structure
    mode = "n" if spec.tf is None else "tf"
    tf_or_n = spec.filter_n if mode == "n" else spec.tf
    coef = {n: float(loop_feedthrough(float(n == "kp"), float(n == "kd"), tf_or_n, D,
                                      has_d=st.has_d, filter_mode=mode))
            for n in ("kp", "kd")}
    return np.array([coef.get(n, 0.0) for n in spec.gain_names])


def _with_filter(spec: TuneSpec, pid: PID) -> PID:
    """``pid`` with the spec's fixed filter even at kd = 0 (the bound of the search).

    :meth:`TuneSpec.pid_from` drops the filter when kd = 0; the response is the same
    either way, but only with the filter state does the derivative with respect to kd
    exist there.
    """
    if spec.structure.has_d and pid.tf == 0.0 and spec.tf is not None:
        return pid.with_tf(spec.tf)
    return pid


@overload
def _segment_peaks(t: np.ndarray, y: np.ndarray, dy: np.ndarray
                   ) -> tuple[np.ndarray, None]: ...
@overload
def _segment_peaks(t: np.ndarray, y: np.ndarray, dy: np.ndarray, sy: np.ndarray,
                   sdy: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...
def _segment_peaks(t: np.ndarray, y: np.ndarray, dy: np.ndarray, sy: np.ndarray | None = None,
                   sdy: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The largest value of the Hermite interpolant of y on every step (the peak the
    verification's metrics see, not a sample of it) and, given the sensitivities ``sy``,
    ``sdy`` (columns: gains), its derivatives: the sensitivities' cubic at the peak's s
    (there y'(s) = 0, so s's own motion does not count)."""
    h = np.diff(t)
    peak, s = hermite.segment_maxima(y[:-1], y[1:], h * dy[:-1], h * dy[1:])
    if sy is None or sdy is None:
        return peak, None
    hc, sc = h[:, None], s[:, None]
    return peak, hermite.cubic(sy[:-1], sy[1:], hc * sdy[:-1], hc * sdy[1:], sc)




def _block_argmax(v: np.ndarray, n_blocks: int) -> np.ndarray:
    """Index of the largest entry of each of ``n_blocks`` contiguous blocks of ``v``.

    A fixed partition keeps every constraint tied to one stretch of time, so the
    constraint set stays put between SLSQP iterations (a "K largest samples" set
    reshuffles and stalls the line search); the maximum of a block is non-smooth only
    where its argmax jumps, which SLSQP tolerates.
    """
    n = v.size
    m = -(-n // min(n_blocks, n))          # block length (the last block is padded)
    nb = -(-n // m)
    padded = np.full(nb * m, -np.inf)
    padded[:n] = v
    return np.arange(nb) * m + np.argmax(padded.reshape(nb, m), axis=1)


def _criterion(spec: TuneSpec, r: Response, S: Sensitivity) -> tuple[float, np.ndarray]:
    """Trapezoid-rule criterion of one response and its gradient."""
    e = r.r - r.y
    de = -S.dy
    tw = r.t if spec.criterion in ("itae", "itse") else np.ones_like(r.t)
    if spec.criterion in ("ise", "itse"):
        f, df = e * e, 2.0 * e[:, None] * de
    elif spec.signed_error:
        f, df = e, de
    else:
        eps = ABS_EPS * (1.0 if r.scenario == "setpoint" else max(abs(r.k), 1e-12))
        a = np.sqrt(e * e + eps * eps)
        f, df = a - eps, (e / a)[:, None] * de
    J = float(np.trapezoid(tw * f, r.t))
    dJ = np.trapezoid(tw[:, None] * df, r.t, axis=0)
    return J, dJ


def _steady_u_limit(plant: Plant, spec: TuneSpec, relative_tol: float, limit: float) -> float:
    """The polish's bound on the steady-state |u|: ``max_control`` itself where the gains
    move it (no integral action), else (u_final = r/k or -d whatever the gains) the
    verification's rule, ``max_control`` (1 + ``relative_tol``): a row the gains cannot
    change must not make the polish infeasible where the verification, and the pre-check
    with it, accept its value."""
    fixed = spec.structure.has_i or plant.integrating
    return limit * (1.0 + relative_tol) if fixed else limit


@dataclass(frozen=True, eq=False)
class _Loop:
    """What a polish row reads: one plant's loop at the current gains.

    ``resp``: the simulated responses (with their gain sensitivities for the exact
    polish, None for the finite-difference one), ``w``: the frequency grid of the
    frequency rows (rad/s), ``relative_tol``: the verification's.
    """

    plant: Plant
    pid: PID
    spec: TuneSpec
    resp: dict[str, tuple[Response, Sensitivity | None]]
    w: np.ndarray
    relative_tol: float

    @cached_property
    def frequency(self) -> FrequencyMetrics:
        """The exact frequency response's figures (margins at their crossovers)."""
        return frequency_metrics(self.plant, self.pid)

    def metrics(self, scenario: str) -> Metrics | None:
        """The step metrics of a simulated response (None if it is not simulated)."""
        if scenario not in self.resp:
            return None
        return step_metrics(self.resp[scenario][0], integrating=self.plant.integrating)


#: A row block: constraints g >= 0 and, for the exact polish, their Jacobian (plant gains).
_Block = tuple[np.ndarray, np.ndarray | None]


def _overshoot_rows(x: _Loop, limit: float, exact: bool) -> list[_Block]:
    """The step peaks (exact: the largest of each block of steps; finite differences: the
    :data:`N_PEAK_SAMPLES` largest) at most ``limit`` % above y_final."""
    if "setpoint" not in x.resp:
        return []
    r, S = x.resp["setpoint"]
    sgn = math.copysign(1.0, r.y_final)
    yf = abs(r.y_final)
    if not exact:
        # one smooth inequality per sample; with tf = kd/(N kp) the node set moves with
        # the gains, so the K largest samples form a vector of fixed length
        ys = _segment_peaks(r.t, sgn * r.y, sgn * r.dy)[0]
        top = np.sort(ys)[-N_PEAK_SAMPLES:]
        return [(100.0 * (limit / 100.0 + OVERSHOOT_SLACK - (top - yf) / yf), None)]
    assert S is not None
    dyf = sgn * S.dy_final
    ys, dys = _segment_peaks(r.t, sgn * r.y, sgn * r.dy, sgn * S.dy, sgn * S.ddy)
    assert dys is not None
    top = _block_argmax(ys, max(N_PEAK_BLOCKS, -(-ys.shape[0] // BLOCK_SAMPLES_MAX)))
    return [(100.0 * (limit / 100.0 + OVERSHOOT_SLACK + 1.0 - ys[top] / yf),
             -100.0 * (dys[top] / yf - np.outer(ys[top], dyf) / yf**2))]


def _sensitivity_rows(x: _Loop, limit: float, exact: bool) -> list[_Block]:
    """|1 + L|^2 M_s^2 >= 1 on the grid (exact: its :data:`N_MS_SAMPLES` smallest), the
    limit tightened by half the verification's tolerance."""
    ms_lim = limit * (1.0 - 0.5 * x.relative_tol)
    pid, w = x.pid, x.w
    if not exact:
        L = pid.frequency_response(w) * x.plant.frequency_response(w)
        return [(np.abs(1 + L) ** 2 * ms_lim**2 - 1.0, None)]
    Gp = np.asarray(x.plant.frequency_response(w))
    jw = 1j * w
    one_l = 1.0 + pid.frequency_response(w) * Gp
    mag2 = np.abs(one_l) ** 2
    sel = np.argsort(mag2)[:N_MS_SAMPLES]
    dC = {"kp": np.ones_like(jw), "ki": 1.0 / jw, "kd": jw / (pid.tf * jw + 1.0)}
    if _n_filter(x.spec):
        dC = _chain_tf(pid, dC, -pid.kd * jw**2 / (pid.tf * jw + 1.0) ** 2)
    return [(mag2[sel] * ms_lim**2 - 1.0,
             np.stack([2.0 * ms_lim**2 * np.real(np.conj(one_l[sel]) * dC[n][sel] * Gp[sel])
                       for n in x.spec.gain_names], axis=1))]


def _control_rows(x: _Loop, limit: float, exact: bool) -> list[_Block]:
    """|u| <= ``limit`` (exact: its :data:`N_U_SAMPLES` largest samples; finite
    differences: the largest) and the steady state u_final that u tends to after the
    horizon (y_final/k - d; -d on an integrating plant)."""
    plant, pid, resp = x.plant, x.pid, x.resp
    u_lim = _steady_u_limit(plant, x.spec, x.relative_tol, limit)
    if not exact:
        # the largest |u| and the steady state, each relative to its bound
        um = max(max(float(np.max(np.abs(r.u))) / limit, abs(steady_input(
            plant, pid, r.scenario, r.r if r.scenario == "setpoint" else r.d)) / u_lim)
                 for r, _ in resp.values())
        return [(np.array([1.0 - um]), None)]
    u = np.concatenate([r.u for r, _ in resp.values()])
    du = np.concatenate([S.du for _, S in resp.values() if S is not None])
    sel = np.argsort(np.abs(u))[-N_U_SAMPLES:]
    out: list[_Block] = [(1.0 - np.abs(u[sel]) / limit,
                          -np.sign(u[sel])[:, None] * du[sel] / limit)]
    for r, S in resp.values():
        assert S is not None
        uf = steady_input(plant, pid, r.scenario, r.r if r.scenario == "setpoint" else r.d)
        if plant.integrating:       # u_final = -d whatever the gains
            G = np.zeros((1, S.dy_final.size))
        else:
            G = -math.copysign(1.0, uf) * S.dy_final[None, :] / (plant.k * u_lim)
        out.append((np.array([1.0 - abs(uf) / u_lim]), G))
    return out


def _timed_rows(get: Callable[[Metrics], float], setpoint: bool
                ) -> Callable[[_Loop, float, bool], list[_Block]]:
    """1 - t/limit >= 0 of a crossing time (finite differences only): on the setpoint
    step (``setpoint``) or the main response."""
    def rows(x: _Loop, limit: float, exact: bool) -> list[_Block]:
        m = x.metrics("setpoint")
        if m is None and not setpoint:
            m = x.metrics("disturbance")
        if m is None:
            return []
        return [(np.array([1.0 - get(m) / limit]), None)]
    return rows


def _dC(x: _Loop, w: np.ndarray) -> np.ndarray:
    """dC/d(gain) at w, one column per gain of the spec (the filter held fixed, or moving
    as tf = kd/(N kp): :func:`_chain_tf`)."""
    jw = 1j * w
    d = {"kp": np.ones_like(jw), "ki": 1.0 / jw, "kd": jw / (x.pid.tf * jw + 1.0)}
    if _n_filter(x.spec):
        d = _chain_tf(x.pid, d, -x.pid.kd * jw**2 / (x.pid.tf * jw + 1.0) ** 2)
    return np.stack([d[n] for n in x.spec.gain_names], axis=1)


def _chain_tf(pid: PID, d: dict[str, np.ndarray], d_tf: np.ndarray) -> dict[str, np.ndarray]:
    """Derivatives at fixed tf ``d`` made total along tf = kd/(N kp): d/dkp - (tf/kp)
    d/dtf, d/dkd + (tf/kd) d/dtf (``d_tf``: the derivative in tf)."""
    out = dict(d)
    out["kp"] = d["kp"] - pid.tf / pid.kp * d_tf
    if "kd" in d:
        out["kd"] = d["kd"] + pid.tf / pid.kd * d_tf
    return out


def _peak_rows(x: _Loop, exact: bool, value: Callable[[np.ndarray, np.ndarray], np.ndarray],
               slope: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
               ) -> list[_Block]:
    """Rows value(C, L) >= 0 on the grid (exact: its :data:`N_MS_SAMPLES` smallest) and
    their Jacobian slope(C, L, dC, dL) (columns: gains)."""
    w = x.w
    C = x.pid.frequency_response(w)
    Gp = np.asarray(x.plant.frequency_response(w))
    L = C * Gp
    g = value(C, L)
    if not exact:
        return [(g, None)]
    sel = np.argsort(g)[:N_MS_SAMPLES]
    dC = _dC(x, w[sel])
    return [(g[sel], slope(C[sel, None], L[sel, None], dC, dC * Gp[sel, None]))]


def _complementary_rows(x: _Loop, limit: float, exact: bool) -> list[_Block]:
    """|1 + L|^2 M_t^2 - |L|^2 >= 0 on the grid, the limit tightened by half the
    verification's tolerance."""
    m2 = (limit * (1.0 - 0.5 * x.relative_tol)) ** 2
    return _peak_rows(
        x, exact, lambda C, L: np.abs(1.0 + L) ** 2 * m2 - np.abs(L) ** 2,
        lambda C, L, dC, dL: 2.0 * np.real(np.conj(1.0 + L) * dL) * m2
        - 2.0 * np.real(np.conj(L) * dL))


def _control_sensitivity_rows(x: _Loop, limit: float, exact: bool) -> list[_Block]:
    """|1 + L|^2 - |C|^2/m^2 >= 0 on the grid and 1 - |C(j inf)|/m >= 0 (C(j inf) = kp +
    kd/tf: |S| -> 1 above the grid), m the limit tightened by half the verification's
    tolerance."""
    m = limit * (1.0 - 0.5 * x.relative_tol)
    out = _peak_rows(
        x, exact, lambda C, L: np.abs(1.0 + L) ** 2 - np.abs(C) ** 2 / m**2,
        lambda C, L, dC, dL: 2.0 * np.real(np.conj(1.0 + L) * dL)
        - 2.0 * np.real(np.conj(C) * dC) / m**2)
    pid = x.pid
    # above the grid, the envelope |C|/(1 - |L|) <= m: 1 - |C| (1 + m |G0|)/m >= 0 on three
    # decades (as the NLP's rows)
    wh = x.w[-1] * np.geomspace(1.0, 1e3, 61)[1:]
    Ch = pid.frequency_response(wh)
    g0 = np.abs(np.asarray(x.plant.frequency_response(wh)))
    a = np.abs(Ch)
    gh = 1.0 - a * (1.0 + m * g0) / m
    out.append((gh, None if not exact else
                -(np.real(np.conj(Ch)[:, None] * _dC(x, wh)) / a[:, None])
                * ((1.0 + m * g0) / m)[:, None]))
    ideal = pid.kd != 0.0 and pid.tf == 0.0
    c_inf = pid.kp + (pid.kd / pid.tf if pid.kd != 0.0 and pid.tf > 0.0 else 0.0)
    g = np.array([-1.0 if ideal else 1.0 - abs(c_inf) / m])
    if not exact:
        return out + [(g, None)]
    dc = {"kp": 1.0, "ki": 0.0, "kd": 1.0 / pid.tf if pid.tf > 0.0 else 0.0}
    if _n_filter(x.spec) and pid.tf > 0.0:    # kp + kd/tf = (1 + N) kp
        dc = {n: float(np.real(v)) for n, v in _chain_tf(
            pid, {n: np.array(v) for n, v in dc.items()},
            np.array(-pid.kd / pid.tf**2)).items()}
    G = np.array([[-math.copysign(1.0, c_inf) * dc[n] / m for n in x.spec.gain_names]])
    return out + [(g, G)]


def _log_slopes(x: _Loop, w: float) -> tuple[complex, np.ndarray]:
    """d ln L/dw and d ln L/d(gain) at w (central differences in w, relative step 1e-7)."""
    h = 1e-7 * w
    ws = np.array([w - h, w, w + h])
    C = x.pid.frequency_response(ws)
    L = C * x.plant.frequency_response(ws)
    dw = complex((L[2] - L[0]) / (2.0 * h) / L[1])
    dx = _dC(x, ws[1:2])[0] / C[1]
    return dw, dx


def _margin_rows(name: str) -> Callable[[_Loop, float, bool], list[_Block]]:
    """value/(limit (1 + tol/2)) - 1 >= 0 of a margin (``phase_margin``, ``gain_margin``
    or ``delay_margin`` of the exact frequency response: the smallest over the
    crossovers), and its exact gradient by the implicit function theorem at that
    crossover: |L(w_gc)| = 1 (PM, DM) or arg L(w_pc) = -pi (GM) fixes w as the gains
    move, d ln L = d ln L/dx dx + d ln L/dw dw."""
    def rows(x: _Loop, limit: float, exact: bool) -> list[_Block]:
        fm = x.frequency
        lim = limit * (1.0 + 0.5 * x.relative_tol)
        value = float(getattr(fm, name))
        g = value / lim - 1.0
        n = len(x.spec.gain_names)
        if math.isnan(g) or g > 1.0:   # not a number: failed; far inside: inactive
            g_row = np.array([-1.0 if math.isnan(g) else 1.0])
            return [(g_row, np.zeros((1, n)) if exact else None)]
        if not exact:
            return [(np.array([g]), None)]
        w = {"gain_margin": fm.w_pc, "phase_margin": fm.w_gc, "delay_margin": fm.w_dm}[name]
        if not (math.isfinite(w) and w > 0.0):
            return [(np.array([g]), np.zeros((1, n)))]
        dw, dx = _log_slopes(x, w)
        if name == "gain_margin":     # Im ln L fixed: the phase crossover moves
            dwdx = -dx.imag / dw.imag
            d_value = -value * (dx.real + dw.real * dwdx)
        else:                         # Re ln L = 0 fixed: the gain crossover moves
            dwdx = -dx.real / dw.real
            d_pm = dx.imag + dw.imag * dwdx        # rad per unit gain
            if name == "phase_margin":
                d_value = np.degrees(d_pm)
            else:                     # DM = PM/w at its own crossover
                pm = value * w
                d_value = (d_pm * w - pm * dwdx) / w**2
        return [(np.array([g]), (d_value / lim)[None, :])]
    return rows


@dataclass(frozen=True)
class PolishRows:
    """The polish's rows of one constraint: ``rows(loop, limit, exact)`` -> blocks of
    g >= 0 (and their Jacobian when ``exact``); ``exact`` False if the constraint has
    no exact gradient (a crossing time), which makes the whole polish use finite
    differences."""

    rows: Callable[[_Loop, float, bool], list[_Block]]
    exact: bool = True


#: The polish's rows of each constraint (by key), appended in table order.
POLISH_ROWS: Mapping[str, PolishRows] = MappingProxyType({
    "max_overshoot_pct": PolishRows(_overshoot_rows),
    "max_sensitivity": PolishRows(_sensitivity_rows),
    "max_control": PolishRows(_control_rows),
    "max_settling_time": PolishRows(_timed_rows(lambda m: m.settling_time, False),
                                    exact=False),
    "max_rise_time": PolishRows(_timed_rows(lambda m: m.rise_time, True), exact=False),
    "min_phase_margin": PolishRows(_margin_rows("phase_margin")),
    "min_gain_margin": PolishRows(_margin_rows("gain_margin")),
    "min_delay_margin": PolishRows(_margin_rows("delay_margin")),
    "max_complementary_sensitivity": PolishRows(_complementary_rows),
    "max_control_sensitivity": PolishRows(_control_sensitivity_rows),
})


def _exact_terms(plant: Plant, pid: PID, spec: TuneSpec, horizon: float,
                 w_ms: np.ndarray, relative_tol: float
                 ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Objective, its gradient, constraints g >= 0 and their Jacobian, in plant gains."""
    gains = spec.gain_names
    resp: dict[str, tuple[Response, Sensitivity]] = {}
    # tf = kd/(N kp): total derivatives through the moving filter (the chain rule)
    n_f = spec.filter_n if _n_filter(spec) else None
    if spec.simulates_setpoint:
        resp["setpoint"] = simulate_sensitivity(plant, pid, gains, horizon, scenario="setpoint",
                                                filter_n=n_f)
    if "disturbance" in spec.scenarios:
        resp["disturbance"] = simulate_sensitivity(plant, pid, gains, horizon,
                                                   scenario="disturbance", filter_n=n_f)
    terms = {s: _criterion(spec, *resp[s]) for s in resp if s in spec.scenarios}
    if spec.scenario == "both":
        ws, wd = spec.weights
        J = ws * terms["setpoint"][0] + wd * terms["disturbance"][0]
        dJ = ws * terms["setpoint"][1] + wd * terms["disturbance"][1]
    else:
        J, dJ = terms[spec.scenario]
    loop = _Loop(plant, pid, spec, dict(resp), w_ms, relative_tol)
    blocks = [b for con, limit in spec.constraints.given()
              for b in POLISH_ROWS[con.key].rows(loop, limit, True)]
    n = len(gains)
    gv = np.concatenate([b[0] for b in blocks]) if blocks else np.zeros(0)
    Gm = np.concatenate([b[1] for b in blocks if b[1] is not None]) if blocks \
        else np.zeros((0, n))
    return J, dJ, gv, Gm


def _fd_terms(plant: Plant, pid: PID, spec: TuneSpec, horizon: float, w_ms: np.ndarray,
              relative_tol: float) -> tuple[float, np.ndarray]:
    """Objective and constraints g >= 0 for the finite-difference polish."""
    rs = rd = None
    resp: dict[str, tuple[Response, Sensitivity | None]] = {}
    if spec.simulates_setpoint:
        rs = simulate(plant, pid, horizon, scenario="setpoint")
        resp["setpoint"] = (rs, None)
    if "disturbance" in spec.scenarios:
        rd = simulate(plant, pid, horizon, scenario="disturbance")
        resp["disturbance"] = (rd, None)
    if spec.signed_error and rs is not None:
        e = rs.r - rs.y
        J = float(np.trapezoid(rs.t * e, rs.t)) if spec.criterion == "itae" \
            else float(np.trapezoid(e, rs.t))
    else:
        ws, wd = spec.weights
        js = integral_criteria(rs)[spec.criterion] if rs is not None else 0.0
        jd = integral_criteria(rd)[spec.criterion] if rd is not None else 0.0
        J = {"setpoint": js, "disturbance": jd}.get(spec.scenario, ws * js + wd * jd)
    loop = _Loop(plant, pid, spec, resp, w_ms, relative_tol)
    blocks = [b[0] for con, limit in spec.constraints.given()
              for b in POLISH_ROWS[con.key].rows(loop, limit, False)]
    return J, (np.concatenate(blocks).astype(float) if blocks else np.zeros(0))


def polish(plant: Plant, pid0: PID, spec: TuneSpec, J0: float, *,
           lower: np.ndarray, upper: np.ndarray, td_max: float,
           relative_tol: float = 1e-3, others: Sequence[Plant] = (),
           weights: Sequence[float] | None = None, worst: bool = False
           ) -> PolishResult | None:
    """Refine ``pid0`` on the exact delay (SLSQP); None if it could not run.

    Parameters
    ----------
    plant, pid0, spec
        The problem and the start.
    J0 : float
        Objective scale (the start's objective), so SLSQP sees O(1) values.
    lower, upper : ndarray
        Gain bounds in plant units (kp, then ki and kd as the structure has them).
    td_max : float
        Upper bound on the derivative time kd/kp in seconds.
    relative_tol : float
        The verification's relative tolerance; the M_s limit is tightened by half of it.
    others : sequence of FOPTD
        More plants on which every constraint must hold too (robust tuning: the design
        set; ``plant`` is the nominal one). They share the spec's horizon.
    weights : sequence of float, optional
        The objective's weight of ``plant`` and each of ``others`` (default: 1 for
        ``plant``, 0 for the others); ignored with ``worst``.
    worst : bool
        Minimise the largest objective over the plants (an epigraph variable t with
        t >= J_p for every plant).
    """
    gains = spec.gain_names
    if _n_filter(spec) and EXACT_FILTER_N:
        # the exact gradients of tf = kd/(N kp) need tf > 0: kd starts and stays above
        # KD_FLOOR of its upper bound (a start without derivative action, a PI rule's)
        lower = np.array(lower, dtype=float)
        lower[-1] = max(lower[-1], KD_FLOOR * float(upper[-1]))
        if pid0.kd < lower[-1]:
            pid0 = spec.pid_from(pid0.kp, pid0.ki, SCALE_FLOOR * float(upper[-1]))
    x0 = np.array([getattr(pid0, n) for n in gains], dtype=float)
    # signed scale: v = x / scale is 1 at the start for either sign of k; a start on (or
    # next to) its lower bound, e.g. kp ~ 0, is scaled by SCALE_FLOOR x its upper bound
    # instead, or SLSQP would see a domain of a million units and crawl
    sgn = math.copysign(1.0, plant.k)
    floor = SCALE_FLOOR * np.asarray(upper, dtype=float)
    at_lower = (np.abs(x0) <= AT_LOWER * np.asarray(lower, dtype=float)) & (np.abs(x0) < floor)
    scale = np.where(x0 == 0, sgn * 1e-3, np.where(at_lower, sgn * floor, x0))
    H = spec.horizon_for(plant)
    plants = (plant, *others)
    exact = all(exact_gradients_available(q, spec) for q in plants) and (
        not _n_filter(spec) or all(_n_filter_exact(q, pid0, spec, H) for q in plants))
    w = np.array([1.0] + [0.0] * len(others) if weights is None else weights, dtype=float)
    if w.size != len(plants):
        raise ParameterError(f"weights: must have one per plant ({len(plants)}), got {w.size}")
    # a grid 10x finer than the NLP's (its 5 % spacing misses the peak by up to 0.3 %)
    w_ms = [np.geomspace(MS_GRID[0], MS_GRID[-1], 10 * MS_GRID.size) / max(
        q.theta, FINE_MIN * Scaling.of(q).Ts) for q in plants]
    J0 = max(J0, 1e-12) if math.isfinite(J0) else 1.0
    cache: dict[bytes, tuple[float, np.ndarray, np.ndarray, np.ndarray]] = {}
    n_v = x0.size + int(worst)      # the gains (scaled), then t for ``worst``
    failed = (1e6, np.zeros(n_v), -np.ones(1), np.zeros((1, n_v)))

    def pid_of(v: np.ndarray) -> PID:
        x = v[:x0.size] * scale
        d = dict(zip(gains, (float(a) for a in x), strict=True))
        return spec.pid_from(d["kp"], d.get("ki", 0.0), d.get("kd", 0.0))

    def model_pid(v: np.ndarray) -> PID:
        pid = pid_of(v)
        return _with_filter(spec, pid) if exact else pid

    def evaluate(v: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        key = v.tobytes()
        if key in cache:
            return cache[key]
        try:
            # SLSQP may step into unstable gains: the responses then overflow, which is
            # handled below (non-finite values), so numpy's warnings are noise here
            with np.errstate(all="ignore"):
                out = _evaluate(model_pid(v), float(v[-1]) if worst else 0.0)
        except (ParameterError, ValueError, FloatingPointError):
            out = failed
        cache[key] = out
        return out

    def _evaluate(pid: PID, t: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        if exact:
            terms = [_exact_terms(q, pid, spec, H, wq, relative_tol)
                     for q, wq in zip(plants, w_ms, strict=True)]
        else:
            terms = [(J_, np.zeros(x0.size), g_, np.zeros((g_.size, x0.size)))
                     for J_, g_ in (_fd_terms(q, pid, spec, H, wq, relative_tol)
                                    for q, wq in zip(plants, w_ms, strict=True))]
        g = np.concatenate([tm[2] for tm in terms])
        G = np.concatenate([tm[3] for tm in terms]) * scale[None, :]
        if worst:
            # min t s.t. t - J_p/J0 >= 0 for every plant (t in units of J0)
            J, dJ = t, np.concatenate([np.zeros(x0.size), [1.0]])
            g = np.concatenate([g, [t - tm[0] / J0 for tm in terms]])
            G = np.vstack([np.hstack([G, np.zeros((G.shape[0], 1))]),
                           np.hstack([np.array([-tm[1] * scale / J0 for tm in terms]),
                                      np.ones((len(terms), 1))])])
        else:
            J = sum(wp * tm[0] for wp, tm in zip(w, terms, strict=True)) / J0
            dJ = sum(wp * tm[1] for wp, tm in zip(w, terms, strict=True)) * scale / J0
        out = (J, dJ, g, G)
        if not (math.isfinite(out[0]) and np.all(np.isfinite(out[2]))
                and np.all(np.isfinite(out[1])) and np.all(np.isfinite(out[3]))):
            # unstable or overflowing: a fixed-size "infeasible, bad" answer
            out = failed if out[2].size <= 1 else (
                1e6, np.zeros(n_v), -np.ones(out[2].size), np.zeros_like(out[3]))
        return out

    v1 = np.ones(n_v)
    if worst:   # t starts just above the largest objective of the start
        v1[-1] = 1.0
        starts = _evaluate(model_pid(v1), 0.0)[2][-len(plants):]
        v1[-1] = (1.0 + 1e-6) * float(np.max(-starts)) if np.all(np.isfinite(starts)) \
            else 1.0
    n_g = evaluate(v1)[2].size
    fun: Callable[[np.ndarray], object]
    cons: list[dict[str, object]] = []
    if exact:
        fun = lambda v: (evaluate(v)[0], evaluate(v)[1])  # noqa: E731
        if n_g:
            cons.append({"type": "ineq", "fun": lambda v: _pad(evaluate(v)[2], n_g),
                         "jac": lambda v: _pad(evaluate(v)[3], n_g)})
    else:
        fun = lambda v: evaluate(v)[0]  # noqa: E731
        if n_g:
            cons.append({"type": "ineq", "fun": lambda v: _pad(evaluate(v)[2], n_g)})
    if spec.structure.has_d:
        # Td = kd/kp <= td_max, i.e. sign(kp) (td_max kp - kd) >= 0: linear in v, and
        # divided by td_max kp at the start (signed: kp < 0 for a reverse-acting plant,
        # where the inequality turns round), so that it reads td_max v_p - v_d Td0/td_max
        a = np.zeros(n_v)
        a[0], a[x0.size - 1] = td_max * scale[0], -scale[-1]
        a /= math.copysign(max(abs(td_max * scale[0]), 1e-12), scale[0])
        cons.append({"type": "ineq", "fun": lambda v: np.array([a @ v]),
                     "jac": lambda v: a[None, :]})
    for q in plants:
        # a biproper plant: |L(j inf)| <= FEEDTHROUGH_MAX, the NLP's bound (linear in v)
        row = feedthrough_row(q, spec)
        if row is not None:
            b = np.zeros(n_v)
            b[:x0.size] = row * scale
            sides = np.stack([-b, b])
            cons.append({"type": "ineq", "fun": lambda v, s=sides: FEEDTHROUGH_MAX + s @ v,
                         "jac": lambda v, s=sides: s})
    bounds = [(max(lower[i] / abs(scale[i]), 0.0), upper[i] / abs(scale[i]))
              for i in range(x0.size)] + ([(None, None)] if worst else [])
    v1[:x0.size] = np.clip(v1[:x0.size], [b[0] for b in bounds[:x0.size]],
                           [b[1] for b in bounds[:x0.size]])
    iterations = 0
    for _ in range(1 + SLSQP_RESTARTS):
        try:
            res = minimize(fun, v1, method="SLSQP", jac=exact, constraints=cons,
                           bounds=bounds, options={"maxiter": MAX_ITER_EXACT if exact
                                                   else MAX_ITER_FD, "ftol": 1e-10})
        except (ValueError, FloatingPointError):
            return None
        if not np.all(np.isfinite(res.x)):
            return None
        iterations += int(res.nit)
        # the block maxima are non-smooth: SLSQP's quasi-Newton model can go stale at a
        # kink and stop ("incompatible" linearisation, or no descent along its step);
        # a restart from where it stopped, with a fresh model, usually finishes the job
        if res.status not in RESTART_STATUSES or np.array_equal(res.x, v1) \
                or evaluate(res.x)[0] >= failed[0]:
            break
        v1 = res.x
    how = "exact gradients" if exact else "finite differences"
    return PolishResult(pid=pid_of(res.x), message=f"SLSQP ({how}): {res.message}",
                        converged=bool(res.success), iterations=iterations,
                        gradients="exact" if exact else "finite differences")


def _pad(a: np.ndarray, n: int) -> np.ndarray:
    """Fixed-length constraint vector/Jacobian for SLSQP (a failed evaluation may differ)."""
    if a.shape[0] == n:
        return a
    if a.ndim == 1:
        return np.full(n, -1.0)
    return np.zeros((n,) + a.shape[1:])
