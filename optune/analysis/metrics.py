"""Step-response metrics and integral criteria.

Definitions (the same as python-control ``step_info`` and MATLAB ``stepinfo``):

* rise time: from the first time y reaches 10 % to the first time it reaches 90 % of the
  final value y_final;
* settling time: the time after which |y - y_final| stays within 2 % of |y_final|;
* overshoot: 100 (max y - y_final)/|y_final| (>= 0), peak = max |y|;
* e_ss = r - y_final (from the loop's DC gain, not from the last sample).

Unlike ``step_info``, crossing times and the peak are interpolated between samples
with the cubic Hermite interpolant of y (dy/dt is known exactly from the simulator),
so they do not snap to the grid.

For a load-disturbance response, the reference size of the deviation is |k d| (the
open-loop effect): the settling band is 2 % of it, ``peak`` is max |y|, rise time and
overshoot are not defined (NaN). On an integrating plant (``integrating=True``) the
open-loop effect k d t grows without bound (k the velocity gain, 1/s): the reference is
then the response's peak deviation max |y - y_final|, the band 2 % of it, as MATLAB's
``stepinfo`` defines the settling time for any response (2 % of the peak error; for a
monotone setpoint step from 0 that is 2 % of |y_final|, the rule above). y_final and e_ss
are the response's own (the loop's DC gain): a P controller on an integrating plant
leaves e_ss = r - b r after a setpoint step and -d/kp after a load step.

Integral criteria of e = r - y over [0, horizon]: ISE = int e^2, IAE = int |e|,
ITAE = int t |e|, ITSE = int t e^2 (trapezoid with the Hermite end correction, and
|e| split at its zero crossings; the correction is dropped on a segment where it is
not small, i.e. where a transient is faster than the step).

Unbounded responses
-------------------
An unstable loop simulated long enough grows past the float range. The metrics of such
responses are still defined, and computing them raises no numpy warning:

* an integral criterion whose value exceeds the float range (e.g. ISE of |e| > 1e154),
  or of a response with non-finite samples, is ``inf`` (all four integrands are >= 0);
* a response with non-finite y or dy (the simulators mark the samples past an overflow
  NaN) has ``peak = inf`` and ``settling_time = inf``, ``peak_time`` is the time of the
  first non-finite sample, and rise time, overshoot and undershoot are those of the
  finite samples before it (huge, or inf, in the direction the response diverged);
* non-finite u gives ``max_u = tv_u = inf``; other values that overflow are ``inf``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import ParameterError
from ..spec import CRITERIA
from . import hermite
from .simulation import Response

__all__ = ["Metrics", "integrals", "integral_criteria", "step_info", "step_metrics"]


@dataclass(frozen=True)
class Metrics:
    """Metrics of one response. Times in seconds; NaN where undefined, inf if not reached."""

    rise_time: float
    settling_time: float
    overshoot_pct: float
    undershoot_pct: float
    peak: float
    peak_time: float
    ess: float
    ise: float
    iae: float
    itae: float
    itse: float
    max_u: float
    tv_u: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict (snake_case keys)."""
        return asdict(self)

    def as_step_info(self, response: Response) -> dict[str, float]:
        """The step metrics under python-control's ``step_info`` keys and definitions.

        :func:`step_info` (``optune.step_info(response)``) is the same without naming the
        response twice.

        Parameters
        ----------
        response : Response
            The setpoint response these metrics were computed from
            (:func:`step_metrics`); SettlingMin, SettlingMax and SteadyStateValue are
            read from it (Metrics does not hold them).

        Returns
        -------
        dict
            ``RiseTime`` (10 % to 90 % of the final value y_f, s), ``SettlingTime`` (2 %
            band, s), ``SettlingMin`` and ``SettlingMax`` (min and max of y from the
            first time it reaches 90 % of y_f on, each with y_f included), ``Overshoot``
            and ``Undershoot`` (% of |y_f|), ``Peak`` (max |y|), ``PeakTime`` (s, its
            first time) and ``SteadyStateValue`` (y_f, from the loop's DC gain as
            ``step_info`` takes ``dcgain()``), in the order ``step_info`` returns them.

        Raises
        ------
        ParameterError
            For a disturbance response, or a final value 0 or not finite (``step_info``
            normalises by y_f).

        Notes
        -----
        The definitions are ``step_info``'s; the values differ from it by the sampling
        only: optune interpolates crossing times and extrema with the cubic Hermite of
        y (dy/dt is exact), where ``step_info`` takes the sample at or after a crossing
        and the largest sample (its times err by up to one step). Where optune's own
        metrics differ, python-control's definition is used: ``SettlingTime`` is NaN,
        not inf, for a response still outside the band at the horizon, and ``Peak`` is
        max |y| of the response, not only in the direction of y_f.
        """
        yf = response.y_final
        if response.scenario != "setpoint":
            raise ParameterError("response: as_step_info needs a setpoint response, got "
                                 f"a {response.scenario} response")
        if not (math.isfinite(yf) and yf != 0.0):
            raise ParameterError(f"response: as_step_info needs a finite non-zero final "
                                 f"value, got y_final = {yf!r}")
        t, y, dy = response.t, response.y, response.dy
        with np.errstate(over="ignore", invalid="ignore"):
            sg = math.copysign(1.0, yf)
            finite = np.isfinite(y) & np.isfinite(dy)
            n = t.size if finite.all() else int(np.argmin(finite))
            t, ys, dys = t[:n], sg * y[:n], sg * dy[:n]
            smin = smax = math.nan
            hi = np.nonzero(ys >= 0.9 * abs(yf))[0]
            if hi.size and n >= 2:
                i = int(min(hi[0], n - 2))
                top, _ = _peak(t[i:], ys[i:], dys[i:])
                # y passes 90 % of y_f at the crossing: the lowest value from then on
                # is at most that (the sample after it lies above)
                low = min(0.9 * abs(yf), -_peak(t[i:], -ys[i:], -dys[i:])[0])
                # back to y's own sign (ys = sg y)
                lo, up = (low, top) if sg > 0 else (-top, -low)
                smin, smax = min(lo, yf), max(up, yf)
            peak, peak_time = self.peak, self.peak_time
            if n >= 2 and n == response.t.size:
                low, low_t = _peak(t, -ys, -dys)
                if low > peak:   # the response's largest |y| is against y_f's sign
                    peak, peak_time = low, low_t
        settling = self.settling_time
        return {
            "RiseTime": float(self.rise_time),
            "SettlingTime": float(settling) if math.isfinite(settling) else math.nan,
            "SettlingMin": float(smin),
            "SettlingMax": float(smax),
            "Overshoot": float(self.overshoot_pct),
            "Undershoot": float(self.undershoot_pct),
            "Peak": float(peak),
            "PeakTime": float(peak_time),
            "SteadyStateValue": float(yf),
        }

    def criterion(self, name: str) -> float:
        """Value of one integral criterion ('ise', 'iae', 'itae' or 'itse')."""
        if name not in CRITERIA:
            raise ParameterError(f"criterion: must be one of {', '.join(CRITERIA)}, got {name!r}")
        return float(getattr(self, name))


