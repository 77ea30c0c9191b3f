"""Exact frequency response of the loop, with e^(-j w theta) evaluated exactly.

L(jw) = C(jw) G(jw),  G(jw) = G0(jw) e^(-j w theta) (the FOPTD's k/(j w tau + 1), or any
plant's rational part, :meth:`frequency_response`), C(jw) = kp + ki/(jw) + kd jw/(tf jw + 1).

M_s = max_w |1/(1 + L(jw))|, gain margin at the phase crossovers (L real negative),
phase margin at the gain crossovers (|L| = 1), delay margin = min PM/w_gc (s), the peak
control sensitivity ||KS||_inf = max_w |C(jw)/(1 + L(jw))| (measurement noise to u), and a
Nyquist verdict from the winding number of 1 + L around the origin (the open loop
has no right-half-plane poles: optune's plants are stable or have one pole at s = 0; the
m poles of L at s = 0, integral action and an integrating plant, m = 2 for a PI on an
IPTD, are indented on the right).

The figures are suprema/infima over all w > 0, not over a window: the grid
(:func:`frequency_grid`) resolves the delay's phase rotation and ends where a rigorous
bound of |L| beyond it shows that no peak or phase crossover there can change M_s, M_t
or the gain margin by more than :data:`TAIL_TOL` (relative), and that |L| < 1 there (no
gain crossover, no Nyquist winding). M_s includes the tail's limit, so it is never below
1 (|S| -> 1 as L -> 0) except for the delay-free loop with an ideal derivative and
kd k > 0, where |S| -> 1/(1 + kd k/tau) < 1 is right (and, for other plants, a
delay-free loop whose L(j inf) = rho_s > 0, e.g. a biproper plant's). With a delay and
rho = |L(j inf)| > 0 (an ideal derivative on a plant of relative degree one, or any
controller on a biproper plant) L turns through -rho on every period 2 pi/theta: M_s >=
1/(1 - rho) and GM <= 1/rho, and rho >= 1 is refused (a neutral, unstable loop).

For figures, :func:`loop_frequency_responses` gives L, S and T of several controllers on
one grid (:func:`common_frequency_grid`) as :class:`LoopFrequencyResponse` data.

References
----------
.. [1] S. Skogestad, I. Postlethwaite, *Multivariable Feedback Control*, 2nd ed.,
       Wiley, 2005, sec. 2.4 (M_s, margins).
.. [2] K. J. Åström, R. M. Murray, *Feedback Systems*, 2nd ed., 2021, ch. 10 (Nyquist).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..errors import ParameterError
from ..model.controller import PID
from ..model.plants import FOPTD, Plant

__all__ = [
    "COMMON_LOG_POINTS", "FrequencyMetrics", "LINEAR_STEP_PHASE", "LoopFrequencyResponse",
    "KS_TAIL_DECADES", "MAX_LINEAR_POINTS", "POINTS_PER_DECADE", "TAIL_TOL", "UltimatePoint",
    "common_frequency_grid",
    "frequency_grid", "frequency_metrics", "loop_frequency_responses", "loop_response",
    "nyquist_encirclements", "refine_max", "ultimate_point",
]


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
    ks : float
        Peak control sensitivity ||KS||_inf = max |C(jw)/(1 + L(jw))|, plant-input units
        per output unit (inf for an unstable loop or an ideal derivative).
    w_ks : float
        Frequency of that peak, rad/s (inf where it is the limit w -> inf).
    w_dm : float
        Gain-crossover frequency of the delay margin, rad/s (the crossover of the smallest
        PM/w_gc: not always that of the smallest phase margin).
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
    ks: float = math.nan
    w_ks: float = math.nan
    w_dm: float = math.nan

    @property
    def gain_margin_db(self) -> float:
        """Gain margin in dB."""
        return 20.0 * math.log10(self.gain_margin) if self.gain_margin > 0 else -math.inf

    def as_dict(self) -> dict[str, float | bool | int]:
        return asdict(self)


def loop_response(plant: Plant, pid: PID, w: np.ndarray) -> np.ndarray:
    """L(jw) = C(jw) G(jw) with the exact delay, w in rad/s (w > 0)."""
    return pid.frequency_response(w) * plant.frequency_response(w)


#: epsilon of the tail bound (relative). The grid is extended until no frequency beyond its
#: last point can raise M_s or M_t, or lower the gain margin, by more than a factor
#: 1 + epsilon (ten times tighter than the verification's relative tolerance of 1e-3 on
#: M_s); with no phase crossover on the grid, every crossover beyond it has GM >= 1/epsilon
#: (80 dB; the gain margin is then reported as inf).
TAIL_TOL = 1e-4

#: Log-grid density in points per decade (0.46 % a step; the former fixed 4000 points
#: gave 450-700 a decade).
POINTS_PER_DECADE = 500

#: Delay phase per step of the linear grid, rad (pi/16 = 11.25 degrees).
LINEAR_STEP_PHASE = math.pi / 16.0

#: Cap on the linear grid's points (its cost); past it the tail bound is applied
#: conservatively (see :func:`frequency_metrics`).
MAX_LINEAR_POINTS = 200_000


@dataclass(frozen=True)
class _Tail:
    """A rigorous bound of the loop beyond a frequency W: :meth:`delta` (W) = d with

    * a delay (theta > 0): |L(jw)| <= rho + d for every w >= W, rho = |kd k/tau| with an
      ideal derivative (tf = 0) and 0 otherwise;
    * no delay: |L(jw) - kd k/tau| <= d (with kd = 0 for a filtered derivative).

    Filtered derivative (or none): |C(jw)| <= |kp| + |ki|/w + |kd|/tf (kd w/|1 + j w tf|
    increases to kd/tf), and both factors of (|kp| + |kd|/tf + |ki|/w) |k|/sqrt(1 + (w tau)^2)
    decrease. Ideal derivative: kd j w k/(j w tau + 1) = rho_s - rho_s/(j w tau + 1), so
    L = e^(-j w theta) (rho_s + r), r = (A + ki/(j w)) k/(j w tau + 1), A = kp - kd/tau,
    with |r| <= (|A| + |ki|/w) |k|/sqrt(1 + (w tau)^2) (the bound without a delay) and,
    exactly, Re r = k (A - ki tau)/(1 + (w tau)^2), |r|^2 = k^2 (A^2 + ki^2/w^2)/(1 + (w tau)^2),
    so |L|^2 = rho^2 + 2 rho_s Re r + |r|^2 <= rho^2 + (p + q/w^2)/(1 + (w tau)^2), with
    p = 2 |rho_s k (A - ki tau)| + k^2 A^2, q = k^2 ki^2: |L| - rho = O(1/w^2), not O(1/w).
    """

    rho_s: float  # kd k/tau (ideal derivative) or 0
    theta: float
    tau: float
    a: float      # linear bound (a + b/w)/sqrt(1 + (w tau)^2)
    b: float
    p: float = 0.0  # quadratic bound (ideal derivative with a delay)
    q: float = 0.0

    @property
    def quadratic(self) -> bool:
        return self.rho_s != 0.0 and self.theta > 0.0

    @property
    def rho(self) -> float:
        """|kd k/tau| (0 with a filtered derivative)."""
        return abs(self.rho_s)

    @property
    def m_c(self) -> float:
        """The bound of |1 + L| beyond W is m_c - d: 1 - rho with a delay (L turns through
        -rho on every period 2 pi/theta), |1 + kd k/tau| without."""
        return 1.0 - self.rho if self.theta > 0.0 else abs(1.0 + self.rho_s)

    def closed(self, d: float) -> bool:
        """True if a bound d beyond the grid closes the Nyquist count there: 1 + L keeps
        away from 0 (d < m_c) and |L| < 1 (no winding)."""
        return d < self.m_c and self.rho + d < 1.0

    def delta(self, w: float) -> float:
        """d at W = w (non-increasing in w)."""
        if self.quadratic:
            z = (self.p + self.q / w**2) / (1.0 + (w * self.tau) ** 2)
            return z / (math.sqrt(self.rho**2 + z) + self.rho)  # sqrt(rho^2 + z) - rho
        return (self.a + self.b / w) / math.sqrt(1.0 + (w * self.tau) ** 2)

    def w_for(self, target: float) -> float:
        """A frequency W with delta(W) <= target (inf if target <= 0): from
        1 + (w tau)^2 >= (w tau)^2, the positive root of tau^2 u x^2 - p x - q (x = w^2,
        u = target (2 rho + target)), or of tau target w^2 - a w - b."""
        if not target > 0.0:
            return math.inf
        tau = self.tau
        if self.quadratic:
            u = target * (2.0 * self.rho + target)
            p, q = self.p, self.q
            return math.sqrt((p + math.sqrt(p * p + 4.0 * tau**2 * u * q)) / (2.0 * tau**2 * u))
        a, b = self.a, self.b
        return (a + math.sqrt(a * a + 4.0 * target * tau * b)) / (2.0 * target * tau)

    def grid_range(self, plant: Plant, pid: PID) -> tuple[float, float, np.ndarray | None]:
        """(w_min, w_top, extra) of the FOPTD's grid: w_min = 1e-4/max(tau, theta, tf),
        w_top = 10/tau, no extra points."""
        tau, theta = self.tau, self.theta
        scales = [tau] + ([theta] if theta > 0 else []) + ([pid.tf] if pid.tf > 0 else [])
        return 1e-4 / max(scales), 10.0 / tau, None


def _tail(plant: FOPTD, pid: PID) -> _Tail:
    """The tail bound of the loop (raises ParameterError for a neutral ideal derivative)."""
    k, tau = plant.k, plant.tau
    kp, ki, kd, tf = pid.kp, pid.ki, pid.kd, pid.tf
    if kd != 0.0 and tf == 0.0:
        rho_s = kd * k / tau
        if abs(rho_s) >= 1.0:
            raise ParameterError(
                "kd: with an ideal derivative and |kd k/tau| >= 1 the loop is neutral and unstable"
            )
        A = kp - kd / tau
        return _Tail(rho_s=rho_s, theta=plant.theta, tau=tau, a=abs(A * k), b=abs(ki * k),
                     p=2.0 * abs(rho_s * k * (A - ki * tau)) + (k * A) ** 2, q=(k * ki) ** 2)
    a = (abs(kp) + (abs(kd) / tf if kd != 0.0 else 0.0)) * abs(k)
    return _Tail(rho_s=0.0, theta=plant.theta, tau=tau, a=a, b=abs(ki * k))


@dataclass(frozen=True, eq=False)
class _RationalTail:
    """The tail bound of :class:`_Tail` for any plant: L(jw) e^(j w theta) = rho_s + r(jw).

    With L0 = C G0 = N/D (C's and G0's polynomials multiplied), rho_s = lim L0(jw) as
    w -> inf (N[0]/D[0] when deg N = deg D: a biproper plant's feedthrough times
    C(inf) = kp + kd/tf, or an ideal derivative on a plant of relative degree one; else
    0) and r = L0 - rho_s = Nr/D strictly proper. For w > w0 = max_j |p_j| (the moduli of
    D's roots: G0's poles, C's 0 and -1/tf):

        |r(jw)| <= g(w) = sum_i |nr_i| w^i / (|D[0]| prod_j (w - |p_j|)),

    |D(jw)| >= |D[0]| prod_j |w - |p_j|| by the triangle inequality and |Nr(jw)| <= sum
    |nr_i| w^i; g is non-increasing there (every term of the numerator over w^deg D
    decreases, every factor 1 - |p_j|/w of the denominator increases) and O(w^-1).

    * no delay, or rho_s = 0: d = g (|L - rho_s| <= d, |L| <= rho + d);
    * a delay and rho_s != 0: |L|^2 = rho^2 + 2 rho_s Re r + |r|^2 with Re r(jw) =
      E(jw), E(s) = (r(s) + r(-s))/2 = Ev(s)/(D(s) D(-s)), Ev the even part of
      Nr(s) D(-s) (its odd powers are exactly zero, so deg Ev <= 2 deg D - 2): |E| <=
      sum_i |ev_i| w^i/(|D[0]| prod_j (w - |p_j|))^2 = O(w^-2), and |L| <= rho + d with
      d = sqrt(rho^2 + z) - rho, z = 2 rho |E| + g^2 = O(w^-2), as for the FOPTD.

    What it assumes: the plant is proper (a biproper plant, D != 0, does not roll off:
    |L| -> rho = |C(inf) D| > 0, and the tail sets M_s >= 1/(1 - rho), GM <= 1/rho as the
    ideal derivative does for the FOPTD); the pole moduli are np.roots' (inflated by a
    relative 1e-9 for its rounding).
    """

    rho_s: float
    theta: float
    w0: float
    lead: float
    poles: np.ndarray
    r_num: np.ndarray  # |coefficients| of Nr, ascending powers
    e_num: np.ndarray  # |coefficients| of Ev, ascending powers

    @property
    def quadratic(self) -> bool:
        return self.rho_s != 0.0 and self.theta > 0.0

    @property
    def rho(self) -> float:
        """|rho_s| = lim |L(jw)|."""
        return abs(self.rho_s)

    @property
    def m_c(self) -> float:
        """The bound of |1 + L| beyond W is m_c - d (as :attr:`_Tail.m_c`)."""
        return 1.0 - self.rho if self.theta > 0.0 else abs(1.0 + self.rho_s)

    def closed(self, d: float) -> bool:
        """True if d closes the Nyquist count beyond the grid: with a delay 1 + L stays in
        |z - 1| < 1 (d < m_c, rho + d < 1); without one, within d < m_c of 1 + rho_s."""
        return d < self.m_c and (self.theta == 0.0 or self.rho + d < 1.0)

    def _ratio(self, a: np.ndarray, w: float, power: int) -> float:
        n = self.poles.size
        if not np.any(a):
            return 0.0
        num = float(np.sum(a * np.power(w, np.arange(a.size) - power * n, dtype=float)))
        den = (self.lead * float(np.prod(1.0 - self.poles / w))) ** power
        return num / den

    def delta(self, w: float) -> float:
        """d at W = w (non-increasing for w > w0; inf at or below w0)."""
        if not w > self.w0:
            return math.inf
        g = self._ratio(self.r_num, w, 1)
        if self.quadratic:
            z = 2.0 * self.rho * self._ratio(self.e_num, w, 2) + g * g
            return z / (math.sqrt(self.rho**2 + z) + self.rho)  # sqrt(rho^2 + z) - rho
        return g

    def w_for(self, target: float) -> float:
        """A frequency W with delta(W) <= target (inf if target <= 0): doubling, or
        halving down to w0, then a bisection on log w to 0.1 %."""
        if not target > 0.0:
            return math.inf
        hi = 2.0 * self.w0 if self.w0 > 0.0 else 1.0
        lo = self.w0
        if self.delta(hi) <= target:
            for _ in range(2000):
                mid = 0.5 * hi
                if not mid > self.w0 or self.delta(mid) > target:
                    lo = max(mid, self.w0)
                    break
                hi = mid
        else:
            for _ in range(2000):
                lo, hi = hi, 2.0 * hi
                if self.delta(hi) <= target:
                    break
            else:
                return math.inf
        for _ in range(60):
            if hi <= lo * 1.001:
                break
            mid = math.sqrt(lo * hi) if lo > 0.0 else 0.5 * hi
            if self.delta(mid) <= target:
                hi = mid
            else:
                lo = mid
        return hi

    def grid_range(self, plant: Plant, pid: PID) -> tuple[float, float, np.ndarray | None]:
        """(w_min, w_top, extra) of any plant's grid: :func:`_generic_range`."""
        return _generic_range(plant, pid)


