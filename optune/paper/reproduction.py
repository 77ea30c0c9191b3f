"""Reproduce every number of the paper beside optune's value and the deviation.

The paper is C. Enwerem, I. Okoro, "Optimal Controller Tuning Technique for a First-Order
Process with Time Delay" (``shared/paper/paper.tex``), plant G(s) = e^(-0.3 s)/(s + 1).
Tables and figures are named by their LaTeX labels and by their number in the compiled
paper (tables and figures are numbered in order of appearance; Fig. 1 is the block
diagram): Table 1 ``tab:routhcase1`` (Routh array), 2 ``tab:zntune`` (Z-N rules),
3 ``tab:contparam`` (Case 1 settings), 4 ``tab:case2pid`` (Case 2 settings),
5 ``tab:poles``, 6 ``tab:perfcomp`` (the two cases), 7 ``tab:perfchar`` (the four
controllers); eq. (8) ``eq:evalcltf`` is the closed loop G_CL of Case 1.

What the reproduction found (details in :func:`format_report`)
-------------------------------------------------------------
* The Routh interval, k_u, the exact ultimate point, Tables 3 (but for PI Ti), 4 and 5
  and eq. (8) are reproduced to the printed digits. The paper's T_u = 0.8219 s was read
  off a plot; the Padé loop's own oscillation at k_u gives 2 pi/7.601 = 0.8266 s.
  Table 3's PI Ti = 0.428 s is not 0.83 T_u = 0.682 s of the paper's own Table 2
  (Table 4 does use 0.83 T_u).
* The paper's minimum-phase claim is false: the Padé numerator 2 - theta s puts a zero
  at s = +2/theta = +6.67 in every Padé loop (P or PID).
* Simulations (MATLAB/Simulink in the paper) are matched best with a derivative filter
  tf = 0.01 s, the default filter coefficient N = 100 of Simulink's PID block: the
  Case 1 row then agrees to the printed digits (t_s 1.83, t_r 0.14, peak 1.44), while
  an ideal derivative gives t_s 1.85, t_r 0.16. Measuring the rise time from
  y(0+) = -0.897 (the jump of the ideal-derivative Padé loop) gives 0.25 s and does not
  explain the paper's t_r; MATLAB's ``stepinfo`` measures from yinit = 0, the value
  before the step, which is optune's definition too.
* The IMC/SIMC rows match the exact-delay simulation with the paper's rounded gains
  (SIMC tight with 1.67, not 1/0.6); the Z-N row matches the Padé model. The IMC
  t_s = 5.99 s and t_r = 3.22 s are those of MATLAB ``stepinfo(y, t)``, which takes
  y_final as the last sample y(10 s) = 0.9986; about the true final value 1 they are
  6.08 s and 3.24 s.
* Case 2 (exact delay, ideal derivative: a neutral loop with recurrent jumps): t_r
  agrees (0.129 s, 0.126 s with tf = 0.01 s; the paper truncates to 0.12), t_s agrees
  with tf = 0.01 s (1.697 s; 1.672 s with an ideal derivative), but the paper's peak
  1.56 / OV 56.4 % exceed optune's 1.537 / 53.7 % (1.544 / 54.3 % with tf = 0.01 s):
  the peak sits on a jump whose size depends on how Simulink approximates the
  derivative of a jumping signal and interpolates its transport-delay buffer;
  optune's simulator resolves the jumps exactly.
* The Z-N/Padé PID that the paper calls superior overshoots 100 % on the real
  (exact-delay) plant, with M_s = 3.8.

Library code: nothing is printed; :func:`format_report` returns the text.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.frequency import UltimatePoint, frequency_metrics, refine_max, ultimate_point
from ..analysis.metrics import Metrics, step_metrics
from ..analysis.simulation import Response, simulate, simulate_pade
from ..io.format import clean_json
from ..io.plot import PALETTE
from ..model.controller import PID
from ..model.loop import (
    characteristic_coefficients,
    is_minimum_phase,
    loop_zeros,
    p_gain_stability_interval,
    pade_loop,
    routh_table_p_gain,
)
from ..model.pade import pade_tf
from ..model.plants import FOPTD, PAPER_PLANT
from ..rules.classic import (
    BASELINE_RULES,
    imc_pi,
    simc_smooth,
    simc_tight,
    zn_exact,
    zn_pade,
)

#: The seed paper, as optune cites it (README, CITATION.cff, ``optune reproduce``). The
#: manuscript (``shared/paper/paper.tex``) is set in the IFAC conference format and names
#: no venue or year; the citation says no more than it does.
PAPER_CITATION = (
    "C. Enwerem and I. Okoro, \"Optimal Controller Tuning Technique for a First-Order "
    "Process with Time Delay\", manuscript in the IFAC conference format (University of "
    "Maryland, College Park, and University of Nigeria, Nsukka; venue and year not stated)"
)

__all__ = [
    "PAPER_CITATION",
    "Comparison",
    "StepInfo",
    "SimRow",
    "BaselineResult",
    "PaperReproduction",
    "reproduce",
    "format_report",
    "paper_closed_loop",
    "pade_sensitivity_peak",
    "FigureData",
    "figure_data",
    "plot_responses",
    "stepinfo_like",
]

#: Simulation horizon of the paper's tables, seconds.
HORIZON = 10.0
#: Derivative filter of Simulink's PID block (filter coefficient N = 100 -> tf = 1/N).
SIMULINK_TF = 0.01
#: The paper's T_u, read off its Fig. 2 (seconds).
PAPER_TU = 0.8219
#: Metric keys written to paper.json for every baseline.
JSON_METRICS = ("rise_time", "settling_time", "overshoot_pct", "peak", "ess", "ise", "iae",
                "itae", "ms")


# ============================================================================ records
@dataclass(frozen=True)
class Comparison:
    """One number of the paper beside optune's value.

    Attributes
    ----------
    where : str
        Table / equation / text location, e.g. ``"Table 3 (tab:contparam)"``.
    quantity : str
        What the number is, e.g. ``"PID K_p"``.
    paper : float
        The printed value.
    decimals : int
        Decimals the paper printed (sets the agreement tolerance).
    optune : float
        optune's value computed as ``variant`` says.
    variant : str
        How optune's value was obtained (model, gains, definition).
    note : str
        Why the values differ, where known.
    """

    where: str
    quantity: str
    paper: float
    decimals: int
    optune: float
    variant: str
    note: str = ""

    @property
    def abs_dev(self) -> float:
        """optune - paper."""
        return self.optune - self.paper

    @property
    def rel_dev(self) -> float:
        """(optune - paper)/|paper| (NaN for a paper value of 0)."""
        return self.abs_dev / abs(self.paper) if self.paper != 0.0 else math.nan

    @property
    def agrees(self) -> bool:
        """|optune - paper| <= one unit of the last printed digit.

        One unit (not half) so that both rounding and truncation by the paper count as
        agreement (the paper truncates some values, e.g. 1/1.8 = 0.5556 -> 0.555).
        """
        return bool(abs(self.abs_dev) <= 10.0 ** (-self.decimals) * (1.0 + 1e-9))

    def as_dict(self) -> dict[str, Any]:
        return {"where": self.where, "quantity": self.quantity, "paper": self.paper,
                "optune": self.optune, "abs_dev": self.abs_dev, "rel_dev": self.rel_dev,
                "agrees": self.agrees, "variant": self.variant, "note": self.note}


@dataclass(frozen=True)
class StepInfo:
    """MATLAB-``stepinfo``-style figures of sampled data, relative to yinit and yfinal.

    Rise time 10 -> 90 % of the way from ``yinit`` to ``yfinal``; settling time once
    |y - yfinal| stays within 2 % of |yfinal - yinit|; overshoot 100 (max y - yfinal) /
    |yfinal - yinit|; peak max |y|. Linear interpolation between samples.
    ``stepinfo(y, t)`` on simulation data uses yinit = 0 and yfinal = the last sample.
    """

    yinit: float
    yfinal: float
    rise_time: float
    settling_time: float
    overshoot_pct: float
    peak: float

    def as_dict(self) -> dict[str, float]:
        return {"yinit": self.yinit, "yfinal": self.yfinal, "rise_time": self.rise_time,
                "settling_time": self.settling_time, "overshoot_pct": self.overshoot_pct,
                "peak": self.peak}


@dataclass(frozen=True)
class SimRow:
    """A simulated setpoint step (horizon 10 s) of one controller on one model.

    Attributes
    ----------
    controller : str
        ``case1`` (Z-N/Padé PID), ``case2`` (Z-N exact PID), ``imc``, ``simc-tight`` or
        ``simc-smooth``.
    gains : str
        ``paper`` (the gains as printed) or ``optune`` (from :mod:`optune.rules`).
    pid : PID
    model : str
        ``pade-1`` or ``exact-delay``.
    metrics : Metrics
        optune's definitions (rise 10 -> 90 % of y_final from y = 0, 2 % settling band
        about the true final value; see :mod:`optune.analysis.metrics`).
    y0_plus : float
        y(0+) (non-zero for the ideal-derivative Padé loop: its D term).
    rise_time_from_y0 : float
        10 -> 90 % of the way from y(0+) to y_final (the y(0+) hypothesis).
    stepinfo_last : StepInfo
        As MATLAB ``stepinfo(y, t)``: yinit = 0, yfinal = the last sample y(10 s).
    """

    controller: str
    gains: str
    pid: PID
    model: str
    metrics: Metrics
    y0_plus: float
    rise_time_from_y0: float
    stepinfo_last: StepInfo

    def as_dict(self) -> dict[str, Any]:
        return {"controller": self.controller, "gains": self.gains, **self.pid.as_dict(),
                "model": self.model, "metrics": self.metrics.as_dict(),
                "y0_plus": self.y0_plus, "rise_time_from_y0": self.rise_time_from_y0,
                "stepinfo_last_sample": self.stepinfo_last.as_dict()}


@dataclass(frozen=True)
class BaselineResult:
    """A baseline rule's PID for the paper plant, checked on both models."""

    name: str
    pid: PID
    metrics_exact: Metrics
    metrics_pade: Metrics
    ms_exact: float
    ms_pade: float

    def as_dict(self) -> dict[str, Any]:
        def pick(m: Metrics, ms: float) -> dict[str, float]:
            d = m.as_dict()
            return {k: (ms if k == "ms" else d[k]) for k in JSON_METRICS}

        return {"name": self.name, "kp": self.pid.kp, "ki": self.pid.ki, "kd": self.pid.kd,
                "tf": self.pid.tf, "metrics_exact": pick(self.metrics_exact, self.ms_exact),
                "metrics_pade": pick(self.metrics_pade, self.ms_pade)}


