"""What every step-test fit shares: the least squares, the starts, the honest covariance.

A model structure (:class:`Structure`) is y = y0 + k x(t; shape) (+ d (t - t_0)), x the
unit-gain response to the held input (:mod:`optune.identification.response`) with the
delay θ the last shape parameter: the FOPTD's (τ, θ), the SOPTD's (S, ρ, θ), the IPTD's
(θ) or (τ, θ). For each, the same steps:

1. a grid over the shape, k and y0 (and the drift) solved linearly at each point, the
   best point of each θ valley a start (:func:`starts`);
2. bounded least squares from each start (analytic Jacobian), the best kept
   (:func:`estimate`);
3. the Jacobian in the reported parameters (the structure's ``reported`` map: the
   SOPTD is fitted in (S, ρ) and reported as two lags or a natural period and damping),
   the residuals' AR(p) model and the calibrated sandwich covariance, Student's t on
   the effective number of samples (:mod:`optune.identification.noise`);
4. the drift: fitted and kept where significant and not trading off against k or a
   lag, the intervals then covering the fit without it (:func:`choose_drift`);
5. θ's interval widened by the input's timing (:func:`timing`), the intervals cut at
   the parameters' domain (:data:`NONNEGATIVE`);
6. the verdicts that leave the model not identified (:func:`gain_sign`,
   :func:`lag_beyond_record`, :func:`correlated_gain`): ``StepFit.unidentified``.

:class:`StepFit` is the fitted model with its intervals and diagnostics (the FOPTD's
:class:`~optune.identification.foptd.FOPTDFit` is one).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import t as student_t

from ..errors import DataError, ParameterError
from ..model.plants import FOPTD, IPTD, SOPTD
from .data import Labels, noise_level
from .noise import NoiseModel, autocorrelation, calibrated_covariance, fit_noise, gram_inverse
from .response import InputSteps

__all__ = ["DRIFT", "CORRELATED", "IMPRECISE", "LAGS", "MISFIT", "MOVES", "NONNEGATIVE",
           "SETTLED", "Estimate", "StepFit", "Structure", "check_options", "choose_drift",
           "correlated_gain", "diagnostics", "estimate", "fit_fields", "gain_sign",
           "lag_bounds", "lag_grid", "lag_beyond_record", "misfit", "solve", "starts",
           "timing"]

#: The drift's name, after the other parameters where it is fitted (output units per s).
DRIFT = "drift"
#: Time constants after the last input change below which the response has not settled.
SETTLED = 3.0
#: |correlation| above which two parameters are reported as not separately identified.
CORRELATED = 0.95
#: Systematic residual (a moving average over a quarter of the model's time scale), as
#: a fraction of the response's span, above which the structure is reported as not
#: fitting the process.
MISFIT = 0.02
#: The fitted response must span this many noise standard deviations.
MOVES = 3.0
#: Half-width of k's interval, relative to k, above which a k correlated (beyond
#: :data:`CORRELATED`) with another parameter is not identified.
IMPRECISE = 0.1
#: The lags (and a period, a damping): what a drift must not trade off against, with k.
LAGS: tuple[str, ...] = ("tau", "tau1", "tau2", "natural_period", "damping")
#: Parameters whose domain ends at 0 (a delay >= 0, the lags, a period and a damping
#: > 0): their intervals are cut there. The truth lies in the domain, so the cut never
#: excludes it: the coverage is the Wald interval's.
NONNEGATIVE = frozenset(("theta", *LAGS))

#: Shape of a structure's response function: (t, steps, shape) -> x.
Response = Callable[[np.ndarray, InputSteps, Any], np.ndarray]
#: ... and of its derivatives: (t, steps, shape) -> (x, dx/dshape_0, ...).
Derivatives = Callable[[np.ndarray, InputSteps, Any], Any]


def lag_grid(dt: float, span: float) -> np.ndarray:
    """The grid's time constants: 14 from a quarter sample (or span/10⁴) to twice the
    span, geometric (a ratio of about 2 for a few hundred samples)."""
    return np.geomspace(max(dt / 4.0, span * 1e-4), 2.0 * span, 14)


def lag_bounds(dt: float, span: float) -> tuple[float, float]:
    """A fitted time constant's bounds: a thousandth of a sample to 100 spans."""
    return min(dt, span) * 1e-3, 100.0 * span


