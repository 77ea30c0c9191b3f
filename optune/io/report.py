"""Reports of a tuning run: the ``result.json`` dict, the Markdown report, the CSV.

Pure functions: they take a :class:`~optune.tuning.TuneResult` (or the baseline rows
of ``optune compare``) and return dicts and strings. Nothing is printed or written
here; :mod:`optune.cli` writes the files. The generic table and JSON helpers they use
are in :mod:`optune.io.format`.

Conventions
-----------
* Every number in the comparison table is from the **exact-delay** verification (the
  independent simulator of :func:`optune.simulate` and the exact frequency response
  with e^(-jωθ) of :func:`optune.frequency_metrics`). Where the Padé-model value
  differs *at the printed precision* it is shown beside it, as ``0.1125 (Padé 0.1128)``;
  M_s, GM and PM come from the exact frequency response only.
* ``result.json`` is strict JSON: NaN and ±inf are written as ``null`` (an undefined
  rise time of a load response, Ti of a controller without integral action, an
  infinite gain margin, ...).
* ``responses.csv`` is in long format, one row per (controller, scenario, time), with
  the columns ``controller, scenario, t, r, d, y, u``: the exact-delay responses of
  every controller shown, sampled on a common uniform grid of :data:`CSV_POINTS`
  points over the horizon (y by the simulator's Hermite interpolant, u linearly).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import Metrics
from ..analysis.robust import PlantSet
from ..analysis.simulation import Response
from ..analysis.verification import OVERSHOOT_TOL_PCT, RELATIVE_TOL, Verification
from ..model.controller import PID
from ..model.forms import TIME_UNITS, Forms
from ..model.plants import Plant
from ..model.reduction import half_rule_reduction
from ..rules.classic import BASELINE_RULES, HALF_RULE
from ..rules.rows import BaselineRow
from ..spec import CONSTRAINTS, DisplayUnits, TuneSpec, first_order
from ..tuning.advice import is_warning
from ..tuning.result import RobustBaseline, SkippedStart, StartOutcome, TuneResult
from ..version import __version__
from .deployed import (
    DEPLOYED_STATEMENT,
    controller_dict,
    controller_lines,
    deployed_objective_line,
    deployed_solver_line,
    deployed_verdict_line,
)
from .describe import describe_spec
from .format import (
    TEXT_WIDTH,
    clean_json,
    format_number,
    markdown_table,
    pid_dict,
    plant_dict,
    text_table,
    with_model,
    wrap_lines,
)
from .robust import (
    robust_compare_dict,
    robust_compare_lines,
    robust_dict,
    robust_markdown,
    robust_rows_table,
    robust_summary_lines,
    robust_verdict_line,
)

__all__ = [
    "VERIFICATION_STATEMENT",
    "CSV_POINTS",
    "ComparisonRow",
    "COMPARISON_HEADERS",
    "COLUMN_FORMATS",
    "plant_dict",
    "pid_dict",
    "verification_dict",
    "baseline_dict",
    "start_dict",
    "skipped_dict",
    "skipped_line",
    "result_dict",
    "compare_dict",
    "comparison_rows",
    "comparison_headers",
    "comparison_cells",
    "comparison_table",
    "TEXT_WIDTH",
    "forms_of",
    "forms_lines",
    "warning_notes",
    "solver_line",
    "polish_note",
    "starts_table",
    "verification_line",
    "nominal_line",
    "optimum_label",
    "result_markdown",
    "compare_markdown",
    "summary_text",
    "compare_text",
    "responses_csv",
    "describe_spec",
    "baseline_pade_order",
]

#: The sentence every report carries (stdout and report.md).
VERIFICATION_STATEMENT = (
    "Every gain was re-checked on the exact delay by an independent simulator and the "
    "exact frequency response e^(-jωθ)."
)

#: Points of the common uniform time grid of ``responses.csv``.
CSV_POINTS = 1001

#: Width of the plain-text comparison table unless ``wide`` (columns dropped to fit) and
#: of every prose line of the stdout texts (wrapped): :data:`optune.io.format.TEXT_WIDTH`.
#: The table's columns dropped first to fit :data:`TEXT_WIDTH` (after the Padé values).
_DROP_ORDER = ("e_ss", "peak", "t_r [{t}]", "GM", "PM [deg]")


# ============================================================================ forms
def forms_of(pid: PID, units: DisplayUnits | None = None, time_unit: str = "s") -> Forms:
    """The industrial forms (:class:`optune.model.Forms`) of ``pid``, whose times are in
    ``time_unit`` (the problem's, :attr:`optune.TuneSpec.time_unit`), shown in that unit;
    the proportional band from the spans of ``units``."""
    u = units if units is not None else DisplayUnits()
    return Forms.of(pid.time_scaled(TIME_UNITS[time_unit]), time_unit=time_unit,
                    output_span=u.output_span, input_span=u.input_span)


def forms_lines(pid: PID, units: DisplayUnits | None = None, time_unit: str = "s"
                ) -> list[str]:
    """The controller faceplate: parallel, ideal (ISA), series, PB and reset, one a line
    (``pid``'s times in ``time_unit``, as :func:`forms_of`)."""
    f = forms_of(pid, units, time_unit)
    tu = f.time_unit
    g6 = {"sig": 6}
    lines = [f"parallel:    kp = {format_number(f.kp, **g6)}, ki = "
             f"{format_number(f.ki * TIME_UNITS[tu], **g6)} 1/{tu}, kd = "
             f"{format_number(f.t(f.kd), **g6)} {tu} (tf = {format_number(f.t(f.tf), sig=4)} "
             f"{tu}, b = {pid.b:g}, c = {pid.c:g})"]
    if f.Kc is None or f.Ti is None or f.Td is None:
        lines.append("ideal (ISA): (not defined for kp = 0); no series form, no band")
        return lines
    n_text = ("" if f.N is None else
              f", N = {'inf (no filter)' if math.isinf(f.N) else format_number(f.N, sig=4)}")
    lines.append(f"ideal (ISA): Kc = {format_number(f.Kc, **g6)}, Ti = "
                 f"{format_number(f.t(f.Ti), **g6)} {tu}, Td = {format_number(f.t(f.Td), **g6)}"
                 f" {tu}{n_text}")
    if f.series is not None:
        kc_s, ti_s, td_s = f.series
        lines.append(f"series:      Kc' = {format_number(kc_s, **g6)}, Ti' = "
                     f"{format_number(f.t(ti_s), **g6)} {tu}, Td' = "
                     f"{format_number(f.t(td_s), **g6)} {tu}"
                     + (" (the filter as N above)" if f.N is not None and f.Td else ""))
    else:
        lines.append(f"series:      {f.series_note}")
    pb = format_number(f.pb_pct, sig=4)
    spans = "spans of plant.units" if f.spans else "unit spans assumed: see plant.units"
    reset = format_number(f.repeats_per_min, sig=4)
    lines.append(f"band, reset: PB = {pb} % ({spans}); reset {reset} repeats/min")
    return lines


def warning_notes(result: TuneResult) -> list[str]:
    """The result's warnings (:mod:`optune.tuning.advice`): notes starting "warning: "."""
    return [n for n in result.notes if is_warning(n)]


# ============================================================================ dicts
def _max_control(ver: Verification) -> float:
    vals = [m.max_u for m in (ver.metrics, ver.metrics_disturbance) if m is not None]
    return max(vals) if vals else math.nan


#: How each verification model was computed (result.json's ``method``).
_METHODS = {
    "exact-delay": "independent exact-delay simulator (optune.simulate) and exact frequency "
                   "response with e^(-jωθ) (optune.frequency_metrics)",
    "exact-hybrid": "exact hybrid loop (optune.analysis.deployed.simulate_deployed: the plant "
                    "with its exact delay between samples, the difference equations, "
                    "saturation and anti-windup, the output between samples) and the sampled "
                    "loop's frequency response on the unit circle "
                    "(optune.analysis.deployed.sampled_frequency_metrics)",
}


def verification_dict(ver: Verification) -> dict[str, Any]:
    """The flat verification fields plus the full metrics (exact delay, or the exact
    hybrid loop of the controller as deployed).

    Keys: model ("exact-delay" or "exact-hybrid"), method, stable, feasible, violations, objective,
    overshoot_pct, rise_time, settling_time, peak, ess, ms, mt, gain_margin,
    gain_margin_db, phase_margin, delay_margin, max_control, and the full ``metrics``
    (main scenario), ``metrics_disturbance`` and ``frequency`` dicts.
    """
    m, f = ver.metrics, ver.frequency
    gm_db = f.gain_margin_db if f.gain_margin > 0 else math.nan
    return {
        "model": ver.model,
        "method": _METHODS[ver.model],
        "stable": bool(ver.stable),
        "feasible": bool(ver.feasible),
        "violations": list(ver.violations),
        "objective": ver.objective,
        "overshoot_pct": m.overshoot_pct,
        "rise_time": m.rise_time,
        "settling_time": m.settling_time,
        "peak": m.peak,
        "ess": m.ess,
        "ms": f.ms,
        "mt": f.mt,
        "gain_margin": f.gain_margin,
        "gain_margin_db": gm_db,
        "phase_margin": f.phase_margin,
        "delay_margin": f.delay_margin,
        "max_control": _max_control(ver),
        "metrics": m.as_dict(),
        "metrics_disturbance": (None if ver.metrics_disturbance is None
                                else ver.metrics_disturbance.as_dict()),
        "frequency": f.as_dict(),
    }


def baseline_pade_order(spec: TuneSpec, result: TuneResult | None = None) -> int:
    """The Padé order of the baselines' model values: the result's order if there is a
    result (tune re-evaluates them there), else the spec's (first automatic) order."""
    if result is not None:
        return int(result.pade_order)
    return first_order(spec)


def baseline_dict(row: BaselineRow, pade_order: int | None = None) -> dict[str, Any]:
    """One baseline: name, gains, meets_constraints, exact ``metrics`` and Padé values."""
    out: dict[str, Any] = {"name": row.name}
    out.update(pid_dict(row.pid))
    out["meets_constraints"] = bool(row.meets_constraints)
    out["violations"] = list(row.verification.violations)
    out["objective_exact"] = row.verification.objective
    out["objective_model"] = row.objective_model
    out["metrics"] = verification_dict(row.verification)
    out["model_metrics"] = {"model": f"pade-{pade_order}" if pade_order else "pade",
                            "pade_order": pade_order, **row.metrics_pade.as_dict()}
    return out


def start_dict(o: StartOutcome) -> dict[str, Any]:
    """One IPOPT start (:class:`optune.tuning.StartOutcome`)."""
    return {
        "name": o.name,
        "pade_order": o.pade_order,
        "status": o.status,
        "success": bool(o.success),
        "iterations": o.iterations,
        "wall_time_s": o.wall_time_s,
        "start": pid_dict(o.start, ideal=False),
        "gains": pid_dict(o.pid, ideal=False),
        "objective_model": o.objective_model,
        "objective_exact": o.objective_exact,
        "feasible_exact": bool(o.feasible_exact),
        "violations": list(o.violations),
    }


def skipped_dict(o: SkippedStart) -> dict[str, Any]:
    """One skipped start (:class:`optune.tuning.SkippedStart`)."""
    return {
        "name": o.name,
        "pade_order": o.pade_order,
        "start": pid_dict(o.start, ideal=False),
        "start_scale": o.start_scale,
        "basin_of": o.basin_of,
    }


def skipped_line(result: TuneResult) -> str | None:
    """One line naming the skipped starts and whose basin each shares (None if none)."""
    skipped = result.skipped
    if not skipped:
        return None
    parts = [f"{o.name} (basin of {o.basin_of})" for o in skipped]
    return (f"skipped by the hill-valley test on the Padé({skipped[0].pade_order}) model: "
            + ", ".join(parts))


def _objective_dict(spec: TuneSpec, plant: Plant, value_model: float | None,
                    value_exact: float | None, pade_order: int | None) -> dict[str, Any]:
    out: dict[str, Any] = {
        "criterion": spec.criterion,
        "scenario": spec.scenario,
        "weights": {"setpoint": spec.weights[0], "disturbance": spec.weights[1]}
        if spec.scenario == "both" else None,
        "horizon": spec.horizon_for(plant),
        "value_model": value_model,
        "value_exact": value_exact,
        "model": None if pade_order is None else f"pade-{pade_order}",
    }
    return out




def result_dict(result: TuneResult, *, config: Mapping[str, Any] | None = None,
                name: str | None = None, units: DisplayUnits | None = None
                ) -> dict[str, Any]:
    """The ``result.json`` content of a :class:`~optune.tuning.TuneResult`.

    Parameters
    ----------
    result : TuneResult
    config : Mapping, optional
        The canonical config dict (:meth:`optune.io.TuneConfig.to_dict`).
    name : str, optional
        Name of the run (default: ``config["name"]``).
    units : DisplayUnits, optional
        The spans of the proportional band in ``forms`` (default unit spans). Every time
        is in the spec's :attr:`~optune.TuneSpec.time_unit`, named by ``time_unit``.

    Returns
    -------
    dict
        JSON-ready (pass it through :func:`dumps_json`): plant, structure, verified,
        success, status, optimum (parallel and ideal gains), forms (parallel, ideal with
        N, series, proportional band, reset: :class:`optune.model.Forms`), objective,
        verification
        (exact delay), model_metrics (Padé), solver, baselines, starts, skipped_starts,
        notes, constraints, config, optune_version.
    """
    spec = result.spec
    order = baseline_pade_order(spec, result)
    return clean_json({
        "optune_version": __version__,
        "command": "tune",
        "name": name if name is not None else (config or {}).get("name"),
        "status": "verified" if result.verified else "unverified",
        "verified": bool(result.verified),
        "success": bool(result.success),
        "statement": VERIFICATION_STATEMENT,
        "time_unit": spec.time_unit,
        "plant": plant_dict(result.plant),
        "structure": spec.structure.value,
        "constraints": spec.constraints.to_dict(),
        "optimum": pid_dict(result.pid),
        "forms": forms_of(result.pid, units, spec.time_unit).as_dict(),
        "objective": _objective_dict(spec, result.plant, result.objective_model,
                                     result.objective_exact, result.pade_order),
        "verification": verification_dict(result.verification),
        "model_metrics": None if result.deployed is not None else {
            "model": f"pade-{result.pade_order}", "pade_order": result.pade_order,
            **result.metrics_pade.as_dict()},
        "solver": {
            "name": "ipopt (casadi)",
            "status": result.status,
            "iterations": result.iterations,
            "wall_time_s": result.wall_time_s,
            "pade_order": result.pade_order,
            "warm_start": result.warm_start,
            "polished": bool(result.polished),
        },
        "baselines_pade_order": order,
        "baselines": [baseline_dict(b, order) for b in result.baselines],
        "starts": [start_dict(o) for o in result.starts],
        "skipped_starts": [skipped_dict(o) for o in result.skipped],
        "notes": list(result.notes),
        "config": dict(config) if config is not None else None,
        # only for a robust run: a nominal run's result.json is unchanged
        **({"robust": robust_dict(result)} if result.robust is not None else {}),
        # only for the controller as deployed (a sample time, output limits)
        **({"controller": controller_dict(result)} if result.deployed is not None else {}),
    })


def compare_dict(plant: Plant, spec: TuneSpec, rows: Sequence[BaselineRow], *,
                 config: Mapping[str, Any] | None = None,
                 pade_order: int | None = None, plant_set: PlantSet | None = None,
                 robust_rows: Sequence[RobustBaseline] = (), deployed: bool = False,
                 notes: Sequence[str] = ()) -> dict[str, Any]:
    """The ``result.json`` of ``optune compare``: baselines only, ``optimum`` null; with
    ``plant_set`` (a robust config) a ``robust`` section: the rules checked on the set
    (``robust_rows``, :class:`optune.tuning.RobustBaseline`); ``deployed``: the rows are
    the rules as deployed (:func:`optune.tuning.deployed.deployed_rows`, each row's
    verification on the exact hybrid loop)."""
    order = baseline_pade_order(spec) if pade_order is None else pade_order
    return clean_json({
        "optune_version": __version__,
        "command": "compare",
        "name": (config or {}).get("name"),
        "status": "baselines-only",
        "verified": None,
        "success": None,
        "statement": DEPLOYED_STATEMENT if deployed else VERIFICATION_STATEMENT,
        "time_unit": spec.time_unit,
        "plant": plant_dict(plant),
        "structure": spec.structure.value,
        "constraints": spec.constraints.to_dict(),
        "optimum": None,
        "objective": _objective_dict(spec, plant, None, None, None),
        "verification": None,
        "solver": None,
        "baselines_pade_order": order,
        "baselines": [baseline_dict(b, order) for b in rows],
        "starts": [],
        "skipped_starts": [],
        "notes": ["no optimisation was run (optune compare)"]
                 + (["the rules as deployed: " + _DEPLOYED_ROWS.replace("as deployed (", "", 1)
                     .rstrip(")")] if deployed else []) + list(notes),
        "config": dict(config) if config is not None else None,
        **({"robust": robust_compare_dict(plant_set, spec, robust_rows)}
           if plant_set is not None else {}),
    })


# ============================================================================ comparison table
@dataclass(frozen=True)
class ComparisonRow:
    """One controller of the comparison table (the optimum or a baseline).

    Attributes
    ----------
    name : str
    pid : PID
    verification : Verification
        Exact-delay figures (the table's main values).
    objective_model : float
        The criterion on the Padé model.
    metrics_pade : Metrics
        Step metrics on the Padé model (shown beside the exact ones where they differ).
    pade_order : int
    meets : bool
        Meets every constraint on the exact delay.
    """

    name: str
    pid: PID
    verification: Verification
    objective_model: float
    metrics_pade: Metrics
    pade_order: int
    meets: bool


def optimum_label(result: TuneResult) -> str:
    """The optimum's name in tables and figures: ``optimum``, ``robust optimum``, with
    ``(UNVERIFIED)`` if it is not verified."""
    name = "robust optimum" if result.robust is not None else "optimum"
    return name if result.verified else f"{name} (UNVERIFIED)"


def comparison_rows(result: TuneResult | None = None,
                    baselines: Sequence[BaselineRow] | None = None, *,
                    spec: TuneSpec | None = None) -> list[ComparisonRow]:
    """Rows of the comparison table: the optimum of ``result`` (if given), then baselines.

    ``baselines`` defaults to ``result.baselines``; ``spec`` (needed without a result)
    fixes the Padé order the baselines were evaluated at.
    """
    if result is not None:
        spec = result.spec if spec is None else spec
        baselines = result.baselines if baselines is None else baselines
    elif spec is None or baselines is None:
        raise TypeError("comparison_rows: without a result, give the baselines and the spec")
    order = baseline_pade_order(spec, result)
    rows: list[ComparisonRow] = []
    if result is not None:
        rows.append(ComparisonRow(
            name=optimum_label(result),
            pid=result.pid, verification=result.verification,
            objective_model=result.objective_model, metrics_pade=result.metrics_pade,
            pade_order=result.pade_order, meets=bool(result.verified)))
    for b in baselines:
        rows.append(ComparisonRow(name=b.name, pid=b.pid, verification=b.verification,
                                  objective_model=b.objective_model,
                                  metrics_pade=b.metrics_pade, pade_order=order,
                                  meets=bool(b.meets_constraints)))
    return rows


#: (header, formatter kwargs) of the numeric columns, in table order.
_GAIN_FMT = {"sig": 4}
_COLS: tuple[tuple[str, str, dict[str, int]], ...] = (
    ("kp", "kp", _GAIN_FMT),
    ("ki", "ki", _GAIN_FMT),
    ("kd", "kd", _GAIN_FMT),
    ("t_s [{t}]", "settling_time", {"decimals": 3}),
    ("t_r [{t}]", "rise_time", {"decimals": 3}),
    ("OV [%]", "overshoot_pct", {"decimals": 3}),
    ("peak", "peak", {"decimals": 4}),
    ("e_ss", "ess", {"decimals": 4}),
    ("{criterion}", "objective", {"sig": 4}),
    ("M_s", "ms", {"decimals": 3}),
    ("GM", "gain_margin", {"decimals": 3}),
    ("PM [deg]", "phase_margin", {"decimals": 1}),
)
#: Static headers of the comparison table ("{criterion}" is replaced by the criterion,
#: "{t}" by the time unit).
COMPARISON_HEADERS: tuple[str, ...] = ("controller",) + tuple(c[0] for c in _COLS) + (
    "meets constraints",)
#: Formatting of each numeric column, by the key used in :func:`verification_dict`.
COLUMN_FORMATS: dict[str, dict[str, int]] = {c[1]: c[2] for c in _COLS}


def comparison_headers(spec: TuneSpec) -> list[str]:
    """Headers of the comparison table for ``spec`` (the criterion column named, the
    times in the spec's unit)."""
    crit = spec.criterion.upper() + (" (weighted)" if spec.scenario == "both" else "")
    return [h.replace("{criterion}", crit).replace("{t}", spec.time_unit)
            for h in COMPARISON_HEADERS]


def comparison_cells(row: ComparisonRow, *, model: bool = True) -> list[str]:
    """The formatted cells of one row (exact value, Padé value beside where it differs;
    ``model`` False: the exact value only)."""
    ver = row.verification
    m, f, mp = ver.metrics, ver.frequency, row.metrics_pade
    exact = {
        "kp": row.pid.kp, "ki": row.pid.ki, "kd": row.pid.kd,
        "settling_time": m.settling_time, "rise_time": m.rise_time,
        "overshoot_pct": m.overshoot_pct, "peak": m.peak, "ess": m.ess,
        "objective": ver.objective, "ms": f.ms, "gain_margin": f.gain_margin,
        "phase_margin": f.phase_margin,
    }
    pade_vals = {
        "settling_time": mp.settling_time, "rise_time": mp.rise_time,
        "overshoot_pct": mp.overshoot_pct, "peak": mp.peak, "ess": mp.ess,
        "objective": row.objective_model,
    }
    cells = [row.name]
    for _, key, fmt in _COLS:
        text = format_number(exact[key], **fmt)
        if model and key in pade_vals:
            text = with_model(text, format_number(pade_vals[key], **fmt))
        cells.append(text)
    cells.append("yes" if row.meets else "NO")
    return cells


def comparison_table(rows: Sequence[ComparisonRow], spec: TuneSpec, *,
                     markdown: bool = True, indent: str = "",
                     width: int | None = None) -> str:
    """The paper-style comparison table (Markdown or plain text).

    With ``width`` (plain text only) the table is made to fit that many columns: first
    the Padé values beside the exact ones go, then e_ss, peak, t_r and GM, in that order,
    until it fits (:func:`narrow_note` says what went).
    """
    headers = comparison_headers(spec)
    body = [comparison_cells(r) for r in rows]
    if markdown:
        return markdown_table(headers, body)
    if width is None:
        return text_table(headers, body, indent=indent)
    headers_n, body_n, _ = _narrowed(rows, spec, width, indent)
    return text_table(headers_n, body_n, indent=indent)


def _table_width(headers: Sequence[str], body: Sequence[Sequence[str]], indent: str) -> int:
    return len(text_table(headers, body, indent=indent).splitlines()[1])


def _narrowed(rows: Sequence[ComparisonRow], spec: TuneSpec, width: int, indent: str = ""
              ) -> tuple[list[str], list[list[str]], list[str]]:
    """(headers, body, what was dropped) of the table narrowed to ``width`` columns."""
    headers = comparison_headers(spec)
    body = [comparison_cells(r) for r in rows]
    dropped: list[str] = []
    if _table_width(headers, body, indent) > width:
        exact = [comparison_cells(r, model=False) for r in rows]
        if exact != body:
            dropped.append("the Padé values")
        body = exact
    headers = [h if h != "meets constraints" else "meets" for h in headers]
    for col in (c.replace("{t}", spec.time_unit) for c in _DROP_ORDER):
        if _table_width(headers, body, indent) <= width:
            break
        j = headers.index(col)
        headers = headers[:j] + headers[j + 1:]
        body = [r[:j] + r[j + 1:] for r in body]
        dropped.append(col.split(" [")[0])
    return headers, body, dropped


def narrow_note(rows: Sequence[ComparisonRow], spec: TuneSpec, width: int = TEXT_WIDTH) -> str:
    """What the table narrowed to ``width`` columns leaves out ("" if nothing)."""
    dropped = _narrowed(rows, spec, width)[2]
    if not dropped:
        return ""
    return (f"({', '.join(dropped)} left out to fit {width} columns; --wide shows them, "
            "report.md has them all)")


def _pade_footnote(rows: Sequence[ComparisonRow]) -> str:
    orders: dict[int, list[str]] = {}
    for r in rows:
        orders.setdefault(r.pade_order, []).append(r.name)
    if len(orders) == 1:
        (order,) = orders
        return f"values in parentheses: the Padé({order}) model, where it differs"
    parts = [f"Padé({o}) for {', '.join(names)}" for o, names in sorted(orders.items())]
    return "values in parentheses: the Padé model, where it differs (" + "; ".join(parts) + ")"


def starts_table(starts: Sequence[StartOutcome], *, markdown: bool = True, indent: str = "") -> str:
    """One row per IPOPT run: start, Padé order, status, iterations, time, gains, J."""
    headers = ["start", "Padé", "status", "iter", "time [s]", "kp", "ki", "kd",
               "J model", "J exact", "exact check"]
    body = []
    for o in starts:
        body.append([
            o.name, str(o.pade_order), o.status, str(o.iterations),
            format_number(o.wall_time_s, decimals=2), format_number(o.pid.kp),
            format_number(o.pid.ki), format_number(o.pid.kd),
            format_number(o.objective_model), format_number(o.objective_exact),
            "pass" if o.feasible_exact else "fail: " + "; ".join(o.violations),
        ])
    align = "lrlrrrrrrrl"
    if markdown:
        return markdown_table(headers, body, align)
    return text_table(headers, body, align, indent=indent)


# ============================================================================ text pieces
def statement(result: TuneResult) -> str:
    """What the verification was: on the exact delay, or on the exact hybrid loop of the
    controller as deployed."""
    return DEPLOYED_STATEMENT if result.deployed is not None else VERIFICATION_STATEMENT


def verification_line(result: TuneResult) -> str:
    """VERIFIED / UNVERIFIED with the exact-delay figures that matter; for a robust run the
    verdict on the set (:func:`optune.io.robust.robust_verdict_line`)."""
    if result.robust is not None:
        return robust_verdict_line(result)
    return nominal_line(result)


#: The quantities the verdict line always shows (:func:`nominal_line`).
_SHOWN = ("overshoot", "t_s", "M_s", "max |u|")


def _constrained_figures(spec: TuneSpec, ver: Verification) -> str:
    """``, PM 45.29 deg, M_t 1.299``: the measured value of each other constraint given
    (:attr:`~optune.analysis.Verification.measured`), in table order."""
    parts = [f", {c.label} {format_number(ver.measured[c.key], sig=4)}"
             f"{c.unit_text(spec.time_unit)}"
             for c, _ in spec.constraints.given()
             if c.label not in _SHOWN and c.key in ver.measured]
    return "".join(parts)


def nominal_line(result: TuneResult) -> str:
    """VERIFIED / UNVERIFIED on the (nominal) plant with the exact-delay figures; a robust
    run's line says it is the nominal plant's."""
    ver = result.verification
    m, f = ver.metrics, ver.frequency
    figures = (f"stable: {'yes' if ver.stable else 'NO'}, "
               f"overshoot {format_number(m.overshoot_pct, decimals=3)} %, "
               f"t_s {format_number(m.settling_time, decimals=3)} {result.spec.time_unit}, "
               f"M_s {format_number(f.ms, decimals=3)}, "
               f"max |u| {format_number(_max_control(ver))}"
               + _constrained_figures(result.spec, ver))
    if result.robust is not None:
        met = ("every constraint met" if ver.feasible else
               "FAILS: " + "; ".join(ver.violations))
        return f"on the nominal plant: {met} ({figures})"
    if result.deployed is not None:
        return deployed_verdict_line(result, figures)
    if result.verified:
        return (f"VERIFIED on the exact delay: every constraint met ({figures})")
    why = "; ".join(ver.violations) if ver.violations else "not verified"
    return f"UNVERIFIED: the best controller found FAILS on the exact delay: {why} ({figures})"


def _tolerance_text() -> str:
    relative = [c.label for c in CONSTRAINTS if c.relative]
    listed = ", ".join(relative[:-1]) + " and " + relative[-1]
    return (f"constraints are met within the verification tolerances: overshoot "
            f"+{OVERSHOOT_TOL_PCT:g} percentage points, {listed} "
            f"{100 * RELATIVE_TOL:g} % relative; max |u| bounds u over the horizon and "
            f"the steady state it tends to (y_final/k - d)")


def _main_scenario(rows: Sequence[ComparisonRow]) -> str:
    if rows and all(r.verification.metrics is r.verification.metrics_disturbance
                    for r in rows):
        return "load-disturbance step (at the plant input; t_r and OV undefined)"
    return "setpoint step"


def _objective_line(result: TuneResult) -> str:
    spec = result.spec
    if result.robust is not None:
        rv = result.robust.verification
        where = "as deployed" if result.deployed is not None else "on the exact delay"
        return (f"objective {spec.criterion.upper()} ({spec.scenario}, robust: {spec.robust}): "
                f"{format_number(result.objective_exact, sig=6)} {where} (nominal "
                f"plant {format_number(rv.nominal_objective, sig=6)}, mean "
                f"{format_number(rv.mean_objective, sig=6)}, worst "
                f"{format_number(rv.worst_objective, sig=6)} over the plants checked)")
    if result.deployed is not None:
        return deployed_objective_line(result)
    return (f"objective {spec.criterion.upper()} ({spec.scenario}): "
            f"{format_number(result.objective_exact, sig=6)} on the exact delay, "
            f"{format_number(result.objective_model, sig=6)} on the Padé({result.pade_order}) "
            "model")


_POLISHED = "; polished on the exact delay "


def solver_line(result: TuneResult) -> str:
    """``solver: ...``: where the answer came from, in words.

    An IPOPT run (from which start, its status and iterations, polished or not), or a
    baseline rule (polished or not) that beat every IPOPT run, with IPOPT's best run;
    for a robust run the cutting-plane rounds.
    """
    if result.deployed is not None:
        return deployed_solver_line(result)
    tail = f"; Padé order {result.pade_order}; {result.wall_time_s:.1f} s"
    status, _, polish = str(result.status).partition(_POLISHED)
    polish_text = f", then polished on the exact delay {polish}" if polish else ""
    if result.robust is not None:
        return (f"solver: robust cutting-plane rounds from the nominal optimum (IPOPT status "
                f"of the last round {status}; {result.iterations} iterations in "
                f"{len(result.robust.rounds)} round(s)){polish_text}{tail}")
    name = str(result.warm_start)
    if name.startswith("baseline "):
        rule = name[len("baseline "):]
        won = (f"a polished baseline ({rule}) won{polish_text.replace(', then', ':')}"
               if polish else f"a baseline ({rule}) won unchanged")
        ipopt = [o for o in result.starts]
        if not ipopt:
            return f"solver: {won}; no IPOPT run{tail}"
        feasible = [o for o in ipopt if o.feasible_exact]
        best = min(feasible or ipopt, key=lambda o: o.objective_exact
                   if math.isfinite(o.objective_exact) else math.inf)
        crit = result.spec.criterion.upper()
        how = ("meets the constraints on the exact delay" if best.feasible_exact
               else "fails on the exact delay: " + "; ".join(best.violations))
        return (f"solver: {won}; IPOPT's best was the run from {best.name} ({best.status}, "
                f"{best.iterations} iterations, {crit} "
                f"{format_number(best.objective_exact, sig=6)} on the exact delay, {how})"
                f"{tail}")
    return (f"solver: IPOPT from the {name} start ({status}; {result.iterations} "
            f"iterations){polish_text}{tail}")


#: The end of SLSQP's message when its convergence test passed.
_SLSQP_CONVERGED = "terminated successfully"


def polish_note(result: TuneResult) -> str | None:
    """Why a result stands whose exact-delay polish stopped short of SLSQP's convergence
    test (its iteration limit, a failed line search, ...); None otherwise.

    What the tuner does (:func:`optune.tuning.selection.select`): the gains where SLSQP
    stopped (or the best verified point bisected from them towards the start, under a
    settling or rise time limit) are verified on the exact delay by
    :func:`optune.verify`, which knows nothing of the polish, and replace the best
    verified candidate only if they verify and lower its objective. A robust run keeps
    the polish only if it scores better on the design set, and its verdict is the check
    on the whole set.
    """
    _, _, polish = str(result.status).partition(_POLISHED)
    if not polish or _SLSQP_CONVERGED in polish:
        return None
    why = polish.strip().removeprefix("(").removesuffix(")").rpartition(": ")[2]
    crit = result.spec.criterion.upper()
    if result.robust is not None:
        kept = ("they were kept only because they score better on the design set, and the "
                "verdict is their check on the whole set")
    else:
        kept = (f"they replaced the best verified candidate only because they verify with a "
                f"lower {crit}")
    return (f"polish: SLSQP stopped before its convergence test ({why}). The result stands: "
            "the verdict is the exact-delay verification of the polished gains, which is "
            f"independent of the polish and of its status, and {kept}. A longer polish might "
            f"lower the {crit} a little further.")


def _files_line(files: Sequence[str | Path]) -> list[str]:
    if not files:
        return []
    return ["", "## Files", ""] + [f"- `{Path(f).name}`" for f in files]


# ============================================================================ markdown
def result_markdown(result: TuneResult, *, title: str | None = None,
                    files: Sequence[str | Path] = (),
                    units: DisplayUnits | None = None) -> str:
    """``report.md`` of a tuning run (``units``: how the faceplate shows the controller)."""
    spec, plant = result.spec, result.plant
    rows = comparison_rows(result)
    L: list[str] = [f"# optune: {title or 'tuning report'}", ""]
    L.append(describe_spec(plant, spec))
    L.append("")
    L.append(f"**{verification_line(result)}**")
    if result.robust is not None:
        L.append("")
        L.append(nominal_line(result) + ".")
    if not result.verified:
        L.append("")
        what = ("on every plant of the set" if result.robust is not None
                else "on the real (exact-delay) plant")
        L.append("> **UNVERIFIED** - do not use these gains: they do not meet the "
                 f"specification {what}.")
    if warnings := warning_notes(result):
        L.append("")
        L += [f"> **Warning:** {w[len('warning: '):]}" + ("  " if k + 1 < len(warnings) else "")
              for k, w in enumerate(warnings)]
    L.append("")
    L.append(statement(result))
    if result.verified and not result.success:
        L.append("")
        L.append("The solver did not report success: the gains are verified but may not be "
                 "optimal.")
    L += ["", "## Optimum", ""]
    L.append(f"- {_objective_line(result)}")
    L += ["", "## Controller faceplate", "", "```"]
    L += forms_lines(result.pid, units, spec.time_unit)
    L += controller_lines(result) if result.deployed is not None else []
    L += ["```", "",
          "Ideal (ISA): Kc (1 + 1/(Ti s) + Td s/(Td/N s + 1)); series (interacting): "
          "Kc' (1 + 1/(Ti' s)) (1 + Td' s), where Ti >= 4 Td; PB = 100/(Kc output_span/"
          "input_span) %; reset = 60/Ti[s] repeats/min. Times in "
          f"{spec.time_unit} (units.time)."]
    deployed = result.deployed is not None
    L += ["", "## Comparison " + ("as deployed" if deployed else "on the exact delay"), ""]
    L.append(comparison_table(rows, spec).rstrip("\n"))
    L.append("")
    where = (f"Every row {_DEPLOYED_ROWS.replace('(', '', 1).rstrip(')')}"
             if deployed else f"Exact delay; {_pade_footnote(rows)}")
    L.append(f"{where}. Step metrics of the "
             f"{_main_scenario(rows)}: t_s 2 % band, t_r 10-90 %, OV and peak of y; "
             f"{spec.criterion.upper()} as optimised; GM as a factor; M_s, GM, PM from "
             + ("the sampled loop's frequency response on the unit circle (the exact ZOH "
                "equivalent of the delayed plant)" if deployed
                else "the exact frequency response only")
             + f". The {_tolerance_text()}.")
    L += _half_rule_lines(result.plant, spec, rows)
    if result.robust is not None:
        L.append("")
        L.append("The table is on the nominal plant; the Robustness section below is on "
                 "the set.")
        L += [""] + robust_markdown(result)
    L += ["", "## Solver", ""]
    L.append(f"- {solver_line(result)}")
    if (note := polish_note(result)) is not None:
        L.append(f"- {note}")
    L.append(f"- status: {result.status}")
    L.append(f"- iterations: {result.iterations}")
    L.append(f"- Padé order: {result.pade_order}")
    L.append(f"- warm start: {result.warm_start}")
    L.append(f"- polished on the exact delay: {'yes' if result.polished else 'no'}")
    L.append(f"- wall time: {result.wall_time_s:.2f} s")
    L += ["", "## Starts", ""]
    L.append(starts_table(result.starts).rstrip("\n") if result.starts else "(none)")
    if (line := skipped_line(result)) is not None:
        L += ["", f"Starts {line}."]
    L += ["", "## Notes", ""]
    L += [f"- {n}" for n in result.notes] if result.notes else ["- none"]
    L += _files_line(files)
    return "\n".join(L) + "\n"


def compare_markdown(plant: Plant, spec: TuneSpec, baselines: Sequence[BaselineRow], *,
                     title: str | None = None, files: Sequence[str | Path] = (),
                     plant_set: PlantSet | None = None,
                     robust_rows: Sequence[RobustBaseline] = (), deployed: bool = False,
                     notes: Sequence[str] = ()) -> str:
    """``report.md`` of ``optune compare`` (baselines only); with ``plant_set`` a
    Robustness section: the rules on the set (``robust_rows``); ``deployed``: the rows
    are the rules as deployed (see :func:`compare_dict`)."""
    rows = comparison_rows(None, baselines, spec=spec)
    L: list[str] = [f"# optune: {title or 'baseline comparison'}", ""]
    L.append(describe_spec(plant, spec))
    L.append("")
    L.append("No optimisation was run (optune compare): baseline tuning rules only.")
    L.append("")
    L.append(DEPLOYED_STATEMENT if deployed else VERIFICATION_STATEMENT)
    L += ["", "## Comparison " + ("as deployed" if deployed else "on the exact delay"), ""]
    if rows:
        L.append(comparison_table(rows, spec).rstrip("\n"))
        L.append("")
        where = (f"Every row {_DEPLOYED_ROWS.replace('(', '', 1).rstrip(')')}"
                 if deployed else f"Exact delay; {_pade_footnote(rows)}")
        L.append(f"{where}. Step metrics of the "
                 f"{_main_scenario(rows)}: t_s 2 % band, t_r 10-90 %, OV and peak of y; "
                 "GM as a factor; M_s, GM, PM from "
                 + ("the sampled loop's frequency response on the unit circle (the exact "
                    "ZOH equivalent of the delayed plant)" if deployed
                    else "the exact frequency response only")
                 + f". The {_tolerance_text()}.")
        L += _half_rule_lines(plant, spec, rows)
    else:
        L.append("No baseline rule applies to this plant and structure.")
    if plant_set is not None and robust_rows:
        L += [""] + robust_compare_lines(plant_set, spec, robust_rows, markdown=True,
                                         deployed=deployed)
    if notes:
        L += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    L += _files_line(files)
    return "\n".join(L) + "\n"


# ============================================================================ stdout
def summary_text(result: TuneResult, *, title: str | None = None, verbose: bool = False,
                 units: DisplayUnits | None = None, wide: bool = False) -> str:
    """The short stdout summary of ``optune tune``.

    ``units``: how the faceplate shows the controller; ``wide``: the comparison table
    with every column (by default it fits :data:`TEXT_WIDTH` columns). Every prose line
    is wrapped at :data:`TEXT_WIDTH` columns, continuation lines indented
    (:func:`optune.io.format.wrap_line`).
    """
    spec, plant = result.spec, result.plant
    L = [f"optune tune: {title}" if title else "optune tune", describe_spec(plant, spec), ""]
    L += forms_lines(result.pid, units, spec.time_unit)
    L += controller_lines(result) if result.deployed is not None else []
    L.append(_objective_line(result))
    L.append(verification_line(result))
    L += warning_notes(result)
    if result.robust is not None:
        L.append(nominal_line(result))
        L += robust_summary_lines(result)
    L.append(statement(result))
    if result.verified and not result.success:
        L.append("warning: the solver did not report success; the gains are verified but "
                 "may not be optimal")
    L.append(solver_line(result))
    if (note := polish_note(result)) is not None:
        L.append(note)
    L = wrap_lines(L)
    L.append("")
    rows = comparison_rows(result)
    L += _text_comparison(rows, spec, wide, result.plant,
                          deployed=result.deployed is not None)
    if result.robust is not None:
        where = "exact hybrid loop" if result.deployed is not None else "exact delay"
        L += ["", *wrap_lines([f"on the set ({where}; checked: set = grid, searches, base "
                               "and design plants; base = the base plants only, where it "
                               "already fails):"]),
              robust_rows_table(result, markdown=False, narrow=not wide).rstrip("\n")]
    if verbose:
        L += ["", "starts:", starts_table(result.starts, markdown=False).rstrip("\n")]
        if (line := skipped_line(result)) is not None:
            L += wrap_lines([f"  {line}"])
        if result.notes:
            L += ["", "notes:"] + wrap_lines(f"  - {n}" for n in result.notes)
    return "\n".join(L) + "\n"


def _half_rule_lines(plant: Plant, spec: TuneSpec, rows: Sequence[ComparisonRow]
                     ) -> list[str]:
    """report.md's half-rule notes (:func:`half_rule_notes`), a paragraph after the
    comparison's footnote."""
    notes = half_rule_notes(plant, spec, [r.name for r in rows])
    return ["", *notes] if notes else []


def half_rule_notes(plant: Plant, spec: TuneSpec, names: Sequence[str]) -> list[str]:
    """How the plant was reduced for the rows named ``<rule> (half rule)`` among ``names``:
    one line per half-rule order used (:attr:`~optune.rules.BaselineRule.half_rule_order`),
    ``imc, amigo on the plant's order-1 half rule: tau1 = 10 + 2/2 = 11 min; ...``, in the
    spec's unit (:func:`~optune.model.reduction.half_rule_reduction`)."""
    by_order: dict[int, list[str]] = {}
    for name in names:
        if name.endswith(HALF_RULE):
            rule = name.removesuffix(HALF_RULE)
            by_order.setdefault(BASELINE_RULES[rule].half_rule_order, []).append(rule)
    return [f"{', '.join(rules)} on the plant's order-{order} "
            + half_rule_reduction(plant, order, time_unit=spec.time_unit).description
            for order, rules in sorted(by_order.items())]


#: The comparison's caption for a deployed result (every row run as deployed).
_DEPLOYED_ROWS = ("as deployed (exact hybrid loop; each rule's gains in the deployed "
                  "controller, anti-windup Tt by rule)")


def _text_comparison(rows: Sequence[ComparisonRow], spec: TuneSpec, wide: bool,
                     plant: Plant, *, deployed: bool = False) -> list[str]:
    """The stdout comparison: a caption, the table (narrowed unless ``wide``), what the
    narrowing left out, how the plant was reduced for the half-rule rows."""
    width = None if wide else TEXT_WIDTH
    note = "" if wide else narrow_note(rows, spec)
    if deployed:
        caption = f"comparison {_DEPLOYED_ROWS}, {_main_scenario(rows)}:"
    else:
        caption = (f"comparison on the exact delay, {_main_scenario(rows)}"
                   + ("" if "Padé values" in note else f" ({_pade_footnote(rows)})") + ":")
    out = [*wrap_lines([caption]),
           comparison_table(rows, spec, markdown=False, width=width).rstrip("\n")]
    return out + wrap_lines(([note] if note else [])
                            + half_rule_notes(plant, spec, [r.name for r in rows]))


def compare_text(plant: Plant, spec: TuneSpec, baselines: Sequence[BaselineRow], *,
                 title: str | None = None, plant_set: PlantSet | None = None,
                 robust_rows: Sequence[RobustBaseline] = (), wide: bool = False,
                 deployed: bool = False, notes: Sequence[str] = ()) -> str:
    """The stdout table of ``optune compare``; with ``plant_set`` the rules on the set
    (``robust_rows``); ``wide``: every column (by default :data:`TEXT_WIDTH`);
    ``deployed``: the rows are the rules as deployed (see :func:`compare_dict`)."""
    rows = comparison_rows(None, baselines, spec=spec)
    L = [*wrap_lines([f"optune compare: {title}" if title else "optune compare",
                      describe_spec(plant, spec),
                      "no optimisation: baseline tuning rules only",
                      DEPLOYED_STATEMENT if deployed else VERIFICATION_STATEMENT]),
         ""]
    if rows:
        L += _text_comparison(rows, spec, wide, plant, deployed=deployed)
    else:
        L.append("no baseline rule applies to this plant and structure")
    if plant_set is not None and robust_rows:
        L += [""] + robust_compare_lines(plant_set, spec, robust_rows, markdown=False,
                                         narrow=not wide, deployed=deployed)
    if notes:
        L += ["", "notes:"] + wrap_lines(f"  - {n}" for n in notes)
    return "\n".join(L) + "\n"


# ============================================================================ CSV
def responses_csv(curves: Sequence[tuple[str, Response]], *, n: int = CSV_POINTS,
                  horizon: float | None = None) -> str:
    """Long-format CSV ``controller,scenario,t,r,d,y,u`` on a common uniform grid.

    Parameters
    ----------
    curves : sequence of (label, Response)
    n : int
        Grid points over [0, horizon].
    horizon : float, optional
        Default: the shortest horizon of the responses.
    """
    if not curves:
        return "controller,scenario,t,r,d,y,u\n"
    H = min(float(resp.t[-1]) for _, resp in curves) if horizon is None else float(horizon)
    t = np.linspace(0.0, H, int(n))
    buf = io.StringIO()
    buf.write("controller,scenario,t,r,d,y,u\n")
    for label, resp in curves:
        y = resp.y_at(t)
        u = np.interp(t, resp.t, resp.u)
        lab = str(label).replace(",", ";")
        for ti, yi, ui in zip(t, y, u, strict=True):
            buf.write(f"{lab},{resp.scenario},{ti:.10g},{resp.r:.10g},{resp.d:.10g},"
                      f"{yi:.10g},{ui:.10g}\n")
    return buf.getvalue()


# TuneResult.summary() and its Jupyter reprs render with these (optune.tuning.result sits
# below io, so io registers them; importing optune imports this module)
from ..tuning import register_renderers  # noqa: E402
from .html import markdown_html  # noqa: E402

register_renderers(text=summary_text, markdown=result_markdown, html=markdown_html)