def _hermite(t: np.ndarray, y: np.ndarray, dy: np.ndarray, i: int, x: float) -> float:
    h = t[i + 1] - t[i]
    return float(hermite.cubic(y[i], y[i + 1], h * dy[i], h * dy[i + 1], (x - t[i]) / h))


def _crossing(t: np.ndarray, y: np.ndarray, dy: np.ndarray, i: int, level: float) -> float:
    """Time in [t[i], t[i+1]] where the Hermite interpolant crosses ``level`` (bisection)."""
    a, b = float(t[i]), float(t[i + 1])
    if b <= a:
        return a
    # the cubic on plain floats (no array indexing in the loop)
    t0, h = a, b - a
    y0, y1, hd0, hd1 = float(y[i]), float(y[i + 1]), h * float(dy[i]), h * float(dy[i + 1])
    fa = y0 - level
    for _ in range(50):
        m = 0.5 * (a + b)
        fm = hermite.cubic(y0, y1, hd0, hd1, (m - t0) / h) - level
        if (fm >= 0) == (fa >= 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def _quadratic_roots(a: float, b: float, c: float) -> tuple[float, ...]:
    """Real roots of a x^2 + b x + c (a linear or constant polynomial if a = 0)."""
    if a == 0.0:
        return (-c / b,) if b != 0.0 else ()
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return ()
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))   # no cancellation
    return (q / a, c / q) if q != 0.0 else (0.0,)


