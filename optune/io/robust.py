"""Reports of robust tuning: the ``robust`` section of result.json, the verdict on the
set, the Robustness section of report.md, the stdout lines, the rules' robust rows.

Pure functions of a :class:`~optune.tuning.TuneResult` whose ``robust`` is set (or, for
``optune compare``, of the rules screened on the set): they return dicts, lines and
tables; nothing is printed or written. :mod:`optune.io.report` calls them for a robust
run only, so a nominal run's outputs do not change.

What was checked is always said: a rule that fails a base plant (the nominal plant, an
extra plant, a vertex or the centre of the box) is not checked further (its row says
``base``); every other controller is checked on the grid, by the local worst-case
searches and on the design plants (``set``). The plant counts of the verdict overlap:
the base plants are on the grid and in the design set; ``plants`` is the number of
distinct plants checked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..analysis.robust import PlantCheck, PlantSet, RobustVerification
from ..analysis.verification import LoopFigures, measure
from ..model.controller import PID
from ..model.plants import Plant
from ..spec import CONSTRAINTS, TuneSpec, check_plant
from ..tuning.result import RobustBaseline, RobustResult, TuneResult
from .describe import set_text
from .format import (
    format_number,
    markdown_table,
    pid_dict,
    plant_dict,
    text_table,
    wrap_line,
)

__all__ = [
    "BASE_ROLES",
    "QUANTITY_LABELS",
    "checked_counts",
    "checked_text",
    "quantity_value",
    "robust_baseline_dict",
    "robust_compare_dict",
    "robust_compare_lines",
    "robust_dict",
    "robust_markdown",
    "robust_rows_table",
    "robust_summary_lines",
    "robust_verdict_line",
    "set_text",
    "set_worst",
    "unstable_checks",
    "UNSTABLE",
    "worst_case_dict",
    "worst_plant",
]

#: How a plant of the set's base was chosen (:meth:`optune.analysis.PlantSet.base_plants`).
BASE_ROLES: tuple[str, ...] = ("nominal", "extra", "vertex", "centre")
#: The constraint quantities (and the objective) as the reports name them.
QUANTITY_LABELS: dict[str, str] = {
    "stable": "stability", **{c.key: c.label for c in CONSTRAINTS}, "objective": "objective",
}
#: What the tables print for a worst overshoot or M_s over a set with an unstable loop.
UNSTABLE = "unstable"


def _robust(result: TuneResult) -> RobustResult:
    """``result.robust``; a ValueError for a result of a single plant."""
    if result.robust is None:
        raise ValueError("not a robust result: the spec has no uncertainty or extra plants")
    return result.robust


# ============================================================================ the set
def _plant_text(p: Plant) -> str:
    """A plant of the set by its fields (``k = 1, tau = 1, theta = 0.3``)."""
    return p.label()


def _field_headers(p: Plant, t: str) -> list[str]:
    """The table's columns of ``p``'s fields (``k``, ``tau [s]``, ``theta [s]``)."""
    return [p.field_symbol(f) + (f" [{t}]" if p.is_time(f) else "") for f in p.fields()]


# ============================================================================ checks
def checked_counts(rv: RobustVerification, design: int | None = None) -> dict[str, int]:
    """How the plants of a :class:`~optune.analysis.RobustVerification` were found.

    ``plants``: distinct plants checked; ``grid``: the grid's plants (all checked);
    ``search``: plants kept from the local searches (the best of each and every failing
    one met); ``base``: nominal, extra, vertices, centre; ``design``: the design set
    (``design`` given) or the design plants beyond the base ones; ``searches`` and
    ``search_evaluations``: the local searches run and the plants they evaluated.
    """
    hows = [c.how for c in rv.checks]
    return {
        "plants": len(rv.checks),
        "grid": int(rv.grid_size),
        "search": hows.count("search"),
        "base": sum(h in BASE_ROLES for h in hows),
        "design": hows.count("design") if design is None else int(design),
        "searches": int(rv.searches),
        "search_evaluations": int(rv.search_evaluations),
    }


def checked_text(counts: dict[str, int]) -> str:
    """``N plants of the set (grid G, searches S, base B, design D)``."""
    return (f"{counts['plants']} plants of the set (grid {counts['grid']}, searches "
            f"{counts['search']}, base {counts['base']}, design {counts['design']})")


def quantity_value(check: PlantCheck, quantity: str, pid: PID, spec: TuneSpec) -> float | None:
    """The quantity's own value on one checked plant: its measure
    (:func:`~optune.analysis.verification.measure`: overshoot in %, M_s, max |u|, t_s,
    t_r in units.time, ...), the objective; for ``stable`` the Nyquist encirclements (0:
    stable). None where the spec does not simulate it (an overshoot without a setpoint
    step)."""
    ver = check.verification
    if quantity == "stable":
        return float(ver.frequency.encirclements)
    if quantity == "objective":
        return float(ver.objective)
    if quantity in ver.measured:
        return float(ver.measured[quantity])
    return measure(quantity, LoopFigures.of(check.plant, pid, spec, ver))


def worst_plant(rv: RobustVerification) -> tuple[PlantCheck, str]:
    """The plant to show as the worst of a set's checks, and why: the largest violation;
    without one the constraint nearest its limit (stability only if nothing else is
    constrained); without constraints the largest objective."""
    cons = [(v, q, c) for q, (v, c) in rv.worst.items() if q != "objective"]
    violated = [x for x in cons if x[0] > 0.0]
    others = [x for x in cons if x[1] != "stable"]
    pick = violated or others
    if pick:
        _, q, c = max(pick, key=lambda x: x[0])
        return c, q
    return rv.worst["objective"][1], "objective"


def worst_case_dict(rv: RobustVerification, pid: PID, spec: TuneSpec) -> dict[str, Any]:
    """Per quantity of ``rv.worst``: the normalised excess (> 0: violated), the
    quantity's value and limit, and the plant where it occurs with how it was found."""
    limits = spec.constraints.to_dict()
    out: dict[str, Any] = {}
    for q, (excess, check) in rv.worst.items():
        out[q] = {
            "excess": None if q == "objective" else excess,
            "value": quantity_value(check, q, pid, spec),
            "limit": limits.get(q),
            "meets": None if q == "objective" else bool(excess <= 0.0),
            "plant": plant_dict(check.plant),
            "how": check.how,
        }
    return out