@dataclass(frozen=True)
class PaperReproduction:
    """All numbers of the paper's reproduction.

    Attributes
    ----------
    plant : FOPTD
    horizon : float
        Simulation horizon, seconds.
    routh : tuple of rows of (a, b)
        Routh array of the Padé(1) P-loop, entries a + b K, normalised like the paper
        (characteristic polynomial (tau s + 1)(theta s + 2) + k K (2 - theta s)).
    routh_interval : (float, float)
        Stabilising P gains from the Routh first column.
    routh_ku, routh_wu, routh_tu : float
        Ultimate gain, oscillation frequency (rad/s, from the auxiliary polynomial of the
        s^2 row) and T_u = 2 pi/w_u (s) of the Padé loop.
    interval_check : (float, float, float)
        :func:`optune.model.loop.p_gain_stability_interval` (lo, hi, w), an independent route.
    zn_case1_paper_tu, zn_case1_own_tu : dict
        Row (``p``, ``pi``, ``pid``) -> PID, with T_u = 0.8219 s (paper) and with T_u
        of the loop (optune).
    closed_loop_paper_tu, closed_loop_own_tu : (ndarray, ndarray)
        Numerator and denominator of eq. (8), descending powers, normalised like the
        paper (den = s (tau s + 1)(theta s + 2) + num).
    ultimate : UltimatePoint
        Exact ultimate point.
    zn_case2 : dict
        Row -> PID (Table 4).
    p_loop_poles : dict
        K -> poles of the Padé(1) P-loop (Table 5).
    p_loop_zeros : ndarray
        Zeros of the Padé(1) P-loop (independent of K).
    pid_loop_poles, pid_loop_zeros : ndarray
        Poles and zeros of eq. (8) (paper T_u gains).
    pid_loop_damping : ndarray
        Damping ratios -Re p/|p| of ``pid_loop_poles``.
    minimum_phase : bool
        Whether the Padé loop is minimum phase (the paper says yes; it is not).
    simulations : tuple of SimRow
        Every simulated row of Tables 6 and 7.
    baselines : tuple of BaselineResult
        Every rule of :data:`optune.rules.BASELINE_RULES` (PID structure, ideal
        derivative) on both models.
    comparisons : tuple of Comparison
        Each paper number beside optune's.
    files : tuple of Path
        paper.json and the figures written (empty without ``out_dir``).
    """

    plant: FOPTD
    horizon: float
    routh: tuple[tuple[tuple[float, float], ...], ...]
    routh_interval: tuple[float, float]
    routh_ku: float
    routh_wu: float
    routh_tu: float
    interval_check: tuple[float, float, float]
    zn_case1_paper_tu: dict[str, PID]
    zn_case1_own_tu: dict[str, PID]
    closed_loop_paper_tu: tuple[np.ndarray, np.ndarray]
    closed_loop_own_tu: tuple[np.ndarray, np.ndarray]
    ultimate: UltimatePoint
    zn_case2: dict[str, PID]
    p_loop_poles: dict[float, np.ndarray]
    p_loop_zeros: np.ndarray
    pid_loop_poles: np.ndarray
    pid_loop_zeros: np.ndarray
    pid_loop_damping: np.ndarray
    minimum_phase: bool
    simulations: tuple[SimRow, ...]
    baselines: tuple[BaselineResult, ...]
    comparisons: tuple[Comparison, ...]
    files: tuple[Path, ...] = field(default=())

    def simulation(self, controller: str, gains: str, model: str, tf: float = 0.0) -> SimRow:
        """The row of ``simulations`` with these keys (KeyError if absent)."""
        for row in self.simulations:
            if (row.controller, row.gains, row.model) == (controller, gains, model) and (
                row.pid.kd == 0.0 or row.pid.tf == tf
            ):
                return row
        raise KeyError((controller, gains, model, tf))

    def comparison(self, where_prefix: str, quantity: str, variant_prefix: str = "") -> Comparison:
        """First comparison matching a location prefix, a quantity and a variant prefix."""
        for c in self.comparisons:
            if (c.where.startswith(where_prefix) and c.quantity == quantity
                    and c.variant.startswith(variant_prefix)):
                return c
        raise KeyError((where_prefix, quantity, variant_prefix))

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (NaN/inf become None when written)."""
        return {
            "paper": "Enwerem & Okoro, Optimal Controller Tuning Technique for a "
                     "First-Order Process with Time Delay",
            "citation": PAPER_CITATION,
            "plant": {"k": self.plant.k, "tau": self.plant.tau, "theta": self.plant.theta},
            "horizon": self.horizon,
            "routh": [[list(e) for e in row] for row in self.routh],
            "routh_interval": list(self.routh_interval),
            "routh_ku": self.routh_ku,
            "routh_wu": self.routh_wu,
            "routh_tu": self.routh_tu,
            "paper_tu": PAPER_TU,
            "exact_ku": self.ultimate.ku,
            "exact_tu": self.ultimate.tu,
            "exact_wc": self.ultimate.wc,
            "exact_gm_db": self.ultimate.gm_db,
            "zn_case1_paper_tu": {k: v.as_dict() for k, v in self.zn_case1_paper_tu.items()},
            "zn_case1_own_tu": {k: v.as_dict() for k, v in self.zn_case1_own_tu.items()},
            "zn_case2": {k: v.as_dict() for k, v in self.zn_case2.items()},
            "closed_loop_paper_tu": {"num": list(self.closed_loop_paper_tu[0]),
                                     "den": list(self.closed_loop_paper_tu[1])},
            "closed_loop_own_tu": {"num": list(self.closed_loop_own_tu[0]),
                                   "den": list(self.closed_loop_own_tu[1])},
            "p_loop_poles": {str(k): _cplx(v) for k, v in self.p_loop_poles.items()},
            "p_loop_zeros": _cplx(self.p_loop_zeros),
            "pid_loop_poles": _cplx(self.pid_loop_poles),
            "pid_loop_zeros": _cplx(self.pid_loop_zeros),
            "pid_loop_damping": list(self.pid_loop_damping),
            "minimum_phase": self.minimum_phase,
            "simulations": [r.as_dict() for r in self.simulations],
            "baselines": [b.as_dict() for b in self.baselines],
            "comparisons": [c.as_dict() for c in self.comparisons],
        }


def _cplx(z: Iterable[complex]) -> list[dict[str, float]]:
    return [{"re": float(np.real(x)), "im": float(np.imag(x))} for x in z]


# ============================================================================ pieces
def paper_closed_loop(plant: FOPTD, pid: PID) -> tuple[np.ndarray, np.ndarray]:
    """Closed loop r -> y of the Padé(1) loop with an ideal-derivative PID, the paper's way.

    G = k (2 - theta s)/((tau s + 1)(theta s + 2)), C = (kd s^2 + kp s + ki)/s;
    num = k (2 - theta s)(kd s^2 + kp s + ki), den = s (tau s + 1)(theta s + 2) + num.
    """
    k, tau, theta = plant.k, plant.tau, plant.theta
    c = [pid.kd, pid.kp, pid.ki]
    num = k * np.polymul([-theta, 2.0], c)
    den = characteristic_coefficients([k], [tau, 1.0], [-theta, 2.0], [theta, 2.0], c, [1.0, 0.0])
    return num, np.array(den, dtype=float)


def pade_sensitivity_peak(plant: FOPTD, pid: PID, order: int = 1) -> float:
    """M_s = max_w |1/(1 + L(jw))| of the Padé(order) loop (inf if that loop is unstable).

    L(jw) = C(jw) k N(jw)/D(jw)/(j w tau + 1) with the Padé approximant N/D in place of
    e^(-j w theta); the companion of :func:`optune.frequency_metrics` for the
    model the paper (and the optimiser) use.
    """
    if not pade_loop(plant, pid, order).stable:
        return math.inf
    if plant.theta > 0.0:
        pn, pd = pade_tf(plant.theta, order)
    else:
        pn, pd = np.array([1.0]), np.array([1.0])

    def sens(w: np.ndarray) -> np.ndarray:
        s = 1j * np.asarray(w, dtype=float)
        G = plant.k * np.polyval(pn, s) / np.polyval(pd, s) / (plant.tau * s + 1.0)
        return np.abs(1.0 / (1.0 + pid.frequency_response(w) * G))

    scales = [plant.tau] + ([plant.theta] if plant.theta > 0 else []) + (
        [pid.tf] if pid.tf > 0 else [])
    w = np.logspace(math.log10(1e-3 / max(scales)), math.log10(1e4 / min(scales)), 20000)
    S = sens(w)
    return refine_max(lambda x: float(sens(np.array([x]))[0]), w, int(np.argmax(S)))[0]


def _first_crossing(t: np.ndarray, y: np.ndarray, level: float, rising: bool = True) -> float:
    hit = np.nonzero(y >= level if rising else y <= level)[0]
    if not hit.size:
        return math.nan
    i = int(hit[0])
    if i == 0 or t[i] == t[i - 1]:
        return float(t[i])
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))


def stepinfo_like(resp: Response, yfinal: float | None = None, yinit: float = 0.0) -> StepInfo:
    """:class:`StepInfo` of a response; ``yfinal`` None = the last sample (``stepinfo(y, t)``)."""
    t, y = resp.t, resp.y
    yf = float(y[-1]) if yfinal is None else float(yfinal)
    span = yf - yinit
    up = span > 0
    t10 = _first_crossing(t, y, yinit + 0.1 * span, up)
    t90 = _first_crossing(t, y, yinit + 0.9 * span, up)
    e = np.abs(y - yf)
    band = 0.02 * abs(span)
    out = np.nonzero(e > band)[0]
    if not out.size:
        ts = 0.0
    elif out[-1] == e.size - 1:
        ts = math.inf
    else:
        i = int(out[-1])
        ts = float(t[i]) if t[i + 1] == t[i] else float(
            t[i] + (e[i] - band) / (e[i] - e[i + 1]) * (t[i + 1] - t[i]))
    if span == 0.0:
        ov = math.nan
    elif up:
        ov = max(0.0, 100.0 * (float(np.max(y)) - yf) / abs(span))
    else:
        ov = max(0.0, 100.0 * (yf - float(np.min(y))) / abs(span))
    return StepInfo(yinit=float(yinit), yfinal=yf, rise_time=t90 - t10, settling_time=ts,
                    overshoot_pct=ov, peak=float(np.max(np.abs(y))))


def _sim(plant: FOPTD, pid: PID, model: str, horizon: float) -> Response:
    if model == "exact-delay":
        return simulate(plant, pid, horizon)
    return simulate_pade(plant, pid, 1, horizon)


def _sim_row(plant: FOPTD, controller: str, gains: str, pid: PID, model: str,
             horizon: float) -> tuple[SimRow, Response]:
    resp = _sim(plant, pid, model, horizon)
    # y(0+): the value just after the step (right limit at t = 0)
    same = np.nonzero(resp.t == resp.t[0])[0]
    y0p = float(resp.y[same[-1]])
    row = SimRow(controller=controller, gains=gains, pid=pid, model=model,
                 metrics=step_metrics(resp), y0_plus=y0p,
                 rise_time_from_y0=stepinfo_like(resp, resp.y_final, y0p).rise_time,
                 stepinfo_last=stepinfo_like(resp))
    return row, resp


def _routh(plant: FOPTD) -> tuple[tuple[tuple[tuple[float, float], ...], ...],
                                  tuple[float, float], float, float]:
    """Routh array of the Padé(1) P-loop as a + b K, scaled to the paper's polynomial."""
    raw = routh_table_p_gain(plant, 1)
    # characteristic_polynomial is (tau s + 1)(s + 2/theta) + k K (2/theta - s); the paper
    # writes theta times it, (tau s + 1)(theta s + 2) + k K (2 - theta s)
    scale = plant.theta
    table = tuple(tuple((float(a) * scale, float(b) * scale) for a, b in row) for row in raw)
    lo, hi = -math.inf, math.inf
    for row in table:
        a, b = row[0]
        if b > 0:
            lo = max(lo, -a / b)
        elif b < 0:
            hi = min(hi, -a / b)
    # sustained oscillation at K = hi: auxiliary polynomial of the s^2 row
    (a0, b0), (a1, b1) = table[0][0], table[0][1]
    wu = math.sqrt((a1 + b1 * hi) / (a0 + b0 * hi))
    return table, (lo, hi), hi, wu