def _segment_max(t: np.ndarray, y: np.ndarray, dy: np.ndarray, i: int) -> tuple[float, float]:
    """Maximum of the Hermite cubic on segment i: (value, time)."""
    h = t[i + 1] - t[i]
    if h <= 0.0:
        return (float(max(y[i], y[i + 1])), float(t[i]))
    # y(s) = a s^3 + b s^2 + c s + d; y'(s) = 3 a s^2 + 2 b s + c
    y0, y1 = y[i], y[i + 1]
    a, b, c, _ = hermite.power_coefficients(y0, y1, h * dy[i], h * dy[i + 1])
    best = (float(y0), float(t[i])) if y0 >= y1 else (float(y1), float(t[i + 1]))
    for s in _quadratic_roots(float(3 * a), float(2 * b), float(c)):
        if 0.0 < s < 1.0:
            v = _hermite(t, y, dy, i, t[i] + s * h)
            if v > best[0]:
                best = (v, float(t[i] + s * h))
    return best


def _peak(t: np.ndarray, y: np.ndarray, dy: np.ndarray) -> tuple[float, float]:
    """Maximum of the Hermite interpolant: refined on the segments next to the top samples."""
    imax = int(np.argmax(y))
    pk, pkt = float(y[imax]), float(t[imax])
    cand = np.argsort(y)[-4:]
    for j in cand:
        for i in (j - 1, j):
            if 0 <= i < t.size - 1:
                v, tv = _segment_max(t, y, dy, int(i))
                if v > pk:
                    pk, pkt = v, tv
    return pk, pkt


def _peak_deviation(t: np.ndarray, e: np.ndarray, de: np.ndarray) -> float:
    """max |e| of the Hermite interpolant of e (derivative de)."""
    i = int(np.argmax(np.abs(e)))
    sg = -1.0 if e[i] < 0 else 1.0
    return abs(_peak(t, sg * e, sg * de)[0])


def _unbounded(x: float) -> float:
    """An integral of a non-negative integrand: a non-finite value means it overflowed."""
    return x if math.isfinite(x) else math.inf


def integrals(t: np.ndarray, e: np.ndarray, de: np.ndarray) -> dict[str, float]:
    """ISE, IAE, ITAE, ITSE of samples e(t) with derivative de (see the module docstring).

    A criterion that overflows (or of non-finite samples) is ``inf``, without warnings.
    """
    # huge errors (an unstable loop) overflow e^2, t e^2 and their sums: inf is the value
    with np.errstate(over="ignore", invalid="ignore"):
        out = _integrals(np.asarray(t, dtype=float), np.asarray(e, dtype=float),
                         np.asarray(de, dtype=float))
    return {name: _unbounded(v) for name, v in out.items()}