def _finite_max(values: Sequence[float | None]) -> float:
    vals = [v for v in values if v is not None and not math.isnan(v)]
    return max(vals) if vals else math.nan


def set_worst(rv: RobustVerification, pid: PID, spec: TuneSpec) -> dict[str, Any]:
    """The largest overshoot (%), M_s and t_s over every plant checked, each with its
    plant (overshoot None without a setpoint step) and whether that plant's loop is
    stable (an unstable loop's overshoot is only how far it grew within the horizon)."""
    out: dict[str, Any] = {}
    for key, q in (("overshoot_pct", "max_overshoot_pct"), ("ms", "max_sensitivity"),
                   ("settling_time", "max_settling_time")):
        values = [(quantity_value(c, q, pid, spec), c) for c in rv.checks]
        rows = [(v, c) for v, c in values if v is not None and not math.isnan(v)]
        if not rows:
            out[key] = {"value": None, "plant": None, "how": None, "stable": None}
            continue
        v, c = max(rows, key=lambda vc: vc[0])
        out[key] = {"value": v, "plant": plant_dict(c.plant), "how": c.how,
                    "stable": bool(c.verification.stable)}
    return out


def unstable_checks(rv: RobustVerification) -> list[PlantCheck]:
    """The plants of ``rv`` on which the controller's loop is unstable (exact delay), the
    most unstable (most Nyquist encirclements) first."""
    bad = [c for c in rv.checks if not c.verification.stable]
    return sorted(bad, key=lambda c: -c.verification.frequency.encirclements)


def _stability_dict(rv: RobustVerification) -> dict[str, Any]:
    """``stable_on_set`` (every plant checked gives a stable loop) and the number of
    ``unstable_plants``: beside the worst values, which are then not bounds."""
    n = len(unstable_checks(rv))
    return {"stable_on_set": n == 0, "unstable_plants": n}