# ============================================================================ comparisons
_T1 = "Table 1 (tab:routhcase1)"
_T3 = "Table 3 (tab:contparam)"
_E8 = "Eq. (8) (eq:evalcltf)"
_C2 = "Case 2 text (eqs. 9-11)"
_T4 = "Table 4 (tab:case2pid)"
_T5 = "Table 5 (tab:poles)"
_TXT = "Text, Sec. 3.2"
_T6 = "Table 6 (tab:perfcomp)"
_T7 = "Table 7 (tab:perfchar)"

_NOTE_TU = ("paper read T_u = 0.8219 s off a plot (Fig. 2); the Padé loop oscillates at "
            "w = sqrt((2 + 2 k_u)/0.3) = 7.601 rad/s, T_u = 0.8266 s")
_NOTE_PI_TI = ("not reproducible: the paper's Table 2 gives Ti = 0.83 T_u = 0.682 s "
               "(Table 4 does use 0.83 T_u)")
_NOTE_TF = ("the paper's Simulink PID block has a derivative filter N = 100 by default "
            "(tf = 0.01 s); an ideal derivative gives a different t_s/t_r")
_NOTE_Y0 = ("MATLAB stepinfo measures from yinit = 0 (the value before the step), not from "
            "y(0+) = {y0:.3f}: the y(0+) definition does not explain the paper")
