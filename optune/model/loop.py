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
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np
import scipy.linalg as sla

from ..errors import ParameterError
from .controller import PID, derivative_kind
from .pade import check_order, pade_ss, pade_tf
from .realisation import Realisation

if TYPE_CHECKING:
    from .plants import Plant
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
    """The Padé closed loop in one arithmetic: z' = A z + Br r + Bd d, y = Cy z + Dyr r +
    Dyd d, u = Cu z + Dur r + Dud d (column matrices B, row matrices C, scalars D; Dyr,
    Dyd are 0 unless the plant has a feedthrough).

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
    Dyr: Any = 0.0
    Dyd: Any = 0.0


def _num(x: Any) -> Any:
    """A number as a Python float; a symbol as it is."""
    return float(x) if isinstance(x, (int, float, np.number)) else x


def _is(x: Any, value: float) -> bool:
    """True if ``x`` is the number ``value`` (never for a symbol)."""
    return isinstance(x, float) and x == value


def _scaled(x: Any, c: Any) -> Any:
    """``x * c``, written as ``x``, ``-x`` for c = 1, -1 (so that the FOPTD's graph and
    rounding are the expressions the paper's loop has always had)."""
    if _is(c, 1.0):
        return x
    if _is(c, -1.0):
        return -x
    return x * c


def loop_matrices(ops: Arithmetic, order: int, plant: Realisation, theta: Any, kp: Any,
                  ki: Any, kd: Any, tf: Any, b: Any, c: Any, *, integral: bool,
                  derivative: str) -> LoopMatrices:
    """The closed loop of G0(s) e^(-theta s), the delay replaced by Padé(``order``)
    (``order`` = 0: no delay states), with a PID, written once for every arithmetic.

    G0 is ``plant``'s realisation x' = (A x + B w)/T, y = C x + D w
    (:class:`~optune.model.realisation.Realisation`; A, B, C, D numbers, T numbers or
    symbols). State z = [x_pade (order), x (the plant's n), I (if ``integral``), F (if
    ``derivative`` is "filter")]. The control law is u = Ku z + Kr r + Kw w with w =
    Cp x_pade + Dp (u + d) the delayed plant input; Kw != 0 comes from a feedthrough D
    (u reads y = C x + D w) or an ideal derivative (-kd dy/dt = -kd C (A x + B w)/T, which
    needs D = 0). The algebraic loop u -> w -> u is solved in closed form; with numbers
    1 - Kw Dp != 0 is checked. The gains may be symbolic.

    Parameters
    ----------
    ops : Arithmetic
        :data:`NUMPY`, or the tuner's CasADi arithmetic.
    order : int
        Padé states (0..12).
    plant : Realisation
        The delay-free plant.
    theta, kp, ki, kd, tf, b, c : scalar
        Delay and controller (gains of absent actions are not used).
    integral : bool
        Integral state present.
    derivative : str
        "none", "filter" (state F) or "ideal" (tf = 0).

    Raises
    ------
    ParameterError
        If the loop is singular (1 - Kw D_pade = 0), or an ideal derivative meets a plant
        with a feedthrough D != 0.
    """
    n = order
    filt = derivative == "filter"
    ideal = derivative == "ideal"
    nx = plant.order
    # Python floats (a numpy scalar times a CasADi symbol would make an object array);
    # symbols (a test's symbolic k) are kept and count as non-zero
    Ar = [[_num(a) for a in row] for row in plant.A]
    Bv = [_num(x) for x in plant.B]
    Cv = [_num(x) for x in plant.C]
    Dv = _num(plant.D)
    T = [_num(t) for t in plant.T]
    if ideal and not _is(Dv, 0.0):
        raise ParameterError("tf: an ideal derivative (tf = 0) needs a strictly proper "
                             "plant (deg num < deg den); give a filter tf > 0 or N")
    nz = n + nx + int(integral) + int(filt)
    ix = range(n, n + nx)
    ii, iF = n + nx, n + nx + int(integral)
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
    for j, xj in enumerate(ix):
        if not _is(Cv[j], 0.0):
            Ku[0, xj] = _scaled(-kp, Cv[j])
    Kr = kp * b
    if integral:
        Ku[0, ii] = ki
    Kw: Any = 0.0
    if not _is(Dv, 0.0):
        Kw = -kp * Dv
    if filt:
        for j, xj in enumerate(ix):
            if not _is(Cv[j], 0.0):
                Ku[0, xj] = Ku[0, xj] - _scaled(kd / tf, Cv[j])
        Ku[0, iF] = -kd / tf
        Kr = Kr + kd * c / tf
        if not _is(Dv, 0.0):
            Kw = Kw - kd / tf * Dv
    elif ideal:
        # -kd dy/dt = -kd sum_i C_i (A_i x + B_i w)/T_i
        for i in range(nx):
            if _is(Cv[i], 0.0):
                continue
            for j, xj in enumerate(ix):
                if not _is(Ar[i][j], 0.0):
                    Ku[0, xj] = Ku[0, xj] + -kd * Cv[i] * Ar[i][j] / T[i]
            if not _is(Bv[i], 0.0):
                Kw = Kw + -kd * Cv[i] * Bv[i] / T[i]
    Cw = ops.zeros(1, nz)
    if n:
        Cw[0, :n] = Cp
    alg = ideal or not _is(Dv, 0.0)
    if alg:
        # eliminate the algebraic loop: u (1 - Kw Dp) = Ku z + Kr r + Kw (Cw z + Dp d)
        den = 1.0 - Kw * Dp
        if isinstance(den, float) and abs(den) < 1e-12:
            raise ParameterError("kd: the loop is singular (1 - Kw D = 0: the controller's "
                                 "direct path cancels the plant's)")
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
        Bd[:n, :] = Bp * (Ud + 1.0) if alg else Bp
    # plant: x_i' = (A_i x + B_i w)/T_i
    for i, xi in enumerate(ix):
        if not _is(Bv[i], 0.0):
            A[xi, :] = A[xi, :] + Bv[i] * Wz / T[i]
            Br[xi, 0] = Bv[i] * Wr / T[i]
            Bd[xi, 0] = Bv[i] * Wd / T[i]
        for j, xj in enumerate(ix):
            a = Ar[i][j]
            if _is(a, -1.0):
                A[xi, xj] = A[xi, xj] - 1.0 / T[i]
            elif not _is(a, 0.0):
                A[xi, xj] = A[xi, xj] + a / T[i]
    # y = C x + D w
    Cy = ops.zeros(1, nz)
    for j, xj in enumerate(ix):
        Cy[0, xj] = Cv[j]
    Dyr: Any = 0.0
    Dyd: Any = 0.0
    if not _is(Dv, 0.0):
        Cy = Cy + Dv * Wz
        Dyr, Dyd = Dv * Wr, Dv * Wd
    # integral: I' = r - y
    if integral:
        for j, xj in enumerate(ix):
            if not _is(Cv[j], 0.0):
                A[ii, xj] = -Cv[j]
        Br[ii, 0] = 1.0
        if not _is(Dv, 0.0):
            A[ii, :] = A[ii, :] - Dv * Wz
            Br[ii, 0] = Br[ii, 0] - Dyr
            Bd[ii, 0] = -Dyd
    # filter: F' = (c r - y - F)/tf
    if filt:
        for j, xj in enumerate(ix):
            if not _is(Cv[j], 0.0):
                A[iF, xj] = -Cv[j] / tf
        A[iF, iF] = -1.0 / tf
        Br[iF, 0] = c / tf
        if not _is(Dv, 0.0):
            A[iF, :] = A[iF, :] - Dv * Wz / tf
            Br[iF, 0] = Br[iF, 0] - Dyr / tf
            Bd[iF, 0] = -Dyd / tf
    Jr = None
    if ideal:
        # impulse kd c r0 delta(t) in u (amplified by the loop) -> state jump Jr r0
        a = kd * c / den
        Jr = ops.zeros(nz, 1)
        if n:
            Jr[:n, :] = Bp * a
        for i, xi in enumerate(ix):
            if not _is(Bv[i], 0.0):
                Jr[xi, 0] = Bv[i] / T[i] * Dp * a
    return LoopMatrices(A=A, Br=Br, Bd=Bd, Cy=Cy, Cu=Uz, Dur=Ur, Dud=Ud, Jr=Jr, Dyr=Dyr,
                        Dyd=Dyd)


@dataclass(frozen=True)
class LoopSS:
    """Closed-loop state space z' = A z + B [r, d]^T, [y, u]^T = C z + D [r, d]^T.

    State order: Padé states, the plant's states x, integral I (if ki != 0), filter F (if
    kd != 0 and tf > 0).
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


def pade_loop(plant: Plant, pid: PID, order: int = 1) -> LoopSS:
    """Closed loop of ``plant`` (delay -> Padé(order)) with ``pid`` (:func:`loop_matrices`
    in numpy).

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        The process (its :meth:`realisation`); for theta = 0 no Padé states are added.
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
    m = loop_matrices(NUMPY, order if plant.theta > 0.0 else 0, plant.realisation(),
                      plant.theta, pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c,
                      integral=pid.ki != 0.0, derivative=derivative_kind(pid.kd, pid.tf))
    A = m.A
    B = np.concatenate((m.Br, m.Bd), axis=1)
    C = np.concatenate((m.Cy, m.Cu), axis=0)
    D = np.array([[m.Dyr, m.Dyd], [m.Dur, m.Dud]], dtype=float)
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


def characteristic_coefficients(plant_num: Sequence[Any], plant_den: Sequence[Any],
                                pade_num: Sequence[Any], pade_den: Sequence[Any],
                                c_num: Sequence[Any], c_den: Sequence[Any]) -> list[Any]:
    """The closed loop's characteristic polynomial (descending), numbers or symbols:

        den0(s) D(s) C_den(s) + num0(s) N(s) C_num(s)

    with num0/den0 the delay-free plant (``[k]``, ``[tau, 1]`` for an FOPTD), N/D the
    Padé approximant ([1], [1] without delay) and C_num/C_den the feedback path
    (:func:`optune.model.controller.feedback_polynomials`). Its roots are the poles of
    :func:`loop_matrices` (up to factors that cancel).
    """
    gd = polymul(plant_den, pade_den)
    gn = polymul(plant_num, pade_num)
    return polyadd(polymul(gd, c_den), polymul(gn, c_num))


def characteristic_polynomial(plant: Plant, pid: PID, order: int = 1) -> np.ndarray:
    """Closed-loop characteristic polynomial (descending), polynomial form.

    For an FOPTD s (tf s + 1)(tau s + 1) D(theta s) + k N(theta s) [(kp tf + kd) s^2 +
    (kp + ki tf) s + ki]; for any plant den0 D C_den + num0 N C_num
    (:func:`characteristic_coefficients`; factors that cancel for P/PD structures are
    dropped; the Padé polynomials in s are scaled monic, as
    :func:`optune.model.pade.pade_tf`). Ill-conditioned above order ~8; use
    :func:`pade_loop` poles for numbers.
    """
    cn, cd = pid.feedback_tf()
    if plant.theta > 0.0:
        pn, pd = pade_tf(plant.theta, order)
    else:
        pn, pd = np.array([1.0]), np.array([1.0])
    num0, den0 = plant.rational()
    return np.array(characteristic_coefficients(list(num0), list(den0), list(pn), list(pd),
                                                list(cn), list(cd)), dtype=float)


def _pade_open_loop(plant: Plant, ss: Any, w: np.ndarray) -> np.ndarray:
    """G0(jw) times the Padé approximant's response (the delay-free part alone for theta = 0)."""
    num, den = plant.rational()   # the FOPTD's k/(j w tau + 1) to the bit
    G = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    return G * ss.frequency_response(w, plant.theta) if ss is not None else G


def p_gain_stability_interval(plant: Plant, order: int = 1) -> tuple[float, float, float]:
    """Interval (K_low, K_high) of P gains that stabilise the Padé(order) loop, and w at K_high.

    Crossings of the imaginary axis happen where the Padé open loop G_n(jw) is real,
    at K = -1/G_n(jw) (w = 0 gives K = -1/k, K = 0 for an integrating plant).
    The interval containing K = 0 (its edge, for an integrating plant: the gains of the
    sign of k) is returned, with the frequency (rad/s) of the sustained oscillation at
    its upper end. For order 1 and the paper plant this is (-1, 7.667) (the paper's
    -1 < K < 7.67).
    """
    order = check_order(order)
    theta = plant.theta
    if theta == 0.0 and plant.order == 1 and not plant.integrating and not plant.zeros().size:
        # a first-order lag k/(tau s + 1) alone: its phase never reaches -180 deg (w = inf)
        k = plant.k
        lo, hi = sorted([-1.0 / k, np.inf if k > 0 else -np.inf])
        return lo, hi, np.inf
    from .plants import time_scales

    ss = pade_ss(order) if theta > 0.0 else None
    scale = theta if theta > 0.0 else time_scales(plant)[0]
    # find where Im G_n(jw) = 0 on a log grid, then refine by bisection
    w = np.concatenate([[0.0], np.logspace(-4, 4, 40000) / scale])
    cands: list[tuple[float, float]] = []
    if plant.integrating:
        w = w[1:]
    else:
        cands.append((-1.0 / plant.k, 0.0))

    def G(x: float) -> complex:
        return complex(_pade_open_loop(plant, ss, np.array([x]))[0])

    im = _pade_open_loop(plant, ss, w).imag
    first = 0 if plant.integrating else 1
    for i in np.nonzero(np.sign(im[first:-1]) != np.sign(im[first + 1:]))[0] + first:
        a, bnd = w[i], w[i + 1]
        ga = G(a)
        for _ in range(60):
            m = 0.5 * (a + bnd)
            gm = G(m)
            if np.sign(gm.imag) == np.sign(ga.imag):
                a, ga = m, gm
            else:
                bnd = m
        m = 0.5 * (a + bnd)
        gm = G(m)
        if abs(gm.real) > 1e-14:
            cands.append((-1.0 / gm.real, m))
    if plant.integrating:
        # the integrator's pole at 0 moves left for K k > 0: K = 0 is an edge
        cands.append((0.0 if plant.k > 0 else -0.0, 0.0))
        neg = [c for c in cands if c[0] < 0 or (c[0] == 0 and plant.k > 0)]
        pos = [c for c in cands if c[0] > 0 or (c[0] == 0 and plant.k < 0)]
    else:
        neg = [c for c in cands if c[0] < 0]
        pos = [c for c in cands if c[0] > 0]
    low = max(neg, key=lambda c: c[0]) if neg else (-np.inf, np.nan)
    high = min(pos, key=lambda c: c[0]) if pos else (np.inf, np.nan)
    return float(low[0]), float(high[0]), float(high[1] if high[0] > 0 else low[1])


def routh_table_p_gain(plant: Plant, order: int = 1) -> list[list[tuple[float, float]]]:
    """Routh array of the Padé(order) P-loop as affine terms (a + b K) where exact.

    Valid (entries exactly affine in K) for order 1; for higher orders entries are
    rational in K and this returns their values at K = 0 and their slope at K = 0.
    """
    def arr(K: float) -> list[list[float]]:
        return routh_array(list(characteristic_polynomial(plant, PID(kp=K), order)))

    a0, a1 = arr(0.0), arr(1.0)
    return [[(x0, x1 - x0) for x0, x1 in zip(r0, r1, strict=True)]
            for r0, r1 in zip(a0, a1, strict=True)]