@dataclass(frozen=True)
class Structure:
    """A model y = y0 + k x(t; shape) (+ d (t - t_0)) to fit to a step test.

    Parameters
    ----------
    kind : str
        ``foptd``, ``soptd``, ``iptd``.
    shape : tuple of str
        The shape parameters fitted by least squares, the delay ``theta`` last.
    response, derivatives : callable
        x(t; shape), and (x, dx/dshape_0, ...), for the input's changes.
    grid : callable
        (dt, span) -> the grid of the shape parameters before θ (a list of tuples; θ
        has its own grid, the same for every structure).
    bounds : callable
        (dt, span) -> (lower, upper) bounds of the shape parameters.
    reported : callable, optional
        shape -> (names, values, M): the shape as reported, with M[i, j] =
        ∂shape_i/∂reported_j (the Jacobian in the reported parameters is J M); None:
        reported as fitted.
    grid_responses : callable, optional
        (t, steps, θ, grid) -> the responses x at every grid point for this θ (a faster
        equivalent of ``response`` at each: shared terms computed once).
    """

    kind: str
    shape: tuple[str, ...]
    response: Response
    derivatives: Derivatives
    grid: Callable[[float, float], list[tuple[float, ...]]]
    bounds: Callable[[float, float], tuple[list[float], list[float]]]
    reported: Callable[[np.ndarray], tuple[tuple[str, ...], np.ndarray, np.ndarray]] | None = (
        None)
    grid_responses: Callable[[np.ndarray, InputSteps, float, list[tuple[float, ...]]],
                             list[np.ndarray]] | None = None

    @property
    def size(self) -> int:
        """Parameters without the drift: k, the shape, y0."""
        return len(self.shape) + 2