_NOTE_C2 = ("peak sits on a jump of the neutral (ideal-derivative) loop; its size depends on "
            "Simulink's derivative approximation and transport-delay interpolation")
_NOTE_LAST = ("MATLAB stepinfo(y, t) takes y_final = the last sample y(10 s) = {yl:.4f} "
              "(the IMC loop has not settled by 10 s)")
_NOTE_SOLVER = ("within Simulink's default solver tolerance (RelTol 1e-3 on y ~ 1.44, i.e. "
                "+/- 0.1 % OV)")


def _comparisons(rep: dict[str, Any], sims: dict[tuple, SimRow]) -> list[Comparison]:
    out: list[Comparison] = []

    def add(where, quantity, paper, dec, value, variant, note=""):
        out.append(Comparison(where, quantity, float(paper), int(dec), float(value), variant,
                              note))

    # --- Table 1, Routh
    T = rep["routh"]
    v = "Padé(1) P-loop, entries a + bK"
    add(_T1, "s^2 row, 1st entry", 0.3, 1, T[0][0][0], v)
    add(_T1, "s^2 row, 2nd entry a", 2, 0, T[0][1][0], v)
    add(_T1, "s^2 row, 2nd entry b", 2, 0, T[0][1][1], v)
    add(_T1, "s^1 row, a", 2.3, 1, T[1][0][0], v)
    add(_T1, "s^1 row, b", -0.3, 1, T[1][0][1], v)
    add(_T1, "s^0 row, a", 2, 0, T[2][0][0], v)
    add(_T1, "s^0 row, b", 2, 0, T[2][0][1], v)
    add(_T1, "K lower bound", -1, 0, rep["routh_interval"][0], "Routh first column")
    add(_T1, "K upper bound = k_u", 7.67, 2, rep["routh_interval"][1], "Routh first column")
    add(_T1, "k_u (loop check)", 7.67, 2, rep["interval_check"][1],
        "p_gain_stability_interval (Padé(1) frequency response)")
    add(_T1, "T_u [s]", PAPER_TU, 4, rep["routh_tu"], "2 pi/w_u of the Padé loop", _NOTE_TU)

    # --- Table 3, Case 1 settings
    for label, zn in (("paper T_u = 0.8219", rep["zn1_paper"]),
                      ("optune T_u = 0.8266", rep["zn1_own"])):
        note_tu = "" if label.startswith("paper") else _NOTE_TU
        Kc, _, _ = zn["p"].ideal()
        add(_T3, "P K_p", 3.83, 2, Kc, f"zn_pade, {label}")
        Kc, Ti, _ = zn["pi"].ideal()
        add(_T3, "PI K_p", 3.45, 2, Kc, f"zn_pade, {label}")
        add(_T3, "PI tau_i [s]", 0.428, 3, Ti, f"zn_pade, {label}", _NOTE_PI_TI)
        Kc, Ti, Td = zn["pid"].ideal()
        add(_T3, "PID K_p", 4.6, 1, Kc, f"zn_pade, {label}")
        add(_T3, "PID tau_i [s]", 0.411, 3, Ti, f"zn_pade, {label}", note_tu)
        add(_T3, "PID tau_d [s]", 0.103, 3, Td, f"zn_pade, {label}", note_tu)
        add(_T3, "PID K_i (text)", 11.194, 3, zn["pid"].ki, f"zn_pade, {label}", note_tu)
        add(_T3, "PID K_d (text)", 0.473, 3, zn["pid"].kd, f"zn_pade, {label}", note_tu)

    # --- eq. (8)
    num, den = rep["cl_paper"]
    v = "paper T_u gains (kp 4.6, ki 11.194, kd 0.4726), paper normalisation"
    printed_num = ((-0.1418, 4), (-0.4348, 4), (5.842, 3), (22.39, 2))
    printed_den = ((0.1582, 4), (1.865, 3), (7.842, 3), (22.39, 2))
    for i, (p, d) in enumerate(printed_num):
        add(_E8, f"num s^{3 - i}", p, d, num[i], v)
    for i, (p, d) in enumerate(printed_den):
        add(_E8, f"den s^{3 - i}", p, d, den[i], v)

    # --- Case 2 ultimate point and Table 4
    up = rep["ultimate"]
    v = "exact ultimate point (w theta + atan(w tau) = pi)"
    add(_C2, "gain margin [dB]", 15.4026, 4, up.gm_db, v)
    add(_C2, "w_c [rad/s]", 5.8047, 4, up.wc, v)
    add(_C2, "k_u", 5.8902, 4, up.ku, v)
    add(_C2, "T_u [s]", 1.0824, 4, up.tu, v)
    z2 = rep["zn2"]
    v = "zn_exact"
    add(_T4, "P K_p", 2.9451, 4, z2["p"].kp, v)
    Kc, Ti, _ = z2["pi"].ideal()
    add(_T4, "PI K_p", 2.6506, 4, Kc, v)
    add(_T4, "PI tau_i [s]", 0.8984, 4, Ti, v)
    Kc, Ti, Td = z2["pid"].ideal()
    add(_T4, "PID K_p", 3.5341, 4, Kc, v)
    add(_T4, "PID tau_i [s]", 0.5412, 4, Ti, v)
    add(_T4, "PID tau_d [s]", 0.1353, 4, Td, v)
    add(_T4, "PID K_i (text)", 6.5301, 4, z2["pid"].ki, v,
        "the paper divides its rounded values, 3.5341/0.5412 = 6.53012")
    add(_T4, "PID K_d (text)", 0.4782, 4, z2["pid"].kd, v)

    # --- Table 5, poles; damping ratios
    for K, (re, im) in ((4.6, (-1.5333, 5.9146)), (5.0, (-1.3333, 6.1824))):
        p = rep["p_poles"][K]
        top = p[np.argmax(p.imag)]
        add(_T5, f"K = {K:g}: Re pole", re, 4, top.real, "Padé(1) P-loop eigenvalues")
        add(_T5, f"K = {K:g}: Im pole", im, 4, top.imag, "Padé(1) P-loop eigenvalues")
    damp = rep["pid_damping"]
    poles = rep["pid_poles"]
    cplx = damp[np.abs(poles.imag) > 1e-9]
    real = damp[np.abs(poles.imag) <= 1e-9]
    v = "poles of eq. (8)"
    add(_TXT, "damping ratio, complex pair", 0.473, 3, float(cplx[0]), v,
        "the same digits as K_d = 0.473 by coincidence")
    add(_TXT, "damping ratio, real pole", 1, 0, float(real[0]), v)

    # --- Table 6, the two cases
    def var_of(gains: str, model: str, tf: float | None) -> str:
        mdl = "Padé(1) loop" if model == "pade-1" else "exact delay"
        return f"{gains} gains, {mdl}" + ("" if tf is None else f", tf = {tf:g} s")

    for key, (ts, tr, pk, ov) in (("case1", (1.83, 0.13, 1.44, 44.1)),
                                  ("case2", (1.70, 0.12, 1.56, 56.4))):
        model = "pade-1" if key == "case1" else "exact-delay"
        c = "Case 1" if key == "case1" else "Case 2"
        for tf in (SIMULINK_TF, 0.0):
            m = sims[(key, "paper", model, tf)].metrics
            var = var_of("paper", model, tf)
            if key == "case1":
                n_ts = n_tr = "" if tf == SIMULINK_TF else _NOTE_TF
                if tf == SIMULINK_TF:
                    n_tr = "the paper truncates (0.1355 -> 0.13; Table 7 prints 0.14)"
                n_pk = ""
            else:
                n_ts = "" if tf == SIMULINK_TF else "with tf = 0.01 s (Simulink default) 1.697"
                n_tr = "the paper truncates" if tf == SIMULINK_TF else ""
                n_pk = _NOTE_C2
            add(_T6, f"{c} t_s [s]", ts, 2, m.settling_time, var, n_ts)
            add(_T6, f"{c} t_r [s]", tr, 2, m.rise_time, var, n_tr)
            add(_T6, f"{c} peak", pk, 2, m.peak, var, n_pk)
            add(_T6, f"{c} % OV", ov, 1, m.overshoot_pct, var, n_pk)
            add(_T6, f"{c} e_ss", 0, 0, m.ess, var)
        if key == "case1":
            r0 = sims[(key, "paper", model, 0.0)]
            add(_T6, "Case 1 t_r [s]", tr, 2, r0.rise_time_from_y0,
                var_of("paper", model, 0.0) + ", rise measured from y(0+)",
                _NOTE_Y0.format(y0=r0.y0_plus))

    # --- Table 7, the four controllers
    rows7: dict[str, tuple[Any, ...]] = {
        "case1": ("Z-N/Padé", "pade-1", (4.600, 3), (11.194, 3), (0.473, 3),
                  (1.83, 2), (0.14, 2), (44.08, 2), (1.44, 2)),
        "imc": ("IMC-PI", "exact-delay", (0.555, 3), (0.555, 3), None,
                (5.99, 2), (3.22, 2), (0.00, 2), (0.999, 3)),
        "simc-tight": ("SIMC tight", "exact-delay", (1.67, 2), (1.67, 2), None,
                       (1.82, 2), (0.57, 2), (4.12, 2), (1.04, 2)),
        "simc-smooth": ("SIMC smooth", "exact-delay", (1.33, 2), (1.33, 2), None,
                        (1.64, 2), (0.85, 2), (0.07, 2), (1.00, 2)),
    }
    for key, (label, model, kp, ki, kd, ts7, tr7, ov7, pk7) in rows7.items():
        own = sims[(key, "optune", model, 0.0)].pid
        add(_T7, f"{label} K_p", kp[0], kp[1], own.kp, "optune rule",
            "the paper truncates 1/1.8 = 0.5556" if key == "imc" else "")
        add(_T7, f"{label} K_i", ki[0], ki[1], own.ki, "optune rule",
            _NOTE_TU if key == "case1" else "")
        if kd is not None:
            add(_T7, f"{label} K_d", kd[0], kd[1], own.kd, "optune rule", _NOTE_TU)
        variants: list[tuple[str, float | None]] = (
            [("paper", SIMULINK_TF), ("paper", 0.0)] if key == "case1"
            else [("paper", None), ("optune", None)])
        for gains, tf7 in variants:
            r = sims[(key, gains, model, tf7 or 0.0)]
            m = r.metrics
            var = var_of(gains, model, tf7)
            n_t = _NOTE_TF if (key == "case1" and tf7 == 0.0) else ""
            n_ov = ""
            if key == "case1":
                n_ov = _NOTE_SOLVER
            elif key == "simc-tight" and gains == "optune":
                n_ov = "1/0.6 = 1.6667 gives 4.05 %: the paper simulated its rounded 1.67"
            if key == "imc":
                n_t = "about the true final value 1; see the stepinfo(y, t) variant"
            add(_T7, f"{label} t_s [s]", ts7[0], ts7[1], m.settling_time, var, n_t)
            add(_T7, f"{label} t_r [s]", tr7[0], tr7[1], m.rise_time, var, n_t)
            if key == "imc":
                si = r.stepinfo_last
                add(_T7, f"{label} t_s [s]", ts7[0], ts7[1], si.settling_time,
                    var + ", stepinfo(y, t)", _NOTE_LAST.format(yl=si.yfinal))
                add(_T7, f"{label} t_r [s]", tr7[0], tr7[1], si.rise_time,
                    var + ", stepinfo(y, t)", _NOTE_LAST.format(yl=si.yfinal))
            add(_T7, f"{label} % OV", ov7[0], ov7[1], m.overshoot_pct, var, n_ov)
            add(_T7, f"{label} peak", pk7[0], pk7[1], m.peak, var)
            add(_T7, f"{label} e_ss", 0.0, 2, m.ess, var)
    return out


