"""Figures of a design study: gains against the swept value, Pareto fronts, baselines.

The figures :func:`optune.study.run.run_study` writes into its ``out_dir`` (see
:func:`write_figures`), drawn from the study's rows (:mod:`optune.study.rows`; nothing
is simulated here):

``gains_vs_<field>.png``
    kp, ki, kd of the optimum (and of the baselines, thin, in their own styles) against
    each swept axis (:func:`gains_figure`).
``pareto_ms.png``
    Exact objective against the achieved M_s, baselines marked; drawn when M_s is swept
    or the plant is fixed (:func:`pareto_ms_figure`).
``pareto_overshoot.png``
    Exact objective against the allowed overshoot; drawn when ``max_overshoot_pct`` is
    swept (:func:`pareto_overshoot_figure`).
``baseline_ratio.png``
    Each baseline's exact objective normalised by the optimum's, against θ/τ; drawn when
    the plant's delay, time constant or ``delay_ratio`` is swept and baselines are
    evaluated (:func:`baseline_ratio_figure`).
``robustness.png``
    The price of robustness and the worst M_s over the box against the box's size, one
    line per set of uncertain parameters; drawn when the rows have the robust columns
    and the box is swept (:func:`robustness_figure`).

Groups: one line per combination of the other swept fields (a product study). In a zip
study (``mode: zip``) the other fields move with the swept one, and each combination is
one point: its lines are instead its sub-sweeps (:func:`zip_runs`, the runs of
consecutive points along which every field keeps moving the same way), and a one-point
run is not drawn as a line of its own (the figure says how many points it leaves out).

A baseline rule has its colour and line style of every optune figure
(:data:`optune.io.plot.RULE_STYLES`; the baseline-ratio figure with several groups gives
each group a line style instead); the optimum's lines take the palette's colours that no
baseline of the figure has.

The figure functions return :class:`matplotlib.figure.Figure` objects built without
``pyplot`` (nothing is shown); matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.plot import (
    LINESTYLES,
    PALETTE,
    REFERENCE_COLOR,
    new_figure,
    place_labels,
    rule_style,
)
from ..spec import CONSTRAINTS
from ..validation import show_value  # the same rendering of given values as config errors
from .result import StudyResult
from .rows import float_or_nan
from .schema import PLANT_FIELDS, UNCERTAINTY_FIELDS, StudySpec, short_name

if TYPE_CHECKING:  # matplotlib is imported only when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "gains_figure",
    "pareto_ms_figure",
    "pareto_overshoot_figure",
    "baseline_ratio_figure",
    "robustness_figure",
    "write_figures",
    "zip_runs",
]


def _rule_color(name: str) -> str:
    """A baseline rule's colour, the same as in every optune figure."""
    style = rule_style(name)
    return style[0] if style is not None else REFERENCE_COLOR


def _rule_ls(name: str) -> str:
    """A baseline rule's line style, the same as in every optune figure."""
    style = rule_style(name)
    return style[1] if style is not None else "--"


def _group_colors(baselines: Sequence[str] = ()) -> list[str]:
    """Colours of the optimum's lines (group k: the k-th, cycling): the palette's, the
    optimum's blue first, without those of the ``baselines`` drawn beside them."""
    taken = {_rule_color(b) for b in baselines}
    free = [c for c in PALETTE if c not in taken]
    return free or list(PALETTE)


def _color(k: int, baselines: Sequence[str] = ()) -> str:
    colors = _group_colors(baselines)
    return colors[k % len(colors)]


