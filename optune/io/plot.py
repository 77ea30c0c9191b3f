"""Figures of a tuning run: step responses, Nyquist plot with the M_s circle, the Bode
diagram of the loop L(jω) with its margins, |S| and |T|, and the envelope of the step
responses over a set of plants (robust tuning).

Every function takes computed data and simulates or evaluates nothing: step responses
(:class:`optune.analysis.Response`, from :func:`optune.simulate`) or loop frequency
responses (:class:`optune.analysis.LoopFrequencyResponse`, from
:func:`optune.analysis.loop_frequency_responses`: the *exact* loop
L(jω) = C(jω) G0(jω) e^(-jωθ) with S and T, several controllers on one grid). It
draws with :class:`matplotlib.figure.Figure` directly (no pyplot, no global state, never
``show``) and returns the Figure; pass ``ax``/``axes`` to draw on existing axes (the
Figure of those axes is returned). The first controller of a list is the one
emphasised (the optimum); the others are drawn thinner.

Every controller curve takes its colour and line style from :func:`curve_styles` (one
place for all of optune's figures, the study's included): a baseline rule by its name,
from :data:`RULE_STYLES` (``imc`` and ``imc (half rule)`` look the same in every figure
of every run, and the 11 rules are 11 distinct colours and (colour, line style) pairs,
none the optimum's blue); any other curve (the optimum first) takes the first
:func:`controller_style` pair that no other curve of the figure has: the optimum is
blue and solid. Limits (the M_s circle and line) are drawn in :data:`LIMIT_COLOR` and
references (setpoint, 0 dB, -180°) in :data:`REFERENCE_COLOR`; no controller uses
either. Annotations stay off the curves: the margins of ``bode.png`` are a legend
beside the axes, a clipped u axis says in its label whose kick was clipped.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..analysis.envelope import Envelope
from ..analysis.frequency import FrequencyMetrics, LoopFrequencyResponse
from ..analysis.simulation import Response
from ..model.plants import time_scales

__all__ = ["step_figure", "nyquist_figure", "bode_figure", "sensitivity_figure",
           "envelope_figure", "figure_bytes", "new_figure", "controller_style",
           "curve_styles", "rule_style", "RULE_STYLES", "PALETTE",
           "LINESTYLES", "LIMIT_COLOR", "REFERENCE_COLOR", "MARGIN_COLOR",
           "NYQUIST_MIN_GAIN", "NYQUIST_TURNS", "place_labels"]

_MAX_POINTS = 40000  # plotted points per curve (the exact grid can hold 200 000)


def new_figure(nrows: int = 1, ncols: int = 1, *, size: tuple[float, float] = (7.5, 5.0),
               sharex: bool = False, height_ratios: Sequence[float] | None = None
               ) -> tuple[Any, Any]:
    """A new :class:`~matplotlib.figure.Figure` (constrained layout) and its axes grid.

    Returns
    -------
    (Figure, ndarray of Axes)
        The axes as a 2-d array (``squeeze=False``).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    kw: dict[str, Any] = {"sharex": sharex, "squeeze": False}
    if height_ratios is not None:
        kw["gridspec_kw"] = {"height_ratios": list(height_ratios)}
    axes = fig.subplots(nrows, ncols, **kw)
    return fig, axes


#: Colours of the controllers: tab10 without its red (kept for limits) and grey (kept for
#: references), and four darker hues, so that 12 controllers differ in colour alone.
PALETTE: tuple[str, ...] = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22",
    "#17becf", "#393b79", "#8c6d31", "#637939", "#a55194")
#: Line styles cycling alongside the colours (controllers stay apart in greyscale too).
LINESTYLES: tuple[str, ...] = ("-", "--", "-.", ":")
#: Colour of limits (the M_s circle, the M_s line) and of worst cases; no controller's.
LIMIT_COLOR = "#d62728"
#: Colour of references (setpoint, 0 dB, -180°, the achieved M_s circle); no controller's.
REFERENCE_COLOR = "0.45"
#: Colour of the gain and phase margin marks; no controller's.
MARGIN_COLOR = "black"


#: (colour, line style) of each baseline rule (:data:`optune.spec.BASELINE_NAMES`), the
#: same in every figure: 11 distinct colours of :data:`PALETTE` (none the optimum's
#: blue), and where two colours are alike (blue and navy, purple and magenta, olive and
#: dark olive, brown and gold, pink and magenta) different line styles.
RULE_STYLES: dict[str, tuple[str, str]] = {
    "zn-pade": (PALETTE[1], "--"),
    "zn-exact": (PALETTE[2], "-."),
    "imc": (PALETTE[3], ":"),
    "simc-tight": (PALETTE[4], "-"),
    "simc-smooth": (PALETTE[5], "--"),
    "simc-pid": (PALETTE[6], "-."),
    "amigo": (PALETTE[7], ":"),
    "cohen-coon": (PALETTE[8], "--"),
    "tyreus-luyben": (PALETTE[9], "-."),
    "itae-rovira": (PALETTE[10], ":"),
    "itae-lopez": (PALETTE[11], "-"),
}


