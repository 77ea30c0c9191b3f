"""Exact frequency response of the loop, with e^(-j w theta) evaluated exactly.

L(jw) = C(jw) G(jw),  G(jw) = k e^(-j w theta)/(j w tau + 1),
C(jw) = kp + ki/(jw) + kd jw/(tf jw + 1).

M_s = max_w |1/(1 + L(jw))|, gain margin at the phase crossovers (L real negative),
phase margin at the gain crossovers (|L| = 1), delay margin = min PM/w_gc (s), and a
Nyquist verdict from the winding number of 1 + L around the origin (the open loop
has no right-half-plane poles; an integrator is indented on the right).

References
----------
.. [1] S. Skogestad, I. Postlethwaite, *Multivariable Feedback Control*, 2nd ed.,
       Wiley, 2005, sec. 2.4 (M_s, margins).
.. [2] K. J. Åström, R. M. Murray, *Feedback Systems*, 2nd ed., 2021, ch. 10 (Nyquist).
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .controller import PID
from .errors import ParameterError
from .plant import FOPTD


@dataclass(frozen=True)
class FrequencyMetrics:
    """Robustness figures of a loop from its exact frequency response.

    Attributes
    ----------
    ms : float
        Peak sensitivity max |S(jw)| (inf if the loop is unstable by Nyquist).
    w_ms : float
        Frequency of the peak, rad/s.
    mt : float
        Peak complementary sensitivity max |T(jw)|.
    gain_margin : float
        Smallest 1/|L| over the phase crossovers (inf if none), as a factor.
    w_pc : float
        Phase-crossover frequency of that margin, rad/s.
    phase_margin : float
        Smallest phase margin over the gain crossovers, degrees (inf if none).
    w_gc : float
        Gain-crossover frequency of that margin, rad/s.
    delay_margin : float
        Extra delay that destabilises the loop, seconds (min PM/w_gc).
    stable : bool
        Nyquist verdict for the exact-delay loop.
    encirclements : int
        Clockwise encirclements of -1 (= closed-loop RHP poles, as the open loop has none).
    """

    ms: float
    w_ms: float
    mt: float
    gain_margin: float
    w_pc: float
    phase_margin: float
    w_gc: float
    delay_margin: float
    stable: bool
    encirclements: int

    @property
    def gain_margin_db(self) -> float:
        """Gain margin in dB."""
        return 20.0 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf

    def as_dict(self) -> dict[str, float | bool | int]:
        return asdict(self)


def loop_response(plant: FOPTD, pid: PID, w: np.ndarray) -> np.ndarray:
    """L(jw) = C(jw) G(jw) with the exact delay, w in rad/s (w > 0)."""
    return pid.frequency_response(w) * plant.frequency_response(w)


def _w_max(plant: FOPTD, pid: PID) -> float:
    """A frequency above which |L(jw)| < 0.5 for sure (bound on |C| |G|)."""
    k, tau = abs(plant.k), plant.tau
    kp, ki, kd, tf = abs(pid.kp), abs(pid.ki), abs(pid.kd), pid.tf
    if kd != 0.0 and tf == 0.0:
        rho = kd * k / tau
        if rho >= 1.0:
            return math.inf
        # |L| <= rho + (kp + ki/w) k /(w tau) (+ kd k/(tau^2 w) from the lag)
        def bound(w):
            return rho * math.sqrt(1 + 1 / (w * tau) ** 2) + (kp + ki / w) * k / (w * tau)
        target = 0.5 * (1.0 + rho)
    else:
        cinf = kp + (kd / tf if kd else 0.0)

        def bound(w):
            return (cinf + ki / w) * k / (w * tau)
        target = 0.5
    w = 1.0 / tau
    while bound(w) > target:
        w *= 2.0
    return max(w, 10.0 / tau)


def frequency_grid(plant: FOPTD, pid: PID, n_log: int = 4000) -> np.ndarray:
    """Frequency grid (rad/s) resolving the delay's phase rotation up to :func:`_w_max`."""
    wmax = _w_max(plant, pid)
    if not math.isfinite(wmax):
        raise ParameterError(
            "kd: with an ideal derivative and |kd k/tau| >= 1 the loop is neutral and unstable"
        )
    theta = plant.theta
    scales = [plant.tau] + ([theta] if theta > 0 else []) + ([pid.tf] if pid.tf > 0 else [])
    wmin = 1e-4 / max(scales)
    grid = [np.logspace(math.log10(wmin), math.log10(wmax), n_log)]
    if theta > 0:
        dw = math.pi / (16.0 * theta)  # <= 11 degrees of delay phase per step
        n_lin = int(min(wmax / dw, 200000))
        grid.append(np.linspace(wmin, wmax, max(n_lin, 2)))
    return np.unique(np.concatenate(grid))


def nyquist_encirclements(plant: FOPTD, pid: PID, w: np.ndarray | None = None,
                          L: np.ndarray | None = None) -> int:
    """Clockwise encirclements of -1 by L(jw), w from -inf to inf, integrator indented right.

    ``L`` may pass :func:`loop_response` on ``w`` when the caller has it already.
    """
    w = frequency_grid(plant, pid) if w is None else w
    f = 1.0 + (loop_response(plant, pid, w) if L is None else L)
    if np.any(np.abs(f) < 1e-12):
        return 10**6  # passes through -1: marginal; treat as unstable
    ph = np.unwrap(np.angle(f))
    delta_pos = ph[-1] - ph[0]
    # tail beyond the grid: |L| < 0.5 (or < (1+rho)/2 < 1), no further winding; the start
    # of the positive axis (w -> 0+) is where the indentation joins
    delta_indent = -math.pi if pid.ki != 0.0 else 0.0
    if pid.ki == 0.0:
        # w from 0 (real) - ph[0] taken at wmin ~ 0
        pass
    total = 2.0 * delta_pos + delta_indent
    return int(round(-total / (2.0 * math.pi)))


