"""Plotly figures of optune's data for the page (zoom, hover): the exact-delay step
responses y and u, Bode and Nyquist of the loops, the trade-off curve and a fit.

The data are optune's (:class:`~optune.analysis.simulation.Response`,
:class:`~optune.analysis.frequency.LoopFrequencyResponse`, the fit's arrays); nothing is
computed here but the drawing: the phase is unwrapped and |L| taken in dB for display.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ..analysis.envelope import Envelope
from ..analysis.frequency import LoopFrequencyResponse
from ..analysis.simulation import Response

__all__ = ["step_plot", "bode_plot", "nyquist_plot", "tradeoff_plot", "fit_plot",
           "empty_plot", "envelope_plot"]

_OPTIMUM = "#1f77b4"
_RULES = ("#7f7f7f", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
          "#bcbd22", "#17becf", "#aec7e8", "#ffbb78")
_MAX_POINTS = 500   # per curve: the page's payload (a knob move resends every curve)


def _style(i: int) -> dict[str, Any]:
    if i == 0:
        return {"color": _OPTIMUM, "width": 3}
    return {"color": _RULES[(i - 1) % len(_RULES)], "width": 1.3, "dash": "dot"}


def _thin(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    n = arrays[0].size
    if n <= _MAX_POINTS:
        return arrays
    idx = np.unique(np.r_[np.linspace(0, n - 1, _MAX_POINTS).astype(int), n - 1])
    return tuple(a[idx] for a in arrays)


def _layout(fig: go.Figure, title: str, height: int = 420) -> go.Figure:
    fig.update_layout(title={"text": title, "font": {"size": 14}}, height=height,
                      margin={"l": 60, "r": 20, "t": 40, "b": 40}, hovermode="x unified",
                      legend={"font": {"size": 10}}, template="plotly_white")
    return fig


def _plain_layout(title: str, height: int, **axes: Any) -> dict[str, Any]:
    """A figure layout as a plain dict (no Plotly validation: the knob redraws fast)."""
    grid = {"gridcolor": "#e5e5e5", "zerolinecolor": "#cccccc"}
    for key, ax in axes.items():
        axes[key] = {**grid, **ax}
    return {"title": {"text": title, "font": {"size": 14}}, "height": height,
            "margin": {"l": 60, "r": 20, "t": 40, "b": 40}, "hovermode": "x unified",
            "legend": {"font": {"size": 10}}, "plot_bgcolor": "white",
            "paper_bgcolor": "white", **axes}


def _numbers(a: np.ndarray) -> list[float | None]:
    """Values for the page, to 6 significant digits (the payload; NaN as a gap)."""
    return [float(f"{v:.6g}") if np.isfinite(v) else None for v in np.asarray(a, float)]


def _trace(x: np.ndarray, y: np.ndarray, **kw: Any) -> dict[str, Any]:
    return {"type": "scatter", "mode": "lines", "x": _numbers(x), "y": _numbers(y), **kw}


def empty_plot(text: str = "") -> go.Figure:
    """A blank figure with a note."""
    fig = go.Figure()
    fig.add_annotation(text=text, showarrow=False, x=0.5, y=0.5, xref="paper", yref="paper")
    fig.update_xaxes(visible=False)
    fig.update_yaxes(visible=False)
    return _layout(fig, "", 300)


def _visible(i: int) -> bool | str:
    return True if i < 4 else "legendonly"


def step_plot(responses: Sequence[tuple[str, Response]], *, time_unit: str = "s",
              scale: float = 1.0) -> dict[str, Any]:
    """y (top) and u (bottom) of each (label, response), a column per scenario; the first
    label (the optimum) drawn bold, the first four shown (the others a click on the
    legend away). ``scale`` divides the times (seconds) into ``time_unit``."""
    scenarios = list(dict.fromkeys(r.scenario for _, r in responses))
    labels = list(dict.fromkeys(label for label, _ in responses))
    n = len(scenarios)
    gap = 0.06
    width = (1.0 - gap * (n - 1)) / n
    data: list[dict[str, Any]] = []
    axes: dict[str, Any] = {}
    notes = []
    for j, scen in enumerate(scenarios):
        top, bottom = 2 * j + 1, 2 * j + 2
        x0 = j * (width + gap)
        dom = [x0, x0 + width]
        for label, r in responses:
            if r.scenario != scen:
                continue
            i = labels.index(label)
            t, y, u = _thin(r.t / scale, r.y, r.u)
            common = {"name": label, "legendgroup": label, "line": _style(i),
                      "visible": _visible(i)}
            data.append(_trace(t, y, xaxis=f"x{top}", yaxis=f"y{top}", showlegend=j == 0,
                               **common))
            data.append(_trace(t, u, xaxis=f"x{bottom}", yaxis=f"y{bottom}",
                               showlegend=False, **common))
        axes[f"xaxis{top}"] = {"domain": dom, "anchor": f"y{top}", "matches": f"x{bottom}",
                               "showticklabels": False}
        axes[f"xaxis{bottom}"] = {"domain": dom, "anchor": f"y{bottom}",
                                  "title": {"text": f"time [{time_unit}]"}}
        axes[f"yaxis{top}"] = {"domain": [0.42, 1.0], "anchor": f"x{top}",
                               "title": {"text": "y" if j == 0 else ""}}
        axes[f"yaxis{bottom}"] = {"domain": [0.0, 0.36], "anchor": f"x{bottom}",
                                  "title": {"text": "u" if j == 0 else ""}}
        notes.append({"text": f"{scen} step", "x": x0 + width / 2, "y": 1.0, "xref": "paper",
                      "yref": "paper", "showarrow": False, "yanchor": "bottom"})
    layout = _plain_layout("Step responses on the exact delay (click a legend entry to "
                           "show it)", 520, **axes)
    layout["annotations"] = notes
    return {"data": data, "layout": layout}


def bode_plot(loops: Sequence[LoopFrequencyResponse]) -> dict[str, Any]:
    """|L(jω)| in dB and its phase in degrees (unwrapped) of each loop."""
    data = []
    for i, lp in enumerate(loops):
        w, L = _thin(np.asarray(lp.w), np.asarray(lp.L))
        mag = 20.0 * np.log10(np.abs(L))
        phase = np.degrees(np.unwrap(np.angle(L)))
        common = {"name": lp.label, "legendgroup": lp.label, "line": _style(i),
                  "visible": _visible(i)}
        data.append(_trace(w, mag, xaxis="x", yaxis="y", **common))
        data.append(_trace(w, phase, xaxis="x2", yaxis="y2", showlegend=False, **common))
    layout = _plain_layout(
        "Bode of the loop L = C G e^(-jωθ)", 480,
        xaxis={"type": "log", "anchor": "y", "matches": "x2", "showticklabels": False},
        xaxis2={"type": "log", "anchor": "y2", "title": {"text": "ω [rad/s]"}},
        yaxis={"domain": [0.53, 1.0], "anchor": "x", "title": {"text": "|L| [dB]"}},
        yaxis2={"domain": [0.0, 0.47], "anchor": "x2", "title": {"text": "∠L [deg]"}})
    return {"data": data, "layout": layout}


def nyquist_plot(loops: Sequence[LoopFrequencyResponse], ms_limit: float | None = None
                 ) -> dict[str, Any]:
    """L(jω) of each loop near -1, the point -1 and, with ``ms_limit``, the circle of
    radius 1/M_s around -1 the curve must stay outside."""
    data = []
    phi = np.linspace(0.0, 2.0 * np.pi, 181)
    if ms_limit is not None:
        data.append(_trace(-1.0 + np.cos(phi) / ms_limit, np.sin(phi) / ms_limit,
                           name=f"M_s = {ms_limit:g} circle",
                           line={"color": "#d62728", "dash": "dash", "width": 1}))
    for i, lp in enumerate(loops):
        L = np.asarray(lp.L)
        (L,) = _thin(L[np.abs(L) < 4.0])
        data.append(_trace(L.real, L.imag, name=lp.label, line=_style(i),
                           visible=_visible(i)))
    data.append({"type": "scatter", "mode": "markers", "x": [-1.0], "y": [0.0], "name": "-1",
                 "marker": {"symbol": "x", "size": 10, "color": "black"}})
    layout = _plain_layout("Nyquist (|L| < 4)", 480,
                           xaxis={"range": [-2.5, 1.0], "title": {"text": "Re L"}},
                           yaxis={"range": [-2.0, 1.0], "title": {"text": "Im L"},
                                  "scaleanchor": "x"})
    layout["hovermode"] = "closest"
    return {"data": data, "layout": layout}


def envelope_plot(envelopes: Sequence[Envelope], *, time_unit: str = "s",
                  scale: float = 1.0) -> dict[str, Any]:
    """The band of y (top) and u (bottom) over the set of each envelope (min to max over
    its plants), its nominal and worst plants' responses drawn in it."""
    data: list[dict[str, Any]] = []
    colours = (_OPTIMUM, "#ff7f0e")
    fills = ("rgba(31,119,180,0.25)", "rgba(255,127,14,0.2)")
    for i, env in enumerate(envelopes):
        t = np.asarray(env.t) / scale
        for row, (lo, hi) in enumerate(((env.y_lo, env.y_hi), (env.u_lo, env.u_hi)), 1):
            ax = {"xaxis": f"x{row}", "yaxis": f"y{row}"}
            tt, lo_, hi_ = _thin(t, np.asarray(lo), np.asarray(hi))
            data.append(_trace(tt, lo_, line={"width": 0, "color": colours[i % 2]},
                               legendgroup=env.label, showlegend=False, hoverinfo="skip",
                               **ax))
            data.append(_trace(tt, hi_, line={"width": 0, "color": colours[i % 2]},
                               fill="tonexty", fillcolor=fills[i % 2],
                               name=f"{env.label}: band over {env.plants} plants",
                               legendgroup=env.label, showlegend=row == 1, **ax))
            for resp, dash, what in ((env.nominal, "solid", "nominal plant"),
                                     (env.worst, "dot", env.worst_why or "worst plant")):
                if resp is None:
                    continue
                rt, ry, ru = _thin(np.asarray(resp.t) / scale, resp.y, resp.u)
                data.append(_trace(rt, ry if row == 1 else ru,
                                   name=f"{env.label}: {what}", legendgroup=env.label,
                                   showlegend=row == 1,
                                   line={"color": colours[i % 2], "dash": dash,
                                         "width": 1.5}, **ax))
    layout = _plain_layout(
        "Step responses over the uncertainty set (exact delay)", 520,
        xaxis1={"anchor": "y1", "matches": "x2", "showticklabels": False},
        xaxis2={"anchor": "y2", "title": {"text": f"time [{time_unit}]"}},
        yaxis1={"domain": [0.42, 1.0], "anchor": "x1", "title": {"text": "y"}},
        yaxis2={"domain": [0.0, 0.36], "anchor": "x2", "title": {"text": "u"}})
    return {"data": data, "layout": layout}