# ============================================================================ the result
@dataclass(frozen=True)
class StepFit:
    """A model fitted to a step test (the fields every structure has).

    Parameters
    ----------
    plant : FOPTD, SOPTD or IPTD
        The fitted model (k in output units per input unit, for an IPTD per input unit
        and second; time constants and θ in s).
    y0, u0 : float
        The initial state: y0 estimated, u0 the input's first sample.
    standard_errors : Mapping[str, float]
        Of ``parameters`` (honest: see ``noise``).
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
        The fitted parameters (k, the shape, y0, and :data:`DRIFT` where fitted).
    drift : float
        The fitted drift of the output, output units per s (0 when not fitted).
    drift_chosen : bool
        The drift was chosen from the data (``drift=None`` and significant): the
        intervals also cover those of the fit without it.
    timing : float
        How much later than logged the input may have changed (s), 0 with
        ``exact_timing``.
    misfit : float
        The largest systematic residual over the response's span.
    settled : float
        Slowest time constants between the last input change reaching the output and
        the end (inf: nothing to settle).
    verdicts : tuple of str
        What the data cannot identify, or where the model does not fit.
    unidentified : tuple of str
        The verdicts that leave the model not identified (a subset of ``verdicts``):
        the gain's sign against the data's steady change, a lag slower than the record
        can show, k not separated from a lag or the drift and imprecise. Such a model
        is no plant to tune (``optune fit`` writes no config.yaml for it).
    notes : tuple of str
        How the data were read (repeated time stamps), the drift's choice, intervals
        cut at a parameter's domain.
    t, u, y, fitted : ndarray
        The data and the fitted response at the samples (one per distinct time stamp).
    starts : int
        Local least-squares solutions computed.
    """

    plant: FOPTD | SOPTD | IPTD
    y0: float
    u0: float
    standard_errors: Mapping[str, float]
    intervals: Mapping[str, tuple[float, float]]
    confidence: float
    rmse: float
    r2: float
    residual_lag1: float
    noise: NoiseModel
    widening: float
    condition: float
    correlation: np.ndarray = field(compare=False, repr=False)
    noise_intervals: Mapping[str, tuple[float, float]] = field(
        default_factory=lambda: MappingProxyType({}))
    parameters: tuple[str, ...] = ()
    drift: float = 0.0
    drift_chosen: bool = False
    timing: float = 0.0
    misfit: float = 0.0
    settled: float = float("inf")
    verdicts: tuple[str, ...] = ()
    unidentified: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    t: np.ndarray = field(default_factory=lambda: np.zeros(0), compare=False, repr=False)
    u: np.ndarray = field(default_factory=lambda: np.zeros(0), compare=False, repr=False)
    y: np.ndarray = field(default_factory=lambda: np.zeros(0), compare=False, repr=False)
    fitted: np.ndarray = field(default_factory=lambda: np.zeros(0), compare=False,
                               repr=False)
    starts: int = 1

    #: Units of each parameter in :meth:`summary` (after the value).
    UNITS: ClassVar[dict[str, str]] = {
        "k": " (output/input)", "tau": " s", "tau1": " s", "tau2": " s",
        "natural_period": " s", "damping": "", "theta": " s", "y0": "",
        DRIFT: " output units/s"}

    @property
    def model(self) -> str:
        """The structure: ``foptd``, ``soptd`` or ``iptd``."""
        return str(self.plant.kind)

    @property
    def identified(self) -> bool:
        """No verdict leaves the model not identified (``unidentified`` is empty)."""
        return not self.unidentified

    @property
    def residuals(self) -> np.ndarray:
        """y - fitted."""
        return self.y - self.fitted

    def value(self, name: str) -> float:
        """The fitted value of parameter ``name`` (one of ``parameters``)."""
        p = self.plant
        if name == "y0":
            return self.y0
        if name == DRIFT:
            return self.drift
        if name == "k":
            return p.k
        if name == "theta":
            return p.theta
        if isinstance(p, SOPTD):
            if name in ("tau1", "tau2") and p.time_constants is not None:
                return p.time_constants[0 if name == "tau1" else 1]
            if name == "natural_period" and p.natural_period is not None:
                return p.natural_period
            if name == "damping" and p.damping is not None:
                return p.damping
        if isinstance(p, IPTD) and name == "tau" and p.time_constant is not None:
            return p.time_constant
        if isinstance(p, FOPTD) and name == "tau":   # the fits name the one lag tau
            return p.tau
        raise ParameterError(f"name: not a parameter of this fit ({', '.join(self.parameters)}), "
                             f"got {name!r}")

    def summary(self) -> str:
        """The fit as a few lines of text (what ``optune fit`` prints)."""
        se, iv = self.standard_errors, self.intervals
        pct = f"{100 * self.confidence:g} %"
        units = dict(self.UNITS)
        if self.plant.integrating:
            units["k"] = " (output/input/s)"

        def row(key: str) -> str:
            lo, hi = iv[key]
            label = "period" if key == "natural_period" else key
            return (f"  {label:<7} = {self.value(key):<10.5g} ± {se[key]:<9.3g} {pct} "
                    f"interval [{lo:.5g}, {hi:.5g}]{units[key]}")

        noise = ("white" if self.noise.order == 0 else
                 f"AR({self.noise.order}), φ1 = {self.noise.ar[0]:.3f}")
        lines = [
            f"{self.model.upper()} fit: {self.plant.describe()}, from y0 = {self.y0:.5g}, "
            f"u0 = {self.u0:.5g} ({self.t.size} samples)",
            *(row(key) for key in self.parameters),
            f"  RMSE {self.rmse:.4g}, R² {self.r2:.6f}, residual lag-1 autocorrelation "
            f"{self.residual_lag1:.3f} (noise {noise}: intervals ×{self.widening:.2f} the "
            f"white-noise ones), condition {self.condition:.3g}, misfit "
            f"{100 * self.misfit:.2f} % of the response",
        ]
        named = [k for k in self.parameters if k not in ("y0", DRIFT)]
        lines += self.summary_tail(f"{', '.join(named[:-1])} and {named[-1]} identified")
        return "\n".join(lines)

    def summary_tail(self, identified: str) -> list[str]:
        """The summary's last lines, every structure's alike: the drift, the input's
        timing, the notes, the verdicts (``identified``: the verdict where there is
        none), and whether the model is identified."""
        lines = []
        if self.drift_chosen:
            lines.append("  a drift of the output is significant and fitted; the intervals "
                         "also cover the fit without it")
        if self.timing > 0.0:
            lines.append(f"  the input's changes are known to {self.timing:.3g} s (a sample): "
                         f"theta's interval reaches {self.timing:.3g} s higher")
        lines += [f"  note: {n}" for n in self.notes]
        if self.verdicts:
            lines += [f"  verdict: {v}" for v in self.verdicts]
        else:
            lines.append(f"  verdict: {identified}")
        if self.unidentified:
            lines.append(f"  NOT IDENTIFIED ({len(self.unidentified)} of the verdicts): the "
                         "fitted model is no plant to tune")
        return lines