def _solved(rows: Iterable[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return [r for r in rows if r.get("status") in ("verified", "unverified")
            and math.isfinite(float_or_nan(r.get("objective_exact")))]


def _groups(rows: Sequence[Mapping[str, Any]], fields: Sequence[str], exclude: Sequence[str]
            ) -> list[tuple[str, list[Mapping[str, Any]]]]:
    keys = [f for f in fields if f not in exclude]
    out: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in rows:
        out.setdefault(tuple(r.get(k) for k in keys), []).append(r)
    return [(", ".join(f"{short_name(k)}={show_value(v)}" for k, v in zip(keys, g, strict=True)),
             rs) for g, rs in out.items()]


def zip_runs(rows: Sequence[Mapping[str, Any]], fields: Sequence[str]
             ) -> list[tuple[str, list[Mapping[str, Any]]]]:
    """The sub-sweeps of a zip study: its points in order (``index``) cut into runs along
    which every swept field keeps moving the same way (up, down or not at all) from one
    point to the next; a point where any field turns starts a new run.

    ``[0, .05, .1]`` of the delay's box with the gain's held at 0, then ``[.05, .1]`` of
    both: two runs, ``gain=0`` and ``gain=0.05..0.1``. Returns (label, rows) per run: the
    fields held in it as ``name=value``, those that move as ``name=first..last``.
    """
    ordered = sorted(rows, key=lambda r: float_or_nan(r.get("index")))

    def way(a: Mapping[str, Any], b: Mapping[str, Any]) -> tuple[int, ...]:
        out = []
        for f in fields:
            x, y = float_or_nan(a.get(f)), float_or_nan(b.get(f))
            if math.isfinite(x) and math.isfinite(y):
                out.append((y > x) - (y < x))
            else:   # a category: moves or not
                out.append(int(show_value(a.get(f)) != show_value(b.get(f))))
        return tuple(out)

    runs: list[list[Mapping[str, Any]]] = []
    signature: tuple[int, ...] | None = None
    for r in ordered:
        if runs and (signature is None or way(runs[-1][-1], r) == signature):
            if signature is None:
                signature = way(runs[-1][-1], r)
            runs[-1].append(r)
        else:
            runs.append([r])
            signature = None
    return [(_run_label(rs, fields), rs) for rs in runs]


def _run_label(rs: Sequence[Mapping[str, Any]], fields: Sequence[str]) -> str:
    parts = []
    for f in fields:
        first, last = show_value(rs[0].get(f)), show_value(rs[-1].get(f))
        parts.append(f"{short_name(f)}={first}" if first == last
                     else f"{short_name(f)}={first}..{last}")
    return ", ".join(parts)


def _lines(rows: Sequence[Mapping[str, Any]], fields: Sequence[str], exclude: Sequence[str],
           zipped: bool, along: str | None = None
           ) -> tuple[list[tuple[str, list[Mapping[str, Any]]]], int]:
    """The groups a figure draws as lines, and how many points it leaves out: a product's
    groups (:func:`_groups`), or a zip's runs (:func:`zip_runs`) of two points or more
    (and along which ``along``, the x axis' field, moves), labelled by the fields not
    in ``exclude``."""
    if not zipped:
        return _groups(rows, fields, exclude), 0
    keep = [f for f in fields if f not in exclude]
    out, left = [], 0
    for _, rs in zip_runs(rows, fields):
        moves = along is None or len({show_value(r.get(along)) for r in rs}) > 1
        if len(rs) < 2 or not moves:
            left += len(rs)
            continue
        out.append((_run_label(rs, keep), rs))
    return out, left


def _note_left(ax: Axes, left: int, along: str | None = None) -> None:
    """Say at the foot of the figure how many points of a zip study are on no line."""
    if left:
        s = "s" if left != 1 else ""
        why = f"{along} is constant on their run, or it is one point" if along \
            else "their run is one point"
        ax.figure.supxlabel(f"{left} point{s} not drawn ({why}); all are in study.csv",
                            fontsize=7, color="0.35")


#: Groups (combinations of the other swept fields) drawn per figure, and for the
#: baseline-ratio figure (its baselines multiply the lines).
MAX_GROUPS = 8
MAX_RATIO_GROUPS = 4


def _note_cut(ax: Axes, shown: int, total: int) -> None:
    """Say on the figure that only the first ``shown`` of ``total`` groups are drawn."""
    if total > shown:
        ax.text(0.01, 0.01, f"first {shown} of {total} groups drawn (all are in study.csv)",
                transform=ax.transAxes, fontsize=7, color="0.35", va="bottom")


def _x_of(rows: Sequence[Mapping[str, Any]], fld: str) -> tuple[np.ndarray, list[str] | None]:
    vals = [r.get(fld) for r in rows]
    if all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in vals):
        return np.array(vals, dtype=float), None
    cats = list(dict.fromkeys(show_value(v) for v in vals))
    return np.array([cats.index(show_value(v)) for v in vals], dtype=float), cats


def _label(fld: str) -> str:
    """The axis label of a swept field: a constraint's by the table (``allowed M_s``,
    ``allowed overshoot (%)``)."""
    if fld == "plant.delay_ratio":
        return "θ/τ (plant.delay_ratio)"
    for c in CONSTRAINTS:
        if c.path == fld:
            unit = {"%": "%", "deg": "deg", "time": "units.time"}.get(c.unit)
            return f"allowed {c.label}" + (f" ({unit})" if unit else "")
    return fld


def gains_figure(rows: Sequence[Mapping[str, Any]], fld: str, *, fields: Sequence[str] = (),
                 baselines: Sequence[str] = (), log: bool = False,
                 zipped: bool = False) -> Figure:
    """kp, ki, kd of the optimum (and of the baselines, thin) against swept ``fld``.

    One line per combination of the other swept ``fields`` (``zipped``: per run of the
    zip along which ``fld`` moves, :func:`zip_runs`); baselines are drawn only when
    there is a single such line.
    """
    rows = _solved(rows)
    gains = [g for g in ("kp", "ki", "kd")
             if any(float_or_nan(r.get(g)) != 0.0 for r in rows)] or ["kp"]
    fig, axes = new_figure(len(gains), 1, size=(9.0, 2.4 * len(gains) + 0.8))
    groups, left = _lines(rows, fields, [fld], zipped, along=fld)
    shown = baselines if len(groups) == 1 else ()
    if len(groups) == 1:  # baselines are drawn against the single group's x
        xb, _ = _x_of(groups[0][1], fld)
        ob = np.argsort(xb)
    cats = None
    for gi, g in enumerate(gains):
        ax = axes[gi][0]
        for k, (name, rs) in enumerate(groups[:MAX_GROUPS]):
            x, cats = _x_of(rs, fld)
            order = np.argsort(x, kind="stable")
            x = x[order]
            y = np.array([float_or_nan(rs[i].get(g)) for i in order])
            ok = np.array([rs[i].get("status") == "verified" for i in order])
            ax.plot(x, y, "-", color=_color(k, shown), lw=1.8,
                    label=f"optimum{' (' + name + ')' if name else ''}")
            ax.plot(x[ok], y[ok], "o", color=_color(k, shown), ms=3.5)
            if (~ok).any():
                ax.plot(x[~ok], y[~ok], "x", color="k", ms=6,
                        label="unverified" if gi == 0 and k == 0 else None)
        if len(groups) == 1:
            rs = groups[0][1]
            for b in baselines:
                yb = np.array([float_or_nan(r.get(f"{b}.{g}")) for r in rs])
                if not np.isfinite(yb).any():
                    continue
                ax.plot(xb[ob], yb[ob], _rule_ls(b), lw=1.0, color=_rule_color(b), label=b)
        ax.set_ylabel(g)
        if log:
            ax.set_xscale("log")
        ys = np.array([float_or_nan(r.get(g)) for r in rows])
        ys = ys[np.isfinite(ys)]
        if ys.size and ys.min() > 0 and ys.max() / ys.min() > 20:
            ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        if cats is not None:
            ax.set_xticks(range(len(cats)), cats)
    if axes[0][0].get_legend_handles_labels()[0]:
        axes[0][0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                          borderaxespad=0.0)   # outside: the baselines span the data
    _note_cut(axes[-1][0], MAX_GROUPS, len(groups))
    axes[-1][0].set_xlabel(_label(fld))
    _note_left(axes[-1][0], left, short_name(fld))
    axes[0][0].set_title(f"Optimal gains vs {fld}")
    return fig


def _plant_fixed(rows: Sequence[Mapping[str, Any]]) -> bool:
    """One plant for every row: the plant cells and any swept plant key (a plant other
    than an FOPTD may change where those cells do not: ``plant.num.0``)."""
    def key(r: Mapping[str, Any]) -> tuple[Any, ...]:
        swept = tuple(sorted((k, str(v)) for k, v in r.items() if k.startswith("plant.")
                             and not k.startswith("plant.uncertainty.")))
        return (r.get("gain"), r.get("time_constant"), r.get("delay"), *swept)
    return len({key(r) for r in rows}) <= 1


def _baseline_points(rows: Sequence[Mapping[str, Any]], b: str, xkey: str
                     ) -> list[tuple[float, float]]:
    pts = {(float_or_nan(r.get(f"{b}.{xkey}")), float_or_nan(r.get(f"{b}.objective")))
           for r in rows}
    return sorted(p for p in pts if math.isfinite(p[0]) and math.isfinite(p[1]))


def _baseline_markers(ax: Axes, rows: Sequence[Mapping[str, Any]], baselines: Sequence[str],
                      xkey: str) -> None:
    """Each baseline at its own (xkey, objective); the plant is fixed, so one point each
    (whether it meets a constraint depends on the point's limit, so no hollow markers)."""
    markers = "sD^v<>ph*"
    for bi, b in enumerate(baselines):
        for k, (x, y) in enumerate(_baseline_points(rows, b, xkey)):
            ax.plot([x], [y], markers[bi % len(markers)], ms=7, color=_rule_color(b),
                    label=b if k == 0 else None, zorder=6)


def _auto_log_y(ax: Axes) -> None:
    ys = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
                        or [np.array([])])
    ys = ys[np.isfinite(ys)]
    if ys.size and ys.min() > 0 and ys.max() / ys.min() > 10:
        ax.set_yscale("log")