def _objectives(rv: RobustVerification) -> dict[str, float]:
    return {"robust": rv.objective, "nominal": rv.nominal_objective,
            "mean": rv.mean_objective, "worst": rv.worst_objective}


def _checked_scope(full: bool) -> str:
    return "set" if full else "base"


# ============================================================================ dicts
def robust_baseline_dict(row: RobustBaseline, spec: TuneSpec) -> dict[str, Any]:
    """One controller checked on the set (a rule's :class:`~optune.tuning.RobustBaseline`,
    or any object with name, pid, verification and full)."""
    rv = row.verification
    worst = set_worst(rv, row.pid, spec)
    return {
        "name": row.name,
        "gains": pid_dict(row.pid, ideal=False),
        "checked": _checked_scope(row.full),
        "full": bool(row.full),
        "robustly_feasible": bool(row.full and rv.verified),
        "worst_overshoot_pct": worst["overshoot_pct"]["value"],
        "worst_ms": worst["ms"]["value"],
        "worst_settling_time": worst["settling_time"]["value"],
        **_stability_dict(rv),
        "objective": rv.objective,
        "objectives": _objectives(rv),
        "counts": checked_counts(rv),
        "worst_case": worst_case_dict(rv, row.pid, spec),
        "violations": list(rv.violations),
    }


def robust_dict(result: TuneResult) -> dict[str, Any]:
    """The ``robust`` section of result.json (``_robust(result)`` set)."""
    rr, spec = _robust(result), result.spec
    rv = rr.verification
    counts = checked_counts(rv, design=len(rr.design))
    binding = rv.binding()
    nominal = rr.nominal
    nom_rv = rr.nominal_on_set
    nom_full = _full(rr.plants, nom_rv)
    nom_worst = set_worst(nom_rv, nominal.pid, spec)
    return {
        "mode": spec.robust,
        "description": set_text(spec),
        "set": rr.plants.as_dict(),
        "extra_plants": [plant_dict(p) for p in rr.plants.extras],
        "horizon": rr.horizon,
        "verified": bool(rv.verified),
        "design": [{"plant": plant_dict(p), "role": role} for p, role in rr.design],
        "rounds": [{
            "index": r.index, "design_size": r.design_size,
            "gains": pid_dict(r.pid, ideal=False), "objective": r.objective,
            "worst_excess": r.worst_excess, "verified": bool(r.verified),
            "added": [{"plant": plant_dict(p), "quantity": q} for p, q in r.added],
            "status": r.status, "iterations": r.iterations, "wall_time_s": r.wall_time_s,
        } for r in rr.rounds],
        "worst_case": worst_case_dict(rv, result.pid, spec),
        "worst_on_set": set_worst(rv, result.pid, spec),
        **_stability_dict(rv),
        "binding_plant": None if binding is None else {
            "plant": plant_dict(binding.plant), "how": binding.how,
            "violations": list(binding.verification.violations)},
        "grid_size": rv.grid_size,
        "grid_points": rr.plants.grid,
        "plants_checked": counts["plants"],
        "counts": counts,
        "checks": [{"plant": plant_dict(c.plant), "how": c.how, "feasible": bool(c.feasible),
                    "objective": c.verification.objective} for c in rv.checks],
        "searches": rv.searches,
        "search_evaluations": rv.search_evaluations,
        "objectives": _objectives(rv),
        "violations": list(rv.violations),
        "price_of_robustness": rr.price,
        "price": {
            "value": rr.price,
            "definition": "nominal objective of the robust optimum / nominal objective of "
                          f"the nominal optimum, both {_where(result)}",
            "robust_nominal_objective": rv.nominal_objective,
            "nominal_optimum_objective": nominal.objective_exact,
        },
        "nominal_optimum": {
            "gains": pid_dict(nominal.pid),
            "objective": nominal.objective_exact,
            "verified": bool(nominal.verified),
            "checked": _checked_scope(nom_full),
            "full": nom_full,
            "robustly_feasible": bool(nom_full and nom_rv.verified),
            "worst_overshoot_pct": nom_worst["overshoot_pct"]["value"],
            "worst_ms": nom_worst["ms"]["value"],
            "worst_on_set": nom_worst,
            **_stability_dict(nom_rv),
            "objectives": _objectives(nom_rv),
            "counts": checked_counts(nom_rv),
            "worst_case": worst_case_dict(nom_rv, nominal.pid, spec),
            "violations": list(nom_rv.violations),
        },
        "baselines": [robust_baseline_dict(b, spec) for b in rr.baselines],
    }


