"""The figure of a step-test fit: the data and the fitted response (the input on a second
axis), and the residuals below. It takes a computed :class:`~optune.identification.StepFit`
(FOPTD, SOPTD, IPTD) and returns the Figure (no pyplot, never ``show``), as
:mod:`optune.io.plot` does."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..identification import StepFit
from .plot import new_figure

__all__ = ["fit_figure"]


def fit_figure(fit: StepFit, *, title: str | None = None,
               labels: tuple[str, str] = ("output", "input")) -> Any:
    """Data, fitted response and input (top), residuals (bottom).

    Parameters
    ----------
    fit : StepFit
        The fit (it holds the data and the fitted response).
    title : str, optional
        The figure's title (default: the fitted model).
    labels : (str, str)
        Names of the output and the input (the CSV's columns).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = new_figure(2, 1, size=(8.0, 6.0), sharex=True, height_ratios=(3, 1.3))
    ax, ax_r = axes[0, 0], axes[1, 0]
    p = fit.plant
    ax.plot(fit.t, fit.y, ".", ms=2.5, color="#7f7f7f", label=f"{labels[0]} (data)")
    model = f"{fit.model.upper()} fit: {p.describe()}"
    ax.plot(fit.t, fit.fitted, "-", lw=1.8, color="#1f77b4",
            label=model + (f" + drift {fit.drift:.3g}/s" if fit.drift != 0.0 else ""))
    ax.set_ylabel(labels[0])
    ax_u = ax.twinx()
    # the input from u0 (a step at the first stamp, logged before and after, shows)
    ax_u.step(np.r_[fit.t[:1], fit.t], np.r_[fit.u0, fit.u], where="post", lw=1.0,
              color="#ff7f0e", label=labels[1])
    ax_u.set_ylabel(labels[1], color="#ff7f0e")
    lines = ax.get_lines() + ax_u.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="best")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"Step-test fit (R² {fit.r2:.4f}, RMSE {fit.rmse:.3g})",
                 fontsize=10)
    r = fit.residuals
    ax_r.plot(fit.t, r, ".", ms=2.0, color="#d62728")
    ax_r.axhline(0.0, color="black", lw=0.8)
    ax_r.set_ylabel("residual")
    ax_r.set_xlabel("time [s]")
    ax_r.grid(True, alpha=0.3)
    span = float(np.max(np.abs(r))) if r.size else 0.0
    if span > 0.0:
        ax_r.set_ylim(-1.1 * span, 1.1 * span)
    return fig
