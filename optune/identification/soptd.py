"""A SOPTD model fitted to a step test: k e^(-θs)/((τ1 s + 1)(τ2 s + 1)), or with an
oscillatory pair k e^(-θs)/(τ0² s² + 2ζτ0 s + 1) where the data call for it.

The fit is that of :mod:`optune.identification.foptd` (:mod:`~.stepfit`: the grid, the
least squares, the AR(p) noise model and calibrated sandwich covariance, the drift, the
input's timing) on the second-order lag's exact response
(:func:`~optune.identification.response.second_order_response`), parametrised by the sum
of the time constants S = τ1 + τ2 and ρ = ((τ1 - τ2)/S)² = 1 - 1/ζ². In (S, ρ) the
response is smooth over every second-order shape, so the least squares move freely
between two well-separated lags, equal lags (ρ = 0) and an oscillatory pair (ρ < 0,
damping ζ >= :data:`DAMPING_MIN`); a vanishing second lag is ρ -> 1 (a FOPTD of τ = S).

Reported: the estimate with ρ > 0 as two real lags ``tau1`` >= ``tau2`` (the YAML's
``time_constants``), with ρ <= 0 as ``natural_period`` τ0 and ``damping`` ζ (the
covariance is computed in the reported parameters). The verdicts say what the data
cannot tell: a second lag not resolved from zero (the data are described as well by a
FOPTD: τ2 trades against θ), the two lags not told from an oscillatory pair (ζ's
interval reaching 1), besides the FOPTD's (never settled, delay not resolved from zero,
structural misfit). Where τ2's interval reaches 0 its upper end (and θ's lower) comes
from the profile of the sum of squares, not the Wald interval: at τ2 -> 0 a lag and a
delay have the same derivative and the Wald interval would shrink to nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import DataError
from ..model.plants import SOPTD
from .data import Labels, check_step_data
from .response import (
    EQUAL_LAGS,
    InputSteps,
    input_steps,
    lag_response,
    second_order_response,
    second_order_shape,
)
from .stepfit import (
    CORRELATED,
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
    solve,
    timing,
)

__all__ = ["DAMPING_MIN", "MIN_ROWS", "STRUCTURE", "SOPTDFit", "fit_soptd"]

#: Fewest samples a SOPTD fit accepts (five parameters and the drift).
MIN_ROWS = 20
#: Lowest damping fitted (ρ >= 1 - 1/ζ²).
DAMPING_MIN = 0.05
#: The grid's lag ratios τ2/τ1, as steps down its geometric τ grid (a ratio of about 2
#: each: τ2/τ1 about 1/2, 1/4, 1/8, 1/30), and its oscillatory dampings.
_RATIO_STEPS = (1, 2, 3, 5)
_DAMPINGS = (0.35, 0.7)
#: ρ's upper bound: τ2 = S (1 - √ρ)/2, 2.5e-7 S.
_RHO_MAX = 1.0 - 1e-6


def _grid(dt: float, span: float) -> list[tuple[float, ...]]:
    """(S, ρ) of lag pairs from a geometric τ grid (FOPTD's), and of oscillatory pairs of
    the same S."""
    taus = lag_grid(dt, span)
    out: list[tuple[float, ...]] = [
        (float(taus[i] + taus[i - j]), float(((taus[i] - taus[i - j]) /
                                              (taus[i] + taus[i - j])) ** 2))
        for i in range(taus.size) for j in _RATIO_STEPS if i - j >= 0]
    out += [(float(total), 1.0 - 1.0 / z**2) for total in taus for z in _DAMPINGS]
    return out


def _grid_responses(t: np.ndarray, steps: InputSteps, theta: float,
                    grid: list[tuple[float, ...]]) -> list[np.ndarray]:
    """:func:`second_order_response` at each (S, ρ) of ``grid``, every lag's response
    computed once."""
    lags: dict[complex, np.ndarray] = {}

    def lag(tau: complex | float) -> np.ndarray:
        key = complex(float(f"{np.real(tau):.12g}"), float(f"{np.imag(tau):.12g}"))
        if key not in lags:
            lags[key] = np.asarray(lag_response(t, steps, tau, theta))
        return lags[key]

    out = []
    for total, rho in grid:
        tau1, tau2 = second_order_shape(total, rho)
        x1 = lag(tau1)
        x2 = np.conj(x1) if rho < 0.0 else lag(tau2)
        out.append(((tau1 * x1 - tau2 * x2) / (tau1 - tau2)).real)
    return out


def _bounds(dt: float, span: float) -> tuple[list[float], list[float]]:
    lo, hi = lag_bounds(dt, span)
    return [lo, 1.0 - 1.0 / DAMPING_MIN**2, 0.0], [2.0 * hi, _RHO_MAX, span]


def _reported(shape: np.ndarray) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """(S, ρ, θ) as (τ1, τ2, θ) for ρ > 0, else (τ0, ζ, θ); M = ∂(S, ρ, θ)/∂reported."""
    total, rho, theta = (float(v) for v in shape)
    if rho >= EQUAL_LAGS:     # two real lags (their coordinates are singular at ρ = 0)
        tau1, tau2 = (float(np.real(v)) for v in second_order_shape(total, rho))
        r = np.sqrt(rho)
        M = np.array([[1.0, 1.0, 0.0],
                      [4.0 * r * tau2 / total**2, -4.0 * r * tau1 / total**2, 0.0],
                      [0.0, 0.0, 1.0]])
        return ("tau1", "tau2", "theta"), np.array([tau1, tau2, theta]), M
    zeta = 1.0 / np.sqrt(1.0 - rho)
    tau0 = total / (2.0 * zeta)
    M = np.array([[2.0 * zeta, 2.0 * tau0, 0.0], [0.0, 2.0 / zeta**3, 0.0], [0.0, 0.0, 1.0]])
    return ("natural_period", "damping", "theta"), np.array([tau0, zeta, theta]), M


#: The second-order lag in (S, ρ, θ), reported as two lags or a period and damping.
STRUCTURE = Structure(
    kind="soptd", shape=("total", "rho", "theta"),
    response=lambda t, steps, p: np.asarray(second_order_response(t, steps, p[0], p[1], p[2])),
    derivatives=lambda t, steps, p: second_order_response(t, steps, p[0], p[1], p[2],
                                                          derivatives=True),
    grid=_grid, bounds=_bounds, reported=_reported, grid_responses=_grid_responses)


@dataclass(frozen=True)
class SOPTDFit(StepFit):
    """A SOPTD model fitted to a step test (the fields of
    :class:`~optune.identification.stepfit.StepFit`).

    ``plant`` is the fitted :class:`~optune.model.plants.SOPTD`: two real lags
    (``parameters`` k, tau1, tau2, theta, y0) or a natural period and damping < 1 (k,
    natural_period, damping, theta, y0), and the drift where fitted. ``settled`` counts
    the slowest decay time (τ1, or τ0/ζ), ``misfit`` smooths over (τ1 + τ2)/4.
    """

    plant: SOPTD


def _rho_interval(e: Estimate) -> tuple[float, float]:
    """ρ's interval (delta method) from the two lags' covariance."""
    i1, i2 = e.index("tau1"), e.index("tau2")
    t1, t2 = e.p[i1], e.p[i2]
    total = t1 + t2
    r = (t1 - t2) / total
    g = np.array([4.0 * r * t2 / total**2, -4.0 * r * t1 / total**2])
    c = e.cov[np.ix_([i1, i2], [i1, i2])]
    sd = float(np.sqrt(max(g @ c @ g, 0.0)))
    return r * r - e.q * sd, r * r + e.q * sd


def _verdicts(plant: SOPTD, e: Estimate, diag: dict, settled: float, slow: float,
              fit_misfit: float, t: np.ndarray, y: np.ndarray, steps: InputSteps
              ) -> tuple[list[str], list[str]]:
    """The verdicts, and those of them that leave the model not identified."""
    out, blocking = [], []
    corr, iv = diag["corr"], diag["iv"]
    real = plant.time_constants is not None
    slow_name = "tau1" if real else "natural_period"
    i_slow = e.index(slow_name)
    r_k = corr[0, i_slow]
    rmse = float(np.sqrt(np.mean(diag["r"] ** 2)))
    for verdict in (gain_sign(plant.k, t, y, steps, rmse),
                    lag_beyond_record("tau1" if real else "the decay time tau0/zeta", slow, t,
                                      steps, plant.theta)):
        if verdict is not None:
            out.append(verdict)
            blocking.append(verdict)
    poor = correlated_gain(plant.k, iv["k"], r_k)
    if settled < SETTLED:
        out.append(f"never settled: the data end {settled:.2g} slowest time constants "
                   f"({slow:.3g} s) after the last input change reaches the output "
                   f"(>= {SETTLED:g} needed); k and {slow_name} are correlated (r = "
                   f"{r_k:.2f}): the gain is extrapolated" + ("" if poor is None else
                                                               f"; {poor}"))
    elif abs(r_k) > CORRELATED:
        out.append(f"k and {slow_name} are correlated (r = {r_k:.2f}): "
                   + ("k is still known to within the gain's interval" if poor is None else
                      f"not separately identified; {poor}"))
    if poor is not None:
        blocking.append(out[-1])
    i_theta = e.index("theta")
    if real:
        i2 = e.index("tau2")
        tau2 = float(e.p[i2])
        if iv["tau2"][0] <= 0.0:
            out.append(f"tau2 is not resolved from zero (its interval reaches 0; r(tau2, "
                       f"theta) = {corr[i2, i_theta]:.2f}): the data do not tell a second lag "
                       "from a longer delay; a FOPTD describes them as well")
        else:
            if _rho_interval(e)[0] <= 0.0:
                out.append("the two lags are not told apart from equal lags or an "
                           f"oscillatory pair (r(tau1, tau2) = {corr[e.index('tau1'), i2]:.2f}; "
                           "damping's interval reaches 1)")
            if tau2 < diag["dt"]:
                out.append(f"tau2 = {tau2:.3g} s is shorter than the sampling interval "
                           f"{diag['dt']:.3g} s: tau2 and theta are not separable (r = "
                           f"{corr[i2, i_theta]:.2f})")
    elif iv["damping"][1] >= 1.0:
        out.append(f"damping's interval reaches 1 ([{iv['damping'][0]:.3g}, "
                   f"{iv['damping'][1]:.3g}]): the data do not tell an oscillatory pair from "
                   "two real lags")
    if iv["theta"][0] <= 0.0 < plant.theta:
        out.append("the delay is not resolved from zero (its interval reaches 0)")
    if fit_misfit > MISFIT:
        out.append(f"structural misfit: the residuals have a systematic shape of "
                   f"{100 * fit_misfit:.1f} % of the response (lag-1 autocorrelation "
                   f"{diag['lag1']:.2f}): the process is not second order plus delay (higher "
                   f"order or nonlinear); the SOPTD is an approximation")
    return out, blocking


def _fixed_lag(tau2: float) -> Structure:
    """Two lags, the second fixed at ``tau2``: shape (τ1, θ)."""
    def response(t: np.ndarray, steps: InputSteps, p: np.ndarray) -> np.ndarray:
        x1 = np.asarray(lag_response(t, steps, p[0], p[1]))
        x2 = np.asarray(lag_response(t, steps, tau2, p[1]))
        return (p[0] * x1 - tau2 * x2) / (p[0] - tau2)

    def derivatives(t: np.ndarray, steps: InputSteps, p: np.ndarray) -> tuple[np.ndarray, ...]:
        x1, d1, h1 = lag_response(t, steps, p[0], p[1], derivatives=True)
        x2, _, h2 = lag_response(t, steps, tau2, p[1], derivatives=True)
        x = (p[0] * x1 - tau2 * x2) / (p[0] - tau2)
        return x, (x1 + p[0] * d1 - x) / (p[0] - tau2), (p[0] * h1 - tau2 * h2) / (p[0] - tau2)

    return Structure(kind="soptd", shape=("tau1", "theta"), response=response,
                     derivatives=derivatives, grid=lambda dt, span: [],
                     bounds=lambda dt, span: ([tau2 * (1.0 + 1e-6), 0.0],
                                              [2.0 * lag_bounds(dt, span)[1], span]))


def _tau2_profile(t: np.ndarray, y: np.ndarray, steps: InputSteps, e: Estimate
                  ) -> tuple[float, float] | None:
    """Where τ2's interval reaches 0, its upper end from the profile of the sum of
    squares: the largest τ2 (with the other parameters refitted, θ trading for it) whose
    sum of squares exceeds the least one by no more than q² σ² w² (w: θ's widening for
    correlated noise, the Wald interval's own calibration); and θ there. At τ2 -> 0 the
    τ2 and θ columns of the Jacobian coincide and the Wald interval says nothing."""
    i2, ith, i1 = e.index("tau2"), e.index("theta"), e.index("tau1")
    if e.p[i2] - e.q * e.se[i2] > 0.0:
        return None
    span = t[-1] - t[0]
    dt = float(np.median(np.diff(t)))
    r = y - e.fitted
    least = float(r @ r)
    widening = e.se[ith] / e.white[ith] if e.white[ith] > 0.0 else 1.0
    limit = (e.q * e.noise.sigma * widening) ** 2
    rest = [j for j in range(e.p.size) if j not in (i1, i2, ith)]    # k, y0 (, drift)
    tau1, tau2, theta = (float(e.p[j]) for j in (i1, i2, ith))

    def rise(c: float) -> tuple[float, float]:
        s = _fixed_lag(c)
        lo, hi = s.bounds(dt, span)
        p0 = np.array([e.p[0], max(tau1, 2.0 * c), max(theta + tau2 - c, 0.0),
                       *e.p[rest[1:]]])
        bounds = (np.array([-np.inf, *lo, *[-np.inf] * (len(rest) - 1)]),
                  np.array([np.inf, *hi, *[np.inf] * (len(rest) - 1)]))
        p, sse = solve(s, p0, t, y, steps, bounds)
        return sse - least, float(p[2])

    below, theta_below, above = tau2, theta, None
    c = max(2.0 * tau2, dt)
    while c < tau1:                    # double up to the first lag, then bisect
        d, th = rise(c)
        if d > limit:
            above = c
            break
        below, theta_below = c, th
        c *= 2.0
    if above is None:
        return max(below, tau2), theta_below
    for _ in range(8):
        mid = 0.5 * (below + above)
        d, th = rise(mid)
        if d > limit:
            above = mid
        else:
            below, theta_below = mid, th
    return below, theta_below


def _result(t: np.ndarray, u: np.ndarray, y: np.ndarray, steps: InputSteps, e: Estimate,
            confidence: float, timing: float, other: Estimate | None,
            notes: tuple[str, ...] = ()) -> SOPTDFit:
    p = e.p
    k, theta = float(p[0]), float(p[e.index("theta")])
    if "tau1" in e.names:
        tau1, tau2 = float(p[1]), float(p[2])
        plant = SOPTD(k, (tau1, tau2), delay=theta)
        total, slow = tau1 + tau2, tau1
    else:
        tau0, zeta = float(p[1]), float(p[2])
        plant = SOPTD(k, natural_period=tau0, damping=zeta, delay=theta)
        total, slow = 2.0 * zeta * tau0, tau0 / zeta
    diag = diagnostics(t, y, e, timing, () if other is None else (other,))
    profile = _tau2_profile(t, y, steps, e) if "tau2" in e.names else None
    if profile is not None:        # τ2 reaches 0: its upper end and θ's lower from the profile
        for key in ("noise_iv", "iv"):
            iv = diag[key]
            iv["tau2"] = (iv["tau2"][0], max(iv["tau2"][1], profile[0]))
            iv["theta"] = (min(iv["theta"][0], profile[1]), iv["theta"][1])
    fit_misfit = misfit(t, diag["r"], total, diag["amplitude"])
    settled = float((t[-1] - (steps.times[-1] + theta)) / slow)
    verdicts, unidentified = _verdicts(plant, e, diag, settled, slow, fit_misfit, t, y, steps)
    return SOPTDFit(plant=plant, misfit=fit_misfit, settled=settled, verdicts=tuple(verdicts),
                    unidentified=tuple(unidentified),
                    **fit_fields(t, u, y, steps, e, confidence, timing, other is not None,
                                 diag, notes))


def fit_soptd(t: Sequence[float] | np.ndarray, u: Sequence[float] | np.ndarray,
              y: Sequence[float] | np.ndarray, *, confidence: float = 0.95,
              labels: Labels | None = None, starts: int = 3, drift: bool | None = None,
              exact_timing: bool = False) -> SOPTDFit:
    """Fit k e^(-θs)/((τ1 s + 1)(τ2 s + 1)) (or an oscillatory pair) to a step test.

    Parameters
    ----------
    t, u, y, confidence, labels, starts, drift, exact_timing
        As :func:`~optune.identification.foptd.fit_foptd` (the grid is over (S, ρ, θ)).

    Returns
    -------
    SOPTDFit

    Raises
    ------
    DataError
        The data cannot identify a model (see
        :func:`optune.identification.data.check_step_data`), fewer than
        :data:`MIN_ROWS` samples, or the fitted response does not move beyond the noise.
    ParameterError
        ``confidence`` not in (0, 1) or ``starts`` < 1.
    """
    check_options(confidence, starts, drift)
    lab = Labels() if labels is None else labels
    data = check_step_data(t, u, y, lab)
    t, u, y = data.t, data.u, data.y
    if t.size < MIN_ROWS:
        raise DataError(f"column '{lab.time}': {t.size} rows, at least {MIN_ROWS} are needed "
                        "for a SOPTD")
    steps = input_steps(t, u, data.u0)
    e, other, notes = choose_drift(STRUCTURE, t, y, steps, drift, starts, confidence, lab)
    return _result(t, u, y, steps, e, confidence,
                   0.0 if exact_timing else timing(t, steps, data.exact), other,
                   (*data.notes, *notes))