def _full(pset: PlantSet, rv: RobustVerification) -> bool:
    """True if ``rv`` covers the whole set (its grid was checked, or there is no box)."""
    return pset.box is None or rv.grid_size > 0


def robust_compare_dict(pset: PlantSet, spec: TuneSpec,
                        rows: Sequence[RobustBaseline]) -> dict[str, Any]:
    """The ``robust`` section of ``optune compare``'s result.json: the set and the rules
    checked on it."""
    return {
        "mode": spec.robust,
        "description": set_text(spec),
        "set": pset.as_dict(),
        "extra_plants": [plant_dict(p) for p in pset.extras],
        "horizon": pset.horizon(spec),
        "grid_size": len(pset.grid_plants()),
        "grid_points": pset.grid,
        "baselines": [robust_baseline_dict(b, spec) for b in rows],
    }


# ============================================================================ lines
def robust_verdict_line(result: TuneResult) -> str:
    """VERIFIED (robust) on N plants, or UNVERIFIED (robust) with the worst plant."""
    rr = _robust(result)
    rv = rr.verification
    counts = checked_counts(rv, design=len(rr.design))
    if rv.verified:
        return (f"VERIFIED (robust) {_where(result)}: every constraint met on "
                f"{checked_text(counts)}")
    binding = rv.binding()
    if binding is None:
        why = "; ".join(rv.violations[:3]) or "not verified"
        return f"UNVERIFIED (robust): {why} ({checked_text(counts)} checked)"
    viol = "; ".join(binding.verification.violations) or "not verified on the whole set"
    return (f"UNVERIFIED (robust): the best controller found FAILS on the set "
            f"({checked_text(counts)} checked): worst plant {_plant_text(binding.plant)} "
            f"({binding.how}): {viol}")


def _unstable_text(rv: RobustVerification) -> str | None:
    """``unstable on N of M plants checked (the most: k = ..., tau = ..., theta = ...,
    how)``, or None if every loop checked is stable."""
    bad = unstable_checks(rv)
    if not bad:
        return None
    c = bad[0]
    return (f"unstable on {len(bad)} of {len(rv.checks)} plants checked (the most: "
            f"{_plant_text(c.plant)}, {c.how})")


#: The worst values :func:`_worst_text` always shows, by the key of their constraint.
_WORST_SHOWN = {"max_overshoot_pct": "overshoot_pct", "max_sensitivity": "ms",
                "max_settling_time": "settling_time"}


def _worst_text(worst: dict[str, Any], rv: RobustVerification, spec: TuneSpec) -> str:
    """The worst overshoot, M_s and t_s with their plants, then the worst value of each
    other constraint given (the plant of its largest excess, ``rv.worst``), in table
    order; "unstable on N of M plants" instead where a loop checked is unstable (its
    overshoot and t_s are then only how far it grew within the horizon, and M_s is not
    defined)."""
    if (text := _unstable_text(rv)) is not None:
        return text
    time_unit = spec.time_unit
    parts = []
    for key, label, fmt, unit in (("overshoot_pct", "overshoot", {"decimals": 3}, " %"),
                                  ("ms", "M_s", {"decimals": 3}, ""),
                                  ("settling_time", "t_s", {"decimals": 3},
                                   f" {time_unit}")):
        w = worst[key]
        if w["value"] is None:
            continue
        plant = check_plant(w["plant"])   # the plant of its YAML mapping, by its fields
        parts.append(f"{label} {format_number(w['value'], **fmt)}{unit} ("
                     f"{_plant_text(plant)}, {w['how']})")
    for c, _ in spec.constraints.given():
        if c.key in _WORST_SHOWN or c.key not in rv.worst:
            continue
        check = rv.worst[c.key][1]
        if c.key not in check.verification.measured:
            continue
        parts.append(f"{c.label} {format_number(check.verification.measured[c.key], sig=4)}"
                     f"{c.unit_text(time_unit)} ({_plant_text(check.plant)}, {check.how})")
    return ", ".join(parts)