# ============================================================================ the model
def _model(s: Structure, p: np.ndarray, t: np.ndarray, steps: InputSteps) -> np.ndarray:
    """y0 + k x(t; shape) (+ d (t - t_0) where p holds a drift d)."""
    n = s.size
    y = p[n - 1] + p[0] * np.asarray(s.response(t, steps, p[1:n - 1]))
    return y + p[n] * (t - t[0]) if p.size > n else y


def _jacobian(s: Structure, p: np.ndarray, t: np.ndarray, steps: InputSteps) -> np.ndarray:
    n = s.size
    x, *dx = s.derivatives(t, steps, p[1:n - 1])
    k = p[0]
    cols = [x, *(k * d for d in dx), np.ones_like(t)]
    return np.column_stack(cols + [t - t[0]] if p.size > n else cols)


def _linear(x: np.ndarray, y: np.ndarray, ramp: np.ndarray | None = None
            ) -> tuple[np.ndarray, float]:
    """([k, y0] or [k, y0, d], SSE) of y ≈ y0 + k x (+ d ramp) by least squares."""
    A = np.column_stack([x, np.ones_like(x)] + ([] if ramp is None else [ramp]))
    if not np.any(x != x[0]):        # the response is flat over the data: no gain
        A[:, 0] = 0.0
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ coef
    return coef, float(res @ res)


def starts(s: Structure, t: np.ndarray, y: np.ndarray, steps: InputSteps, n: int,
           drift: bool = False) -> list[np.ndarray]:
    """The best points of a (shape, θ) grid (k, y0 and the drift solved linearly), one
    per θ valley, best first: at most ``n`` starts [k, *shape, y0(, d)]."""
    span = t[-1] - t[0]
    dt = float(np.median(np.diff(t)))
    reach = max(t[-1] - steps.times[0], dt)   # the time after the first change
    thetas = np.linspace(0.0, 0.6 * reach, 25)
    grid = s.grid(dt, span)
    ramp = t - t[0] if drift else None
    best = np.full(thetas.size, np.inf)
    arg: list[tuple[np.ndarray, tuple[float, ...]]] = [(np.zeros(3), ())] * thetas.size
    for i, theta in enumerate(thetas):
        xs = (s.grid_responses(t, steps, theta, grid) if s.grid_responses is not None else
              (np.asarray(s.response(t, steps, (*lag, theta))) for lag in grid))
        for lag, x in zip(grid, xs, strict=True):
            coef, sse = _linear(x, y, ramp)
            if sse < best[i]:
                best[i], arg[i] = sse, (coef, lag)
    # local minima along θ, best first
    minima = [i for i in range(thetas.size)
              if (i == 0 or best[i] <= best[i - 1]) and
              (i == thetas.size - 1 or best[i] <= best[i + 1])]
    minima.sort(key=lambda i: best[i])
    out = []
    for i in minima[:n]:
        coef, lag = arg[i]
        out.append(np.array([coef[0], *lag, thetas[i], *coef[1:]]))
    return out


def solve(s: Structure, p0: np.ndarray, t: np.ndarray, y: np.ndarray, steps: InputSteps,
           bounds: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, float]:
    """The bounded least-squares solution [k, *shape, y0(, d)] from ``p0``, and its sum
    of squares."""
    lo, hi = bounds
    p0 = np.clip(p0, lo, hi)
    if p0[0] == 0.0:
        p0[0] = 1.0
    sol = least_squares(lambda p: _model(s, p, t, steps) - y, p0,
                        jac=lambda p: _jacobian(s, p, t, steps), bounds=bounds,
                        x_scale="jac", ftol=1e-13, xtol=1e-13, gtol=1e-13, max_nfev=400,
                        method="trf")
    return _at_bounds(sol.x, lo, hi), float(2.0 * sol.cost)


#: How close to a bound (relative to the bounds' span) a solution is on it.
_ON_BOUND = 1e-10