def _loop_polynomials(plant: Plant, pid: PID) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, D, |roots of D|): L0 = C G0 = N/D, descending powers (N's leading zeros cut),
    D's root moduli from G0's poles and C's (0 with integral action, 1/tf with a filter)."""
    num_g, den_g = plant.rational()
    nc, dc = pid.feedback_tf()
    N = np.trim_zeros(np.polymul(np.asarray(nc, dtype=float), num_g), "f")
    if N.size == 0:
        N = np.zeros(1)
    D = np.polymul(np.asarray(dc, dtype=float), den_g)
    pc = ([0.0] if dc.size > 1 and dc[-1] == 0.0 else []) + \
        ([1.0 / pid.tf] if pid.kd != 0.0 and pid.tf > 0.0 else [])
    poles = np.concatenate([np.abs(plant.poles()), np.array(pc, dtype=float)])
    return N, D, poles


def _rational_tail(plant: Plant, pid: PID) -> _RationalTail:
    """The tail bound of any plant's loop (see :class:`_RationalTail`).

    Raises
    ------
    ParameterError
        An ideal derivative on a biproper plant (L improper); a neutral loop with a delay,
        |rho_s| >= 1 (unstable for any delay); without a delay 1 + rho_s = 0 (singular).
    """
    N, D, poles = _loop_polynomials(plant, pid)
    ideal = pid.kd != 0.0 and pid.tf == 0.0
    if N.size > D.size:
        raise ParameterError("tf: an ideal derivative (tf = 0) needs a strictly proper "
                             "plant (deg num < deg den); give a filter tf > 0 or N")
    if N.size == D.size:
        rho_s = float(N[0] / D[0])
        Nr = (N - rho_s * D)[1:]  # the leading coefficient is 0 by construction
    else:
        rho_s = 0.0
        Nr = N
    theta = plant.theta
    if theta > 0.0 and abs(rho_s) >= 1.0:
        if ideal:
            raise ParameterError(
                f"kd: with an ideal derivative and |kd lim s G0(s)| = {abs(rho_s):.4g} >= 1 "
                "the loop is neutral and unstable")
        raise ParameterError(
            f"kp: with the plant's feedthrough, |L(j inf)| = |(kp + kd/tf) G0(inf)| = "
            f"{abs(rho_s):.4g} >= 1: the delayed loop is neutral and unstable")
    if theta == 0.0 and abs(1.0 + rho_s) < 1e-12:
        raise ParameterError("kp: the loop is singular (1 + L(j inf) = 0: the controller's "
                             "direct path cancels the plant's)")
    n = D.size - 1
    Dm = D * (-1.0) ** (n - np.arange(D.size))  # D(-s)
    P = np.polymul(Nr, Dm) if Nr.size else np.zeros(1)
    P = np.array(P, dtype=float)
    P[(P.size - 1 - np.arange(P.size)) % 2 == 1] = 0.0  # the even part: odd powers are 0
    poles = poles * (1.0 + 1e-9)
    return _RationalTail(rho_s=rho_s, theta=theta,
                         w0=float(np.max(poles)) if poles.size else 0.0,
                         lead=abs(float(D[0])), poles=poles,
                         r_num=np.abs(Nr[::-1]), e_num=np.abs(P[::-1]))


def _tail_of(plant: Plant, pid: PID) -> _Tail | _RationalTail:
    """The FOPTD's own tail (:func:`_tail`, its numbers unchanged) or the generic one; each
    gives its grid's range (:meth:`_Tail.grid_range`, :meth:`_RationalTail.grid_range`)."""
    if isinstance(plant, FOPTD):   # the closed-form bound on k/(j w tau + 1), as always
        return _tail(plant, pid)
    return _rational_tail(plant, pid)


def _integrators(plant: Plant, pid: PID) -> int:
    """Poles of L at s = 0 (net of zeros there): the FOPTD's 1 with integral action; in
    general the controller's and the plant's (a PI on an integrating plant: 2)."""
    N, D, _ = _loop_polynomials(plant, pid)
    zd = D.size - np.trim_zeros(D, "b").size
    zn = N.size - np.trim_zeros(N, "b").size if np.any(N) else 0
    return max(zd - zn, 0)


def _tail_limits(tail: _Tail | _RationalTail) -> tuple[float, float, float]:
    """The tail's own limits (w -> inf): lim sup |S| = 1/m_c, lim sup |T| = rho/m_c and
    lim inf of the crossovers' GM = 1/rho (with a delay L -> (kd k/tau) e^(-j w theta)
    turns through -rho on every period 2 pi/theta; without one L -> kd k/tau, a crossover
    in the limit if negative), inf if none. With a filtered derivative: 1, 0, inf."""
    rho, mc = tail.rho, tail.m_c
    gm = 1.0 / rho if rho > 0.0 and (tail.theta > 0.0 or tail.rho_s < 0.0) else math.inf
    return 1.0 / mc, rho / mc, gm


def _tail_targets(tail: _Tail | _RationalTail, ms: float, mt: float,
                  gm: float) -> tuple[float, float, float, float]:
    """The largest d = delta(W) for which nothing beyond W changes ms, mt or gm by more
    than :data:`TAIL_TOL` (relative), and (the fourth) for which |L| != 1 there (< 1; > 1
    without a delay and rho > 1: no gain crossover).

    With the bound d of :class:`_Tail` beyond W: |S| <= 1/(m_c - d),
    |T| <= (rho + d)/(m_c - d), a phase crossover there has GM >= 1/(rho + d), and
    |L| <= rho + d (|L| >= rho - d > 1 for a delay-free rho > 1). ``ms`` >= 1/m_c,
    ``mt`` >= rho/m_c and ``gm`` <= the tail's limit 1/rho (:func:`_tail_limits`) make the
    targets positive (but for an identically zero loop, whose d is 0).
    """
    rho, mc, e = tail.rho, tail.m_c, TAIL_TOL
    t_ms = mc - 1.0 / (ms * (1.0 + e))
    q = mt * (1.0 + e)
    t_mt = (q * mc - rho) / (1.0 + q)
    if math.isfinite(gm):
        t_gm = (1.0 + e) / gm - rho
    elif tail.theta == 0.0 and tail.rho_s > 0.0:
        t_gm = tail.rho_s * (1.0 - e)  # L stays within d of rho_s > 0: no crossover at all
    else:
        t_gm = e  # no crossover on the grid: those beyond have GM >= 1/e
    t_l = abs(1.0 - rho) * (1.0 - e)  # |L| < 1 (> 1 for rho > 1): no gain crossover
    return t_ms, t_mt, t_gm, t_l


def _grid_points(wmin: float, lo: float, hi: float, dw: float,
                 extra: np.ndarray | None = None) -> np.ndarray:
    """The grid's points in (lo, hi), and hi: log points wmin 10^(i/POINTS_PER_DECADE),
    linear points wmin + i dw (none if dw is inf), the ``extra`` points in (lo, hi)
    (resonances), sorted. Nested: the grid up to W2 >= W1 holds every point of the grid
    up to W1 below W1."""
    r = POINTS_PER_DECADE
    i0 = max(int(math.floor(r * math.log10(lo / wmin))), 0)
    i1 = int(math.ceil(r * math.log10(hi / wmin)))
    parts = [wmin * 10.0 ** (np.arange(i0, i1 + 1) / r), np.array([hi])]
    if math.isfinite(dw):
        j0 = max(int(math.floor((lo - wmin) / dw)), 0)
        j1 = int(math.ceil((hi - wmin) / dw))
        parts.append(wmin + dw * np.arange(j0, j1 + 1))
    if extra is not None and extra.size:
        parts.append(extra[(extra > lo) & (extra <= hi)])
    w = np.unique(np.concatenate(parts))
    return w[(w > lo) & (w <= hi)]


def _grid_estimates(L: np.ndarray) -> tuple[float, float, float]:
    """Sampled max |S|, max |T| and a gain margin: 1/ the smaller |L| of each pair of
    samples bracketing a phase crossover (both with Re L < 0; one passing between samples
    of opposite Re L is near the origin, with a large GM), so not below the exact one."""
    mag = np.abs(L)
    one = np.abs(1.0 + L)
    ms = float(np.max(1.0 / one))
    mt = float(np.max(mag / one))
    im = L.imag
    idx = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:]))
                     & (L.real[:-1] < 0) & (L.real[1:] < 0))[0]
    gm = float(1.0 / np.max(np.minimum(mag[idx], mag[idx + 1]))) if idx.size else math.inf
    return ms, mt, gm


