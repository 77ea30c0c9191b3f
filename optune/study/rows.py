"""One row of a study: its columns, the point's identity cells, its gains read back.

A row is a flat mapping, one per point, the same in memory, in ``study.csv``
(:mod:`optune.study.store`) and in :attr:`optune.study.result.StudyResult.rows`:
the point's id, index and swept values, the plant, the status, the optimum's gains,
its Padé and exact objectives, exact-delay metrics and margins, for a study with robust
points the robustness cells (:data:`ROBUST_COLUMNS`), and per baseline its gains,
objective, M_s, overshoot, feasibility and ratio to the optimum (:func:`columns`).
:mod:`optune.study.solve` fills the result cells.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..io import TuneConfig
from ..model import PID
from .plan import Point
from .schema import plain_value, ratio_time_constant

__all__ = [
    "DISTURBANCE_COLUMNS",
    "FREQUENCY_COLUMNS",
    "METRIC_COLUMNS",
    "ROBUST_COLUMNS",
    "STATUSES",
    "columns",
    "float_or_nan",
    "float_or_none",
    "pid_of_row",
    "point_row",
]

#: Exact-delay step metrics of the setpoint response (their column names).
METRIC_COLUMNS: tuple[str, ...] = ("overshoot_pct", "rise_time", "settling_time", "iae", "ise",
                                   "itae", "itse", "max_u")
#: Exact-delay metrics of the load-disturbance response (columns ``dist_<name>``).
DISTURBANCE_COLUMNS: tuple[str, ...] = ("peak", "iae", "ise", "itae", "itse", "max_u")
#: Exact frequency-domain robustness of the optimum.
FREQUENCY_COLUMNS: tuple[str, ...] = ("ms", "mt", "gain_margin", "phase_margin",
                                      "delay_margin")
#: Robust tuning (only in a study with a robust point, so a nominal study's columns do not
#: change): ``uncertain`` the uncertain parameters (``gain time_constant delay``, empty on
#: a nominal point), ``box_size`` the box's largest relative half-width (0.1 for +-10 %),
#: ``verified_robust`` the verdict on the set, ``price_of_robustness`` the nominal
#: objective of the robust optimum over the nominal optimum's (both exact delay; 1 on a
#: nominal point), ``nominal_objective`` / ``nominal_optimum_objective`` those two,
#: ``worst_*`` over every plant checked, ``robust_rounds`` the cutting-plane rounds,
#: ``design_size`` / ``grid_size`` / ``plants_checked`` the plant counts,
#: ``nominal_optimum_robust`` whether the nominal optimum is robustly feasible and
#: ``rules_robust`` the rules that are (space-separated).
ROBUST_COLUMNS: tuple[tuple[str, str], ...] = (
    ("uncertain", "str"), ("box_size", "float"), ("verified_robust", "bool"),
    ("price_of_robustness", "float"), ("nominal_objective", "float"),
    ("nominal_optimum_objective", "float"), ("worst_overshoot_pct", "float"),
    ("worst_ms", "float"), ("worst_objective", "float"), ("robust_rounds", "int"),
    ("design_size", "int"), ("grid_size", "int"), ("plants_checked", "int"),
    ("nominal_optimum_robust", "bool"), ("rules_robust", "str"))
_BASELINE_FIELDS = (("kp", "float"), ("ki", "float"), ("kd", "float"), ("objective", "float"),
                    ("ms", "float"), ("overshoot_pct", "float"), ("feasible", "bool"),
                    ("ratio", "float"))
#: Status classes of a row (an error row's status is ``error: <type>: <message>``).
STATUSES: tuple[str, ...] = ("verified", "unverified", "infeasible", "error")


def columns(fields: Sequence[str], baselines: Sequence[str], *, robust: bool = False
            ) -> list[tuple[str, str]]:
    """(name, type) of every CSV column of a study (type: str, int, float, bool, any);
    ``robust``: with :data:`ROBUST_COLUMNS` (a study with a robust point)."""
    cols: list[tuple[str, str]] = [("point_id", "str"), ("index", "int")]
    cols += [(f, "any") for f in fields]
    cols += [("gain", "float"), ("time_constant", "float"), ("delay", "float"),
             ("delay_ratio", "float"), ("structure", "str"),
             ("status", "str"), ("verified", "bool"), ("solver_success", "bool"),
             ("warm_started", "bool"), ("start", "str"), ("pade_order", "int"),
             ("iterations", "int"), ("polished", "bool"), ("tune_calls", "int"),
             ("wall_time_s", "float"), ("worker", "str"),
             ("kp", "float"), ("ki", "float"), ("kd", "float"), ("tf", "float"),
             ("Kc", "float"), ("Ti", "float"), ("Td", "float"),
             ("objective_model", "float"), ("objective_exact", "float")]
    cols += [(c, "float") for c in METRIC_COLUMNS]
    cols += [(f"dist_{c}", "float") for c in DISTURBANCE_COLUMNS]
    cols += [(c, "float") for c in FREQUENCY_COLUMNS]
    if robust:
        cols += list(ROBUST_COLUMNS)
    for b in baselines:
        cols += [(f"{b}.{f}", t) for f, t in _BASELINE_FIELDS]
    cols.append(("message", "str"))
    return cols


def float_or_none(x: Any) -> float | None:
    """``float(x)``, or None for a missing or non-numeric cell."""
    if x is None:
        return None
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def float_or_nan(x: Any) -> float:
    """``float(x)``, or NaN for a missing or non-numeric cell."""
    v = float_or_none(x)
    return math.nan if v is None else v


def point_row(pt: Point, pc: TuneConfig | None) -> dict[str, Any]:
    """The identity cells of a point's row: id, index, swept values and (given the
    point's validated config ``pc``) the plant and the controller structure.

    The plant cells: ``gain`` its k (an integrating plant's velocity gain), ``delay``
    theta, ``time_constant`` the tau of theta/tau and ``delay_ratio`` that ratio
    (:func:`~optune.study.schema.ratio_time_constant`: an SOPTD's larger lag; empty for
    an IPTD and a transfer function, whose swept keys have their own columns)."""
    row: dict[str, Any] = {"point_id": pt.id, "index": pt.index}
    row.update({f: plain_value(v) for f, v in pt.values})
    if pc is not None:
        p = pc.plant
        tc = ratio_time_constant(p)   # an FOPTD's tau
        row.update(gain=p.k, time_constant=tc, delay=p.theta,
                   delay_ratio=None if tc is None else p.theta / tc)
        row.update(structure=pc.controller.structure.value)
    return row


def pid_of_row(row: Mapping[str, Any]) -> PID | None:
    """The gains of a verified row (to warm-start the next point from), else None."""
    try:
        if row.get("status") != "verified":
            return None
        kp, ki, kd, tf = (float(row[k]) for k in ("kp", "ki", "kd", "tf"))
        if not all(math.isfinite(x) for x in (kp, ki, kd, tf)):
            return None
        return PID(kp=kp, ki=ki, kd=kd, tf=tf)
    except (KeyError, TypeError, ValueError):
        return None