def _loop_at(plant: FOPTD, pid: PID) -> Callable[[float], complex]:
    """w -> L(jw) for one frequency, with the operations of :func:`loop_response` on
    Python complex numbers (the scalar root searches call it tens of times)."""
    k, tau, theta = plant.k, plant.tau, plant.theta
    kp, ki, kd, tf = pid.kp, pid.ki, pid.kd, pid.tf

    def L(w: float) -> complex:
        s = 1j * float(w)
        c = kp + ki / s + kd * s / (tf * s + 1.0)
        return c * (k * cmath.exp(-s * theta) / (tau * s + 1.0))

    return L


def _refine_max(fun, w: np.ndarray, i: int) -> tuple[float, float]:
    lo = w[max(i - 1, 0)]
    hi = w[min(i + 1, w.size - 1)]
    if hi <= lo:
        return float(fun(w[i])), float(w[i])
    res = minimize_scalar(lambda x: -fun(x), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-10 * max(1.0, hi)})
    if -res.fun > fun(w[i]):
        return float(-res.fun), float(res.x)
    return float(fun(w[i])), float(w[i])


def frequency_metrics(plant: FOPTD, pid: PID) -> FrequencyMetrics:
    """M_s, M_t, margins, delay margin and Nyquist stability of the exact-delay loop."""
    w = frequency_grid(plant, pid)
    L = loop_response(plant, pid, w)
    enc = nyquist_encirclements(plant, pid, w, L)
    stable = enc == 0
    S = np.abs(1.0 / (1.0 + L))
    T = np.abs(L / (1.0 + L))
    i = int(np.argmax(S))
    Lw = _loop_at(plant, pid)
    ms, w_ms = _refine_max(lambda x: abs(1.0 / (1.0 + Lw(x))), w, i)
    j = int(np.argmax(T))
    mt, _ = _refine_max(lambda x: abs(1.0 - 1.0 / (1.0 + Lw(x))), w, j)
    if not stable:
        ms = math.inf
    # phase crossovers: Im L changes sign with Re L < 0
    gm, w_pc = math.inf, math.nan
    im = L.imag
    for idx in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        if L.real[idx] >= 0 and L.real[idx + 1] >= 0:
            continue
        wc = brentq(lambda x: Lw(x).imag, w[idx], w[idx + 1])
        Lc = Lw(wc)
        if Lc.real < 0 and 1.0 / abs(Lc) < gm:
            gm, w_pc = 1.0 / abs(Lc), wc
    # gain crossovers
    pm, w_gc, dm = math.inf, math.nan, math.inf
    mag = np.abs(L) - 1.0
    for idx in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        wc = brentq(lambda x: abs(Lw(x)) - 1.0, w[idx], w[idx + 1])
        Lc = Lw(wc)
        pmi = math.degrees(math.atan2(Lc.imag, Lc.real)) + 180.0
        pmi = (pmi + 180.0) % 360.0 - 180.0
        if pmi < pm:
            pm, w_gc = pmi, wc
        if pmi > 0:
            dm = min(dm, math.radians(pmi) / wc)
        else:
            dm = 0.0
    return FrequencyMetrics(ms=ms, w_ms=w_ms, mt=mt, gain_margin=gm, w_pc=w_pc,
                            phase_margin=pm, w_gc=w_gc, delay_margin=dm, stable=stable,
                            encirclements=enc)


@dataclass(frozen=True)
class UltimatePoint:
    """Ultimate (critical) gain and period of the P-controlled exact-delay loop.

    Attributes
    ----------
    ku : float
        Ultimate gain = gain margin of G (factor).
    tu : float
        Ultimate period 2 pi / w_c, seconds.
    wc : float
        Phase-crossover frequency, rad/s.
    gm_db : float
        Gain margin of G in dB (the paper's 15.4026 dB).
    """

    ku: float
    tu: float
    wc: float
    gm_db: float


def ultimate_point(plant: FOPTD) -> UltimatePoint:
    """Exact ultimate point: w_c solves w theta + atan(w tau) = pi; k_u = 1/|G(j w_c)|.

    For the paper plant: w_c = 5.8047 rad/s, k_u = 5.8902, T_u = 1.0824 s.

    Raises
    ------
    ParameterError
        If theta = 0 (the phase never reaches -180 degrees: no ultimate point).
    """
    k, tau, theta = plant.k, plant.tau, plant.theta
    if theta == 0.0:
        raise ParameterError("theta: the ultimate point needs a delay > 0 (phase never reaches -180 deg)")
    f = lambda w: w * theta + math.atan(w * tau) - math.pi  # noqa: E731
    hi = math.pi / theta
    wc = brentq(f, 1e-12, hi, xtol=1e-14, rtol=1e-15)
    ku = math.sqrt(1.0 + (wc * tau) ** 2) / abs(k)
    return UltimatePoint(ku=ku, tu=2.0 * math.pi / wc, wc=wc, gm_db=20.0 * math.log10(ku))