#: Damping below which a complex pole or zero of L gets its own grid points (the log grid's
#: 0.46 % steps resolve a resonance of relative width zeta >= 0.1 with >= 20 points).
RESONANCE_DAMPING = 0.1


def _generic_range(plant: Plant, pid: PID) -> tuple[float, float, np.ndarray]:
    """(w_min, w_top, extra) of a non-FOPTD loop's grid.

    The corner frequencies of L0 = C G0: the moduli of G0's and C's non-zero poles and
    zeros, 1/theta, and with m >= 1 poles at 0 (integrators, the plant's and the
    controller's) the low-frequency crossover |K|^(1/m), L0 ~ K/s^m. w_min is 1e-4 times
    the lowest, so below it L0 is K/s^m (|L| >= 1e4, its phase within ~1e-4 rad of
    K's - m 90 deg: where the indentation of the Nyquist count joins); w_top a decade
    above the highest. ``extra``: points every |Re q|/10 over +-10 |Re q| around |Im q| of
    each complex pole or zero q with damping below :data:`RESONANCE_DAMPING`."""
    nc, _ = pid.feedback_tf()
    nc = np.trim_zeros(np.asarray(nc, dtype=float), "f")
    czeros = np.roots(nc) if nc.size > 1 else np.zeros(0)
    cpoles = [1.0 / pid.tf] if pid.kd != 0.0 and pid.tf > 0.0 else []
    roots = np.concatenate([plant.poles(), plant.zeros(), czeros,
                            -np.array(cpoles, dtype=float)])
    mods = np.abs(roots)
    corners = list(mods[mods > 0.0])
    if plant.theta > 0.0:
        corners.append(1.0 / plant.theta)
    m = _integrators(plant, pid)
    if m >= 1:
        N, D, _ = _loop_polynomials(plant, pid)
        Np, Dp = np.trim_zeros(N, "b"), np.trim_zeros(D, "b")
        K = float(Np[-1] / Dp[-1])
        corners.append(abs(K) ** (1.0 / m))
    if not corners:
        corners = [1.0]
    wmin = 1e-4 * min(corners)
    w_top = 10.0 * max(corners)
    res = roots[(roots.imag != 0.0) & (roots.real != 0.0)
                & (np.abs(roots.real) < RESONANCE_DAMPING * np.abs(roots))]
    offs = np.arange(-100, 101) / 10.0
    pts = [abs(q.imag) + abs(q.real) * offs for q in res]
    extra = np.unique(np.concatenate(pts)) if pts else np.zeros(0)
    return wmin, w_top, extra[extra > wmin]


