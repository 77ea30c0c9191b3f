"""The Padé closed loop: plant with its delay replaced by a Padé(n) approximant, plus PID.

State z = [x_pade (n), x (plant lag), I (integral), F (derivative filter, if tf > 0)],
inputs [r (setpoint), d (load disturbance at the plant input)], outputs [y, u].

With an ideal derivative (tf = 0) the loop has an algebraic path u -> Padé feedthrough
-> dy/dt -> u, solved here in closed form, and a setpoint step gives an impulse
kd c r0 delta(t) in u; the state is shifted by the jump it causes (xi = z - J r), so the
returned (A, B, C, D) describe y and the impulse-free part of u exactly.

The assembly (:func:`loop_matrices`) and the characteristic polynomial
(:func:`characteristic_coefficients`) are written once, generic over the arithmetic:
:func:`pade_loop` runs them on numpy arrays, the tuner (:mod:`optune.tuning.nlp`) on
CasADi SX, handing in its own :class:`Arithmetic` (this layer does not import CasADi).

References
----------
.. [1] C. Enwerem, I. Okoro, "Optimal Controller Tuning Technique for a First-Order
       Process with Time Delay" (the paper in shared/paper), eqs. (6)-(8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
import scipy.linalg as sla

from ..errors import ParameterError
from .controller import PID, derivative_kind
from .pade import check_order, pade_ss, pade_tf
from .plant import FOPTD
from .stability import routh_array

__all__ = ["NUMPY", "Arithmetic", "LoopMatrices", "LoopSS", "NumpyArithmetic",
           "characteristic_coefficients", "characteristic_polynomial", "is_minimum_phase",
           "loop_matrices", "loop_tf", "loop_zeros", "p_gain_stability_interval", "pade_loop",
           "polyadd", "polymul", "routh_table_p_gain"]


# ============================================================================ arithmetic
class Arithmetic(Protocol):
    """The matrix arithmetic :func:`loop_matrices` is written on: 2-D matrices that support
    ``M[i, j]`` and slice reads and writes, + - with matrices, * / with scalars; scalars
    are floats or symbols. :data:`NUMPY` is numpy's; the tuner hands in CasADi's (SX)."""

    def zeros(self, rows: int, cols: int) -> Any:
        """A rows x cols matrix of zeros."""
        ...

    def constant(self, values: np.ndarray) -> Any:
        """A 2-D float array as a matrix of this arithmetic."""
        ...

    def outer(self, col: Any, row: Any) -> Any:
        """The product of an n x 1 and a 1 x m matrix (n x m)."""
        ...


class NumpyArithmetic:
    """:class:`Arithmetic` on numpy float arrays."""

    def zeros(self, rows: int, cols: int) -> np.ndarray:
        return np.zeros((rows, cols))

    def constant(self, values: np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=float)

    def outer(self, col: np.ndarray, row: np.ndarray) -> np.ndarray:
        return np.outer(col, row)


NUMPY = NumpyArithmetic()


# ============================================================================ the loop
class LoopMatrices(NamedTuple):
    """The Padé closed loop in one arithmetic: z' = A z + Br r + Bd d, y = Cy z,
    u = Cu z + Dur r + Dud d (column matrices B, row matrices C, scalars D).

    ``Jr`` (ideal derivative only, else None) is the state jump per unit setpoint step
    that the impulse kd c r0 delta(t) in u causes (an n_z x 1 matrix).
    """

    A: Any
    Br: Any
    Bd: Any
    Cy: Any
    Cu: Any
    Dur: Any
    Dud: Any
    Jr: Any = None


def loop_matrices(ops: Arithmetic, order: int, k: Any, tau: Any, theta: Any, kp: Any, ki: Any,
                  kd: Any, tf: Any, b: Any, c: Any, *, integral: bool,
                  derivative: str) -> LoopMatrices:
    """The closed loop of k e^(-theta s)/(tau s + 1), the delay replaced by Padé(``order``)
    (``order`` = 0: no delay states), with a PID, written once for every arithmetic.

    State z = [x_pade (order), x (plant lag), I (if ``integral``), F (if ``derivative``
    is "filter")]. The control law is u = Ku z + Kr r + Kw w with w = Cp x_pade +
    Dp (u + d) the delayed plant input; with an ideal derivative (Kw != 0: -kd dy/dt =
    -kd (-x + k w)/tau) the algebraic loop u -> w -> u is solved in closed form, which
    needs numbers (1 - Kw Dp != 0 is checked). The gains may be symbolic for "none" and
    "filter".

    Parameters
    ----------
    ops : Arithmetic
        :data:`NUMPY`, or the tuner's CasADi arithmetic.
    order : int
        Padé states (0..12).
    k, tau, theta, kp, ki, kd, tf, b, c : scalar
        Plant and controller (gains of absent actions are not used).
    integral : bool
        Integral state present.
    derivative : str
        "none", "filter" (state F) or "ideal" (tf = 0, numbers only).

    Raises
    ------
    ParameterError
        If the ideal-derivative loop is singular (1 + kd k D_pade / tau = 0).
    """
    n = order
    filt = derivative == "filter"
    ideal = derivative == "ideal"
    nz = n + 1 + int(integral) + int(filt)
    ix, ii, iF = n, n + 1, n + 1 + int(integral)
    if n:
        ss = pade_ss(n)
        Ap = ops.constant(ss.A) / theta
        Bp = ops.constant(ss.B.reshape(-1, 1)) / theta
        Cp = ops.constant(ss.C.reshape(1, -1))
        Dp = ss.D
    else:  # no delay: the plant input is u + d itself
        Dp = 1.0
    # u = Ku z + Kr r + Kw w
    Ku = ops.zeros(1, nz)
    Ku[0, ix] = -kp
    Kr = kp * b
    if integral:
        Ku[0, ii] = ki
    Kw = 0.0
    if filt:
        Ku[0, ix] = Ku[0, ix] - kd / tf
        Ku[0, iF] = -kd / tf
        Kr = Kr + kd * c / tf
    elif ideal:
        Ku[0, ix] = Ku[0, ix] + kd / tau
        Kw = -kd * k / tau
    Cw = ops.zeros(1, nz)
    if n:
        Cw[0, :n] = Cp
    if ideal:
        # eliminate the algebraic loop: u (1 - Kw Dp) = Ku z + Kr r + Kw (Cw z + Dp d)
        den = 1.0 - Kw * Dp
        if abs(den) < 1e-12:
            raise ParameterError("kd: the ideal-derivative loop is singular (kd k D/tau = -1)")
        Uz = (Ku + Kw * Cw) / den
        Ur = Kr / den
        Ud = Kw * Dp / den
        Wd = Dp * (Ud + 1.0)
    else:
        Uz, Ur, Ud, Wd = Ku, Kr, 0.0, Dp
    # w = Cw z + Dp (u + d)
    Wz = Cw + Dp * Uz
    Wr = Dp * Ur
    A = ops.zeros(nz, nz)
    Br = ops.zeros(nz, 1)
    Bd = ops.zeros(nz, 1)
    # Padé states: xp' = Ap xp + Bp (u + d)
    if n:
        A[:n, :n] = Ap
        A[:n, :] = A[:n, :] + ops.outer(Bp, Uz)
        Br[:n, :] = Bp * Ur
        Bd[:n, :] = Bp * (Ud + 1.0) if ideal else Bp
    # plant lag: x' = (-x + k w)/tau
    A[ix, :] = A[ix, :] + k * Wz / tau
    A[ix, ix] = A[ix, ix] - 1.0 / tau
    Br[ix, 0] = k * Wr / tau
    Bd[ix, 0] = k * Wd / tau
    # integral: I' = r - x
    if integral:
        A[ii, ix] = -1.0
        Br[ii, 0] = 1.0
    # filter: F' = (c r - x - F)/tf
    if filt:
        A[iF, ix] = -1.0 / tf
        A[iF, iF] = -1.0 / tf
        Br[iF, 0] = c / tf
    Cy = ops.zeros(1, nz)
    Cy[0, ix] = 1.0
    Jr = None
    if ideal:
        # impulse kd c r0 delta(t) in u (amplified by the loop) -> state jump Jr r0
        a = kd * c / den
        Jr = ops.zeros(nz, 1)
        if n:
            Jr[:n, :] = Bp * a
        Jr[ix, 0] = k / tau * Dp * a
    return LoopMatrices(A=A, Br=Br, Bd=Bd, Cy=Cy, Cu=Uz, Dur=Ur, Dud=Ud, Jr=Jr)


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
    """Closed loop of ``plant`` (delay -> Padé(order)) with ``pid`` (:func:`loop_matrices`
    in numpy).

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
    m = loop_matrices(NUMPY, order if plant.theta > 0.0 else 0, plant.k, plant.tau,
                      plant.theta, pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c,
                      integral=pid.ki != 0.0, derivative=derivative_kind(pid.kd, pid.tf))
    A = m.A
    B = np.concatenate((m.Br, m.Bd), axis=1)
    C = np.concatenate((m.Cy, m.Cu), axis=0)
    D = np.array([[0.0, 0.0], [m.Dur, m.Dud]])
    if m.Jr is not None and pid.c != 0.0:
        # the setpoint impulse: xi = z - Jr r, so that (A, B, C, D) describe y and the
        # impulse-free part of u
        J = m.Jr[:, 0]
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