def _where(result: TuneResult) -> str:
    """How the set was checked: on the exact delay, or as deployed (the exact hybrid loop
    of the sampled controller, :mod:`optune.tuning.deployed`)."""
    return ("as deployed (exact hybrid loop)" if result.deployed is not None
            else "on the exact delay")


def _price_text(result: TuneResult) -> str:
    rr, spec = _robust(result), result.spec
    crit = spec.criterion.upper()
    return (f"price of robustness {format_number(rr.price, sig=4)}: nominal {crit} "
            f"{format_number(rr.verification.nominal_objective, sig=6)} of the robust "
            f"optimum / {format_number(rr.nominal.objective_exact, sig=6)} of the nominal "
            f"optimum (both {_where(result)})")


def _feasible_names(rows: Sequence[RobustBaseline]) -> tuple[list[str], list[str]]:
    ok = [b.name for b in rows if b.full and b.verification.verified]
    return ok, [b.name for b in rows if b.name not in ok]


def _objectives_text(rv: RobustVerification, spec: TuneSpec,
                     where: str = "on the exact delay") -> str:
    crit = spec.criterion.upper()
    return (f"objective {crit} over the set ({spec.robust}): "
            f"{format_number(rv.objective, sig=6)} {where} (nominal plant "
            f"{format_number(rv.nominal_objective, sig=6)}, mean "
            f"{format_number(rv.mean_objective, sig=6)}, worst "
            f"{format_number(rv.worst_objective, sig=6)})")


def robust_summary_lines(result: TuneResult) -> list[str]:
    """The robust lines of stdout (after the verdict line)."""
    rr, spec = _robust(result), result.spec
    rv = rr.verification
    nom_rv = rr.nominal_on_set
    nom_full = _full(rr.plants, nom_rv)
    nominal_ok = nom_full and nom_rv.verified
    ok, _ = _feasible_names(rr.baselines)
    t = spec.time_unit
    return [f"set: {set_text(spec)}; horizon {rr.horizon:g} {t}",
         _objectives_text(rv, spec, _where(result)),
         f"worst case on the set: {_worst_text(set_worst(rv, result.pid, spec), rv, spec)}",
         _price_text(result),
         "nominal optimum on the set: "
         f"{_worst_text(set_worst(nom_rv, rr.nominal.pid, spec), nom_rv, spec)}"
         f"; robustly feasible: {'yes' if nominal_ok else 'NO'}"
         + ("" if nom_full else " (fails on a base plant)"),
         f"robust rounds: {len(rr.rounds)}; design set {len(rr.design)} plants; "
         f"{rv.searches} local searches, {rv.search_evaluations} evaluations",
         "rules robustly feasible: " + (", ".join(ok) if ok else "none")]