def _sampled_loop(plant: Plant, pid: PID
                  ) -> tuple[np.ndarray, np.ndarray, _Tail | _RationalTail]:
    """The grid, L on it, and the tail bound; see :func:`frequency_grid`."""
    theta = plant.theta
    tail = _tail_of(plant, pid)
    wmin, w_top, extra = tail.grid_range(plant, pid)
    dw = LINEAR_STEP_PHASE / theta if theta > 0 else math.inf
    w_cap = wmin + MAX_LINEAR_POINTS * dw  # inf without a delay
    w_hi = min(max(tail.w_for(0.35 * tail.m_c), w_top), w_cap)
    w = np.concatenate([[wmin], _grid_points(wmin, wmin, w_hi, dw, extra)])
    L = loop_response(plant, pid, w)
    ms, mt, gm = _grid_estimates(L)
    ms_inf, mt_inf, gm_inf = _tail_limits(tail)
    ms, mt, gm = max(ms, ms_inf), max(mt, mt_inf), min(gm, gm_inf)
    if _integrators(plant, pid) >= 1:
        mt = max(mt, 1.0)  # |T| -> 1 as w -> 0 with an integrator in the loop
    ws, Ls = [w], [L]
    for it in range(1000):
        target = min(_tail_targets(tail, ms, mt, gm))
        if tail.delta(w_hi) <= target or w_hi >= w_cap:
            break
        w_next = tail.w_for(target)
        if not math.isfinite(gm) and theta > 0.0 and it < 100:
            # a phase crossover lies within 4 pi/theta (the delay turns the phase by 2 pi
            # more than the rational part's total variation, <= 2 pi): find it first,
            # doubling (lag-dominant loops meet it well before)
            w_next = min(w_next, w_hi + 5.0 * math.pi / theta, 2.0 * w_hi)
        w_next = min(w_next, w_cap)
        if not math.isfinite(w_next):
            break  # (not reached: the targets are positive) frequency_metrics bounds the tail
        wn = _grid_points(wmin, w_hi, w_next, dw, extra)
        Ln = loop_response(plant, pid, wn)
        e_ms, e_mt, e_gm = _grid_estimates(np.concatenate([Ls[-1][-1:], Ln]))
        ms, mt, gm = max(ms, e_ms), max(mt, e_mt), min(gm, e_gm)
        ws.append(wn)
        Ls.append(Ln)
        w_hi = w_next
    if len(ws) == 1:
        return w, L, tail
    return np.concatenate(ws), np.concatenate(Ls), tail