def _integrals(t: np.ndarray, e: np.ndarray, de: np.ndarray) -> dict[str, float]:
    h = np.diff(t)
    e0, e1, d0, d1, t0, t1 = e[:-1], e[1:], de[:-1], de[1:], t[:-1], t[1:]

    def corr(f0, f1, g0, g1):
        # Hermite end correction; dropped on segments where the end slopes disagree with
        # the secant far more than the values change (a transient much faster than the
        # step, e.g. e^(-lambda t) with lambda h > ~6: the cubic does not hold there)
        trap = 0.5 * h * (f0 + f1)
        c = h**2 / 12.0 * (g0 - g1)
        sec = np.where(h > 0, (f1 - f0) / np.where(h > 0, h, 1.0), 0.0)
        dev = h * np.maximum(np.abs(g0 - sec), np.abs(g1 - sec))
        ok = dev <= 4.0 * (np.abs(f1 - f0) + 0.5 * (np.abs(f0) + np.abs(f1))) + 1e-300
        return trap, np.where(ok, c, 0.0)

    def herm(f0, f1, g0, g1):
        trap, c = corr(f0, f1, g0, g1)
        return float(np.sum(trap + c))

    ise = herm(e0**2, e1**2, 2 * e0 * d0, 2 * e1 * d1)
    itse = herm(t0 * e0**2, t1 * e1**2, e0**2 + 2 * t0 * e0 * d0, e1**2 + 2 * t1 * e1 * d1)
    s0, s1 = np.sign(e0), np.sign(e1)
    same = (s0 == s1) | (e0 == 0) | (e1 == 0)
    a0, a1 = np.abs(e0), np.abs(e1)
    sg0 = np.where(e0 != 0, s0, s1)
    sg1 = np.where(e1 != 0, s1, s0)
    iae_same = sum(corr(a0, a1, sg0 * d0, sg1 * d1))
    itae_same = sum(corr(t0 * a0, t1 * a1, a0 + t0 * sg0 * d0, a1 + t1 * sg1 * d1))
    # sign change: split at the linear root, trapezoid on both parts
    with np.errstate(divide="ignore"):
        frac = np.where(same, 0.5, a0 / (a0 + a1))
    tz = t0 + frac * h
    iae_cross = 0.5 * (tz - t0) * a0 + 0.5 * (t1 - tz) * a1
    itae_cross = 0.5 * (tz - t0) * t0 * a0 + 0.5 * (t1 - tz) * t1 * a1
    iae = float(np.sum(np.where(same, iae_same, iae_cross)))
    itae = float(np.sum(np.where(same, itae_same, itae_cross)))
    return {"ise": ise, "iae": iae, "itae": itae, "itse": itse}


def integral_criteria(resp: Response) -> dict[str, float]:
    """ISE, IAE, ITAE, ITSE of e = r - y over the response's horizon."""
    return integrals(resp.t, resp.r - resp.y, -resp.dy)


def step_info(response: Response) -> dict[str, float]:
    """python-control's ``step_info`` of a setpoint response: its keys, in its order
    (RiseTime, SettlingTime, SettlingMin, SettlingMax, Overshoot, Undershoot, Peak,
    PeakTime, SteadyStateValue), and its definitions.

    ``step_metrics(response).as_step_info(response)`` in one call; see
    :meth:`Metrics.as_step_info` for the definitions and what is refused.

    Parameters
    ----------
    response : Response
        A setpoint response (:func:`optune.simulate`).

    Returns
    -------
    dict

    Raises
    ------
    ParameterError
        For a disturbance response, or a final value 0 or not finite.
    """
    return step_metrics(response).as_step_info(response)


def step_metrics(resp: Response, *, integrating: bool = False) -> Metrics:
    """All metrics of a response (see the module docstring for the definitions).

    Parameters
    ----------
    resp : Response
    integrating : bool
        True if the plant is integrating (``plant.integrating``): a load response's
        settling band is then 2 % of its peak deviation, not of |k d| (module docstring).
        A setpoint response's metrics do not depend on it.

    Unbounded responses (an unstable loop) have well-defined metrics, inf where a value
    overflows, and raise no numpy warning (module docstring, "Unbounded responses").
    """
    # huge responses overflow squares, differences and percentages: the values are inf
    # then (as documented); the checks below need no numpy warnings about it
    with np.errstate(over="ignore", invalid="ignore"):
        return _step_metrics(resp, bool(integrating))


