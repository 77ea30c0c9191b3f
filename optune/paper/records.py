"""The records of the paper's reproduction: each number beside optune's, the simulated
rows, the baselines and the whole reproduction (frozen dataclasses with ``as_dict``), and
the paper's constants they refer to."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.frequency import UltimatePoint
from ..analysis.metrics import Metrics
from ..model.controller import PID
from ..model.plants import FOPTD

__all__ = ["PAPER_CITATION", "HORIZON", "SIMULINK_TF", "PAPER_TU", "JSON_METRICS",
           "Comparison", "StepInfo", "SimRow", "BaselineResult", "PaperReproduction"]

#: The seed paper, as optune cites it (README, CITATION.cff, ``optune reproduce``). The
#: manuscript (``shared/paper/paper.tex``) is set in the IFAC conference format and names
#: no venue or year; the citation says no more than it does.
PAPER_CITATION = (
    "C. Enwerem and I. Okoro, \"Optimal Controller Tuning Technique for a First-Order "
    "Process with Time Delay\", manuscript in the IFAC conference format (University of "
    "Maryland, College Park, and University of Nigeria, Nsukka; venue and year not stated)"
)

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

