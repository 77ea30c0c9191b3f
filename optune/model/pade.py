"""Padé approximants of the time delay e^(-theta s).

The [n/n] approximant is N(theta s)/D(theta s) with

    D(x) = sum_k a_k x^k,   N(x) = D(-x),   a_k = (2n-k)! n! / ((2n)! k! (n-k)!)

(all-pass: |N(jw)/D(jw)| = 1). Polynomial coefficients span many decades at high
order (a_12 ~ 1e-15), so the state-space realisation used for simulation and
optimisation is built in *modal* form from the poles of D in the scaled variable
x = theta s: a real block-diagonal A (2x2 blocks for complex pairs) with balanced
B and C. A, B scale with 1/theta; C, D do not.

References
----------
.. [1] G. A. Baker, P. Graves-Morris, *Padé Approximants*, 2nd ed., CUP, 1996.
.. [2] python-control, ``control.pade`` (same coefficients, used as test oracle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from ..errors import ParameterError

__all__ = ["MAX_ORDER", "check_order", "pade_coefficients", "pade_tf", "PadeSS", "pade_ss"]

MAX_ORDER = 12


def check_order(n: int) -> int:
    """Validate a Padé order (an integer 1..12) and return it."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_ORDER:
        raise ParameterError(f"pade_order: must be an integer 1..{MAX_ORDER}, got {n!r}")
    return int(n)


def pade_coefficients(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients a_k of D(x) and of N(x) = D(-x), in *ascending* powers of x = theta s.

    Parameters
    ----------
    n : int
        Order 1..12 (numerator degree = denominator degree).

    Returns
    -------
    num, den : ndarray
        ``num[k]`` and ``den[k]`` multiply x**k; ``den[0] = num[0] = 1``.
    """
    n = check_order(n)
    den = np.array(
        [
            math.factorial(2 * n - k) * math.factorial(n)
            / (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k))
            for k in range(n + 1)
        ]
    )
    num = den * (-1.0) ** np.arange(n + 1)
    return num, den


def pade_tf(theta: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the approximant in s, *descending* powers, den monic.

    Same convention as ``control.pade(theta, n)``.
    """
    if not theta > 0.0:
        raise ParameterError(f"theta: the Padé polynomial form needs theta > 0, got {theta!r}")
    num, den = pade_coefficients(n)
    powers = theta ** np.arange(n + 1)
    num_s, den_s = (num * powers)[::-1], (den * powers)[::-1]
    return num_s / den_s[0], den_s / den_s[0]


@dataclass(frozen=True)
class PadeSS:
    """Unit-delay (theta = 1) Padé state space in modal form: x' = A x + B v, w = C x + D v.

    For a delay theta use ``A/theta``, ``B/theta`` with the same ``C``, ``D``.
    """

    order: int
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float

    def scaled(self, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(A, B, C, D) of e^(-theta s) for a delay theta > 0 in seconds."""
        return self.A / theta, self.B / theta, self.C, self.D

    def frequency_response(self, w: np.ndarray, theta: float) -> np.ndarray:
        """Complex response of the realisation at w rad/s for delay theta."""
        A, B, C, D = self.scaled(theta)
        w = np.atleast_1d(np.asarray(w, dtype=float))
        M = 1j * w[:, None, None] * np.eye(self.order)[None] - A[None]
        x = np.linalg.solve(M, np.broadcast_to(B, (w.size, self.order))[..., None])[..., 0]
        return x @ C + D


def _polish_root(coef_asc: np.ndarray, x: complex) -> complex:
    """Two Newton steps on D(x) (Horner in ascending coefficients) for a root x."""
    p = np.polynomial.Polynomial(coef_asc)
    dp = p.deriv()
    for _ in range(3):
        x = x - p(x) / dp(x)
    return x


@cache
def pade_ss(n: int) -> PadeSS:
    """Well-conditioned (modal, balanced) state space of the [n/n] Padé approximant of e^(-x).

    Parameters
    ----------
    n : int
        Order 1..12.

    Returns
    -------
    PadeSS
        Realisation for a unit delay; see :meth:`PadeSS.scaled`.
    """
    n = check_order(n)
    num, den = pade_coefficients(n)
    roots = np.polynomial.Polynomial(den).roots()
    roots = np.array([_polish_root(den, complex(r)) for r in roots])
    D = float((-1.0) ** n)  # N(x)/D(x) -> (-1)^n as x -> inf
    A = np.zeros((n, n))
    B = np.zeros(n)
    C = np.zeros(n)
    i = 0
    done = np.zeros(len(roots), dtype=bool)
    order = np.argsort(np.abs(roots.imag))
    for j in order:
        if done[j]:
            continue
        p = roots[j]
        # residue of D(-x)/D(x) at p in product form (no cancellation):
        # r = prod_i(-p - p_i) / prod_{i != j}(p - p_i)
        others = np.delete(roots, j)
        r = np.prod(-p - roots) / np.prod(p - others)
        if abs(p.imag) < 1e-9 * max(1.0, abs(p)):
            s = math.sqrt(abs(r.real))
            A[i, i], B[i], C[i] = p.real, s, r.real / s
            done[j] = True
            i += 1
        else:
            # partner conj root
            partner = int(np.argmin(np.abs(roots - np.conj(p)) + done * 1e9))
            done[j] = done[partner] = True
            sig, om = p.real, abs(p.imag)
            if p.imag < 0:
                r = np.conj(r)
            s = math.sqrt(2.0 * abs(r))
            A[i : i + 2, i : i + 2] = [[sig, om], [-om, sig]]
            B[i] = s
            C[i], C[i + 1] = 2.0 * r.real / s, 2.0 * r.imag / s
            i += 2
    return PadeSS(order=n, A=A, B=B, C=C, D=D)