def frequency_grid(plant: Plant, pid: PID) -> np.ndarray:
    """Frequency grid (rad/s) of :func:`frequency_metrics`, provably covering the peaks.

    FOPTD: from w_min = 1e-4/max(tau, theta, tf). Any other plant: from w_min = 1e-4
    times the lowest corner of L0 = C G0 (the non-zero moduli of G0's and C's poles and
    zeros, 1/theta, and with m integrators in the loop, m = 2 for a PI on an integrating
    plant, the crossover |K|^(1/m) of L0 ~ K/s^m), so that below w_min L is K/(jw)^m to
    ~1e-4 (|S| -> 0, |T| -> 1 monotonically; the Nyquist indentation joins there), plus
    points every |Re q|/10 around each lightly damped pole or zero q (damping below
    :data:`RESONANCE_DAMPING`). Then log points (:data:`POINTS_PER_DECADE` a decade)
    and, with a delay, linear points every pi/(16 theta) (<= 11.25 degrees of delay phase a
    step), up to a last point W chosen adaptively from a rigorous tail bound d (see
    :class:`_Tail`, :class:`_RationalTail`): |L(jw)| <= rho + d for all w >= W
    (|L(jw) - rho_s| <= d without a delay), rho = |rho_s| = lim |L(jw)|: 0 with a filtered
    derivative on a strictly proper plant, |kd k/tau| with an ideal one on the FOPTD
    (|kd lim s G0(s)| on any plant of relative degree one), |(kp + kd/tf) G0(inf)| on a
    biproper plant (D != 0: it does not roll off).

    What the bound assumes of a general plant: G0 proper (an ideal derivative needs a
    relative degree >= 1) and the moduli of its poles as computed (np.roots, inflated by
    1e-9); the bound holds above the largest of them and is O(1/w) (O(1/w^2) for |L| -
    rho with a delay and rho > 0), so W is finite for every proper loop.

    Guarantee: W is extended until, beyond it, |S| <= 1/(m_c - d) <= M_s (1 + eps),
    |T| <= (rho + d)/(m_c - d) <= M_t (1 + eps), every phase crossover has
    GM >= 1/(rho + d) >= GM/(1 + eps) (>= 1/eps when the grid has none) and |L| < 1 (no
    gain crossover, no Nyquist winding; without a delay |L| stays within d < m_c of
    rho_s, and |L| != 1), with eps = :data:`TAIL_TOL`, m_c = 1 - rho with
    a delay (|1 + rho_s| without), and M_s, M_t, GM the sampled figures up to W. With a
    filtered derivative this is |S| <= 1/(1 - d), |T| <= d/(1 - d), GM >= 1/d. So peaks
    and phase crossovers beyond W cannot change the figures by more than eps. Below W
    the figures are the sampled ones, refined between samples (as for the FOPTD).

    Cost: W stops where the bound drops below ~1 - 1/M_s, just past the features; the
    linear part is capped at :data:`MAX_LINEAR_POINTS` points (the grid then ends
    there, fully resolved, and :func:`frequency_metrics` applies the bound conservatively).

    Raises
    ------
    ParameterError
        If kd: an ideal derivative with |kd k/tau| >= 1 (|rho_s| >= 1 for any plant, a
        neutral, unstable loop); tf: an ideal derivative on a biproper plant; kp: with a
        delay, a biproper plant's |rho_s| >= 1 (neutral and unstable), without one
        1 + rho_s = 0 (a singular loop).
    """
    return _sampled_loop(plant, pid)[0]


#: Points of the log part of :func:`common_frequency_grid`.
COMMON_LOG_POINTS = 4000


def common_frequency_grid(plant: Plant, pids: Sequence[PID]) -> np.ndarray:
    """One frequency grid (rad/s) for several controllers of ``plant``.

    The union of their :func:`frequency_grid` ranges [w_lo, w_hi] (w_hi at least twice
    each one's ||KS|| peak frequency ``w_ks``): :data:`COMMON_LOG_POINTS`
    log-spaced points and, with a delay, linear points every pi/(16 theta) (resolving the
    delay's phase rotation as :func:`frequency_grid` does; at most
    :data:`MAX_LINEAR_POINTS`), and for a plant other than the FOPTD the points around its
    lightly damped poles and zeros, sorted and unique. Empty for no controllers.

    Raises
    ------
    ParameterError
        As :func:`frequency_grid` (an ideal derivative with |kd k/tau| >= 1).
    """
    if not pids:
        return np.zeros(0)
    grids = [frequency_grid(plant, pid) for pid in pids]
    w_lo = min(float(g[0]) for g in grids)
    w_hi = max(float(g[-1]) for g in grids)
    # and past each controller's ||KS|| peak (a filtered derivative's lies above the
    # figures of L): the control-sensitivity panel shows it
    peaks = [frequency_metrics(plant, pid).w_ks for pid in pids]
    w_hi = max([w_hi] + [2.0 * p for p in peaks if math.isfinite(p)])
    parts = [np.logspace(math.log10(w_lo), math.log10(w_hi), COMMON_LOG_POINTS)]
    if plant.theta > 0:
        dw = math.pi / (16.0 * plant.theta)  # LINEAR_STEP_PHASE/theta
        n = math.ceil((w_hi - w_lo) / dw) + 1   # steps of at most dw
        parts.append(np.linspace(w_lo, w_hi, int(min(max(n, 2), MAX_LINEAR_POINTS))))
    for pid in pids:  # the resonances' points (:func:`frequency_grid`; the FOPTD has none)
        extra = _tail_of(plant, pid).grid_range(plant, pid)[2]
        if extra is not None:
            parts.append(extra[(extra >= w_lo) & (extra <= w_hi)])
    return np.unique(np.concatenate(parts))


@dataclass(frozen=True, eq=False)
class LoopFrequencyResponse:
    """The exact-delay frequency response of one loop: L, S and T on a grid.

    Computed by :func:`loop_frequency_responses`; the figures of :mod:`optune.io.plot`
    draw it. The arrays are read-only.

    Attributes
    ----------
    label : str
        Name of the controller (the legend entry).
    plant : Plant
    pid : PID
    w : ndarray
        Frequencies, rad/s (increasing; shared by the loops computed together).
    L : ndarray of complex
        Loop transfer L(jw) = C(jw) G0(jw) e^(-jw theta) (:func:`loop_response`).
    S : ndarray of complex
        Sensitivity 1/(1 + L(jw)) (inf or nan where L = -1).
    T : ndarray of complex
        Complementary sensitivity L/(1 + L(jw)).
    KS : ndarray of complex
        Control sensitivity C(jw)/(1 + L(jw)) (measurement noise to u).
    """

    label: str
    plant: Plant
    pid: PID
    w: np.ndarray
    L: np.ndarray
    S: np.ndarray
    T: np.ndarray
    KS: np.ndarray

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of L(jw), degrees, unwrapped along ``w`` (continuous: the delay's
        -w theta goes on below -180 deg instead of jumping back by 360).

        The exact grid steps the delay's phase by at most ``LINEAR_STEP_PHASE`` where it
        is linear, so the unwrapping follows the curve. With m >= 2 poles of L at s = 0 (a
        PI on an integrating plant) the curve starts near the negative real axis, where
        the principal angle may be +180 deg; it is then taken by whole turns to start
        within 180 deg of the asymptote -90 m deg.
        """
        ph = np.degrees(np.unwrap(np.angle(self.L)))
        m = _integrators(self.plant, self.pid)
        if m >= 2 and ph.size:
            ph = ph - 360.0 * round((float(ph[0]) + 90.0 * m) / 360.0)
        return ph


def loop_frequency_responses(plant: Plant, loops: Sequence[tuple[str, PID]], *,
                             w: np.ndarray | None = None
                             ) -> tuple[LoopFrequencyResponse, ...]:
    """L(jw), S(jw) and T(jw) of several controllers of ``plant`` on one grid.

    Parameters
    ----------
    plant : Plant
    loops : sequence of (label, PID)
    w : ndarray, optional
        Frequencies (rad/s, > 0); default :func:`common_frequency_grid` of the
        controllers.

    Returns
    -------
    tuple of LoopFrequencyResponse
        One per controller, in the order given, all on the same ``w``.

    Raises
    ------
    ParameterError
        As :func:`frequency_grid` (an ideal derivative with |kd k/tau| >= 1), if ``w`` is
        not given.
    """
    if w is None:
        w = common_frequency_grid(plant, [pid for _, pid in loops])
    w = np.array(w, dtype=float)
    w.setflags(write=False)
    out = []
    for label, pid in loops:
        L = loop_response(plant, pid, w)
        with np.errstate(divide="ignore", invalid="ignore"):
            S = 1.0 / (1.0 + L)
            T = L / (1.0 + L)
            KS = pid.frequency_response(w) * S
        for a in (L, S, T, KS):
            a.setflags(write=False)
        out.append(LoopFrequencyResponse(label=str(label), plant=plant, pid=pid, w=w,
                                         L=L, S=S, T=T, KS=KS))
    return tuple(out)


def _winding(f: np.ndarray, m: int, tail_closed: bool, negative_limit: bool = False) -> int:
    """Clockwise encirclements of 0 by f = 1 + L on the Nyquist contour, from f on the
    grid (w > 0), with ``m`` poles of L at s = 0 indented on the right."""
    ph = np.unwrap(np.angle(f))
    delta_pos = ph[-1] - ph[0]
    if tail_closed:
        # beyond the grid 1 + L stays in the disc |z - 1| < 1 (or |z - 1 - rho_s| < 1 + rho_s
        # without a delay): its argument returns to 0 at w -> inf with no further winding;
        # without a delay and 1 + rho_s < 0 (``negative_limit``) it returns to pi
        if negative_limit:
            delta_pos += float(np.angle(-np.conj(f[-1])))  # pi - arg f, wrapped
        else:
            delta_pos -= float(np.angle(f[-1]))
    # the integrators' indentation on the right: L ~ K/s^m sweeps m half circles at
    # infinity clockwise (-m pi); w -> 0+ is where the indentation joins
    delta_indent = -math.pi * m if m else 0.0
    total = 2.0 * delta_pos + delta_indent
    return int(round(-total / (2.0 * math.pi)))


def _count(plant: Plant, pid: PID, f: np.ndarray, tail: _Tail | _RationalTail,
           closed: bool) -> int:
    """:func:`_winding` of f = 1 + L on the grid for ``plant``'s loop."""
    neg = isinstance(tail, _RationalTail) and tail.theta == 0.0 and 1.0 + tail.rho_s < 0.0
    return _winding(f, _integrators(plant, pid), closed, neg)