def _at_bounds(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``p`` with the parameters within :data:`_ON_BOUND` of a finite bound's span put
    on it: the trust region keeps its iterates strictly inside, so a delay at its bound 0
    comes out as 1e-23 s (a number no simulation of the delay can take a step of)."""
    both = np.isfinite(lo) & np.isfinite(hi)
    tol = np.where(both, _ON_BOUND * (hi - lo), 0.0)
    out = np.where(both & (p - lo <= tol), lo, p)
    return np.where(both & (hi - out <= tol), hi, out)


# ============================================================================ the estimate
@dataclass(frozen=True)
class Estimate:
    """A least-squares estimate with its covariance (in the reported parameters).

    ``p`` holds [k, *shape as reported, y0(, drift)], ``fitted`` the model at the
    samples, ``J`` the Jacobian in the reported parameters, ``q`` the Student quantile
    of the intervals, ``starts`` the local solutions computed.
    """

    p: np.ndarray
    names: tuple[str, ...]
    fitted: np.ndarray
    J: np.ndarray
    noise: NoiseModel
    cov: np.ndarray
    se: np.ndarray
    white: np.ndarray
    q: float
    starts: int

    def index(self, name: str) -> int:
        """The position of parameter ``name``."""
        return self.names.index(name)


def estimate(s: Structure, t: np.ndarray, y: np.ndarray, steps: InputSteps, drift: bool,
             n_starts: int, confidence: float, lab: Labels) -> Estimate:
    """The best local least-squares solution from the grid's starts, and its honest
    covariance.

    Raises
    ------
    DataError
        The fitted response does not move beyond the noise.
    """
    span = t[-1] - t[0]
    dt = float(np.median(np.diff(t)))
    shape_lo, shape_hi = s.bounds(dt, span)
    lo = [-np.inf, *shape_lo, -np.inf] + ([-np.inf] if drift else [])
    hi = [np.inf, *shape_hi, np.inf] + ([np.inf] if drift else [])
    bounds = (np.array(lo), np.array(hi))
    best: tuple[np.ndarray, float] | None = None
    starts_run = starts(s, t, y, steps, n_starts, drift)
    for p0 in starts_run:
        p, sse = solve(s, p0, t, y, steps, bounds)
        if best is None or sse < best[1]:
            best = (p, sse)
    assert best is not None   # the grid has at least one local minimum
    p = best[0]
    n = s.size
    shape_names = s.shape
    fitted = _model(s, p, t, steps)
    r = y - fitted
    k = float(p[0])
    amplitude = float(np.ptp(fitted - (p[n] * (t - t[0]) if drift else 0.0)))
    noise_sd = max(float(np.std(r)), noise_level(y))
    if k == 0.0 or amplitude <= MOVES * noise_sd:
        raise DataError(f"column '{lab.output}': the output does not move beyond its noise "
                        f"(the fitted response spans {amplitude:.3g}, the noise is "
                        f"{noise_sd:.3g})")
    J = _jacobian(s, p, t, steps)
    if s.reported is not None:      # the covariance in the parameters as reported
        shape_names, values, M = s.reported(p[1:n - 1])
        J = np.column_stack([J[:, :1], J[:, 1:n - 1] @ M, J[:, n - 1:]])
        p = np.concatenate([p[:1], values, p[n - 1:]])
    names = ("k", *shape_names, "y0") + ((DRIFT,) if drift else ())
    noise = fit_noise(r, n_params=len(names))
    cov, factor = calibrated_covariance(J, noise)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    white = np.sqrt(np.maximum(np.diag(gram_inverse(J)), 0.0)) * noise.sigma
    if abs(k) < 2.0 * se[0] and not _explains(t, y, r, drift):
        raise DataError(f"column '{lab.output}': the output does not move beyond its noise "
                        f"(gain {k:.3g} ± {se[0]:.3g})")
    n_eff = max(t.size / (noise.long_run_ratio * float(np.mean(factor))) - len(names), 2.0)
    q = float(student_t.ppf(0.5 + confidence / 2.0, n_eff))
    return Estimate(p=p, names=names, fitted=fitted, J=J, noise=noise, cov=cov, se=se,
                    white=white, q=q, starts=len(starts_run))


def _explains(t: np.ndarray, y: np.ndarray, r: np.ndarray, drift: bool) -> bool:
    """Whether the fitted response explains the data far beyond the model without it (y0,
    and the drift where fitted): the null's RMSE above :data:`MOVES` times the fit's. An
    imprecise gain is then a gain the data do not tell from another parameter (a
    verdict says so), not an output that does not move."""
    A = np.column_stack([np.ones_like(t)] + ([t - t[0]] if drift else []))
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    null = y - A @ coef
    return float(null @ null) > MOVES**2 * float(r @ r)


def check_options(confidence: float, n_starts: int, drift: bool | None) -> None:
    """Refuse a ``confidence`` outside (0, 1), ``starts`` < 1, a ``drift`` not
    True/False/None (:class:`~optune.errors.ParameterError`)."""
    if not 0.0 < confidence < 1.0:
        raise ParameterError(f"confidence: must be in (0, 1), got {confidence!r}")
    if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
        raise ParameterError(f"starts: must be an integer >= 1, got {n_starts!r}")
    if drift is not None and not isinstance(drift, bool):
        raise ParameterError(f"drift: must be True, False or None (automatic), got {drift!r}")


def choose_drift(s: Structure, t: np.ndarray, y: np.ndarray, steps: InputSteps,
                 drift: bool | None, n_starts: int, confidence: float, lab: Labels
                 ) -> tuple[Estimate, Estimate | None, tuple[str, ...]]:
    """The estimate with or without the drift, where the drift was chosen the estimate
    without it, and a note on the choice.

    ``drift=None``: with the drift where it is significant (its interval excludes 0)
    and told apart from the response. A record with no baseline before the response (and
    none after it settles) cannot tell a drift from a slow lag: the two describe the
    curve alike, and fitting the drift moves k, the lags and y0 by whatever it takes (a
    negative gain cancelled by a steep drift, in the worst case). The drift is left out
    where it takes the precision of k or of a lag: where their standard error with the
    drift exceeds the one without by more than 1/√(1 - r²) at r = :data:`CORRELATED`
    (×3.2: as much as a correlation of 0.95 takes).
    """
    choices = [False, True] if drift is None else [drift]
    est = [estimate(s, t, y, steps, d, n_starts, confidence, lab) for d in choices]
    e, other = est[0], None
    if drift is None:
        with_drift = est[1]
        d, se_d = with_drift.p[-1], with_drift.se[-1]
        visible = abs(d) * (t[-1] - t[0]) > 1e-6 * float(np.ptp(y))   # not round-off
        if visible and abs(d) > with_drift.q * se_d:    # significant: its interval excludes 0
            name, r = _drift_trade(est[0], with_drift)
            if r <= CORRELATED:
                return with_drift, est[0], ()
            before = int(np.count_nonzero(t <= steps.times[0]))
            return e, None, (
                f"a drift of the output ({d:.3g} ± {se_d:.3g} per s) would be significant but "
                f"trades off against {name}: with it, {name}'s standard error grows "
                f"×{1.0 / np.sqrt(max(1.0 - r * r, 1e-300)):.3g} (as a correlation of "
                f"{r:.3f} would); not fitted ({before} sample{'' if before == 1 else 's'} "
                "before the input's first change: no baseline to tell a drift from a slow "
                "lag); a forced drift fits it",)
    return e, other, ()


def _drift_trade(without: Estimate, with_drift: Estimate) -> tuple[str, float]:
    """Among k and the lags, the parameter whose precision the drift takes most, and the
    correlation that would take as much: √(1 - (se without / se with)²)."""
    worst, r_max = "k", 0.0
    for name in ("k", *LAGS):
        if name in without.names and name in with_drift.names:
            se0, se1 = without.se[without.index(name)], with_drift.se[with_drift.index(name)]
            r = float(np.sqrt(max(1.0 - (se0 / se1) ** 2, 0.0))) if se1 > 0.0 else 0.0
            if r > r_max:
                worst, r_max = name, r
    return worst, r_max


# ============================================================================ diagnostics
def timing(t: np.ndarray, steps: InputSteps, exact: np.ndarray | None = None) -> float:
    """The largest sampling interval before an input change: how much earlier than
    logged the input may have changed. Changes at the stamps ``exact`` (logged with
    their value before and after at one stamp) are known to the instant: 0 if every
    change is."""
    times = steps.times
    if exact is not None and exact.size:
        times = times[~np.isin(times, exact)]
        if times.size == 0:
            return 0.0
    i = np.searchsorted(t, times)
    i = i[i > 0]
    return float(np.max(t[i] - t[i - 1])) if i.size else float(np.median(np.diff(t)))


def _intervals(e: Estimate) -> dict[str, tuple[float, float]]:
    return {name: (float(e.p[i] - e.q * e.se[i]), float(e.p[i] + e.q * e.se[i]))
            for i, name in enumerate(e.names)}


def _domain(iv: dict[str, tuple[float, float]]) -> tuple[dict[str, tuple[float, float]],
                                                         str | None]:
    """The intervals cut at 0 where the parameter's domain ends (:data:`NONNEGATIVE`),
    and a note naming the cut ones (None if none)."""
    cut = {name: lo for name, (lo, _) in iv.items() if name in NONNEGATIVE and lo < 0.0}
    if not cut:
        return iv, None
    out = {name: ((0.0, hi) if name in cut else (lo, hi)) for name, (lo, hi) in iv.items()}
    listed = ", ".join(f"{name} (from {lo:.3g})" for name, lo in cut.items())
    return out, (f"intervals cut at 0, the end of the parameter's domain (a delay >= 0, a lag "
                 f"> 0; the truth lies inside, so no coverage is lost): {listed}")


def misfit(t: np.ndarray, r: np.ndarray, scale: float, amplitude: float) -> float:
    """max |moving average of r over scale/4| / amplitude."""
    dt = float(np.median(np.diff(t)))
    w = int(np.clip(round(scale / (4.0 * dt)), 3, max(3, r.size // 4)))
    smooth = np.convolve(r, np.ones(w) / w, mode="valid")
    return float(np.max(np.abs(smooth)) / amplitude) if amplitude > 0.0 else 0.0


def diagnostics(t: np.ndarray, y: np.ndarray, e: Estimate, timing: float,
                covers: Sequence[Estimate] = ()) -> dict[str, Any]:
    """What every fit reports of estimate ``e`` besides its model: ``r``, ``dt``,
    ``corr``, ``condition``, ``ss_tot``, ``lag1``, ``drift``, ``amplitude``,
    ``noise_iv``, ``iv`` (θ's upper bound widened by ``timing``; both cut at 0 for the
    parameters of :data:`NONNEGATIVE`), ``notes`` (on the cut).

    ``covers``: the other models the data do not rule out (the model without the drift
    where the drift was chosen from the data; the IPTD with a lag where it was left
    out), whose intervals these also cover (the parameters they share).
    """
    p, se = e.p, e.se
    r = y - e.fitted
    dt = float(np.median(np.diff(t)))
    d = np.where(se > 0.0, se, 1.0)
    corr = e.cov / np.outer(d, d)
    norms = np.linalg.norm(e.J, axis=0)
    condition = float(np.linalg.cond(e.J / np.where(norms > 0.0, norms, 1.0)))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    lag1 = autocorrelation(r, 1)
    drift = float(p[-1]) if e.names[-1] == DRIFT else 0.0
    amplitude = float(np.ptp(e.fitted - drift * (t - t[0])))
    noise_iv = _intervals(e)
    for other in covers:        # the choice of the model is uncertain too: cover both
        for name, (lo, hi) in _intervals(other).items():
            if name in noise_iv:
                noise_iv[name] = (min(lo, noise_iv[name][0]), max(hi, noise_iv[name][1]))
    noise_iv, cut = _domain(noise_iv)
    iv = dict(noise_iv)
    iv["theta"] = (noise_iv["theta"][0], noise_iv["theta"][1] + timing)
    return {"r": r, "dt": dt, "corr": corr, "condition": condition, "ss_tot": ss_tot,
            "lag1": lag1, "drift": drift, "amplitude": amplitude, "noise_iv": noise_iv,
            "iv": iv, "notes": () if cut is None else (cut,)}


def fit_fields(t: np.ndarray, u: np.ndarray, y: np.ndarray, steps: InputSteps, e: Estimate,
               confidence: float, timing: float, drift_chosen: bool, diag: dict[str, Any],
               notes: Sequence[str] = ()) -> dict[str, Any]:
    """The :class:`StepFit` fields every structure fills alike (all but ``plant``,
    ``misfit``, ``settled``, ``verdicts`` and ``unidentified``); ``notes``: the data's
    and the drift's (the intervals' cut is added)."""
    se = e.se
    r = diag["r"]
    ss_tot = diag["ss_tot"]
    return {
        "y0": float(e.p[e.index("y0")]), "u0": steps.u0,
        "standard_errors": MappingProxyType({nm: float(se[i]) for i, nm in enumerate(e.names)}),
        "intervals": MappingProxyType(diag["iv"]), "confidence": float(confidence),
        "rmse": float(np.sqrt(np.mean(r**2))),
        "r2": 1.0 - float(r @ r) / ss_tot if ss_tot > 0.0 else 1.0,
        "residual_lag1": diag["lag1"], "noise": e.noise,
        "widening": float(se[0] / e.white[0]) if e.white[0] > 0.0 else 1.0,
        "condition": diag["condition"], "correlation": diag["corr"],
        "noise_intervals": MappingProxyType(diag["noise_iv"]), "parameters": e.names,
        "drift": diag["drift"], "drift_chosen": drift_chosen, "timing": float(timing),
        "t": t, "u": u, "y": y, "fitted": e.fitted, "starts": e.starts,
        "notes": (*notes, *diag["notes"]),
    }


# ============================================================================ identified?
def gain_sign(k: float, t: np.ndarray, y: np.ndarray, steps: InputSteps, rmse: float, *,
              integrating: bool = False) -> str | None:
    """A verdict where the gain's sign contradicts the data's steady change (None
    otherwise, or where the data show none).

    The change over the input's first hold (from its first change to its second, or to
    the end): the output's mean over the hold's last tenth against its mean up to the
    first change (the process at rest: the output cannot have responded yet). Every
    structure's step response keeps the sign of k Δu (a lag, two lags, an oscillatory
    pair without zeros, an integrator's ramp), so the change has the sign of k Δu_1
    whatever the later steps. For an integrating process: the change of the output's
    slope (least-squares lines over the same stretches, the later a fifth of the hold;
    at least 3 samples before the test). It counts where it exceeds :data:`MOVES` times
    the noise (the larger of the fit's ``rmse`` and
    :func:`~optune.identification.data.noise_level`: a quantised sensor may show no white
    noise at all; for a slope, its white-noise standard error).
    """
    if steps.times.size == 0:
        return None
    du = float(steps.changes[0])
    start = steps.times[0]
    stop = steps.times[1] if steps.times.size > 1 else t[-1]
    sigma = max(noise_level(y), rmse)
    before = t <= start
    hold = np.flatnonzero((t > start) & (t <= stop))
    tail = np.zeros(t.size, dtype=bool)
    tail[hold[hold.size - max(hold.size // (5 if integrating else 10), 1):]] = True
    if np.count_nonzero(tail) < (3 if integrating else 1):
        return None
    if not integrating:
        change = float(np.mean(y[tail]) - np.mean(y[before]))
        noise = sigma
        what = (f"the output's change over the input's first hold is {change:+.4g} (from "
                f"{np.mean(y[before]):.4g} at rest to {np.mean(y[tail]):.4g} at its end)")
    else:
        if np.count_nonzero(before) < 3:
            return None
        (s1, v1), (s0, v0) = (_slope(t[m], y[m], sigma) for m in (tail, before))
        change, noise = s1 - s0, float(np.sqrt(v1 + v0))
        what = (f"the output's slope changes by {change:+.4g} per s over the input's first "
                f"hold (from {s0:.4g} before the test to {s1:.4g} at the hold's end)")
    if abs(change) <= MOVES * noise or np.sign(change) == np.sign(k * du):
        return None
    return (f"the gain's sign contradicts the data: k = {k:.4g} for the input's change "
            f"{du:+.4g}, but {what}: not identified")


def _slope(t: np.ndarray, y: np.ndarray, sigma: float) -> tuple[float, float]:
    """The least-squares slope of y(t) and its variance under white noise ``sigma``."""
    tc = t - t.mean()
    ss = float(tc @ tc)
    return float(tc @ (y - y.mean()) / ss), sigma**2 / ss


def lag_beyond_record(name: str, lag: float, t: np.ndarray, steps: InputSteps,
                      theta: float) -> str | None:
    """A verdict where the lag ``name`` (s) exceeds the record of the response (from the
    first input change reaching the output to the end): the data show less than 63 %
    of its rise, and the gain is extrapolated from the model's shape alone."""
    reach = float(t[-1] - (steps.times[0] + theta)) if steps.times.size else 0.0
    if lag <= reach:
        return None
    return (f"{name} = {lag:.4g} s exceeds the {max(reach, 0.0):.4g} s the record shows of the "
            "response (the first input change reaching the output to the end): the data "
            "cannot show so slow a lag; not identified")


def correlated_gain(k: float, interval: tuple[float, float], r: float) -> str | None:
    """Why a gain correlated with another parameter (r) is not identified: |r| >
    :data:`CORRELATED` and k's interval wider than ±:data:`IMPRECISE` of k (None where
    it is)."""
    spread = 0.5 * (interval[1] - interval[0]) / abs(k)
    if abs(r) <= CORRELATED or spread <= IMPRECISE:
        return None
    return f"k is known to ±{100 * spread:.0f} % only: not identified"