def robust_rows_table(result: TuneResult | None = None,
                      rows: Sequence[RobustBaseline] | None = None, *,
                      spec: TuneSpec | None = None, markdown: bool = True, indent: str = "",
                      narrow: bool = False) -> str:
    """The controllers on the set: the robust and the nominal optimum (given ``result``),
    then each rule; worst overshoot, M_s, the objectives and whether robustly feasible,
    with what was checked (``set``: grid, searches, base and design plants; ``base``:
    only the base plants, where it already fails). ``narrow`` (plain text): without the
    gains (the comparison table above has them) and "robust" for "robustly feasible", to
    fit 100 columns."""
    if spec is None:
        if result is None:
            raise ValueError("robust_rows_table: give a result or a spec")
        spec = result.spec
    crit = spec.criterion.upper()
    headers = ["controller", "kp", "ki", "kd", "checked", "worst OV [%]", "worst M_s",
               f"{crit} nominal", f"{crit} mean", f"{crit} worst", "robustly feasible"]
    entries: list[tuple[str, PID, RobustVerification, bool]] = []
    if result is not None:
        rr = _robust(result)
        entries.append(("robust optimum", result.pid, rr.verification, True))
        entries.append(("nominal optimum", rr.nominal.pid, rr.nominal_on_set,
                        _full(rr.plants, rr.nominal_on_set)))
        rows = rr.baselines if rows is None else rows
    for b in rows or ():
        entries.append((b.name, b.pid, b.verification, b.full))
    body = []
    for name, pid, rv, full in entries:
        worst = set_worst(rv, pid, spec)
        # on a set with an unstable loop the worst OV and M_s are not bounds: "unstable"
        unstable = bool(unstable_checks(rv))
        body.append([
            name, format_number(pid.kp), format_number(pid.ki), format_number(pid.kd),
            f"{_checked_scope(full)} ({len(rv.checks)})",
            UNSTABLE if unstable and worst["overshoot_pct"]["value"] is not None
            else format_number(worst["overshoot_pct"]["value"], decimals=3),
            UNSTABLE if unstable else format_number(worst["ms"]["value"], decimals=3),
            format_number(rv.nominal_objective, sig=4),
            format_number(rv.mean_objective, sig=4),
            format_number(rv.worst_objective, sig=4),
            "yes" if full and rv.verified else "NO",
        ])
    align = "lrrrlrrrrrr"
    if markdown:
        return markdown_table(headers, body, align)
    if narrow:
        headers = [headers[0], *headers[4:-1], "robust"]
        body = [[r[0], *r[4:]] for r in body]
        align = align[0] + align[4:]
    return text_table(headers, body, align, indent=indent)


def _checked_note(where: str = "on the exact delay") -> str:
    return ("checked: `set` - the grid, the local worst-case searches and the base (and "
            f"design) plants, all {where}; `base` - only the nominal plant, the extra plants "
            "and the box's vertices and centre, where the controller already fails (not "
            "robustly feasible without the grid). Worst values over the plants checked.")


def _check_row(check: PlantCheck, label: str, pid: PID, spec: TuneSpec) -> list[str]:
    ver = check.verification
    ov = quantity_value(check, "max_overshoot_pct", pid, spec)
    ov_text, ms_text = format_number(ov, decimals=3), format_number(ver.frequency.ms,
                                                                     decimals=3)
    if not ver.stable:   # the loop diverges: no overshoot or M_s to speak of
        ov_text, ms_text = (UNSTABLE if ov is not None else ov_text), UNSTABLE
    return [label, *(format_number(v, sig=4) for v in check.plant.fields().values()),
            ov_text, ms_text,
            format_number(ver.metrics.settling_time, decimals=3),
            format_number(ver.objective, sig=4), "yes" if check.feasible else "NO"]


