"""An IPTD model fitted to a step or pulse test of an integrating process: k e^(-θs)/s,
or with a lag k e^(-θs)/(s (τs + 1)); k is the velocity gain (output units per input
unit and second: the slope of the ramp per unit step).

The fit is that of :mod:`optune.identification.foptd` (:mod:`~.stepfit`) on the
integrator's exact response to the held input
(:func:`~optune.identification.response.integrator_response`): y = y0 + k x(t) +
d (t - t_0). An integrating process is rarely balanced before a test: the input u0 it
starts from is not the one that holds the output still, and the output ramps at a slope
d = k (u0 - u_balance) already. That slope is the drift term, fitted by default
(``drift=True``: leaving out a slope the noise hides would put all of it into k). The
samples before the first change reaching the output measure it: a test logged from the
step on leaves d and k correlated (a verdict says so; ``drift=False`` asserts a
balanced start).

The lag (``lag=None``) is fitted as well and kept where significant (its interval
excluding 0): a lag shorter than the sampling interval, or one the curvature of the ramp
does not show, is indistinguishable from more delay and is left out; the delay of the
fit without it is then θ + τ, and the intervals also cover the fit with the lag.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..model.plants import IPTD
from .data import Labels, check_step_data
from .response import InputSteps, input_steps, integrator_response
from .stepfit import (
    CORRELATED,
    DRIFT,
    IMPRECISE,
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

__all__ = ["IMPRECISE", "STRUCTURE", "LAG_STRUCTURE", "IPTDFit", "fit_iptd"]

def _lag_grid(dt: float, span: float) -> list[tuple[float, ...]]:
    return [(tau,) for tau in lag_grid(dt, span)]


def _lag_bounds(dt: float, span: float) -> tuple[list[float], list[float]]:
    lo, hi = lag_bounds(dt, span)
    return [lo, 0.0], [hi, span]


#: k e^(-θs)/s: the ramp, its θ grid.
STRUCTURE = Structure(
    kind="iptd", shape=("theta",),
    response=lambda t, steps, p: np.asarray(integrator_response(t, steps, p[0])),
    derivatives=lambda t, steps, p: integrator_response(t, steps, p[0], derivatives=True),
    grid=lambda dt, span: [()],
    bounds=lambda dt, span: ([0.0], [span]))

#: k e^(-θs)/(s (τs + 1)): the lagged ramp, its (τ, θ) grid.
LAG_STRUCTURE = Structure(
    kind="iptd", shape=("tau", "theta"),
    response=lambda t, steps, p: np.asarray(integrator_response(t, steps, p[1], p[0])),
    derivatives=lambda t, steps, p: integrator_response(t, steps, p[1], p[0],
                                                        derivatives=True),
    grid=_lag_grid, bounds=_lag_bounds)


@dataclass(frozen=True)
class IPTDFit(StepFit):
    """An IPTD model fitted to a step test (the fields of
    :class:`~optune.identification.stepfit.StepFit`).

    ``plant`` is the fitted :class:`~optune.model.plants.IPTD` (``parameters`` k, theta,
    y0, or k, tau, theta, y0 with the lag; and the drift, the output's slope before the
    test, where fitted). ``settled`` counts lags τ after the last change reaches the
    output (inf without a lag); ``misfit`` smooths over max(τ + θ, span/10)/4.
    ``lag_chosen``: the lag was fitted because it is significant; ``lag_covered``: it
    was not, and the intervals also cover the fit with it (``lag=None``).
    """

    plant: IPTD
    lag_chosen: bool = False
    lag_covered: bool = False

    def summary(self) -> str:
        """The fit as a few lines of text (what ``optune fit`` prints)."""
        lines = super().summary().split("\n")
        at = next(i for i, ln in enumerate(lines) if ln.startswith("  verdict:"))
        if self.lag_chosen:
            lines.insert(at, "  a lag is significant and fitted")
        elif self.lag_covered:
            lines.insert(at, "  a lag is not significant and left out; the intervals also "
                             "cover the fit with it")
        return "\n".join(lines)


def _sse(y: np.ndarray, e: Estimate) -> float:
    r = y - e.fitted
    return float(r @ r)


def _verdicts(plant: IPTD, e: Estimate, diag: dict, settled: float, fit_misfit: float,
              t: np.ndarray, y: np.ndarray, steps: InputSteps) -> tuple[list[str], list[str]]:
    """The verdicts, and those of them that leave the model not identified."""
    out, blocking = [], []
    corr, iv = diag["corr"], diag["iv"]
    i_theta = e.index("theta")
    rmse = float(np.sqrt(np.mean(diag["r"] ** 2)))
    sign = gain_sign(plant.k, t, y, steps, rmse, integrating=True)
    if sign is not None:
        out.append(sign)
        blocking.append(sign)
    if plant.time_constant is not None:
        i_tau = e.index("tau")
        r_k = corr[0, i_tau]
        beyond = lag_beyond_record("τ", plant.time_constant, t, steps, plant.theta)
        if beyond is not None:
            out.append(beyond)
            blocking.append(beyond)
        poor = correlated_gain(plant.k, iv["k"], r_k)
        if settled < SETTLED:
            out.append(f"the ramp never straightens: the data end {settled:.2g} τ after the "
                       f"last input change reaches the output (>= {SETTLED:g} τ needed); k "
                       f"and τ are correlated (r = {r_k:.2f}): the slope is extrapolated"
                       + ("" if poor is None else f"; {poor}"))
        elif abs(r_k) > CORRELATED:
            out.append(f"k and τ are correlated (r = {r_k:.2f}): "
                       + ("k is still known to within the gain's interval" if poor is None
                          else f"not separately identified; {poor}"))
        if poor is not None:
            blocking.append(out[-1])
        if plant.time_constant < diag["dt"]:
            out.append(f"τ = {plant.time_constant:.3g} s is shorter than the sampling interval "
                       f"{diag['dt']:.3g} s: τ and θ are not separable (r = "
                       f"{corr[i_tau, i_theta]:.2f})")
    if DRIFT in e.names:
        # k and the slope before the test are always strongly correlated (k is the change
        # of slope): a verdict where that leaves k poorly known
        r_d = corr[0, e.index(DRIFT)]
        poor = correlated_gain(plant.k, iv["k"], r_d)
        if poor is not None:
            out.append(f"k and the drift (the output's slope before the test) are correlated "
                       f"(r = {r_d:.3f}): {poor}; log the output at the initial input for "
                       "longer before the test")
            blocking.append(out[-1])
    if iv["theta"][0] <= 0.0 < plant.theta:
        out.append("the delay is not resolved from zero (its interval reaches 0)")
    if fit_misfit > MISFIT:
        out.append(f"structural misfit: the residuals have a systematic shape of "
                   f"{100 * fit_misfit:.1f} % of the response (lag-1 autocorrelation "
                   f"{diag['lag1']:.2f}): the process is not integrating plus delay (a "
                   "self-regulating process levels off: a FOPTD or SOPTD may fit); the IPTD "
                   "is an approximation")
    return out, blocking


def _result(t: np.ndarray, u: np.ndarray, y: np.ndarray, steps: InputSteps, e: Estimate,
            confidence: float, timing: float, covers: list[Estimate], drift_chosen: bool,
            lag_chosen: bool, lag_covered: bool, notes: tuple[str, ...] = ()) -> IPTDFit:
    k, theta = float(e.p[0]), float(e.p[e.index("theta")])
    tau = float(e.p[e.index("tau")]) if "tau" in e.names else None
    plant = IPTD(k, theta, time_constant=tau)
    diag = diagnostics(t, y, e, timing, covers)
    scale = max((tau or 0.0) + theta, (t[-1] - t[0]) / 10.0)
    fit_misfit = misfit(t, diag["r"], scale, diag["amplitude"])
    settled = (float((t[-1] - (steps.times[-1] + theta)) / tau) if tau is not None
               else float("inf"))
    verdicts, unidentified = _verdicts(plant, e, diag, settled, fit_misfit, t, y, steps)
    return IPTDFit(plant=plant, misfit=fit_misfit, settled=settled, verdicts=tuple(verdicts),
                   unidentified=tuple(unidentified), lag_chosen=lag_chosen,
                   lag_covered=lag_covered,
                   **fit_fields(t, u, y, steps, e, confidence, timing, drift_chosen, diag,
                                notes))


def fit_iptd(t: Sequence[float] | np.ndarray, u: Sequence[float] | np.ndarray,
             y: Sequence[float] | np.ndarray, *, confidence: float = 0.95,
             labels: Labels | None = None, starts: int = 3, drift: bool | None = True,
             lag: bool | None = None, exact_timing: bool = False) -> IPTDFit:
    """Fit k e^(-θs)/s (or k e^(-θs)/(s (τs + 1))) to a step or pulse test.

    Parameters
    ----------
    t, u, y, confidence, labels, starts, exact_timing
        As :func:`~optune.identification.foptd.fit_foptd`; y0 is the output at ``t[0]``
        (the process need not be at rest).
    drift : bool, optional
        Fit the output's slope before the test (an unbalanced initial input): always
        (default: leaving out a slope the noise hides biases k by all of it), never (the
        process was balanced), or None: where significant, as the FOPTD's drift.
    lag : bool, optional
        Fit a lag τ: None (default) where significant, the intervals of a fit without it
        then covering those of the fit with it (a lag the data do not show still moves
        θ); or always / never.

    Returns
    -------
    IPTDFit

    Raises
    ------
    DataError
        The data cannot identify a model, or the fitted response does not move beyond
        the noise.
    ParameterError
        ``confidence`` not in (0, 1), ``starts`` < 1, ``drift`` or ``lag`` not a bool or
        None.
    """
    check_options(confidence, starts, drift)
    if lag is not None and not isinstance(lag, bool):
        raise ParameterError(f"lag: must be True, False or None (automatic), got {lag!r}")
    lab = Labels() if labels is None else labels
    data = check_step_data(t, u, y, lab)
    t, u, y = data.t, data.u, data.y
    steps = input_steps(t, u, data.u0)
    structures = [LAG_STRUCTURE] if lag else [STRUCTURE] if lag is False else [
        STRUCTURE, LAG_STRUCTURE]
    fits = [choose_drift(s, t, y, steps, drift, starts, confidence, lab) for s in structures]
    e, other, notes = fits[0]
    covers = [] if other is None else [other]
    lag_chosen = lag_covered = False
    if lag is None:
        with_lag, other_lag, _ = fits[1]
        i = with_lag.index("tau")
        gain = _sse(y, e) - _sse(y, with_lag)       # what the lag explains beyond round-off
        visible = gain > 1e-18 * t.size * float(np.ptp(y)) ** 2
        if visible and with_lag.p[i] > with_lag.q * with_lag.se[i]:   # its interval excludes 0
            e, other, notes = fits[1]
            covers, lag_chosen = ([] if other is None else [other]), True
        else:                                             # not shown, not ruled out either
            covers += [with_lag] + ([] if other_lag is None else [other_lag])
            lag_covered = True
    return _result(t, u, y, steps, e, confidence,
                   0.0 if exact_timing else timing(t, steps, data.exact), covers,
                   other is not None, lag_chosen, lag_covered, (*data.notes, *notes))
