"""``study.md``: the markdown summary of a design study (:func:`study_markdown`).

Numbers and tables are rendered by :mod:`optune.io.report` (the same formatting as
``report.md``); objectives and metrics are the exact-delay values of the rows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io import TuneConfig
from ..io.format import format_number, markdown_table
from ..io.robust import UNSTABLE
from ..model.plants import FOPTD
from .result import StudyResult
from .rows import float_or_nan
from .schema import DELAY_RATIO, StudySpec, short_name

__all__ = ["study_markdown"]


def _fmt(x: Any, sig: int = 4) -> str:
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, str):
        return x
    return format_number(x, sig=sig)


def _describe_config(cfg: TuneConfig, study: StudySpec) -> list[str]:
    p = cfg.plant
    ctl = cfg.controller
    o = cfg.objective
    t = cfg.units.time
    swept = set(study.fields)
    if isinstance(p, FOPTD):   # its three parameters, each marked if swept
        plant = ("G(s) = k e^(-θs)/(τs + 1), "
                 f"k = {p.k:g}" + ("" if "plant.gain" not in swept else " (swept)")
                 + f", τ = {p.tau:g} {t}" + (" (swept)" if "plant.time_constant" in swept else "")
                 + (", θ swept" if swept & {"plant.delay", DELAY_RATIO}
                    else f", θ = {p.theta:g} {t}"))
    else:
        moved = [f for f in study.fields if f.startswith("plant.")
                 and not f.startswith("plant.uncertainty.")]
        plant = (f"G(s) = {p.describe()} (base)"
                 + (f", swept: {', '.join(moved)}" if moved else ""))
    cons = [f"{k} = {v:g}" for k, v in cfg.constraints.to_dict().items() if v is not None]
    scen = o.scenario + (f" (weights {o.weight_setpoint:g}/{o.weight_disturbance:g})"
                         if o.scenario == "both" else "")
    return [
        f"- Plant: {plant}",
        f"- Controller: {ctl.structure.value.upper()}"
        + (f", derivative filter {f'tf = {ctl.tf:g} {t}' if ctl.tf else f'N = {ctl.filter_n:g}'}"
           if ctl.structure.has_d else ""),
        f"- Objective: {o.criterion.upper()}, scenario {scen}, horizon "
        f"{'automatic' if o.horizon is None else f'{o.horizon:g} {t}'}"
        + ("" if t == "s" else f" (every time in {t}: units.time)"),
        f"- Constraints (base): {', '.join(cons) if cons else 'none'}",
        f"- Padé order: {cfg.pade_order}; exact-delay polish: "
        f"{'on' if study.polish else 'off'}",
        "- Sweep (" + study.mode + "): " + "; ".join(a.describe() for a in study.axes)
        + f" → {study.size} points",
    ]


def _unless_unstable(ms: Any, text: str) -> str:
    """``text``, or :data:`~optune.io.robust.UNSTABLE` where the row's M_s (its worst over
    the set, for a robust point) is infinite: the exact-delay loop is unstable by Nyquist
    (:class:`~optune.analysis.frequency.FrequencyMetrics`), so its overshoot is only how
    far the response grew within the horizon. Read from the row's own M_s, so study.csv's
    columns (and resuming an older study) are unchanged."""
    return UNSTABLE if float_or_nan(ms) == math.inf else text


def _count(x: Any) -> str:
    v = float_or_nan(x)
    return str(int(v)) if math.isfinite(v) else "-"


def _robust_lines(rows: Sequence[Mapping[str, Any]], study: StudySpec) -> list[str]:
    """The Robustness section (rows with the robust columns only)."""
    if not any("price_of_robustness" in r for r in rows):
        return []
    lines = ["## Robustness", "",
             "Price of robustness = nominal objective of the robust optimum / objective of "
             "the nominal optimum (both on the exact delay; 1 without a box). Worst values "
             "over every plant checked (grid, local searches, base and design plants).", ""]
    head = [short_name(f) for f in study.fields] + \
        ["uncertain", "box ±%", "verified (robust)", "price", "worst OV %", "worst M_s",
         "rounds", "design", "plants checked", "nominal optimum robust", "rules robust"]
    body = []
    for r in rows:
        size = float_or_nan(r.get("box_size"))
        body.append([_fmt(r.get(f)) for f in study.fields] +
                    [str(r.get("uncertain") or "-"),
                     _fmt(100.0 * size) if math.isfinite(size) else "-",
                     "yes" if r.get("verified_robust") else "NO",
                     _fmt(r.get("price_of_robustness")),
                     _unless_unstable(r.get("worst_ms"),
                                      format_number(r.get("worst_overshoot_pct"), decimals=3)),
                     _unless_unstable(r.get("worst_ms"),
                                      format_number(r.get("worst_ms"), decimals=3)),
                     _count(r.get("robust_rounds")),
                     _count(r.get("design_size")), _count(r.get("plants_checked")),
                     "yes" if r.get("nominal_optimum_robust") else "no",
                     str(r.get("rules_robust") or "none")])
    lines.append(markdown_table(head, body))
    return lines


def _checked_text(cfg: TuneConfig, study: StudySpec) -> str:
    """How every point was verified: on the exact delay, or as deployed (a sample time in
    the base config or on a swept axis)."""
    swept = any(ax.field == "controller.sample_time" for ax in study.axes)
    if cfg.spec().deployed or swept:
        return ("Every optimum was re-checked as deployed where the point has a sample time "
                "(the exact hybrid loop: the plant with its exact delay between samples, the "
                "controller's difference equations, the output between samples too), else on "
                "the exact delay (independent simulator and exact frequency response "
                "e^(-jωθ)); objectives and metrics below are those values.")
    return ("Every optimum was re-checked on the exact delay (independent simulator and exact "
            "frequency response e^(-jωθ)); objectives and metrics below are exact-delay values "
            "unless marked Padé.")


def study_markdown(result: StudyResult, cfg: TuneConfig, study: StudySpec,
                   baselines: Sequence[str], figures: Sequence[Path] = ()) -> str:
    """The study.md summary: the study, the counts, the baselines against the optimum,
    every point and the points not verified.

    Parameters
    ----------
    result : StudyResult
    cfg : TuneConfig
        The study's base config.
    study : StudySpec
    baselines : sequence of str
        The baselines with columns (:func:`optune.study.plan.baseline_names`).
    figures : sequence of Path
        The figures written beside it (linked).
    """
    name = cfg.name or result.out_dir.name
    c = result.counts()
    rows = result.rows
    lines = [f"# Design study: {name}", ""]
    lines += _describe_config(cfg, study)
    warm = sum(1 for r in rows if r.get("warm_started"))
    lines += [
        "",
        f"**Points:** {result.done}/{result.total} done — {c['verified']} verified, "
        f"{c['unverified']} unverified, {c['infeasible']} infeasible, {c['error']} errors. "
        f"This run computed {result.computed} ({result.tune_calls} tune calls), resumed "
        f"{result.resumed}; {warm} of all points were warm-started from their neighbour.",
        "",
        _checked_text(cfg, study),
        "",
    ]
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{p.stem}]({p.name})" for p in figures]
        lines.append("")
    solved = [r for r in rows if r.get("status") == "verified"]
    if baselines and solved:
        lines += ["## Baselines against the optimum", "",
                  "Ratio = J(baseline) / J(optimum) on the exact delay. A baseline that "
                  "violates the constraints can score below 1.", ""]
        body = []
        for b in baselines:
            rs = [r for r in solved if math.isfinite(float_or_nan(r.get(f"{b}.ratio")))]
            if not rs:
                continue
            ratios = np.array([float_or_nan(r[f"{b}.ratio"]) for r in rs])
            worst = rs[int(np.argmax(ratios))]
            where = ", ".join(f"{short_name(f)}={_fmt(worst.get(f))}" for f in study.fields)
            feas = sum(bool(r.get(f"{b}.feasible")) for r in rs)
            body.append([b, _fmt(float(ratios.min())), _fmt(float(np.median(ratios))),
                         _fmt(float(ratios.max())), where, f"{feas}/{len(rs)}"])
        if body:
            lines.append(markdown_table(["baseline", "min ratio", "median", "max ratio",
                                 "worst at", "meets constraints"], body))
    lines += _robust_lines(rows, study)
    lines += ["## Points", ""]
    head = [short_name(f) for f in study.fields] + \
        ["kp", "ki", "kd", "J exact", "J Padé", "M_s", "overshoot %", "status", "warm"]
    body = []
    for r in rows:
        status = str(r.get("status"))
        body.append([_fmt(r.get(f)) for f in study.fields] +
                    [_fmt(r.get(k)) for k in ("kp", "ki", "kd", "objective_exact",
                                              "objective_model")] +
                    [_unless_unstable(r.get("ms"), _fmt(r.get(k)))
                     for k in ("ms", "overshoot_pct")] +
                    [status if len(status) < 60 else status[:57] + "...",
                     "yes" if r.get("warm_started") else "no"])
    lines.append(markdown_table(head, body))
    bad = [r for r in rows if r.get("status") != "verified"]
    if bad:
        lines += ["## Points not verified", ""]
        lines += [f"- {', '.join(f'{f}={_fmt(r.get(f))}' for f in study.fields)}: "
                  f"{r.get('status')} — {r.get('message') or ''}".rstrip(" —") for r in bad]
        lines.append("")
    lines += ["## Files", "", "- `study.csv`: one row per point (resumable; see the columns "
              "for gains, objectives, exact metrics, M_s, baselines and status)",
              "- `study.md`: this summary"]
    lines += [f"- `{p.name}`" for p in figures]
    return "\n".join(lines) + "\n"