def polymul(a: Sequence[Any], b: Sequence[Any]) -> list[Any]:
    """Product of two polynomials (descending coefficients, numbers or symbols)."""
    out: list[Any] = [0] * (len(a) + len(b) - 1)
    for i, ai in enumerate(a):
        for j, bj in enumerate(b):
            out[i + j] = out[i + j] + ai * bj
    return out


def polyadd(a: Sequence[Any], b: Sequence[Any]) -> list[Any]:
    """Sum of two polynomials (descending coefficients, numbers or symbols)."""
    n = max(len(a), len(b))
    a = [0] * (n - len(a)) + list(a)
    b = [0] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b, strict=True)]


def characteristic_coefficients(k: Any, tau: Any, pade_num: Sequence[Any],
                                pade_den: Sequence[Any], c_num: Sequence[Any],
                                c_den: Sequence[Any]) -> list[Any]:
    """The closed loop's characteristic polynomial (descending), numbers or symbols:

        (tau s + 1) D(s) C_den(s) + k N(s) C_num(s)

    with N/D the Padé approximant ([1], [1] without delay) and C_num/C_den the feedback
    path (:func:`optune.model.controller.feedback_polynomials`). Its roots are the poles
    of :func:`loop_matrices` (up to factors that cancel).
    """
    gd = polymul([tau, 1.0], pade_den)
    gn = [k * x for x in pade_num]
    return polyadd(polymul(gd, c_den), polymul(gn, c_num))


def characteristic_polynomial(plant: FOPTD, pid: PID, order: int = 1) -> np.ndarray:
    """Closed-loop characteristic polynomial (descending), polynomial form.

    s (tf s + 1)(tau s + 1) D(theta s) + k N(theta s) [(kp tf + kd) s^2 + (kp + ki tf) s + ki]
    (factors that cancel for P/PD structures are dropped; the Padé polynomials in s are
    scaled monic, as :func:`optune.model.pade.pade_tf`). Ill-conditioned above order ~8;
    use :func:`pade_loop` poles for numbers.
    """
    cn, cd = pid.feedback_tf()
    if plant.theta > 0.0:
        pn, pd = pade_tf(plant.theta, order)
    else:
        pn, pd = np.array([1.0]), np.array([1.0])
    return np.array(characteristic_coefficients(plant.k, plant.tau, list(pn), list(pd),
                                                list(cn), list(cd)), dtype=float)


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
    return [[(x0, x1 - x0) for x0, x1 in zip(r0, r1, strict=True)]
            for r0, r1 in zip(a0, a1, strict=True)]
