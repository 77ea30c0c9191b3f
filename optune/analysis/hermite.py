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

__all__ = ["cubic", "midpoint", "power_coefficients"]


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
