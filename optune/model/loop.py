"""The Padé closed loop: plant with its delay replaced by a Padé(n) approximant, plus PID.

State z = [x_pade (n), x (plant lag), I (integral), F (derivative filter, if tf > 0)],
inputs [r (setpoint), d (load disturbance at the plant input)], outputs [y, u].

With an ideal derivative (tf = 0) the loop has an algebraic path u -> Padé feedthrough
-> dy/dt -> u, solved here in closed form, and a setpoint step gives an impulse
kd c r0 delta(t) in u; the state is shifted by the jump it causes (xi = z - J r), so the
returned (A, B, C, D) describe y and the impulse-free part of u exactly.

References
----------
.. [1] C. Enwerem, I. Okoro, "Optimal Controller Tuning Technique for a First-Order
       Process with Time Delay" (the paper in shared/paper), eqs. (6)-(8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..errors import ParameterError
from .controller import PID
from .pade import check_order, pade_ss
from .plant import FOPTD
from .stability import routh_array


@dataclass(frozen=True)
class LoopSS:
    """Closed-loop state space z' = A z + B [r, d]^T, [y, u]^T = C z + D [r, d]^T.

    State order: Padé states, plant lag x, integral I (if ki != 0), filter F (if kd != 0
    and tf > 0).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    order: int

    @property
    def poles(self) -> np.ndarray:
        """Closed-loop poles (eigenvalues of A), sorted by real part, in rad/s."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    @property
    def stable(self) -> bool:
        """True if every pole has a negative real part."""
        return bool(np.all(self.poles.real < 0.0))


def pade_loop(plant: FOPTD, pid: PID, order: int = 1) -> LoopSS:
    """Closed loop of ``plant`` (delay -> Padé(order)) with ``pid``.

    Parameters
    ----------
    plant : FOPTD
        The process; for theta = 0 no Padé states are added.
    pid : PID
        Controller (tf = 0: ideal derivative).
    order : int
        Padé order 1..12.

    Raises
    ------
    ParameterError
        If the ideal-derivative loop is singular (1 + kd k D_pade / tau = 0).
    """
    order = check_order(order)
    k, tau, theta = plant.k, plant.tau, plant.theta
    kp, ki, kd, tf, b, c = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
    if theta > 0.0:
        Ap, Bp, Cp, Dp = pade_ss(order).scaled(theta)
        n = order
    else:
        Ap, Bp, Cp, Dp = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0
        n = 0
    filt = kd != 0.0 and tf > 0.0
    integ = ki != 0.0
    nz = n + 1 + int(integ) + int(filt)
    ix = n
    ii = n + 1 if integ else -1
    iF = n + 1 + int(integ) if filt else -1
    # u = Ku z + Kr r + Kd d + Kw * w, with w = Cp xp + Dp (u + d)
    Ku = np.zeros(nz)
    Ku[ix] = -kp
    if integ:
        Ku[ii] = ki
    Kr = kp * b
    Kw = 0.0
    if filt:
        Ku[ix] += -kd / tf
        Ku[iF] = -kd / tf
        Kr += kd * c / tf
    elif kd != 0.0:
        # ideal derivative: -kd dy/dt = -kd (-x + k w)/tau
        Ku[ix] += kd / tau
        Kw = -kd * k / tau
    # eliminate the algebraic loop: u (1 - Kw Dp) = Ku z + Kr r + Kw (Cp xp + Dp d)
    den = 1.0 - Kw * Dp
    if abs(den) < 1e-12:
        raise ParameterError("kd: the ideal-derivative loop is singular (kd k D/tau = -1)")
    Cw = np.zeros(nz)
    Cw[:n] = Cp
    Uz = (Ku + Kw * Cw) / den
    Ur = Kr / den
    Ud = Kw * Dp / den
    # w = Cw z + Dp (u + d)
    Wz = Cw + Dp * Uz
    Wr = Dp * Ur
    Wd = Dp * (Ud + 1.0)
    A = np.zeros((nz, nz))
    B = np.zeros((nz, 2))
    # Padé states: xp' = Ap xp + Bp (u + d)
    if n:
        A[:n, :n] = Ap
        A[:n, :] += np.outer(Bp, Uz)
        B[:n, 0] = Bp * Ur
        B[:n, 1] = Bp * (Ud + 1.0)
    # plant lag: x' = (-x + k w)/tau
    A[ix, ix] += -1.0 / tau
    A[ix, :] += k / tau * Wz
    B[ix, 0] = k / tau * Wr
    B[ix, 1] = k / tau * Wd
    # integral: I' = r - x
    if integ:
        A[ii, ix] = -1.0
        B[ii, 0] = 1.0
    if filt:
        A[iF, ix] = -1.0 / tf
        A[iF, iF] = -1.0 / tf
        B[iF, 0] = c / tf
    C = np.zeros((2, nz))
    D = np.zeros((2, 2))
    C[0, ix] = 1.0
    C[1, :] = Uz
    D[1, 0] = Ur
    D[1, 1] = Ud
    if not filt and kd != 0.0 and c != 0.0:
        # impulse kd c r0 delta(t) in u (amplified by the loop) -> state jump J r0
        a = kd * c / den
        J = np.zeros(nz)
        J[:n] = Bp * a
        J[ix] = k / tau * Dp * a
        B[:, 0] = B[:, 0] + A @ J
        D[:, 0] = D[:, 0] + C @ J
    return LoopSS(A=A, B=B, C=C, D=D, order=order)


def loop_tf(loop: LoopSS, input: str = "r", output: str = "y") -> tuple[np.ndarray, np.ndarray]:
    """Transfer function (num, den, descending powers, den monic) of one channel."""
    from scipy.signal import ss2tf

    j = {"r": 0, "d": 1}[input]
    i = {"y": 0, "u": 1}[output]
    num, den = ss2tf(loop.A, loop.B[:, [j]], loop.C[[i], :], loop.D[[i], [j]].reshape(1, 1))
    num = np.trim_zeros(np.where(np.abs(num[0]) < 1e-12 * np.max(np.abs(num[0])), 0.0, num[0]),
                        "f")
    return num, den


def loop_zeros(loop: LoopSS, input: str = "r", output: str = "y") -> np.ndarray:
    """Transmission zeros of one channel (generalised eigenvalues of the Rosenbrock pencil)."""
    j = {"r": 0, "d": 1}[input]
    i = {"y": 0, "u": 1}[output]
    nz = loop.A.shape[0]
    M = np.block([[loop.A, loop.B[:, [j]]], [loop.C[[i], :], loop.D[[i], [j]].reshape(1, 1)]])
    N = np.zeros_like(M)
    N[:nz, :nz] = np.eye(nz)
    ev = sla.eigvals(M, N)
    ev = ev[np.isfinite(ev)]
    return ev[np.lexsort((ev.imag, ev.real))]


def is_minimum_phase(loop: LoopSS, input: str = "r", output: str = "y") -> bool:
    """True if all poles and zeros of the channel are in the open left half-plane."""
    z = loop_zeros(loop, input, output)
    return bool(loop.stable and np.all(z.real < 0.0))


def characteristic_polynomial(plant: FOPTD, pid: PID, order: int = 1) -> np.ndarray:
    """Closed-loop characteristic polynomial (descending), polynomial form.

    s (tf s + 1)(tau s + 1) D(theta s) + k N(theta s) [(kp tf + kd) s^2 + (kp + ki tf) s + ki]
    (factors that cancel for P/PD structures are dropped). Ill-conditioned above order ~8;
    use :func:`pade_loop` poles for numbers.
    """
    from .pade import pade_tf

    cn, cd = pid.feedback_tf()
    if plant.theta > 0.0:
        pn, pd = pade_tf(plant.theta, order)
    else:
        pn, pd = np.array([1.0]), np.array([1.0])
    gd = np.polymul([plant.tau, 1.0], pd)
    gn = plant.k * pn
    return np.polyadd(np.polymul(gd, cd), np.polymul(gn, cn))


def p_gain_stability_interval(plant: FOPTD, order: int = 1) -> tuple[float, float, float]:
    """Interval (K_low, K_high) of P gains that stabilise the Padé(order) loop, and w at K_high.

    Crossings of the imaginary axis happen where the Padé open loop G_n(jw) is real,
    at K = -1/G_n(jw) (w = 0 gives K = -1/k). The interval containing K = 0 is returned,
    with the frequency (rad/s) of the sustained oscillation at its upper end.
    For order 1 and the paper plant this is (-1, 7.667) (the paper's -1 < K < 7.67).
    """
    order = check_order(order)
    k, tau, theta = plant.k, plant.tau, plant.theta
    if theta == 0.0:
        lo, hi = sorted([-1.0 / k, np.inf if k > 0 else -np.inf])
        return lo, hi, np.inf
    ss = pade_ss(order)
    # phase of G_n(jw): -atan(w tau) - (phase lag of the all-pass); find where Im G_n = 0
    w = np.concatenate([[0.0], np.logspace(-4, 4, 40000) / theta])
    G = k * ss.frequency_response(w, theta) / (1j * w * tau + 1.0)
    cands: list[tuple[float, float]] = [(-1.0 / k, 0.0)]
    im = G.imag
    for i in np.nonzero(np.sign(im[1:-1]) != np.sign(im[2:]))[0] + 1:
        # refine by bisection
        a, bnd = w[i], w[i + 1]
        for _ in range(60):
            m = 0.5 * (a + bnd)
            gm = k * ss.frequency_response(np.array([m]), theta)[0] / (1j * m * tau + 1.0)
            ga = k * ss.frequency_response(np.array([a]), theta)[0] / (1j * a * tau + 1.0)
            if np.sign(gm.imag) == np.sign(ga.imag):
                a = m
            else:
                bnd = m
        m = 0.5 * (a + bnd)
        gm = k * ss.frequency_response(np.array([m]), theta)[0] / (1j * m * tau + 1.0)
        if abs(gm.real) > 1e-14:
            cands.append((-1.0 / gm.real, m))
    neg = [c for c in cands if c[0] < 0]
    pos = [c for c in cands if c[0] > 0]
    lo = max(neg, key=lambda c: c[0]) if neg else (-np.inf, np.nan)
    hi = min(pos, key=lambda c: c[0]) if pos else (np.inf, np.nan)
    return float(lo[0]), float(hi[0]), float(hi[1] if hi[0] > 0 else lo[1])


def routh_table_p_gain(plant: FOPTD, order: int = 1) -> list[list[tuple[float, float]]]:
    """Routh array of the Padé(order) P-loop as affine terms (a + b K) where exact.

    Valid (entries exactly affine in K) for order 1; for higher orders entries are
    rational in K and this returns their values at K = 0 and their slope at K = 0.
    """
    def arr(K: float) -> list[list[float]]:
        return routh_array(list(characteristic_polynomial(plant, PID(kp=K), order)))

    a0, a1 = arr(0.0), arr(1.0)
    return [[(x0, x1 - x0) for x0, x1 in zip(r0, r1)] for r0, r1 in zip(a0, a1)]