def rule_style(label: str) -> tuple[str, str] | None:
    """(colour, line style) of the baseline rule a curve's label names (its first word:
    ``"imc (half rule)"`` is ``imc``), None for any other label."""
    return RULE_STYLES.get(str(label).split(" ", 1)[0])


def _width(i: int, emphasize_first: bool) -> dict[str, Any]:
    if emphasize_first and i == 0:
        return {"lw": 2.4, "zorder": 5}
    return {"lw": 1.3, "alpha": 0.9, "zorder": 2}


def curve_styles(labels: Sequence[str], emphasize_first: bool = True) -> list[dict[str, Any]]:
    """Colour, line style and width of each curve of one figure (``Axes.plot`` keywords).

    A baseline rule keeps its :data:`RULE_STYLES` pair (in every figure); every other
    label takes, in order, the first pair of :func:`controller_style` (0, 1, 2, ...)
    that no curve of this figure has yet, so the optimum is blue and solid and the
    figure's pairs are distinct (up to 48 curves). Curve 0 is drawn thick and on top if
    ``emphasize_first``.
    """
    fixed = [rule_style(label) for label in labels]
    seen: set[str] = set()
    for k, (label, pair) in enumerate(zip(labels, fixed, strict=True)):
        name = str(label).split(" ", 1)[0]
        if pair is not None and name in seen:   # a rule twice: the second is "other"
            fixed[k] = None
        seen.add(name)
    used = {pair for pair in fixed if pair is not None}
    j = 0
    out = []
    for i, given in enumerate(fixed):
        pair = given
        if pair is None:
            pair = _pair(j)
            while pair in used and j < 4 * len(PALETTE):
                j += 1
                pair = _pair(j)
            used.add(pair)
        color, ls = pair
        out.append({"color": color, "ls": ls, **_width(i, emphasize_first)})
    return out


