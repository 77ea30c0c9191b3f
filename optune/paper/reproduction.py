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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.frequency import frequency_metrics, refine_max, ultimate_point
from ..analysis.metrics import step_metrics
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
from .comparisons import paper_comparisons
from .records import (
    HORIZON,
    PAPER_CITATION,
    PAPER_TU,
    SIMULINK_TF,
    BaselineResult,
    Comparison,
    PaperReproduction,
    SimRow,
    StepInfo,
)
from .report import format_report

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
    comps = paper_comparisons(parts, sims)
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