def robust_markdown(result: TuneResult) -> list[str]:
    """The Robustness section of report.md (its lines, heading included)."""
    rr, spec = _robust(result), result.spec
    rv = rr.verification
    crit, t = spec.criterion.upper(), spec.time_unit
    L = ["## Robustness", ""]
    L.append(f"**{robust_verdict_line(result)}**")
    L.append("")
    L.append(f"- set: {set_text(spec)}; every plant simulated over {rr.horizon:g} {t}")
    box = rr.plants.box
    if box is not None:
        spans = ", ".join(
            f"{box.nominal.field_symbol(f)} in [{lo:.4g}, {hi:.4g}]"
            + (f" {t}" if box.nominal.is_time(f) else "") for f, lo, hi in box.intervals)
        L.append(f"- box: {spans} "
                 f"around the nominal plant; a grid of {rv.grid_size} plants "
                 f"({rr.plants.grid} per uncertain parameter)")
    for i, p in enumerate(rr.plants.extras):
        L.append(f"- extra plant {i}: {_plant_text(p)}")
    counts = checked_counts(rv, design=len(rr.design))
    L.append(f"- checked: {counts['plants']} distinct plants {_where(result)}: the grid "
             f"({counts['grid']}), {counts['searches']} local worst-case searches "
             f"({counts['search_evaluations']} evaluations, {counts['search']} plants kept: "
             f"the best of each and every failing one), the base plants ({counts['base']}) "
             f"and the design set ({counts['design']}); the counts overlap")
    L.append(f"- {_objectives_text(rv, spec, _where(result))}")
    L.append(f"- {_price_text(result)}")
    nom_rv = rr.nominal_on_set
    nom_full = _full(rr.plants, nom_rv)
    L.append(f"- nominal optimum (kp = {format_number(rr.nominal.pid.kp, sig=6)}, ki = "
             f"{format_number(rr.nominal.pid.ki, sig=6)}, kd = "
             f"{format_number(rr.nominal.pid.kd, sig=6)}) on the set: "
             f"{_worst_text(set_worst(nom_rv, rr.nominal.pid, spec), nom_rv, spec)}; robustly "
             "feasible: "
             f"{'yes' if nom_full and nom_rv.verified else 'NO'}"
             + ("" if nom_full else " (it fails on a base plant; the grid was not checked)"))
    L += ["", f"### Base plants and worst plants (robust optimum, {_where(result)})", ""]
    headers = ["plant", *_field_headers(result.plant, t), "OV [%]", "M_s", f"t_s [{t}]",
               crit, "meets"]
    body = [_check_row(c, c.how, result.pid, spec) for c in rv.checks if c.how in BASE_ROLES]
    for q, (v, c) in rv.worst.items():
        if q == "stable" and v <= 0.0:      # every plant checked is stable: no worst one
            continue
        body.append(_check_row(c, f"worst {QUANTITY_LABELS.get(q, q)} ({c.how})",
                               result.pid, spec))
    L.append(markdown_table(headers, body, "l" + "r" * (len(headers) - 2) + "l").rstrip("\n"))
    L += ["", "### Rounds", ""]
    headers = ["round", "design", crit, "worst excess", "verified", "added", "IPOPT status",
               "iter", "time [s]"]
    body = []
    for r in rr.rounds:
        added = "; ".join(f"{_plant_text(p)} ({q})" for p, q in r.added) or "-"
        body.append([str(r.index), str(r.design_size), format_number(r.objective, sig=6),
                     format_number(r.worst_excess, sig=3), "yes" if r.verified else "no",
                     added, r.status, str(r.iterations),
                     format_number(r.wall_time_s, decimals=2)])
    L.append(markdown_table(headers, body, "rrrrlllrr").rstrip("\n") if body else "(none)")
    L.append("")
    L.append("Final design set: " + "; ".join(f"{_plant_text(p)} ({role})"
                                               for p, role in rr.design) + ".")
    L += ["", "### Controllers on the set", ""]
    L.append(robust_rows_table(result).rstrip("\n"))
    ok, _ = _feasible_names(rr.baselines)
    L.append("")
    L.append("Rules robustly feasible: " + (", ".join(ok) if ok else "none") + ". "
             + _checked_note(_where(result)))
    return L


def robust_compare_lines(pset: PlantSet, spec: TuneSpec, rows: Sequence[RobustBaseline], *,
                         markdown: bool, narrow: bool = False,
                         deployed: bool = False) -> list[str]:
    """The rules on the set, for ``optune compare`` (stdout or report.md; ``narrow``: the
    stdout table without the gains, :func:`robust_rows_table`; ``deployed``: checked as
    deployed)."""
    ok, _ = _feasible_names(rows)
    grid = len(pset.grid_plants())
    where = "as deployed (exact hybrid loop)" if deployed else "exact delay"
    head = (f"the rules on the set ({set_text(spec)}; grid of {grid} plants, horizon "
            f"{pset.horizon(spec):g} {spec.time_unit}), {where}:")
    table = robust_rows_table(None, rows, spec=spec, markdown=markdown,
                              narrow=narrow).rstrip("\n")
    tail = "rules robustly feasible: " + (", ".join(ok) if ok else "none")
    if markdown:
        return ["## Robustness", "", head[0].upper() + head[1:], "", table, "",
                tail[0].upper() + tail[1:] + ". " + _checked_note(
                    "as deployed (exact hybrid loop)" if deployed else "on the exact delay")]
    return [*wrap_line(head), table, *wrap_line(tail)]