def _pair(j: int) -> tuple[str, str]:
    return PALETTE[j % len(PALETTE)], LINESTYLES[(j + j // len(PALETTE)) % len(LINESTYLES)]


def controller_style(i: int, emphasize_first: bool = True) -> dict[str, Any]:
    """Colour, line style and width of curve ``i`` by its index alone (keyword arguments
    of ``Axes.plot``); the figures use :func:`curve_styles`, which keeps a rule's style.

    Curve ``i`` takes ``PALETTE[i % 12]`` and ``LINESTYLES[(i + i // 12) % 4]``: the pairs
    of the first 48 curves are distinct, and neighbours differ in both.

    Parameters
    ----------
    i : int
        Index of the curve (0: the first, the optimum).
    emphasize_first : bool
        Draw curve 0 thick and on top (the optimum); False: all alike.

    Returns
    -------
    dict
        ``color``, ``ls``, ``lw``, ``zorder`` (and ``alpha`` for the thin curves).
    """
    color, ls = _pair(i)
    return {"color": color, "ls": ls, **_width(i, emphasize_first)}


def _decimate(*arrays: np.ndarray, keep: int = _MAX_POINTS) -> tuple[np.ndarray, ...]:
    n = arrays[0].size
    if n <= keep:
        return arrays
    idx = np.unique(np.linspace(0, n - 1, keep).astype(int))
    return tuple(a[idx] for a in arrays)


# ============================================================================ step
def step_figure(
    curves: Sequence[tuple[str, Response]],
    *,
    title: str | None = None,
    axes: Sequence[Any] | None = None,
    kick_ratio: float = 8.0,
    emphasize_first: bool = True,
    time_unit: str = "s",
    u_limits: tuple[float, float] | None = None,
    where: str = "on the exact delay",
) -> Any:
    """Step responses (output above, control signal below) of several controllers.

    Parameters
    ----------
    curves : sequence of (label, Response)
        Responses of one scenario (setpoint or load disturbance); the first is
        emphasised.
    title : str, optional
    axes : (ax_y, ax_u), optional
        Axes to draw on; default: a new Figure with two stacked axes.
    kick_ratio : float
        If the largest |u| exceeds ``kick_ratio`` times the 98th percentile of |u|
        (a derivative kick), the u axis is clipped to the bulk of the data and the
        clipping is stated in the axis label.
    emphasize_first : bool
        Draw the first curve thick (the optimum); False: all alike (baselines only).
    time_unit : str
        The unit of the times (the problem's, :attr:`optune.TuneSpec.time_unit`) on the axes.
    u_limits : (float, float), optional
        The actuator range: the region outside it is shaded on the u axis.
    where : str
        How the responses were computed, for the title (``as deployed (exact hybrid
        loop)``: a sampled controller's u is drawn as the staircase it is).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, grid = new_figure(2, 1, size=(7.5, 6.0), sharex=True, height_ratios=(3, 2))
        ax_y, ax_u = grid[0, 0], grid[1, 0]
    else:
        ax_y, ax_u = axes
        fig = ax_y.figure
    scenario = curves[0][1].scenario if curves else "setpoint"
    u_all: list[np.ndarray] = []
    styles = curve_styles([label for label, _ in curves], emphasize_first)
    for (label, resp), st in zip(curves, styles, strict=True):
        ax_y.plot(resp.t, resp.y, label=label, **st)
        t_k = getattr(resp, "t_k", None)
        if t_k is not None and len(t_k):   # a sampled controller: the held u_k
            ax_u.step(t_k, resp.u_k, where="post", label=label, **st)  # type: ignore[attr-defined]
        else:
            ax_u.plot(resp.t, resp.u, label=label, **st)
        u_all.append(np.abs(np.asarray(resp.u, dtype=float)))
    if u_limits is not None:
        lo, hi = u_limits
        for edge, beyond in ((hi, math.inf), (lo, -math.inf)):
            if math.isfinite(edge):
                ax_u.axhline(edge, color=REFERENCE_COLOR, lw=0.8, ls="--")
                top = edge + (1.0 if beyond > 0 else -1.0) * max(abs(hi - lo), 1.0)
                ax_u.axhspan(min(edge, top), max(edge, top), color=REFERENCE_COLOR,
                             alpha=0.12, lw=0)
        ax_u.set_ylim(*(lo - 0.1 * (hi - lo) if math.isfinite(lo) else None,
                        hi + 0.1 * (hi - lo) if math.isfinite(hi) else None))
    if scenario == "setpoint" and curves:
        ax_y.axhline(curves[0][1].r, color=REFERENCE_COLOR, lw=0.8, ls=":", label="setpoint")
        ax_y.set_ylabel("output y")
    else:
        ax_y.axhline(0.0, color=REFERENCE_COLOR, lw=0.8, ls=":")
        ax_y.set_ylabel("output y (load step at the plant input)")
    ulabel = "control u"
    if u_all:
        u = np.concatenate(u_all)
        bulk = float(np.percentile(u, 98.0))
        peak = float(np.max(u))
        if bulk > 0 and peak > kick_ratio * bulk:
            lo = min(float(np.min(np.concatenate([np.asarray(r.u) for _, r in curves]))), 0.0)
            ax_u.set_ylim(max(lo, -2.0 * bulk) - 0.1 * bulk, 2.0 * bulk)
            ulabel += " (clipped)"
            _note_kick(ax_u, curves[int(np.argmax([_max(a) for a in u_all]))][0], peak)
    ax_u.set_ylabel(ulabel)
    ax_u.set_xlabel(f"t [{time_unit}]")
    for ax in (ax_y, ax_u):
        ax.grid(True, alpha=0.3)
    ax_y.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax_y.set_title(title or (f"Setpoint step {where}" if scenario == "setpoint"
                             else f"Load-disturbance step {where}"), fontsize=10)
    return fig


def _max(a: np.ndarray) -> float:
    """Largest finite value of ``a`` (-inf if none)."""
    a = a[np.isfinite(a)]
    return float(np.max(a)) if a.size else -math.inf


def _note_kick(ax: Any, label: str | None, peak: float) -> None:
    """Say above a clipped u axis what the clipping hides: whose kick, how high (``label``
    None: only the scale is another column's)."""
    text = (f"u axis clipped: {label} kicks to |u| = {peak:.3g}" if label is not None
            else "u axis clipped to the columns' common scale")
    ax.set_title(text, fontsize=8, loc="right", color=REFERENCE_COLOR)


# ============================================================================ Nyquist
#: Defaults of the Nyquist curves' end (see :func:`nyquist_figure`).
NYQUIST_MIN_GAIN = 0.05
NYQUIST_TURNS = 0.5


def _nyquist_end(loop: LoopFrequencyResponse, min_gain: float, turns: float) -> int:
    """Number of grid points of ``loop`` the Nyquist plot draws (see :func:`nyquist_figure`)."""
    n = loop.w.size
    if n == 0:
        return 0
    mag = np.abs(loop.L)
    above = np.flatnonzero(mag >= min_gain)
    end = int(above[-1]) + 2 if above.size else n
    phase = loop.phase_deg
    past = np.flatnonzero(phase <= -180.0 - 360.0 * turns)
    if past.size:
        end = min(end, int(past[0]) + 1)
    with np.errstate(invalid="ignore"):
        s = np.abs(loop.S)
    if np.any(np.isfinite(s)):   # never cut before the point nearest -1 (the M_s point)
        end = max(end, int(np.nanargmax(np.where(np.isfinite(s), s, np.nan))) + 2)
    return min(end, n)


def nyquist_figure(
    loops: Sequence[LoopFrequencyResponse],
    *,
    ms_limit: float | None = None,
    ms_achieved: float | None = None,
    title: str | None = None,
    ax: Any = None,
    emphasize_first: bool = True,
    min_gain: float = NYQUIST_MIN_GAIN,
    turns: float = NYQUIST_TURNS,
    mirror: bool = False,
) -> Any:
    """Nyquist plot of the exact loop L(jω), ω > 0, with the M_s circle(s) around -1.

    The delay makes every curve spiral into the origin (or onto a circle of radius
    |kd k/τ| for an ideal derivative) for ever; only the first turn matters for
    robustness. Each curve therefore ends at the first of: the last frequency where
    |L| >= ``min_gain``; the frequency where the unwrapped phase of L reaches
    -180° - 360°·``turns`` (``turns`` full turns past the first -180° crossing); but never
    before the point nearest -1 (the peak of |S|). The legend says so.

    Parameters
    ----------
    loops : sequence of LoopFrequencyResponse
        The loops of the controllers (:func:`optune.analysis.loop_frequency_responses`);
        the first is emphasised.
    ms_limit : float, optional
        The M_s constraint: circle of radius 1/ms_limit around -1, in :data:`LIMIT_COLOR`
        (no controller's colour); the curves must stay outside it.
    ms_achieved : float, optional
        M_s of the first controller: a second (dotted, :data:`REFERENCE_COLOR`) circle of
        radius 1/ms_achieved, which the curve touches. Drawn if given (and not equal to
        the limit).
    title : str, optional
    ax : Axes, optional
    emphasize_first : bool
        Draw the first loop thick; False: all alike.
    min_gain : float
        |L| below which a curve ends (default :data:`NYQUIST_MIN_GAIN`).
    turns : float
        Turns past -180° after which a curve ends (default :data:`NYQUIST_TURNS`).
    mirror : bool
        Also draw the first loop's mirror image (ω < 0), thin and dashed, labelled in the
        legend. Default False: ω > 0 only (the mirror adds nothing: L(-jω) = conj L(jω)).

    Returns
    -------
    matplotlib.figure.Figure
        The legend sits outside the axes, to the right of the data.
    """
    if ax is None:
        fig, grid = new_figure(1, 1, size=(9.0, 6.0))
        ax = grid[0, 0]
    else:
        fig = ax.figure
    styles = curve_styles([loop.label for loop in loops], emphasize_first)
    for i, (loop, st) in enumerate(zip(loops, styles, strict=True)):
        end = _nyquist_end(loop, min_gain, turns)
        re, im = _decimate(loop.L.real[:end], loop.L.imag[:end])
        ax.plot(re, im, label=loop.label, **st)
        if i == 0 and mirror:
            ax.plot(re, -im, ls=(0, (2, 2)), lw=0.8, color=st["color"], alpha=0.6,
                    label=f"{loop.label}, ω < 0 (mirror image)")
    phi = np.linspace(0.0, 2.0 * math.pi, 361)
    radius = 0.0
    if ms_limit is not None and ms_limit > 0:
        r = 1.0 / ms_limit
        radius = max(radius, r)
        ax.plot(-1 + r * np.cos(phi), r * np.sin(phi), color=LIMIT_COLOR, lw=1.6,
                zorder=6, label=f"M_s limit {ms_limit:g} (radius {r:.3g})")
    if (ms_achieved is not None and math.isfinite(ms_achieved) and ms_achieved > 0
            and (ms_limit is None or abs(ms_achieved - ms_limit) > 1e-3 * ms_limit)):
        r = 1.0 / ms_achieved
        radius = max(radius, r)
        ax.plot(-1 + r * np.cos(phi), r * np.sin(phi), color=REFERENCE_COLOR, lw=1.0,
                ls=":", label=f"achieved M_s = {ms_achieved:.3f} (radius {r:.3g})")
    ax.plot([-1.0], [0.0], "+", color=MARGIN_COLOR, ms=10, mew=1.5, label="-1")
    span = max(2.2, 1.6 + 1.5 * radius)
    ax.set_xlim(-1.0 - span, -1.0 + 0.8 * span)
    ax.set_ylim(-0.9 * span, 0.9 * span)
    ax.set_aspect("equal", adjustable="box")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.axvline(0.0, color="0.7", lw=0.6)
    ax.set_xlabel("Re L(jω)")
    ax.set_ylabel("Im L(jω)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
              title=f"ω > 0; curves end at |L| < {min_gain:g}\nor {turns:g} turn(s) past -180°",
              title_fontsize=7)
    ax.set_title(title or "Nyquist plot of L(jω), exact delay e^(-jωθ)", fontsize=10)
    return fig


# ============================================================================ Bode of L
def _two_panels(axes: Sequence[Any] | None, size: tuple[float, float]
                ) -> tuple[Any, Any, Any]:
    """(figure, top, bottom) of a two-panel frequency figure: the caller's ``axes``, or a
    new figure of ``size`` inches with a shared ω axis."""
    if axes is None:
        fig, grid = new_figure(2, 1, size=size, sharex=True)
        return fig, grid[0, 0], grid[1, 0]
    top, bottom = axes
    return top.figure, top, bottom


def _w_range(loops: Sequence[LoopFrequencyResponse]) -> tuple[float, float] | None:
    """The ω axis: from two decades below the plant's corner 1/(τ + θ) (or the grid's
    first point) to the grid's last point; τ is the slowest time constant of the plant's
    rational part (:func:`~optune.model.plants.time_scales`; the delay, or 1 s, for a pure
    integrator)."""
    w_lo, w_hi, w_axis = math.inf, 0.0, math.inf
    for loop in loops:
        if loop.w.size:
            w_lo, w_hi = min(w_lo, float(loop.w[0])), max(w_hi, float(loop.w[-1]))
        w_axis = min(w_axis, 0.01 / (time_scales(loop.plant)[1] + loop.plant.theta))
    if math.isfinite(w_lo) and w_hi > w_lo:
        return max(w_lo, w_axis), w_hi
    return None


def bode_figure(
    loops: Sequence[LoopFrequencyResponse],
    *,
    margins: FrequencyMetrics | None = None,
    title: str | None = None,
    axes: Sequence[Any] | None = None,
    emphasize_first: bool = True,
    time_unit: str = "s",
) -> Any:
    """Bode diagram of the exact loop L(jω): magnitude [dB] above, phase [deg] below,
    with the gain and phase margins of the first loop marked.

    Parameters
    ----------
    loops : sequence of LoopFrequencyResponse
        The loops of the controllers (:func:`optune.analysis.loop_frequency_responses`,
        on one grid); the first is emphasised. The phase is
        :attr:`~optune.analysis.LoopFrequencyResponse.phase_deg` (unwrapped). The ω axis
        starts two decades below the plant's corner 1/(τ + θ) (or at the grid's first
        point) and ends a decade above the last gain crossover (|L| = 1) of the loops.
    margins : FrequencyMetrics, optional
        The first loop's margins as optune computed them
        (:func:`optune.analysis.frequency_metrics`, or a result's
        ``verification.frequency``): the gain margin is marked at the phase crossover
        ω_pc (a vertical line and a bar from |L(jω_pc)| up to 0 dB), the phase margin at
        the gain crossover ω_gc (a bar from -180° up to the phase); their values, and
        an infinite margin (not drawn), are in a legend beside the phase axes, titled
        with the first loop's label, so that no text covers a curve.
    title : str, optional
    axes : (ax_mag, ax_phase), optional
    emphasize_first : bool
        Draw the first loop thick; False: all alike.
    time_unit : str
        The unit of the times (the problem's, :attr:`optune.TuneSpec.time_unit`) on the axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax_m, ax_p = _two_panels(axes, (8.5, 6.5))
    rng = _w_range(loops)
    w_gc_last = 0.0
    mags, phases = [], []
    handles: list[Any] = []     # the controllers' legend (the margins have their own)
    styles = curve_styles([loop.label for loop in loops], emphasize_first)
    for loop, st in zip(loops, styles, strict=True):
        with np.errstate(divide="ignore", invalid="ignore"):
            mag = 20.0 * np.log10(np.abs(loop.L))
        phase = loop.phase_deg
        above = np.flatnonzero(mag >= 0.0)
        if above.size:
            w_gc_last = max(w_gc_last, float(loop.w[above[-1]]))
        w, mag, phase = _decimate(loop.w, mag, phase)
        handles += ax_m.semilogx(w, mag, label=loop.label, **st)
        ax_p.semilogx(w, phase, label=loop.label, **st)
        mags.append((w, mag))
        phases.append((w, phase))
    ax_m.axhline(0.0, color=REFERENCE_COLOR, lw=0.9, ls=":")
    ax_p.axhline(-180.0, color=REFERENCE_COLOR, lw=0.9, ls=":")
    if rng is not None:
        lo, hi = rng
        if w_gc_last > 0:
            hi = min(hi, max(10.0 * w_gc_last, lo * 10.0))
        ax_m.set_xlim(lo, hi)
        _fit_y(ax_m, mags, lo, hi, floor=-60.0, pad=5.0)
        _fit_y(ax_p, phases, lo, hi, floor=-540.0, pad=20.0)
    if margins is not None:
        _mark_margins(ax_m, ax_p, margins, loops[0].label if loops else "", time_unit)
    from matplotlib.ticker import MultipleLocator

    p_lo, p_hi = ax_p.get_ylim()
    ax_p.yaxis.set_major_locator(MultipleLocator(90.0 if p_hi - p_lo <= 540 else 180.0))
    for ax in (ax_m, ax_p):
        _log_grid(ax)
    ax_m.set_ylabel("magnitude [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel(f"ω [rad/{time_unit}]")
    if handles:
        ax_m.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                    borderaxespad=0.0)
    ax_m.set_title(title or "Bode diagram of the loop L(jω), exact delay", fontsize=10)
    return fig


def _log_grid(ax: Any, alpha: float = 0.3) -> None:
    """The grid of a log-ω axes: the major lines as matplotlib's, the minor lines
    (2..9 x 10^k inside the final x limits) as one line collection drawn alike.

    The same picture as ``ax.grid(True, which="both")`` without the minor ticks: matplotlib
    builds a tick object (marks, grid line, labels) for each of the ~40 minor ticks of every
    axes and measures them at the layout and again at the draw, which was half the time of
    a Bode or sensitivity figure. Call it once the x limits are final.
    """
    import matplotlib as mpl
    from matplotlib.collections import LineCollection
    from matplotlib.ticker import NullLocator

    ax.grid(True, which="major", alpha=alpha)
    ax.xaxis.set_minor_locator(NullLocator())
    lo, hi = sorted(ax.get_xlim())
    if not (lo > 0.0 and math.isfinite(hi)):
        return
    xs = [m * 10.0 ** k for k in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
          for m in range(2, 10) if lo <= m * 10.0 ** k <= hi]
    rc = mpl.rcParams
    ax.add_collection(LineCollection(
        [((x, 0.0), (x, 1.0)) for x in xs], transform=ax.get_xaxis_transform(),
        colors=rc["grid.color"], linewidths=rc["grid.linewidth"],
        linestyles=rc["grid.linestyle"], alpha=alpha, zorder=1.5), autolim=False)


def _fit_y(ax: Any, curves: Sequence[tuple[np.ndarray, np.ndarray]], lo: float, hi: float,
           *, floor: float, pad: float) -> None:
    """y limits of the curves' visible part (ω in [lo, hi]), not below ``floor``."""
    vals = [v[(w >= lo) & (w <= hi) & np.isfinite(v)] for w, v in curves]
    vals = [v for v in vals if v.size]
    if not vals:
        return
    v = np.concatenate(vals)
    ax.set_ylim(max(float(v.min()), floor) - pad, float(v.max()) + pad)


def _mark_margins(ax_m: Any, ax_p: Any, m: FrequencyMetrics, owner: str,
                  time_unit: str = "s") -> None:
    """GM and PM marks (see :func:`bode_figure`): bars and crossover lines on the axes,
    the values in a legend beside the phase axes, off the curves."""
    from matplotlib.lines import Line2D

    handles: list[Any] = []
    if math.isfinite(m.gain_margin) and m.gain_margin > 0 and m.w_pc > 0:
        gm_db = m.gain_margin_db
        for ax in (ax_m, ax_p):
            ax.axvline(m.w_pc, color=MARGIN_COLOR, lw=0.8, ls="--", zorder=7)
        handles.append(ax_m.plot(
            [m.w_pc, m.w_pc], [-gm_db, 0.0], color=MARGIN_COLOR, lw=2.5,
            solid_capstyle="butt", zorder=8,
            label=f"GM = {gm_db:.3g} dB ({m.gain_margin:.3g}×)\nat ω_pc = {m.w_pc:.3g} "
                  f"rad/{time_unit} "
                  "(dashed)")[0])
    else:
        handles.append(Line2D([], [], ls="none", label="GM = ∞ (no phase crossover)"))
    if math.isfinite(m.phase_margin) and m.w_gc > 0:
        for ax in (ax_m, ax_p):
            ax.axvline(m.w_gc, color=MARGIN_COLOR, lw=0.8, ls="-.", zorder=7)
        handles.append(ax_p.plot(
            [m.w_gc, m.w_gc], [-180.0, -180.0 + m.phase_margin], color=MARGIN_COLOR,
            lw=2.5, solid_capstyle="butt", zorder=8,
            label=f"PM = {m.phase_margin:.3g}°\nat ω_gc = {m.w_gc:.3g} rad/{time_unit} "
                  "(dash-dot)")[0])
    else:
        handles.append(Line2D([], [], ls="none", label="PM = ∞ (no gain crossover)"))
    ax_p.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                borderaxespad=0.0, title=f"margins of {owner}" if owner else "margins",
                title_fontsize=7)


# ============================================================================ |S|, |T|
def sensitivity_figure(
    loops: Sequence[LoopFrequencyResponse],
    *,
    ms_limit: float | None = None,
    ks_limit: float | None = None,
    mt_limit: float | None = None,
    title: str | None = None,
    axes: Sequence[Any] | None = None,
    emphasize_first: bool = True,
    time_unit: str = "s",
) -> Any:
    """Magnitude of S = 1/(1 + L) (top), T = L/(1 + L) (middle) and the control
    sensitivity KS = C/(1 + L) (bottom: measurement noise to u), exact delay.

    Parameters
    ----------
    loops : sequence of LoopFrequencyResponse
        The loops of the controllers (:func:`optune.analysis.loop_frequency_responses`,
        on one grid); the first is emphasised. The ω axis starts two decades below the
        plant's corner 1/(τ + θ) (or at the grid's first point) and ends at its last.
    ms_limit : float, optional
        The M_s constraint, drawn as a horizontal line (in dB, :data:`LIMIT_COLOR`) on
        the |S| axes.
    ks_limit : float, optional
        The ||KS||_inf constraint, drawn so on the |KS| axes.
    mt_limit : float, optional
        The M_t constraint, drawn so on the |T| axes.
    title : str, optional
    axes : (ax_s, ax_t) or (ax_s, ax_t, ax_ks), optional
        Two axes: |S| and |T| only.
    emphasize_first : bool
        Draw the first loop thick; False: all alike.
    time_unit : str
        The unit of the times (the problem's, :attr:`optune.TuneSpec.time_unit`) on the axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if axes is None:
        fig, grid = new_figure(3, 1, size=(8.5, 8.0), sharex=True)
        ax_s, ax_t, ax_ks = grid[0, 0], grid[1, 0], grid[2, 0]
    else:
        ax_s, ax_t = axes[0], axes[1]
        ax_ks = axes[2] if len(axes) > 2 else None
        fig = ax_s.figure
    styles = curve_styles([loop.label for loop in loops], emphasize_first)
    for loop, st in zip(loops, styles, strict=True):
        with np.errstate(divide="ignore", invalid="ignore"):
            S = 20.0 * np.log10(np.abs(loop.S))
            T = 20.0 * np.log10(np.abs(loop.T))
            KS = 20.0 * np.log10(np.abs(loop.KS))
        w, S, T, KS = _decimate(loop.w, S, T, KS)
        ax_s.semilogx(w, S, label=loop.label, **st)
        ax_t.semilogx(w, T, label=loop.label, **st)
        if ax_ks is not None:
            ax_ks.semilogx(w, KS, label=loop.label, **st)
    limit_lines: dict[str, Any] = {}     # the |T| and |KS| axes' legends: their limit only
    for ax, limit, name in ((ax_s, ms_limit, "M_s"), (ax_t, mt_limit, "M_t"),
                            (ax_ks, ks_limit, "‖KS‖∞")):
        if ax is not None and limit is not None and limit > 0:
            db = 20.0 * math.log10(limit)
            limit_lines[name] = ax.axhline(db, color=LIMIT_COLOR, lw=1.4, zorder=6,
                                           label=f"{name} limit {limit:g} ({db:.3g} dB)")
    rng = _w_range(loops)
    if rng is not None:
        ax_s.set_xlim(*rng)
    for ax in (ax_s, ax_t):
        ax.set_ylim(-40.0, 15.0)
        ax.axhline(0.0, color=REFERENCE_COLOR, lw=0.8, ls=":")
    ax_s.set_ylabel("|S(jω)| [dB]")
    ax_t.set_ylabel("|T(jω)| [dB]")
    last = ax_t
    for ax in (ax_s, ax_t, ax_ks):
        if ax is not None:
            _log_grid(ax)
    if ax_ks is not None:
        ax_ks.set_ylabel("|K(jω)S(jω)| [dB]")
        last = ax_ks
    for ax, name in ((ax_t, "M_t"), (ax_ks, "‖KS‖∞")):
        if name in limit_lines:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      borderaxespad=0.0, handles=[limit_lines[name]])
    last.set_xlabel(f"ω [rad/{time_unit}]")
    ax_s.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax_s.set_title(title or "Sensitivity |S|, complementary sensitivity |T| and control "
                   "sensitivity |KS|, exact delay", fontsize=10)
    return fig


# ============================================================================ envelope
def envelope_figure(
    envelopes: Sequence[Envelope],
    *,
    title: str | None = None,
    axes: Any = None,
    kick_ratio: float = 8.0,
    time_unit: str = "s",
) -> Any:
    """The band of step responses over a set of plants, one column per controller.

    Parameters
    ----------
    envelopes : sequence of Envelope
        One per controller (:func:`optune.analysis.set_envelope`), e.g. the robust optimum
        and the nominal optimum: the band (min/max over the grid and the base plants) of
        y (top row) and u (bottom row), the nominal plant's response and the worst plant's.
        The y (and u) axes of the columns share their limits.
    title : str, optional
        The figure's title.
    axes : 2-d array of Axes, optional
        (2, len(envelopes)) axes to draw on; default: a new Figure.
    kick_ratio : float
        As :func:`step_figure`: a derivative kick above ``kick_ratio`` times the 98th
        percentile of |u| clips the u axes (stated in the axis label).
    time_unit : str
        The unit of the times (the problem's, :attr:`optune.TuneSpec.time_unit`) on the axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = len(envelopes)
    if axes is None:
        fig, axes = new_figure(2, max(n, 1), size=(6.0 * max(n, 1), 6.5),
                               height_ratios=(3, 2))
    else:
        fig = axes[0][0].figure
    u_all = [np.abs(np.concatenate([e.u_lo, e.u_hi])) for e in envelopes]
    clip = None
    if u_all:
        u = np.concatenate(u_all)
        u = u[np.isfinite(u)]
        bulk = float(np.percentile(u, 98.0)) if u.size else 0.0
        peak = float(np.max(u)) if u.size else 0.0
        if bulk > 0 and peak > kick_ratio * bulk:
            lo = min(min(float(np.nanmin(e.u_lo)) for e in envelopes), 0.0)
            clip = (max(lo, -2.0 * bulk) - 0.1 * bulk, 2.0 * bulk, peak)
    for j, env in enumerate(envelopes):
        ax_y, ax_u = axes[0][j], axes[1][j]
        band = f"band over {env.plants} plants (grid, base)"
        ax_y.fill_between(env.t, env.y_lo, env.y_hi, color=PALETTE[0], alpha=0.25, lw=0,
                          label=band)
        ax_u.fill_between(env.t, env.u_lo, env.u_hi, color=PALETTE[0], alpha=0.25, lw=0,
                          label=band)
        nom = env.nominal
        for ax, data in ((ax_y, nom.y), (ax_u, nom.u)):
            ax.plot(nom.t, data, color=PALETTE[0], lw=1.8, label="nominal plant", zorder=4)
        if env.worst is not None and env.worst_plant is not None:
            p = env.worst_plant
            why = f", {env.worst_why}" if env.worst_why else ""
            # a plant of a box: by its fields (an FOPTD's k, τ, θ)
            greek = {"tau": "τ", "theta": "θ"}
            fields = ", ".join(f"{greek.get(sym, sym)} = {v:.3g}" for sym, v in (
                (p.field_symbol(f), v) for f, v in p.fields().items()))
            label = f"worst plant ({fields}{why})"
            for ax, data in ((ax_y, env.worst.y), (ax_u, env.worst.u)):
                ax.plot(env.worst.t, data, color=LIMIT_COLOR, lw=1.4, ls="--", label=label,
                        zorder=5)
        if env.scenario == "setpoint":
            ax_y.axhline(env.reference, color=REFERENCE_COLOR, lw=0.8, ls=":",
                         label="setpoint")
            ax_y.set_ylabel("output y")
        else:
            ax_y.axhline(0.0, color=REFERENCE_COLOR, lw=0.8, ls=":")
            ax_y.set_ylabel("output y (load step at the plant input)")
        ulabel = "control u"
        if clip is not None:
            ax_u.set_ylim(clip[0], clip[1])
            own = _max(np.abs(np.concatenate([env.u_lo, env.u_hi])))
            ulabel += " (clipped)"
            _note_kick(ax_u, env.label if own > clip[1] else None, own)
        ax_u.set_ylabel(ulabel)
        ax_u.set_xlabel(f"t [{time_unit}]")
        for ax in (ax_y, ax_u):
            ax.grid(True, alpha=0.3)
            ax.set_xlim(0.0, float(env.t[-1]))
        ax_y.legend(fontsize=7, loc="lower right" if env.scenario == "setpoint" else "best")
        where = ("as deployed" if env.nominal.model in ("sampled-exact", "saturated-exact")
                 else "exact delay")
        ax_y.set_title(f"{env.label}: {env.scenario} step over the set, {where}",
                       fontsize=10)
    if n > 1:   # one y scale for the columns, so that the bands compare
        for row in (0,) + ((1,) if clip is None else ()):
            lims = [axes[row][j].get_ylim() for j in range(n)]
            lo, hi = min(v[0] for v in lims), max(v[1] for v in lims)
            for j in range(n):
                axes[row][j].set_ylim(lo, hi)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


# ============================================================================ labels
#: Offsets (points) and alignments :func:`place_labels` tries, nearest first.
_LABEL_SPOTS: tuple[tuple[float, float, str, str], ...] = tuple(
    (f * dx, f * dy, ha, va) for f in (1.0, 2.2, 3.6)
    for dx, dy, ha, va in ((5, 5, "left", "bottom"), (5, -5, "left", "top"),
                           (-5, 5, "right", "bottom"), (-5, -5, "right", "top"),
                           (0, 8, "center", "bottom"), (0, -8, "center", "top")))


def _renderer(fig: Any) -> Any:
    """The figure's renderer, after its layout is done (an Agg canvas if it has none)."""
    if not hasattr(fig.canvas, "get_renderer"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    fig.draw_without_rendering()
    return fig.canvas.get_renderer()


def place_labels(ax: Any, points: Sequence[tuple[float, float]], texts: Sequence[str], *,
                 fontsize: float = 7.0, color: str = REFERENCE_COLOR) -> list[Any]:
    """Annotate data points with short texts that do not collide.

    Call it after the axes' limits and scales are final. Each text is tried at the
    offsets of ``_LABEL_SPOTS`` (right-above, right-below, left-above, left-below, above,
    below; then farther out) and kept at the first where its box overlaps no label
    already placed nor the legend, covers no point drawn on the axes (the vertices of its
    lines: markers and the labelled points) and stays inside the axes; a text that fits nowhere
    is left out (the values are in the data the figure was drawn from).

    Parameters
    ----------
    ax : Axes
    points : sequence of (x, y)
        Data coordinates of the points (non-finite ones are skipped).
    texts : sequence of str
        One per point.
    fontsize : float
    color : str

    Returns
    -------
    list of matplotlib.text.Annotation
        The labels placed, in the order of ``points``.
    """
    renderer = _renderer(ax.figure)
    frame = ax.get_window_extent(renderer)
    marks = []   # every point drawn on the axes (the labelled ones and any other marker)
    for line in ax.get_lines():
        xy = np.asarray(line.get_xydata(), dtype=float).reshape(-1, 2)
        xy = xy[np.isfinite(xy).all(axis=1)]
        if xy.size:
            marks.extend(ax.transData.transform(xy))
    pad = 4.0 * ax.figure.dpi / 72.0   # about a marker's half width, in pixels
    legend = ax.get_legend()
    taken: list[Any] = [legend.get_window_extent(renderer)] if legend is not None else []
    placed = []
    for (x, y), text in zip(points, texts, strict=True):
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        for dx, dy, ha, va in _LABEL_SPOTS:
            ann = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points",
                              ha=ha, va=va, fontsize=fontsize, color=color)
            ann.set_in_layout(False)
            box = ann.get_window_extent(renderer)
            inside = (box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y0 >= frame.y0
                      and box.y1 <= frame.y1)
            clear = inside and not any(box.overlaps(b) for b in taken) and not any(
                box.x0 - pad < mx < box.x1 + pad and box.y0 - pad < my < box.y1 + pad
                for mx, my in marks)
            if clear:
                taken.append(box)
                placed.append(ann)
                break
            ann.remove()
    return placed


# ============================================================================ output
def figure_bytes(fig: Any, fmt: str = "png", *, dpi: int = 120) -> bytes:
    """The figure rendered to ``fmt`` ("png" or "svg") in memory (PNG at zlib level 3:
    a third less encoding time than the default 6 for files about 10 % larger)."""
    buf = io.BytesIO()
    extra = {"pil_kwargs": {"compress_level": 3}} if fmt == "png" else {}
    fig.savefig(buf, format=fmt, dpi=dpi, **extra)
    return buf.getvalue()
