"""Routh array and Routh–Hurwitz conditions, numeric or CasADi-symbolic.

The Routh array of a_n s^n + ... + a_0 has first-column entries whose signs give the
number of right-half-plane roots (sign changes). All entries positive (with a_n > 0)
is necessary and sufficient for stability (Routh–Hurwitz).

References
----------
.. [1] E. J. Routh, *A Treatise on the Stability of a Given State of Motion*, 1877.
.. [2] K. Ogata, *Modern Control Engineering*, 5th ed., 2010, sec. 5-6.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def routh_array(coeffs: Sequence[Any], *, eps: float = 1e-12) -> list[list[Any]]:
    """Routh array of a polynomial given in *descending* powers.

    Works with floats or with symbolic scalars (CasADi SX/MX) that support + - * /.
    For floats, a zero pivot is replaced by ``eps`` (the epsilon method) and an
    all-zero row by the derivative of the auxiliary polynomial.

    Parameters
    ----------
    coeffs : sequence
        a_n, ..., a_0.
    eps : float
        Replacement for a zero first-column entry (numeric case only).

    Returns
    -------
    list of rows
        Row i corresponds to s^(n-i); each row is padded with zeros to equal length.
    """
    a = list(coeffs)
    n = len(a) - 1
    width = n // 2 + 1
    rows = [a[0::2], a[1::2]]
    rows = [r + [0.0] * (width - len(r)) for r in rows]
    numeric = all(isinstance(x, (int, float, np.floating, np.integer)) for x in a)
    for i in range(2, n + 1):
        prev, cur = rows[i - 2], rows[i - 1]
        if numeric:
            if all(abs(x) == 0.0 for x in cur):
                # auxiliary polynomial from the row above: derivative
                deg = n - (i - 2)
                cur = [prev[j] * (deg - 2 * j) for j in range(width)]
                rows[i - 1] = cur
            if cur[0] == 0.0:
                cur = [eps] + list(cur[1:])
                rows[i - 1] = cur
        new = [
            (cur[0] * prev[j + 1] - prev[0] * cur[j + 1]) / cur[0] for j in range(width - 1)
        ] + [0.0]
        rows.append(new)
    return rows[: n + 1]


def routh_first_column(coeffs: Sequence[Any]) -> list[Any]:
    """First column of the Routh array (numeric or symbolic)."""
    return [row[0] for row in routh_array(coeffs)]


def hurwitz_margins(coeffs: Sequence[Any]) -> list[Any]:
    """Routh first-column entries divided by a_n: all > 0 <=> Hurwitz stable.

    For a CasADi polynomial these are the symbolic stability constraints used by the
    tuner (``g >= delta``), the paper's R-H test generalised to any order.
    """
    col = routh_first_column(coeffs)
    return [x / coeffs[0] for x in col]


def rhp_roots_by_routh(coeffs: Sequence[float]) -> int:
    """Number of sign changes in the first column = number of roots with Re s > 0."""
    col = np.array(routh_first_column([float(c) for c in coeffs]))
    s = np.sign(col)
    s[s == 0] = 1
    return int(np.sum(s[1:] != s[:-1]))


def is_hurwitz(coeffs: Sequence[float]) -> bool:
    """True if every root of the polynomial (descending coefficients) has Re s < 0.

    Strict: a zero in the first column (a zero row: roots on the imaginary axis, or a
    zero pivot) means not Hurwitz; no epsilon substitution is made.
    """
    c = np.trim_zeros(np.asarray(coeffs, dtype=float), "f")
    if c.size <= 1:
        return True
    c = c / c[0]
    if np.any(c <= 0.0):
        return False  # necessary condition: all coefficients of one sign
    n = c.size - 1
    width = n // 2 + 1
    prev = list(c[0::2]) + [0.0] * (width - len(c[0::2]))
    cur = list(c[1::2]) + [0.0] * (width - len(c[1::2]))
    for _ in range(n - 1):
        if not cur[0] > 0.0:
            return False
        new = [(cur[0] * prev[j + 1] - prev[0] * cur[j + 1]) / cur[0]
               for j in range(width - 1)] + [0.0]
        prev, cur = cur, new
    return bool(cur[0] > 0.0)