def nyquist_encirclements(plant: Plant, pid: PID, w: np.ndarray | None = None,
                          L: np.ndarray | None = None) -> int:
    """Clockwise encirclements of -1 by L(jw), w from -inf to inf, the poles of L at s = 0
    (integral action, an integrating plant: m of them) indented on the right.

    The open loop has no right-half-plane poles (optune's plants are stable or have one
    pole at 0; C's are at 0 and -1/tf), so this is the number of closed-loop RHP poles.
    The indentation s = eps e^(j phi), phi from -90 to 90 deg, maps to L ~ K/s^m: m half
    circles at infinity, clockwise (-m pi in the argument of 1 + L), joined at w -> 0+ to
    the grid's first point, where L is K/(jw)^m to ~1e-4 (:func:`frequency_grid`).
    On the default grid the tail bound proves |L| < 1 beyond its last point (without a
    delay: |L - rho_s| < |1 + rho_s|), so the curve 1 + L does not wind there and its
    argument returns to 0 (pi if 1 + rho_s < 0).
    ``w`` may pass another grid (the tail is then closed only if the bound holds at its last
    point), and ``L`` :func:`loop_response` on ``w`` when the caller has it already.
    """
    tail = _tail_of(plant, pid)
    if w is None:
        w, L, _ = _sampled_loop(plant, pid)
    f = 1.0 + (loop_response(plant, pid, w) if L is None else L)
    if np.any(np.abs(f) < 1e-12):
        return 10**6  # passes through -1: marginal; treat as unstable
    d = tail.delta(float(w[-1]))
    return _count(plant, pid, f, tail, tail.closed(d))


def _loop_at(plant: Plant, pid: PID) -> Callable[[float], complex]:
    """w -> L(jw) for one frequency, with the operations of :func:`loop_response` on
    Python complex numbers (the scalar root searches call it tens of times)."""
    kp, ki, kd, tf = pid.kp, pid.ki, pid.kd, pid.tf
    G = plant.evaluator()   # the FOPTD's closed form, else Horner on G0

    def L(w: float) -> complex:
        s = 1j * float(w)
        c = kp + ki / s + kd * s / (tf * s + 1.0)
        return c * G(s)

    return L


def refine_max(fun: Callable[[float], float], w: np.ndarray, i: int) -> tuple[float, float]:
    """The maximum of ``fun`` near the sample ``w[i]``: a bounded scalar search between
    the neighbours ``w[i - 1]`` and ``w[i + 1]``, never below ``fun(w[i])``.

    Parameters
    ----------
    fun : callable
        A scalar function of one frequency (e.g. |S(jw)|).
    w : ndarray
        Increasing sample points.
    i : int
        Index of the sampled maximum (or a local one).

    Returns
    -------
    (float, float)
        The maximum and where it is.
    """
    lo = w[max(i - 1, 0)]
    hi = w[min(i + 1, w.size - 1)]
    if hi <= lo:
        return float(fun(w[i])), float(w[i])
    res = minimize_scalar(lambda x: -fun(x), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-10 * max(1.0, hi)})
    if -res.fun > fun(w[i]):
        return float(-res.fun), float(res.x)
    return float(fun(w[i])), float(w[i])