def _step_metrics(resp: Response, integrating: bool = False) -> Metrics:
    t, y, dy = resp.t, resp.y, resp.dy
    yf = resp.y_final
    ints = integral_criteria(resp)
    u = resp.u
    if resp.impulses or not np.all(np.isfinite(u)):
        max_u = tv_u = math.inf
    else:
        max_u = float(np.max(np.abs(u)))
        tv_u = float(np.sum(np.abs(np.diff(u))) + abs(u[0]))
    ess = float(resp.r - yf) if math.isfinite(yf) else math.nan
    nan = math.nan
    # a response that left the float range: its finite samples before that
    finite = np.isfinite(y) & np.isfinite(dy)
    n_ok = t.size if finite.all() else int(np.argmin(finite))
    if n_ok < t.size:
        if n_ok < 2:
            return Metrics(
                rise_time=nan, settling_time=math.inf, overshoot_pct=nan,
                undershoot_pct=nan, peak=math.inf, peak_time=float(t[n_ok]), ess=ess,
                ise=ints["ise"], iae=ints["iae"], itae=ints["itae"], itse=ints["itse"],
                max_u=max_u, tv_u=tv_u)
        m = _step_metrics_of(resp, t[:n_ok], y[:n_ok], dy[:n_ok], ints, max_u, tv_u, ess,
                             integrating)
        return Metrics(**{**m.as_dict(), "peak": math.inf, "peak_time": float(t[n_ok]),
                          "settling_time": math.inf})
    return _step_metrics_of(resp, t, y, dy, ints, max_u, tv_u, ess, integrating)


def _step_metrics_of(resp: Response, t: np.ndarray, y: np.ndarray, dy: np.ndarray,
                     ints: dict[str, float], max_u: float, tv_u: float, ess: float,
                     integrating: bool = False) -> Metrics:
    """The step metrics of the finite samples t, y, dy of ``resp``."""
    yf = resp.y_final
    nan = math.nan
    if resp.scenario == "setpoint" and math.isfinite(yf) and yf != 0.0:
        sg = math.copysign(1.0, yf)
        ys, dys = sg * y, sg * dy
        yfa = abs(yf)
        rise = nan
        lo_idx = np.nonzero(ys >= 0.1 * yfa)[0]
        hi_idx = np.nonzero(ys >= 0.9 * yfa)[0]
        if lo_idx.size and hi_idx.size:
            t10 = float(t[0]) if lo_idx[0] == 0 else _crossing(t, ys, dys, lo_idx[0] - 1, 0.1 * yfa)
            t90 = float(t[0]) if hi_idx[0] == 0 else _crossing(t, ys, dys, hi_idx[0] - 1, 0.9 * yfa)
            rise = t90 - t10
        band = 0.02 * yfa
        ref = yfa
        pk, pkt = _peak(t, ys, dys)
        overshoot = max(0.0, 100.0 * (pk - yfa) / yfa)
        under = max(0.0, -100.0 * float(np.min(ys)) / yfa)
        peak = abs(pk)
        dev = np.abs(ys - yfa)
        target = yfa
    else:
        rise = nan
        overshoot = nan
        under = nan
        imax = int(np.argmax(np.abs(y)))
        sg = math.copysign(1.0, y[imax]) if y[imax] != 0 else 1.0
        ys, dys = sg * y, sg * dy
        pk, pkt = _peak(t, ys, dys)
        peak = abs(pk)
        target = sg * yf if math.isfinite(yf) else 0.0
        dev = np.abs(ys - target)
        if integrating:
            ref = _peak_deviation(t, ys - target, dys)
        else:
            ref = abs(resp.k * resp.d)
        band = 0.02 * ref if ref > 0 else 0.02
    # settling: last sample outside the band, then the crossing after it
    outside = np.nonzero(dev > band)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == t.size - 1:
        settling = math.inf
    else:
        i = int(outside[-1])
        level = target + band if ys[i] > target else target - band
        settling = _crossing(t, ys, dys, i, level)
    return Metrics(
        rise_time=float(rise), settling_time=float(settling), overshoot_pct=float(overshoot),
        undershoot_pct=float(under), peak=float(peak), peak_time=float(pkt), ess=ess,
        ise=ints["ise"], iae=ints["iae"], itae=ints["itae"], itse=ints["itse"],
        max_u=max_u, tv_u=tv_u,
    )