def tradeoff_plot(ms: Sequence[float], objective: Sequence[float], criterion: str,
                  current: tuple[float, float] | None = None) -> go.Figure:
    """The sweep's objective vs M_s, the current design marked."""
    fig = go.Figure(go.Scatter(x=list(ms), y=list(objective), mode="lines+markers",
                               name="verified optimum per M_s limit",
                               line={"color": "#7f7f7f"}))
    if current is not None:
        fig.add_trace(go.Scatter(x=[current[0]], y=[current[1]], mode="markers",
                                 name="current design",
                                 marker={"color": _OPTIMUM, "size": 14, "symbol": "star"}))
    fig.update_xaxes(title_text="M_s on the exact delay (robust ←  → fast)")
    fig.update_yaxes(title_text=criterion.upper(), type="log")
    fig = _layout(fig, "Trade-off: performance vs robustness", 360)
    fig.update_layout(hovermode="closest")
    return fig


def fit_plot(fit: Mapping[str, Any], labels: tuple[str, str] = ("output", "input")
             ) -> go.Figure:
    """A fit's data and fitted response (top), input (bottom), as ``fit.png``."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, row_heights=[0.65, 0.35],
                        vertical_spacing=0.06)
    t = np.asarray(fit["t"])
    fig.add_trace(go.Scatter(x=t, y=fit["y"], mode="markers", name=f"{labels[0]} (data)",
                             marker={"size": 3, "color": "#7f7f7f"}), row=1, col=1)
    fig.add_trace(go.Scatter(x=t, y=fit["fitted"], name="fit", line={"color": _OPTIMUM}),
                  row=1, col=1)
    fig.add_trace(go.Scatter(x=np.r_[t[:1], t], y=np.r_[fit["u0"], fit["u"]],
                             name=labels[1], line={"shape": "hv", "color": "#ff7f0e"}),
                  row=2, col=1)
    fig.update_xaxes(title_text="time [s]", row=2, col=1)
    return _layout(fig, "Step-test fit", 440)