def _peak(fun: Callable[[float], float], w: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """max of ``fun`` sampled as ``v`` on ``w``: of the sampled local maxima, the one whose
    parabola through its neighbours peaks highest (so the right one of two humps of nearly
    equal height) refined by :func:`refine_max`; never below the largest sample."""
    i = int(np.argmax(v))
    n = v.size
    if n < 3:
        return float(v[i]), float(w[i])
    y0, y1, y2 = v[:-2], v[1:-1], v[2:]
    loc = np.nonzero((y1 >= y0) & (y1 >= y2))[0]
    j = i
    if loc.size:
        x0, x1, x2 = w[loc], w[loc + 1], w[loc + 2]
        a0, a1, a2 = y0[loc], y1[loc], y2[loc]
        d1, d2 = x1 - x0, x2 - x1
        s1, s2 = (a1 - a0) / d1, (a2 - a1) / d2
        curv = (s2 - s1) / (d1 + d2)            # y = curv (x - xv)^2 + yv
        slope = (s1 * d2 + s2 * d1) / (d1 + d2)  # dy/dx at x1
        with np.errstate(divide="ignore", invalid="ignore"):
            rise = np.where(curv < 0.0, -slope**2 / (4.0 * curv), 0.0)
        rise = np.minimum(rise, a1 - np.minimum(a0, a2))  # no blow-up on flat samples
        k = int(np.argmax(a1 + rise))
        if a1[k] + rise[k] > v[i]:
            j = int(loc[k]) + 1
    m, wm = refine_max(fun, w, j)
    if m < v[i]:
        return float(v[i]), float(w[i])
    return m, wm


def _bracketed_root(fun: Callable[[float], float], a: float, b: float) -> float:
    """brentq of ``fun`` on [a, b], whose samples changed sign there; if the scalar
    evaluation does not (a sample within rounding of the root: e.g. |L| = 1 on a grid
    point), the end nearer to the root."""
    fa, fb = fun(a), fun(b)
    if fa == 0.0 or fb == 0.0 or (fa > 0.0) == (fb > 0.0):
        return a if abs(fa) <= abs(fb) else b
    return float(brentq(fun, a, b))


#: Decades of the smooth upper bound of |KS| beyond the exact grid
#: (:func:`_control_sensitivity`).
KS_TAIL_DECADES = 6


def _ks_tail(plant: Plant, pid: PID, tail: _Tail | _RationalTail, W: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """Upper bounds of |C S| beyond W (past the frequency grid): (w_i, b_i) with b_i >=
    sup |KS| over [w_i, inf), non-increasing.

    With a delay |1 + L| >= 1 - |L| (|L| < 1 there, :func:`frequency_grid`), so |KS| <=
    |C|/(1 - |L|): a function without the delay's oscillation, sampled on a log grid of
    :data:`POINTS_PER_DECADE` a decade over :data:`KS_TAIL_DECADES` decades; without a
    delay |KS| itself is smooth there and sampled so. Beyond the last point W2:
    (|c_inf| + e_c(W2))/(m_c - d(W2)), c_inf = kp + kd/tf = C(j inf), e_c(w) = |ki|/w +
    |kd|/(tf |1 + j w tf|) >= |C(jw) - c_inf| (non-increasing), d the tail bound of |L|
    (:class:`_Tail`). The bound is tight to within the change of |C| and |L| over one
    turn of the delay 2 pi/theta: on each turn L passes the negative real axis, where
    |KS| = |C|/(1 - |L|)."""
    w = W * 10.0 ** (np.arange(0, KS_TAIL_DECADES * POINTS_PER_DECADE + 1) / POINTS_PER_DECADE)
    C = pid.frequency_response(w)
    L = C * plant.frequency_response(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        if plant.theta > 0.0:
            mag = np.abs(L)
            env = np.where(mag < 1.0, np.abs(C) / (1.0 - mag), math.inf)
        else:
            env = np.abs(C) / np.abs(1.0 + L)
    W2 = float(w[-1])
    d = tail.delta(W2)
    c_inf = pid.kp + (pid.kd / pid.tf if pid.kd != 0.0 else 0.0)
    e_c = abs(pid.ki) / W2 + (abs(pid.kd) / (pid.tf * math.hypot(1.0, W2 * pid.tf))
                              if pid.kd != 0.0 else 0.0)
    end = (abs(c_inf) + e_c) / (tail.m_c - d) if d < tail.m_c else math.inf
    env = np.maximum(np.nan_to_num(env, nan=math.inf), end)
    return w, np.maximum.accumulate(env[::-1])[::-1]


def _control_sensitivity(plant: Plant, pid: PID, w: np.ndarray, L: np.ndarray,
                         tail: _Tail | _RationalTail) -> tuple[float, float]:
    """||KS||_inf = sup_w |C(jw)/(1 + L(jw))| of a stable loop and where it is.

    The samples on the grid of :func:`frequency_grid` (its L), the largest refined as
    M_s is (:func:`_peak`), and the limit |c_inf|/m_c as w -> inf (c_inf = kp + kd/tf;
    with a delay |S| comes back to 1/(1 - rho) on every turn). The grid ends where the
    figures of L are settled, but |C| may still grow (a filtered derivative up to 1/tf):
    the exact grid is extended (doubling, with the same log and linear points) until the
    rigorous bound of :func:`_ks_tail` beyond it cannot raise the figure by more than
    :data:`TAIL_TOL` (relative); at the linear grid's cap (:data:`MAX_LINEAR_POINTS`)
    the bound itself is the figure (the safe side of a limit). An ideal derivative
    (tf = 0, kd != 0): inf (|C| grows without bound).
    """
    if pid.kd != 0.0 and pid.tf == 0.0:
        return math.inf, math.inf
    kp, ki, kd, tf = pid.kp, pid.ki, pid.kd, pid.tf
    Lw = _loop_at(plant, pid)

    def ks_at(x: float) -> float:
        s = 1j * float(x)
        return abs((kp + ki / s + kd * s / (tf * s + 1.0)) / (1.0 + Lw(x)))

    def samples(wv: np.ndarray, Lv: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.abs(pid.frequency_response(wv)) / np.abs(1.0 + Lv)

    ws, vs = [w], [samples(w, L)]
    c_inf = kp + (kd / tf if kd != 0.0 else 0.0)
    ks_inf = abs(c_inf) / tail.m_c
    theta = plant.theta
    dw = LINEAR_STEP_PHASE / theta if theta > 0 else math.inf
    wmin = float(w[0])
    w_cap = wmin + MAX_LINEAR_POINTS * dw
    W = float(w[-1])
    wt, bt = _ks_tail(plant, pid, tail, W)
    top = max(float(np.max(vs[0])), ks_inf)
    capped = math.nan
    while True:
        # the samples' largest value is within the refinement of the peak (a fraction of
        # TAIL_TOL below it), so it is the test's figure
        bound = float(bt[min(int(np.searchsorted(wt, W)), bt.size - 1)])
        if bound <= top * (1.0 + TAIL_TOL):
            break
        if W >= min(w_cap, float(wt[-1])):
            capped = bound
            break
        W_next = min(2.0 * W, w_cap, float(wt[-1]))
        wn = _grid_points(wmin, W, W_next, dw)
        ws.append(wn)
        vs.append(samples(wn, loop_response(plant, pid, wn)))
        top = max(top, float(np.max(vs[-1])))
        W = W_next
    wa, va = (ws[0], vs[0]) if len(ws) == 1 else (np.concatenate(ws), np.concatenate(vs))
    ks, w_ks = _peak(ks_at, wa, va)
    if ks < ks_inf:
        ks, w_ks = ks_inf, math.inf
    if capped > ks:
        ks, w_ks = capped, math.inf
    return float(ks), float(w_ks)


def frequency_metrics(plant: Plant, pid: PID) -> FrequencyMetrics:
    """M_s, M_t, margins, delay margin and Nyquist stability of the exact-delay loop.

    On :func:`frequency_grid`, whose tail bound keeps every figure within
    :data:`TAIL_TOL` (relative) of its supremum/infimum over all w > 0. M_s and M_t
    include the tail's limits: M_s >= 1/m_c >= 1 with a delay or a filtered derivative
    (|S| -> 1 as L -> 0; with an ideal derivative |S| comes back to 1/(1 - rho) on every
    turn of the delay, and the gain margin to 1/rho), M_t >= rho/m_c; a figure set by that
    limit has its frequency inf. M_t >= 1 with an integrator in the loop (integral action
    or an integrating plant: |T| -> 1 as w -> 0; below w_min the loop is K/(jw)^m to
    1e-4, where |S| and |T| are monotone).

    Any plant (:data:`~optune.model.plants.Plant`): the same figures from the exact
    L(jw) = C(jw) G(jw) (G's own :meth:`frequency_response`); the FOPTD's path and numbers
    are those of the FOPTD-only code. With a PI on an integrating plant L ~ -ki k/w^2 as
    w -> 0 (a double integrator), the Nyquist count indents both poles (see
    :func:`nyquist_encirclements`).

    Should the grid's cap (:data:`MAX_LINEAR_POINTS`) stop it before the bound meets the
    tolerance, the bound itself is used: M_s and M_t raised and GM lowered to the worst
    values it allows (and ``stable`` False, M_s inf, if it cannot prove |L| < 1), so the
    figures stay on the safe side of a verdict.

    Raises
    ------
    ParameterError
        As :func:`frequency_grid`: kd, an ideal derivative with |kd k/tau| >= 1 (a
        neutral, unstable loop; |kd lim s G0(s)| for other plants); tf, an ideal
        derivative on a biproper plant; kp, a biproper plant's neutral or singular loop.
    """
    w, L, tail = _sampled_loop(plant, pid)
    rho, mc = tail.rho, tail.m_c
    d = tail.delta(float(w[-1]))
    tail_ok = tail.closed(d)
    f = 1.0 + L
    if np.any(np.abs(f) < 1e-12):
        enc = 10**6  # passes through -1: marginal; treat as unstable
    else:
        enc = _count(plant, pid, f, tail, tail_ok)
    stable = enc == 0 and tail_ok
    absf = np.abs(f)
    S = 1.0 / absf
    T = np.abs(L) / absf
    Lw = _loop_at(plant, pid)
    ms, w_ms = _peak(lambda x: abs(1.0 / (1.0 + Lw(x))), w, S)
    mt, _ = _peak(lambda x: abs(1.0 - 1.0 / (1.0 + Lw(x))), w, T)
    ms_inf, mt_inf, gm_inf = _tail_limits(tail)
    if ms < ms_inf:  # the tail's limit (|S| -> 1 as L -> 0)
        ms, w_ms = ms_inf, math.inf
    mt = max(mt, mt_inf)
    if _integrators(plant, pid) >= 1:
        mt = max(mt, 1.0)  # |T| -> 1 as w -> 0 with an integrator in the loop
    # phase crossovers: Im L changes sign with Re L < 0
    gm, w_pc = math.inf, math.nan
    im = L.imag
    for idx in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        if L.real[idx] >= 0 and L.real[idx + 1] >= 0:
            continue
        wc = _bracketed_root(lambda x: Lw(x).imag, w[idx], w[idx + 1])
        Lc = Lw(wc)
        if Lc.real < 0 and 1.0 / abs(Lc) < gm:
            gm, w_pc = 1.0 / abs(Lc), wc
    if gm_inf < gm:
        gm, w_pc = gm_inf, math.inf
    # where the grid stopped short of a target (its cap): the bound itself, conservatively
    t_ms, t_mt, t_gm, _ = _tail_targets(tail, ms, mt, gm)
    if d > t_ms:
        ms, w_ms = (1.0 / (mc - d) if d < mc else math.inf), math.inf
    if d > t_mt:
        mt = (rho + d) / (mc - d) if d < mc else math.inf
    if d > t_gm:
        gm, w_pc = 1.0 / (rho + d), math.inf
    if not stable:
        ms = math.inf
    # gain crossovers
    pm, w_gc, dm, w_dm = math.inf, math.nan, math.inf, math.nan
    mag = np.abs(L) - 1.0
    for idx in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        wc = _bracketed_root(lambda x: abs(Lw(x)) - 1.0, w[idx], w[idx + 1])
        Lc = Lw(wc)
        pmi = math.degrees(math.atan2(Lc.imag, Lc.real)) + 180.0
        pmi = (pmi + 180.0) % 360.0 - 180.0
        if pmi < pm:
            pm, w_gc = pmi, wc
        dmi = math.radians(pmi) / wc if pmi > 0 else 0.0
        if dmi < dm:
            dm, w_dm = dmi, wc
    ks, w_ks = (_control_sensitivity(plant, pid, w, L, tail) if stable
                else (math.inf, math.inf))
    return FrequencyMetrics(ms=ms, w_ms=w_ms, mt=mt, gain_margin=gm, w_pc=w_pc,
                            phase_margin=pm, w_gc=w_gc, delay_margin=dm, stable=stable,
                            encirclements=enc, ks=ks, w_ks=w_ks, w_dm=w_dm)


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


def ultimate_point(plant: Plant) -> UltimatePoint:
    """Exact ultimate point: the gain k_u and frequency w_c at which the P loop
    k_u sign(k) G(s) is marginally stable (the Nyquist curve through -1).

    FOPTD: w_c solves w theta + atan(w tau) = pi; k_u = 1/|G(j w_c)|. For the paper
    plant: w_c = 5.8047 rad/s, k_u = 5.8902, T_u = 1.0824 s.

    Any other plant: k_u is the gain margin of the loop sign(k) G (the smallest 1/|G| over
    the phase crossovers, where sign(k) G(jw) is real and negative: the first gain at which
    the P loop, stable for small gains as G is stable or integrating, loses stability),
    and w_c its crossover, from a scan of the exact G(jw) refined by Brent's method
    (:func:`_ultimate_point_generic`; the rules' ultimate point too). For the IPTD
    k e^(-theta s)/s: w_c = pi/(2 theta), k_u = pi/(2 k theta).

    Raises
    ------
    ParameterError
        If theta = 0 for the FOPTD (the phase never reaches -180 degrees: no ultimate
        point); for another plant if the phase of sign(k) G never reaches -180 degrees,
        or a biproper plant with a delay has its ultimate gain at infinite frequency.
    """
    if not isinstance(plant, FOPTD):   # the FOPTD's closed form below, as always
        return _ultimate_point_generic(plant)
    k, tau, theta = plant.k, plant.tau, plant.theta
    if theta == 0.0:
        raise ParameterError(
            "theta: the ultimate point needs a delay > 0 (phase never reaches -180 deg)")
    f = lambda w: w * theta + math.atan(w * tau) - math.pi  # noqa: E731
    hi = math.pi / theta
    wc = brentq(f, 1e-12, hi, xtol=1e-14, rtol=1e-15)
    ku = math.sqrt(1.0 + (wc * tau) ** 2) / abs(k)
    return UltimatePoint(ku=ku, tu=2.0 * math.pi / wc, wc=wc, gm_db=20.0 * math.log10(ku))


#: Frequency ratio between neighbouring points of the phase-crossover scan of
#: :func:`ultimate_point` (a step of 0.05 %).
_SCAN_RATIO = 1.0005


def _ultimate_point_generic(plant: Plant) -> UltimatePoint:
    """The exact ultimate point of a plant other than the FOPTD, on |k| G.

    The P loop K |k| G(s)/k is stable for small K > 0 (G stable, or one integrator) and
    loses stability where the exact G(jw) crosses the negative real axis, at
    K = -1/G(jw): k_u is the smallest such K, T_u = 2 pi / w there. The crossings are
    the sign changes of Im G(jw) on a log grid from 1e-4 of the slowest to 1e3 over the
    fastest time scale (plant time constants and theta; a step of 0.05 %), refined by
    Brent's method to rtol 1e-14. A biproper plant with a delay crosses again and again
    as w -> inf with |G| -> |D|: where that limit is at least the largest finite
    crossing's |G|, the ultimate point lies at infinite frequency and is refused.
    """
    if plant.k < 0.0:
        plant = plant.with_gain(-plant.k)
    theta = plant.theta
    fast, slow = plant.time_scales()
    lo = min(fast, theta) if theta > 0.0 else fast
    hi = max(slow, theta)
    n = int(math.ceil(math.log(1e7 * hi / lo) / math.log(_SCAN_RATIO)))
    w = np.geomspace(1e-4 / hi, 1e3 / lo, n)
    G = np.asarray(plant.frequency_response(w))
    i = np.nonzero((np.sign(G.imag[:-1]) * np.sign(G.imag[1:]) < 0.0)
                   & (G.real[:-1] + G.real[1:] < 0.0))[0]

    def imag(x: float) -> float:
        return float(plant.frequency_response(np.array([x]))[0].imag)

    best: tuple[float, float] | None = None
    if i.size:
        # refine the crossings whose grid estimate of K is within 1 % of the smallest
        k_grid = -2.0 / (G.real[i] + G.real[i + 1])
        for j in i[k_grid <= 1.01 * float(np.min(k_grid))]:
            wc = brentq(imag, float(w[j]), float(w[j + 1]), xtol=1e-300, rtol=1e-14)
            re = float(plant.frequency_response(np.array([wc]))[0].real)
            if re < 0.0 and (best is None or -1.0 / re < best[0]):
                best = (-1.0 / re, wc)
    if best is None:
        raise ParameterError("plant: the phase of G(jw) never reaches -180 deg: no "
                             "ultimate point")
    num, den = plant.rational()
    D = abs(num[0] / den[0]) if num.size == den.size else 0.0
    if theta > 0.0 and D > 0.0 and D >= 1.0 / best[0]:
        raise ParameterError(f"plant: biproper with a delay: the P loop's ultimate gain "
                             f"1/|D| = {1.0 / D:.4g} lies at infinite frequency")
    ku, wc = best
    return UltimatePoint(ku=ku, tu=2.0 * math.pi / wc, wc=wc, gm_db=20.0 * math.log10(ku))