def _finish_pareto(ax: Axes, rows: Sequence[Mapping[str, Any]], baselines: Sequence[str],
                   metric: str, xlabel: str, what: str) -> None:
    """Baseline markers (one plant only), axes, title and legend of a Pareto figure."""
    if _plant_fixed(rows):
        _baseline_markers(ax, rows, baselines, metric)
    _auto_log_y(ax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("objective (exact delay)")
    ax.set_title(f"Pareto front: {what}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def pareto_ms_figure(rows: Sequence[Mapping[str, Any]], *, fields: Sequence[str] = (),
                     baselines: Sequence[str] = (), zipped: bool = False) -> Figure:
    """Objective (exact) against the achieved M_s of each optimum, baselines marked.

    Points are grouped by the swept fields other than the constraints (``zipped``: by the
    runs of the zip, :func:`zip_runs`); baselines are marked when the plant is the same
    for every point (hollow: violates constraints).
    """
    rows = _solved(rows)
    fig, axes = new_figure()
    ax = axes[0][0]
    cons = [f for f in fields if f.startswith("constraints.")]
    groups, left = _lines(rows, fields, cons, zipped)
    shown = baselines if _plant_fixed(rows) else ()
    _note_cut(ax, MAX_GROUPS, len(groups))
    labels: list[tuple[tuple[float, float], str]] = []
    for k, (name, rs) in enumerate(groups[:MAX_GROUPS]):
        rs = sorted(rs, key=lambda r: float_or_nan(r.get("ms")))
        x = np.array([float_or_nan(r.get("ms")) for r in rs])
        y = np.array([float_or_nan(r.get("objective_exact")) for r in rs])
        ax.plot(x, y, "o-", color=_color(k, shown), lw=2, ms=5,
                label=f"optimum{' (' + name + ')' if name else ''}")
        if "constraints.max_sensitivity" in fields:
            for r, xi, yi in zip(rs, x, y, strict=True):
                ms_max = r.get("constraints.max_sensitivity")
                if ms_max is not None:
                    labels.append(((float(xi), float(yi)), f"{float_or_nan(ms_max):g}"))
    _finish_pareto(ax, rows, baselines, "ms", "M_s (exact)", "performance vs robustness")
    _note_left(ax, left)
    if labels:   # after the limits are final; a label that would collide is left out
        place_labels(ax, [p for p, _ in labels], [t for _, t in labels])
        ax.text(0.99, 0.99, "labels: the M_s limit of the point", transform=ax.transAxes,
                ha="right", va="top", fontsize=7, color=REFERENCE_COLOR)
    return fig


def pareto_overshoot_figure(rows: Sequence[Mapping[str, Any]], *, fields: Sequence[str] = (),
                            baselines: Sequence[str] = (), zipped: bool = False) -> Figure:
    """Objective (exact) against the allowed overshoot; achieved overshoot and baselines
    (at their own overshoot) marked (``zipped``: a line per run of the zip along which the
    allowed overshoot moves, :func:`zip_runs`)."""
    rows = _solved(rows)
    fig, axes = new_figure()
    ax = axes[0][0]
    fld = "constraints.max_overshoot_pct"
    groups, left = _lines(rows, fields, [fld], zipped, along=fld)
    shown = baselines if _plant_fixed(rows) else ()
    _note_cut(ax, MAX_GROUPS, len(groups))
    for k, (name, rs) in enumerate(groups[:MAX_GROUPS]):
        rs = sorted(rs, key=lambda r: float_or_nan(r.get(fld)))
        x = np.array([float_or_nan(r.get(fld)) for r in rs])
        xa = np.array([float_or_nan(r.get("overshoot_pct")) for r in rs])
        y = np.array([float_or_nan(r.get("objective_exact")) for r in rs])
        ax.plot(x, y, "o-", color=_color(k, shown), lw=2, ms=5,
                label=f"optimum vs allowed overshoot{' (' + name + ')' if name else ''}")
        ax.plot(xa, y, "x", color=_color(k, shown), ms=6,
                label="optimum at its achieved overshoot" if k == 0 else None)
    _finish_pareto(ax, rows, baselines, "overshoot_pct", "overshoot (%)",
                   "performance vs overshoot")
    _note_left(ax, left, short_name(fld))
    return fig


def baseline_ratio_figure(rows: Sequence[Mapping[str, Any]], *, fields: Sequence[str] = (),
                          baselines: Sequence[str] = (), zipped: bool = False) -> Figure:
    """Each baseline's exact objective divided by the optimum's, against θ/τ.

    Filled markers: the baseline meets the config's constraints; hollow: it does not
    (a ratio below 1 is then possible). ``zipped``: a line style per run of the zip along
    which θ/τ moves (:func:`zip_runs`).
    """
    rows = [r for r in _solved(rows) if r.get("status") == "verified"]
    fig, axes = new_figure()
    ax = axes[0][0]
    groups, left = _lines(rows, fields, list(PLANT_FIELDS), zipped, along="delay_ratio")
    styles = LINESTYLES
    _note_cut(ax, MAX_RATIO_GROUPS, len(groups))
    for gi, (name, rs) in enumerate(groups[:MAX_RATIO_GROUPS]):
        rs = sorted(rs, key=lambda r: float_or_nan(r.get("delay_ratio")))
        x = np.array([float_or_nan(r.get("delay_ratio")) for r in rs])
        for b in baselines:
            y = np.array([float_or_nan(r.get(f"{b}.ratio")) for r in rs])
            if not np.isfinite(y).any():
                continue
            feas = np.array([bool(r.get(f"{b}.feasible")) for r in rs])
            c = _rule_color(b)
            # one group: the rule's own line style; more: a style per group
            ls = _rule_ls(b) if len(groups) == 1 else styles[gi % len(styles)]
            ax.plot(x, y, ls, color=c, lw=1.5,
                    label=f"{b}{' (' + name + ')' if name else ''}")
            ax.plot(x[feas], y[feas], "o", color=c, ms=4)
            ax.plot(x[~feas], y[~feas], "o", color=c, mfc="none", ms=4)
    ax.axhline(1.0, color=PALETTE[0], lw=2, label="optimum")
    if len(rows) and np.nanmin([float_or_nan(r.get("delay_ratio")) for r in rows]) > 0:
        ax.set_xscale("log")
    ax.set_xlabel("θ/τ")
    _note_left(ax, left, "θ/τ")
    ax.set_ylabel("J(baseline) / J(optimum), exact delay")
    ax.set_title("Baselines normalised by the optimum (hollow: violates constraints)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncols=2)
    return fig


_PARAM_LABELS = {"gain": "k", "time_constant": "τ", "delay": "θ"}


def robustness_figure(rows: Sequence[Mapping[str, Any]], *, fields: Sequence[str] = (),
                      zipped: bool = False) -> Figure:
    """The price of robustness (top) and the worst M_s over the box (bottom) against the
    box's largest relative half-width, in %.

    One line per set of uncertain parameters (the ``uncertain`` column) and combination
    of the other swept fields; a point without a box (size 0, price 1) starts every line
    of its combination (``zipped``: the other fields move with the box, so there is one
    combination). Crosses: not verified on the set.
    """
    rows = [r for r in _solved(rows) if math.isfinite(float_or_nan(r.get("box_size")))]
    fig, axes = new_figure(2, 1, size=(7.5, 6.4))
    others = [] if zipped else [f for f in fields if f not in UNCERTAINTY_FIELDS]
    groups = _groups(rows, others, ())
    lines: list[tuple[str, list[Mapping[str, Any]]]] = []
    for name, rs in groups:
        zero = [r for r in rs if not r.get("uncertain")]
        kinds = list(dict.fromkeys(str(r.get("uncertain")) for r in rs if r.get("uncertain")))
        for kind in kinds or [""]:
            label = "uncertain: " + ", ".join(_PARAM_LABELS.get(p, p) for p in kind.split()) \
                if kind else "no box"
            if name:
                label += f" ({name})"
            lines.append((label, zero + [r for r in rs if kind and r.get("uncertain") == kind]))
    _note_cut(axes[-1][0], MAX_GROUPS, len(lines))
    for k, (label, rs) in enumerate(lines[:MAX_GROUPS]):
        rs = sorted(rs, key=lambda r: float_or_nan(r.get("box_size")))
        x = 100.0 * np.array([float_or_nan(r.get("box_size")) for r in rs])
        ok = np.array([bool(r.get("verified_robust")) for r in rs])
        for ax, key in ((axes[0][0], "price_of_robustness"), (axes[1][0], "worst_ms")):
            y = np.array([float_or_nan(r.get(key)) for r in rs])
            ax.plot(x, y, "o-", color=_color(k), lw=1.8, ms=4, label=label)
            if (~ok).any():
                ax.plot(x[~ok], y[~ok], "x", color="k", ms=7,
                        label="not verified on the set" if k == 0 else None)
    axes[0][0].axhline(1.0, color="0.5", lw=0.8, ls=":")
    axes[0][0].set_ylabel("price of robustness\nJ(robust) / J(nominal optimum)")
    axes[1][0].set_ylabel("worst M_s over the box")
    axes[1][0].set_xlabel("box size: largest relative half-width (± %)")
    axes[0][0].set_title("Price of robustness (nominal objective, exact delay)")
    for ax in (axes[0][0], axes[1][0]):
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=8)
    return fig


def _fig_name(fld: str, fields: Sequence[str]) -> str:
    leaf = short_name(fld).replace(".", "_")
    if sum(short_name(f) == short_name(fld) for f in fields) > 1:
        leaf = fld.replace(".", "_")
    return f"gains_vs_{leaf}.png"


def write_figures(result: StudyResult, study: StudySpec, baselines: Sequence[str]
                  ) -> list[Path]:
    """Draw and save the study's figures into ``result.out_dir``; returns the paths."""
    rows = result.rows
    solved = _solved(rows)
    if not solved:
        return []
    fields = study.fields
    kw: dict[str, Any] = {"fields": fields, "zipped": study.mode == "zip"}
    out: list[tuple[str, Figure]] = []
    for ax in study.axes:
        out.append((_fig_name(ax.field, fields),
                    gains_figure(rows, ax.field, baselines=baselines, log=ax.log, **kw)))
    if "constraints.max_sensitivity" in fields or (_plant_fixed(solved) and len(solved) > 1):
        out.append(("pareto_ms.png", pareto_ms_figure(rows, baselines=baselines, **kw)))
    if "constraints.max_overshoot_pct" in fields:
        out.append(("pareto_overshoot.png", pareto_overshoot_figure(rows, baselines=baselines,
                                                                    **kw)))
    if baselines and any(f in fields for f in PLANT_FIELDS):
        out.append(("baseline_ratio.png", baseline_ratio_figure(rows, baselines=baselines,
                                                                **kw)))
    if any(f in fields for f in UNCERTAINTY_FIELDS) and any("box_size" in r for r in solved):
        out.append(("robustness.png", robustness_figure(rows, **kw)))
    paths = []
    for name, fig in out:
        p = result.out_dir / name
        fig.savefig(p, dpi=110)
        paths.append(p)
    return paths
