"""A FOPTD model k e^(-θs)/(τs + 1) fitted to a step test, with honest intervals.

The model is simulated exactly on the measured input (held between samples, any
spacing, the delay continuous: :mod:`optune.identification.response`) from the initial
steady state (u0 = the first input sample, y0 estimated), and (k, τ, θ, y0) are fitted
by least squares (:func:`scipy.optimize.least_squares`, analytic Jacobian). The sum of
squares is not convex in θ: a grid over (τ, θ), with k and y0 solved linearly at each
point, gives the starts, and the best local solution is kept.

A slow drift of the output (ambient temperature, fouling) biases k and τ: the fit is
also made with a linear drift y += d (t - t_0) and keeps it where d is significant (its
interval excludes 0) and told apart from the lag (it does not take k's or τ's
precision as a correlation above 0.95 would: without a baseline before the step or a
settled tail a drift and a slow lag look alike), ``drift=None``; the intervals of k, τ,
θ and y0 then cover those of the model without the drift as well (coloured noise can
pass for a drift: the choice is uncertain too). ``drift=True`` / ``False`` force the
choice.

The intervals come from the sandwich covariance of the least-squares estimate under an
AR(p) model of the residuals (:mod:`optune.identification.noise`), with Student's t on
the effective number of samples (``noise_intervals``). A logged input is known only to
a sample: a change seen at t_i happened in (t_(i-1), t_i], so the true delay may exceed
the fitted one by up to that interval; ``intervals`` add it to θ's upper bound
(``exact_timing=True``: the input changed exactly at the logged samples; a change
logged with its value before and after at one stamp is exact anyway). The intervals
of τ and θ stop at 0. The verdicts say what the data could not identify, and
``unidentified`` those that leave no plant to tune.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.plants import FOPTD
from .data import Labels, check_step_data
from .response import InputSteps, input_steps, lag_response
from .stepfit import (
    CORRELATED,
    DRIFT,
    MISFIT,
    SETTLED,
    Estimate,
    StepFit,
    Structure,
    check_options,
    choose_drift,
    correlated_gain,
    diagnostics,
    fit_fields,
    gain_sign,
    lag_beyond_record,
    lag_bounds,
    lag_grid,
    misfit,
    timing,
)

__all__ = ["DRIFT", "PARAMETERS", "STRUCTURE", "FOPTDFit", "fit_foptd"]

#: The fitted parameters, in FOPTD's attribute names (and y0).
PARAMETERS: tuple[str, ...] = ("k", "tau", "theta", "y0")


@dataclass(frozen=True)
class FOPTDFit(StepFit):
    """A FOPTD model fitted to a step test.

    Parameters
    ----------
    plant : FOPTD
        The fitted k e^(-θs)/(τs + 1) (k in output units per input unit, τ and θ in s).
    y0, u0 : float
        The initial steady state: y0 estimated, u0 the input's first sample.
    standard_errors : Mapping[str, float]
        Of ``k``, ``tau``, ``theta`` and ``y0`` (and ``drift`` where fitted; honest: see
        ``noise``).
    intervals : Mapping[str, tuple[float, float]]
        The ``confidence`` intervals of the same, θ's upper bound widened by ``timing``.
    noise_intervals : Mapping[str, tuple[float, float]]
        The intervals from the noise alone (the input's timing taken as exact).
    confidence : float
        Their confidence level.
    rmse, r2 : float
        Root-mean-square residual (output units) and the coefficient of determination.
    residual_lag1 : float
        The residuals' autocorrelation at lag 1 (0 for white noise).
    noise : NoiseModel
        The residuals' AR model behind the intervals.
    widening : float
        How much wider the intervals are than the white-noise ones (of k).
    condition : float
        Condition number of the Jacobian with unit-norm columns (large: the data tell
        parameters apart poorly).
    correlation : ndarray, shape (p, p)
        Correlation matrix of the estimates (order ``parameters``).
    parameters : tuple of str
        The fitted parameters: :data:`PARAMETERS`, and :data:`DRIFT` where fitted.
    drift : float
        The fitted drift of the output, output units per s (0 when not fitted).
    drift_chosen : bool
        The drift was chosen from the data (``drift=None`` and significant): the
        intervals also cover those of the fit without it.
    timing : float
        How much later than logged the input may have changed (s): the sampling
        interval before each change (the largest), 0 with ``exact_timing``.
    misfit : float
        The largest systematic residual (moving average over τ/4) over the response's
        span: a few per cent when the process is not first order plus delay.
    settled : float
        Time constants between the last input change reaching the output and the end.
    verdicts : tuple of str
        What the data cannot identify, or where the model does not fit.
    unidentified : tuple of str
        The verdicts that leave the model not identified (``identified`` is False): the
        gain's sign against the data, τ beyond the record, k correlated with τ and
        imprecise.
    notes : tuple of str
        How the data were read (repeated time stamps), the drift's choice, intervals cut
        at 0.
    t, u, y, fitted : ndarray
        The data (one sample per distinct time stamp) and the fitted response.
    starts : int
        Local least-squares solutions computed (from the (τ, θ) grid's best points).
    """

    plant: FOPTD
    parameters: tuple[str, ...] = PARAMETERS

    def summary(self) -> str:
        """The fit as a few lines of text (what ``optune fit`` prints)."""
        p = self.plant
        se, iv = self.standard_errors, self.intervals
        pct = f"{100 * self.confidence:g} %"

        def row(name: str, key: str, value: float, unit: str) -> str:
            lo, hi = iv[key]
            return (f"  {name:<6} = {value:<10.5g} ± {se[key]:<9.3g} {pct} interval "
                    f"[{lo:.5g}, {hi:.5g}]{unit}")

        noise = ("white" if self.noise.order == 0 else
                 f"AR({self.noise.order}), φ1 = {self.noise.ar[0]:.3f}")
        lines = [
            f"FOPTD fit: {p.k:.5g} e^(-{p.theta:.4g} s)/({p.tau:.4g} s + 1), "
            f"from y0 = {self.y0:.5g}, u0 = {self.u0:.5g} ({self.t.size} samples)",
            row("k", "k", p.k, " (output/input)"),
            row("tau", "tau", p.tau, " s"),
            row("theta", "theta", p.theta, " s"),
            row("y0", "y0", self.y0, ""),
            *([row("drift", DRIFT, self.drift, " output units/s")]
              if DRIFT in self.parameters else []),
            f"  RMSE {self.rmse:.4g}, R² {self.r2:.6f}, residual lag-1 autocorrelation "
            f"{self.residual_lag1:.3f} (noise {noise}: intervals ×{self.widening:.2f} the "
            f"white-noise ones), condition {self.condition:.3g}, misfit "
            f"{100 * self.misfit:.2f} % of the response",
        ]
        lines += self.summary_tail("k, tau and theta identified")
        return "\n".join(lines)


# ============================================================================ the model
def _grid(dt: float, span: float) -> list[tuple[float, ...]]:
    return [(tau,) for tau in lag_grid(dt, span)]


def _bounds(dt: float, span: float) -> tuple[list[float], list[float]]:
    lo, hi = lag_bounds(dt, span)
    return [lo, 0.0], [hi, span]


#: k e^(-θs)/(τs + 1): the lag's response, its (τ, θ) grid and bounds.
STRUCTURE = Structure(
    kind="foptd", shape=("tau", "theta"),
    response=lambda t, steps, p: np.asarray(lag_response(t, steps, p[0], p[1])),
    derivatives=lambda t, steps, p: lag_response(t, steps, p[0], p[1], derivatives=True),
    grid=_grid, bounds=_bounds)


# ============================================================================ verdicts
def _verdicts(fit: dict[str, float], corr: np.ndarray, dt: float, iv: dict[str, Any],
              t: np.ndarray, y: np.ndarray, steps: InputSteps) -> tuple[list[str], list[str]]:
    """The verdicts, and those of them that leave the model not identified."""
    out, blocking = [], []
    r_kt = corr[0, 1]
    for verdict in (gain_sign(fit["k"], t, y, steps, fit["rmse"]),
                    lag_beyond_record("τ", fit["tau"], t, steps, fit["theta"])):
        if verdict is not None:
            out.append(verdict)
            blocking.append(verdict)
    poor = correlated_gain(fit["k"], iv["k"], r_kt)
    if fit["settled"] < SETTLED:
        out.append(f"never settled: the data end {fit['settled']:.2g} τ after the last input "
                   f"change reaches the output (>= {SETTLED:g} τ needed); k and τ are "
                   f"correlated (r = {r_kt:.2f}): the gain is extrapolated"
                   + ("" if poor is None else f"; {poor}"))
    elif abs(r_kt) > CORRELATED:
        out.append(f"k and τ are correlated (r = {r_kt:.2f}): "
                   + ("k is still known to within the gain's interval" if poor is None else
                      f"not separately identified; {poor}"))
    if poor is not None:
        blocking.append(out[-1])
    if fit["tau"] < dt:
        out.append(f"τ = {fit['tau']:.3g} s is shorter than the sampling interval "
                   f"{dt:.3g} s: τ and θ are not separable (r = {corr[1, 2]:.2f})")
    if iv["theta"][0] <= 0.0 < fit["theta"]:
        out.append("the delay is not resolved from zero (its interval reaches 0)")
    if fit["misfit"] > MISFIT:
        out.append(f"structural misfit: the residuals have a systematic shape of "
                   f"{100 * fit['misfit']:.1f} % of the response (lag-1 autocorrelation "
                   f"{fit['lag1']:.2f}): the process is not first order plus delay (higher "
                   f"order or nonlinear); the FOPTD is an approximation")
    return out, blocking


# ============================================================================ the fit
def fit_foptd(t: Sequence[float] | np.ndarray, u: Sequence[float] | np.ndarray,
              y: Sequence[float] | np.ndarray, *, confidence: float = 0.95,
              labels: Labels | None = None, starts: int = 3, drift: bool | None = None,
              exact_timing: bool = False) -> FOPTDFit:
    """Fit k e^(-θs)/(τs + 1) to a step test.

    Parameters
    ----------
    t : array_like
        Sample times in seconds, non-decreasing (any spacing); rows at a repeated stamp
        are one instant, an input change between them a step at that instant, the
        output's readings averaged
        (:func:`~optune.identification.data.check_step_data`).
    u : array_like
        The input, held from each sample to the next (zero-order hold); any
        piecewise-constant sequence (a step anywhere, several steps, a doublet). The
        process is taken to be in steady state at u0 = u[0] before ``t[0]``.
    y : array_like
        The measured output.
    confidence : float
        Level of the intervals, in (0, 1).
    labels : Labels, optional
        How error messages name the three series (the CSV's columns).
    starts : int
        Local least-squares solutions to compute, from the best valleys in θ of a
        (τ, θ) grid (>= 1).
    drift : bool, optional
        Fit a linear drift of the output: None (default) where it is significant and
        does not trade off against k or τ
        (:func:`~optune.identification.stepfit.choose_drift`), or always / never.
    exact_timing : bool
        The input changed exactly at the logged samples (e.g. a simulated test); by
        default a change logged at t_i happened in (t_(i-1), t_i] and θ's interval
        reaches that much higher.

    Returns
    -------
    FOPTDFit

    Raises
    ------
    DataError
        The data cannot identify a model (see
        :func:`optune.identification.data.check_step_data`), or the fitted response
        does not move beyond the noise.
    ParameterError
        ``confidence`` not in (0, 1) or ``starts`` < 1.
    """
    check_options(confidence, starts, drift)
    lab = Labels() if labels is None else labels
    data = check_step_data(t, u, y, lab)
    t, u, y = data.t, data.u, data.y
    steps = input_steps(t, u, data.u0)
    e, other, notes = choose_drift(STRUCTURE, t, y, steps, drift, starts, confidence, lab)
    return _result(t, u, y, steps, e, confidence,
                   0.0 if exact_timing else timing(t, steps, data.exact), other,
                   (*data.notes, *notes))


def _result(t: np.ndarray, u: np.ndarray, y: np.ndarray, steps: InputSteps, e: Estimate,
            confidence: float, timing: float, other: Estimate | None = None,
            notes: tuple[str, ...] = ()) -> FOPTDFit:
    """The fit of estimate ``e``; ``other``: the model without the drift where the drift
    was chosen from the data, whose intervals the reported ones also cover; ``notes``:
    the data's and the drift's."""
    k, tau, theta = (float(v) for v in e.p[:3])
    diag = diagnostics(t, y, e, timing, () if other is None else (other,))
    fit_misfit = misfit(t, diag["r"], tau, diag["amplitude"])
    settled = float((t[-1] - (steps.times[-1] + theta)) / tau)
    verdicts, unidentified = _verdicts(
        {"k": k, "settled": settled, "tau": tau, "theta": theta, "misfit": fit_misfit,
         "lag1": diag["lag1"], "rmse": float(np.sqrt(np.mean(diag["r"] ** 2)))},
        diag["corr"], diag["dt"], diag["iv"], t, y, steps)
    return FOPTDFit(plant=FOPTD(k=k, tau=tau, theta=theta), misfit=fit_misfit, settled=settled,
                    verdicts=tuple(verdicts), unidentified=tuple(unidentified),
                    **fit_fields(t, u, y, steps, e, confidence, timing, other is not None,
                                 diag, notes))
