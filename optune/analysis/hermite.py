"""The cubic Hermite interpolant of samples with known derivatives, written once.

On a step [t_i, t_i + h] with values y0, y1 and *scaled* slopes d0 = h y'(t_i),
d1 = h y'(t_i + h), the interpolant at s = (t - t_i)/h in [0, 1] is

    y(s) = (2 s^3 - 3 s^2 + 1) y0 + (s^3 - 2 s^2 + s) d0 + (-2 s^3 + 3 s^2) y1 + (s^3 - s^2) d1

The functions take floats, numpy arrays (broadcasting) or CasADi expressions alike: the
simulator (the response between nodes), the metrics (crossings, the peak), the exact
polish (samples inside steps) and the NLP (the midpoint constraint) all use this one
cubic.

References
----------
.. [1] C. de Boor, *A Practical Guide to Splines*, rev. ed., Springer, 2001, ch. IV.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["cubic", "midpoint", "power_coefficients", "segment_maxima"]


def cubic(y0: Any, y1: Any, d0: Any, d1: Any, s: Any) -> Any:
    """The Hermite cubic at the fraction ``s`` of the step (``d0``, ``d1`` = h y')."""
    s2, s3 = s**2, s**3
    return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * d0
            + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * d1)


def midpoint(y0: Any, y1: Any, d0: Any, d1: Any) -> Any:
    """The cubic at s = 1/2: (y0 + y1)/2 + (d0 - d1)/8."""
    return 0.5 * (y0 + y1) + (d0 - d1) / 8.0


def power_coefficients(y0: Any, y1: Any, d0: Any, d1: Any) -> tuple[Any, Any, Any, Any]:
    """(a, b, c, d) of the same cubic written a s^3 + b s^2 + c s + d."""
    a = 2 * y0 + d0 - 2 * y1 + d1
    b = -3 * y0 - 2 * d0 + 3 * y1 - d1
    return a, b, d0, y0


def segment_maxima(y0: np.ndarray, y1: np.ndarray, d0: np.ndarray, d1: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The largest value of the cubic on each step, and the fraction s where it is.

    Arrays of one entry per step. The maximum is an end (s = 0 or 1) or the interior
    root of y'(s) = 3 a s^2 + 2 b s + c with y'' < 0 (:func:`power_coefficients`): the
    peak of the interpolant itself, not of samples of it. At that s the derivative of
    the maximum with respect to anything the cubic depends on is the cubic of the
    derivatives (y'(s) = 0 there).
    """
    y0, y1, d0, d1 = (np.asarray(v, dtype=float) for v in (y0, y1, d0, d1))
    a, b, c, _ = power_coefficients(y0, y1, d0, d1)
    best = np.where(y1 > y0, y1, y0)
    at = np.where(y1 > y0, 1.0, 0.0)
    qa, qb, qc = 3.0 * a, 2.0 * b, c
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = qb * qb - 4.0 * qa * qc
        root = np.sqrt(np.where(disc >= 0.0, disc, 0.0))
        # the root where y'' = 2 qa s + qb = -sqrt(disc) < 0 (a maximum); y' linear
        # where a = 0
        quad = np.where(qa != 0.0, (-qb - root) / (2.0 * np.where(qa != 0.0, qa, 1.0)),
                        np.where(qb != 0.0, -qc / np.where(qb != 0.0, qb, 1.0), -1.0))
    ok = (disc >= 0.0) & (quad > 0.0) & (quad < 1.0) & (6.0 * a * quad + 2.0 * b < 0.0)
    s = np.where(ok, quad, 0.5)
    val = cubic(y0, y1, d0, d1, s)
    take = ok & (val > best)
    return np.where(take, val, best), np.where(take, s, at)