# ============================================================================ figures
def plot_responses(
    curves: Sequence[tuple[str, Response, str]],
    *,
    title: str,
    ylabel: str = "y",
    setpoint: float | None = 1.0,
    ax: Any = None,
) -> Any:
    """Plot computed step responses (output y); simulates nothing.

    Uses :class:`matplotlib.figure.Figure` directly (no pyplot, no global state, no
    ``show``).

    Parameters
    ----------
    curves : sequence of (label, Response, linestyle)
    title : str
    ylabel : str
    setpoint : float or None
        A dotted horizontal line at this value (None: none).
    ax : Axes, optional
        Axes to draw on; default: a new Figure.

    Returns
    -------
    matplotlib.figure.Figure
        The new Figure, or that of ``ax``.
    """
    from matplotlib.figure import Figure

    if ax is None:
        fig = Figure(figsize=(7.0, 4.2), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    for i, (label, resp, style) in enumerate(curves):
        ax.plot(resp.t, resp.y, style, label=label, lw=1.4,
                color=PALETTE[i % len(PALETTE)])
    if setpoint is not None:
        ax.axhline(setpoint, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


@dataclass(frozen=True)
class FigureData:
    """The data of one figure of the reproduction: what :func:`plot_responses` draws.

    Attributes
    ----------
    name : str
        File name, e.g. ``"two_cases.png"``.
    title : str
        In words, with the figure's number in the compiled paper (its LaTeX label is in
        ``label``).
    curves : tuple of (label, Response, linestyle)
    setpoint : float or None
        The dotted setpoint line (None: none).
    label : str
        The paper's LaTeX label of the figure, e.g. ``"fig:twocases"`` (never drawn).
    """

    name: str
    title: str
    curves: tuple[tuple[str, Response, str], ...]
    setpoint: float | None = 1.0
    label: str = ""


def figure_data(plant: FOPTD, horizon: float, responses: Mapping[tuple, Response], *,
                ku_pade: float, ku_exact: float) -> tuple[FigureData, ...]:
    """The data of the paper's figures: the step responses of the tables are reused, the
    P-control ones are simulated here.

    Parameters
    ----------
    plant : FOPTD
    horizon : float
        Simulation horizon, seconds.
    responses : Mapping
        (controller, gains, model, tf) -> the response of that :class:`SimRow` (as
        simulated in :func:`reproduce`); the paper's gains of every controller are used.
    ku_pade, ku_exact : float
        Ultimate gains of the Padé(1) loop (Routh) and of the exact delay: the gains of
        the two constant-amplitude oscillations.

    Returns
    -------
    tuple of FigureData
        Draw each with :func:`plot_responses`.
    """
    ku1, ku2 = ku_pade, ku_exact
    out = [
        FigureData("oscillation_pade.png",
                   "Constant-amplitude oscillation of the Padé(1) loop (paper Fig. 2)",
                   ((f"K = k_u = {ku1:.4g}", simulate_pade(plant, PID(kp=ku1), 1, horizon),
                     "-"),), setpoint=None, label="fig:constamp"),
        FigureData("oscillation_exact.png",
                   "Constant-amplitude oscillation on the exact delay (paper Fig. 4)",
                   ((f"K = k_u = {ku2:.5g}", simulate(plant, PID(kp=ku2), horizon), "-"),),
                   setpoint=None, label="fig:constampnq"),
        FigureData("pade_p_gains.png",
                   "P control of the Padé(1) loop for several gains K (paper Fig. 5)",
                   tuple((f"K = {K:g}", simulate_pade(plant, PID(kp=K), 1, horizon), "-")
                         for K in (4.6, 5.0, 7.67, 8.0)), setpoint=None,
                   label="fig:piddiffgain"),
    ]

    def paper(controller: str, model: str, tf: float = 0.0) -> Response:
        return responses[(controller, "paper", model, tf)]

    out.append(FigureData(
        "two_cases.png",
        "Case 1 (Padé design) and Case 2 (exact-delay design) compared (paper Fig. 6)", (
        ("Case 1: Z-N/Padé PID on Padé(1) loop", paper("case1", "pade-1"), "-"),
        ("Case 2: Z-N exact PID on exact delay (ideal D)", paper("case2", "exact-delay"), "-"),
        (f"Case 2, tf = {SIMULINK_TF:g} s", paper("case2", "exact-delay", SIMULINK_TF),
         "--")), label="fig:twocases"))
    out.append(FigureData(
        "controllers.png",
        "Z-N, IMC and SIMC controllers on the exact delay (paper Fig. 7)",
        ((f"Z-N/Padé PID (tf = {SIMULINK_TF:g} s), exact delay",
          paper("case1", "exact-delay", SIMULINK_TF), "-"),
         ("Z-N/Padé PID on its Padé(1) model (dashed)",
          paper("case1", "pade-1", SIMULINK_TF), "--"),
         ("IMC-PI (0.555)", paper("imc", "exact-delay"), "-"),
         ("SIMC-PI tight (1.67)", paper("simc-tight", "exact-delay"), "-"),
         ("SIMC-PI smooth (1.33)", paper("simc-smooth", "exact-delay"), "-")),
        label="fig:imcvssimc"))
    return tuple(out)


def _write_figures(figures: Sequence[FigureData], out_dir: Path) -> list[Path]:
    """Draw each figure with :func:`plot_responses` and save it as ``out_dir/name``."""
    files: list[Path] = []
    for data in figures:
        fig = plot_responses(data.curves, title=data.title, setpoint=data.setpoint)
        path = out_dir / data.name
        fig.savefig(path, dpi=120)
        files.append(path)
    return files


# ============================================================================ main entry
def reproduce(out_dir: Path | None = None, *, figures: bool = True) -> PaperReproduction:
    """Recompute every number of the paper and compare it with the printed value.

    Parameters
    ----------
    out_dir : Path, optional
        Directory for ``paper.json`` and (with ``figures``) the PNG figures; created if
        missing. None: nothing is written.
    figures : bool
        Write the figures (only with ``out_dir``).

    Returns
    -------
    PaperReproduction
        All numbers; :func:`format_report` renders them.
    """
    plant = PAPER_PLANT
    horizon = HORIZON
    table, interval, ku, wu = _routh(plant)
    routh_tu = 2.0 * math.pi / wu
    check = p_gain_stability_interval(plant, 1)
    zn1_paper = {s: zn_pade(plant, s, tu=PAPER_TU) for s in ("p", "pi", "pid")}
    zn1_own = {s: zn_pade(plant, s) for s in ("p", "pi", "pid")}
    up = ultimate_point(plant)
    zn2 = {s: zn_exact(plant, s) for s in ("p", "pi", "pid")}
    cl_paper = paper_closed_loop(plant, zn1_paper["pid"])
    cl_own = paper_closed_loop(plant, zn1_own["pid"])

    p_loops = {K: pade_loop(plant, PID(kp=K), 1) for K in (4.6, 5.0)}
    p_poles = {K: loop.poles for K, loop in p_loops.items()}
    p_zeros = loop_zeros(p_loops[4.6])
    pid_loop = pade_loop(plant, zn1_paper["pid"], 1)
    pid_poles = pid_loop.poles
    pid_zeros = np.roots(cl_paper[0])
    pid_damping = -pid_poles.real / np.abs(pid_poles)
    minimum_phase = is_minimum_phase(p_loops[4.6]) and is_minimum_phase(pid_loop)

    # the paper's printed gains, and optune's own
    pid_case1 = PID(kp=4.6, ki=11.194, kd=0.473)
    pid_case2 = PID(kp=3.5341, ki=6.5301, kd=0.4782)
    controllers: dict[str, dict[str, PID]] = {
        "case1": {"paper": pid_case1, "optune": zn_pade(plant, "pid")},
        "case2": {"paper": pid_case2, "optune": zn_exact(plant, "pid")},
        "imc": {"paper": PID(kp=0.555, ki=0.555), "optune": imc_pi(plant)},
        "simc-tight": {"paper": PID(kp=1.67, ki=1.67), "optune": simc_tight(plant)},
        "simc-smooth": {"paper": PID(kp=1.33, ki=1.33), "optune": simc_smooth(plant)},
    }
    sims: dict[tuple, SimRow] = {}
    responses: dict[tuple, Response] = {}  # the same keys; reused by the figures
    rows: list[SimRow] = []
    for key, by_gains in controllers.items():
        for gains, pid in by_gains.items():
            tfs = (0.0, SIMULINK_TF) if pid.kd != 0.0 else (0.0,)
            for tf in tfs:
                for model in ("pade-1", "exact-delay"):
                    row, resp = _sim_row(plant, key, gains, pid.with_tf(tf), model, horizon)
                    sims[(key, gains, model, tf)] = row
                    responses[(key, gains, model, tf)] = resp
                    rows.append(row)

    results: list[BaselineResult] = []
    for name, rule in BASELINE_RULES.items():
        pid = rule(plant, "pid")
        results.append(BaselineResult(
            name=name, pid=pid,
            metrics_exact=step_metrics(simulate(plant, pid, horizon)),
            metrics_pade=step_metrics(simulate_pade(plant, pid, 1, horizon)),
            ms_exact=frequency_metrics(plant, pid).ms,
            ms_pade=pade_sensitivity_peak(plant, pid, 1)))

    parts: dict[str, Any] = {
        "routh": table, "routh_interval": interval, "interval_check": check,
        "routh_tu": routh_tu, "routh_ku": ku, "zn1_paper": zn1_paper,
        "zn1_own": zn1_own, "cl_paper": cl_paper, "ultimate": up, "zn2": zn2,
        "p_poles": p_poles, "pid_poles": pid_poles, "pid_damping": pid_damping,
    }
    comps = _comparisons(parts, sims)
    rep = PaperReproduction(
        plant=plant, horizon=horizon, routh=table, routh_interval=interval, routh_ku=ku,
        routh_wu=wu, routh_tu=routh_tu, interval_check=check,
        zn_case1_paper_tu=zn1_paper, zn_case1_own_tu=zn1_own,
        closed_loop_paper_tu=cl_paper, closed_loop_own_tu=cl_own, ultimate=up,
        zn_case2=zn2, p_loop_poles=p_poles, p_loop_zeros=p_zeros,
        pid_loop_poles=pid_poles, pid_loop_zeros=pid_zeros, pid_loop_damping=pid_damping,
        minimum_phase=minimum_phase, simulations=tuple(rows), baselines=tuple(results),
        comparisons=tuple(comps),
    )
    if out_dir is None:
        return rep
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    if figures:
        figs = figure_data(plant, horizon, responses, ku_pade=ku, ku_exact=up.ku)
        files += _write_figures(figs, out_dir)
    json_path = out_dir / "paper.json"
    json_path.write_text(
        json.dumps(clean_json(rep.as_dict()), indent=1, allow_nan=False) + "\n",
        encoding="utf-8")
    files.insert(0, json_path)
    return replace(rep, files=tuple(files))


# ============================================================================ report
def _f(x: float, nd: int = 4) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{nd}f}"


def _poly(c: np.ndarray) -> str:
    n = len(c) - 1
    terms = []
    for i, a in enumerate(c):
        p = n - i
        s = "" if p == 0 else ("s" if p == 1 else f"s^{p}")
        terms.append(f"{a:+.4f}{(' ' + s) if s else ''}")
    return " ".join(terms)


def format_report(rep: PaperReproduction) -> str:
    """The reproduction as text: each section, then every paper number with its deviation."""
    L: list[str] = []
    p = rep.plant
    L.append("Reproduction of Enwerem & Okoro, 'Optimal Controller Tuning Technique for a "
             "First-Order Process with Time Delay'")
    L.append(f"cite: {PAPER_CITATION}")
    L.append(f"plant G(s) = {p.k:g} e^(-{p.theta:g} s)/({p.tau:g} s + 1); simulations "
             f"{rep.horizon:g} s; tables/figures by LaTeX label and compiled number")
    L.append("")
    L.append("1. Routh array of the 1/1 Padé P-loop (Table 1), "
             "0.3 s^2 + (2.3 - 0.3K) s + (2 + 2K):")
    for name, row in zip(("s^2", "s^1", "s^0"), rep.routh, strict=True):
        L.append(f"   {name}: " + " | ".join(f"{a:.4g} {b:+.4g} K" for a, b in row))
    lo, hi = rep.routh_interval
    L.append(f"   stable for {lo:.4g} < K < {hi:.6g} (paper: -1 < K < 7.67); k_u = {hi:.6g}; "
             f"w_u = {rep.routh_wu:.4f} rad/s, T_u = {rep.routh_tu:.4f} s "
             f"(paper read {PAPER_TU} s off a plot)")
    L.append("")
    L.append("2. Case 1 Z-N settings (Table 3)      Kc       Ti [s]    Td [s]    ki       kd")
    for label, zn in (("paper T_u 0.8219", rep.zn_case1_paper_tu),
                      ("optune T_u 0.8266", rep.zn_case1_own_tu)):
        for s, pid in zn.items():
            Kc, Ti, Td = pid.ideal()
            L.append(f"   {label:18s} {s.upper():4s} {Kc:8.4f} {_f(Ti):>9s} {Td:9.4f} "
                     f"{pid.ki:8.4f} {pid.kd:8.4f}")
    L.append("   paper: P 3.83 | PI 3.45, 0.428 | PID 4.6, 0.411, 0.103 (ki 11.194, kd 0.473);"
             " PI Ti 0.428 contradicts 0.83 T_u = 0.682")
    L.append("   G_CL of eq. (8), paper's normalisation (den = s(s+1)(0.3s+2) + num):")
    for label, (num, den) in (("paper T_u", rep.closed_loop_paper_tu),
                              ("optune T_u", rep.closed_loop_own_tu)):
        L.append(f"     {label:10s} num {_poly(num)}")
        L.append(f"     {'':10s} den {_poly(den)}")
    L.append("     paper      num -0.1418 s^3 -0.4348 s^2 +5.842 s +22.39; "
             "den 0.1582 s^3 +1.865 s^2 +7.842 s +22.39")
    L.append("")
    up = rep.ultimate
    L.append(f"3. Case 2, exact ultimate point: GM = {up.gm_db:.4f} dB, w_c = {up.wc:.4f} rad/s, "
             f"k_u = {up.ku:.4f}, T_u = {up.tu:.4f} s (paper 15.4026, 5.8047, 5.8902, 1.0824)")
    for s, pid in rep.zn_case2.items():
        Kc, Ti, Td = pid.ideal()
        L.append(f"   Table 4 {s.upper():4s} Kc {Kc:.4f}  Ti {_f(Ti)}  Td {Td:.4f}  "
                 f"ki {pid.ki:.4f}  kd {pid.kd:.4f}")
    L.append("   paper: P 2.9451 | PI 2.6506, 0.8984 | PID 3.5341, 0.5412, 0.1353 "
             "(ki 6.5301, kd 0.4782)")
    L.append("")
    L.append("4. Poles of the Padé(1) P-loop (Table 5) and phase:")
    for K, poles in rep.p_loop_poles.items():
        L.append(f"   K = {K:g}: " + ", ".join(f"{z.real:.4f} {z.imag:+.4f}j" for z in poles))
    L.append("   paper: K = 4.6: -1.5333 +/- j5.9146; K = 5: -1.3333 +/- j6.1824")
    zs = ", ".join(f"{z.real:+.4f}" + (f"{z.imag:+.4f}j" if abs(z.imag) > 1e-9 else "")
                   for z in rep.p_loop_zeros)
    L.append(f"   zeros of the P-loop: {zs}  (= +2/theta from the Padé numerator 2 - theta s)")
    zs = ", ".join(f"{z.real:+.4f}" + (f"{z.imag:+.4f}j" if abs(z.imag) > 1e-9 else "")
                   for z in rep.pid_loop_zeros)
    L.append(f"   zeros of eq. (8) (PID loop): {zs}")
    L.append("   minimum phase: " + ("yes" if rep.minimum_phase else
             "NO - the paper's claim is false: a zero at +6.67 in the right half-plane"))
    L.append("   damping ratios of eq. (8) poles: "
             + ", ".join(f"{d:.4f}" for d in rep.pid_loop_damping)
             + " (paper: 0.473 twice and 1)")
    L.append("")
    L.append("5. Step responses (Tables 6 and 7); t_s 2 % band, t_r 10-90 % from y = 0, "
             "OV and peak of y; horizon 10 s")
    L.append("   controller   gains  model        tf     kp      ki      kd     "
             "t_s    t_r    OV%     peak   e_ss  | t_r(y0+) | stepinfo(y,t): t_s  t_r")
    for r in rep.simulations:
        m = r.metrics
        L.append(f"   {r.controller:12s} {r.gains:6s} {r.model:12s} {r.pid.tf:5.3f} "
                 f"{r.pid.kp:7.4f} {r.pid.ki:7.4f} {r.pid.kd:6.4f} "
                 f"{_f(m.settling_time, 3):>6s} {_f(m.rise_time, 3):>6s} "
                 f"{_f(m.overshoot_pct, 2):>6s} {_f(m.peak, 4):>7s} {_f(m.ess, 2):>5s}  | "
                 f"{_f(r.rise_time_from_y0, 3):>6s}   | "
                 f"{_f(r.stepinfo_last.settling_time, 3):>6s} "
                 f"{_f(r.stepinfo_last.rise_time, 3):>6s}")
    L.append("   paper Table 6: Case 1 1.83/0.13/1.44/44.1, Case 2 1.70/0.12/1.56/56.4 "
             "(t_s/t_r/peak/OV)")
    L.append("   paper Table 7: Z-N/Padé 1.83/0.14/44.08/1.44, IMC 5.99/3.22/0.00/0.999, "
             "SIMC tight 1.82/0.57/4.12/1.04, smooth 1.64/0.85/0.07/1.00 (t_s/t_r/OV/peak)")
    L.append("   The IMC/SIMC rows match the exact delay, the Z-N/Padé row the Padé model;")
    L.append("   on the exact delay the Z-N/Padé PID overshoots about 100 %.")
    L.append("")
    L.append("6. Every baseline rule (PID structure, ideal derivative) on both models")
    L.append("   name            kp       ki       kd     | exact: t_s    OV%    IAE    Ms   "
             "| Padé(1): t_s    OV%    IAE    Ms")
    for b in rep.baselines:
        e, q = b.metrics_exact, b.metrics_pade
        L.append(f"   {b.name:14s} {b.pid.kp:8.4f} {b.pid.ki:8.4f} {b.pid.kd:7.4f} | "
                 f"{_f(e.settling_time, 3):>7s} {_f(e.overshoot_pct, 2):>6s} "
                 f"{_f(e.iae, 3):>6s} {_f(b.ms_exact, 3):>5s} | "
                 f"{_f(q.settling_time, 3):>9s} {_f(q.overshoot_pct, 2):>6s} "
                 f"{_f(q.iae, 3):>6s} {_f(b.ms_pade, 3):>5s}")
    L.append("")
    n_ok = sum(c.agrees for c in rep.comparisons)
    L.append(f"7. Paper numbers vs optune ({n_ok} of {len(rep.comparisons)} agree within one "
             "unit of the last printed digit)")
    L.append("   ok? where                         quantity                      paper"
             "      optune     abs dev    rel dev   variant / note")
    for c in rep.comparisons:
        tag = " ok " if c.agrees else "DIFF"
        rel = "-" if math.isnan(c.rel_dev) else f"{100 * c.rel_dev:+.2f}%"
        L.append(f"   {tag} {c.where:29s} {c.quantity:28s} {c.paper:10.4f} {c.optune:10.4f} "
                 f"{c.abs_dev:+10.4f} {rel:>9s}   {c.variant}"
                 + (f" -- {c.note}" if c.note else ""))
    if rep.files:
        L.append("")
        L.append("Files: " + ", ".join(str(f) for f in rep.files))
    return "\n".join(L) + "\n"
