"""Routh array and Routh–Hurwitz conditions, numeric or CasADi-symbolic.

The Routh array of a_n s^n + ... + a_0 has first-column entries whose signs give the
number of right-half-plane roots (sign changes). All entries positive (with a_n > 0)
is necessary and sufficient for stability (Routh–Hurwitz).

One recursion (:func:`routh_rows`) serves every use: the full array (numeric, with the
epsilon method and the auxiliary polynomial for the singular cases, or symbolic), the
tuner's symbolic stability margins and the strict numeric test :func:`is_hurwitz`.

References
----------
.. [1] E. J. Routh, *A Treatise on the Stability of a Given State of Motion*, 1877.
.. [2] K. Ogata, *Modern Control Engineering*, 5th ed., 2010, sec. 5-6.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

__all__ = ["hurwitz_margins", "is_hurwitz", "rhp_roots_by_routh", "routh_array",
           "routh_first_column", "routh_rows"]

#: Rewrites the row ``cur`` before it is used as a pivot row: (row above, row, degree of
#: the row above) -> row.
RowRepair = Callable[[list[Any], list[Any], int], list[Any]]


def routh_rows(coeffs: Sequence[Any], repair: RowRepair | None = None) -> Iterator[list[Any]]:
    """The rows of the Routh array of a polynomial in *descending* powers, one at a time.

    Row i (of s^(n-i)) is yielded before row i + 1, which divides by its first entry, is
    computed: a caller that stops at a zero pivot never divides by it. Entries are floats
    or symbolic scalars (anything with + - * /); rows are padded with zeros to equal
    length.

    Parameters
    ----------
    coeffs : sequence
        a_n, ..., a_0.
    repair : callable, optional
        Applied to every row from the second to the last-but-one before it becomes a
        pivot row (the numeric singular cases of :func:`routh_array`).
    """
    a = list(coeffs)
    n = len(a) - 1
    width = n // 2 + 1
    prev = a[0::2] + [0.0] * (width - len(a[0::2]))
    cur = a[1::2] + [0.0] * (width - len(a[1::2]))
    yield prev
    if n < 1:
        return
    for i in range(2, n + 1):
        if repair is not None:
            cur = repair(prev, cur, n - (i - 2))
        yield cur
        new = [
            (cur[0] * prev[j + 1] - prev[0] * cur[j + 1]) / cur[0] for j in range(width - 1)
        ] + [0.0]
        prev, cur = cur, new
    yield cur


def _epsilon_repair(eps: float) -> RowRepair:
    """The numeric singular cases: an all-zero row becomes the derivative of the auxiliary
    polynomial of the row above, a zero pivot becomes ``eps``."""

    def repair(prev: list[Any], cur: list[Any], deg: int) -> list[Any]:
        if all(abs(x) == 0.0 for x in cur):
            cur = [prev[j] * (deg - 2 * j) for j in range(len(prev))]
        if cur[0] == 0.0:
            cur = [eps] + list(cur[1:])
        return cur

    return repair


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
    numeric = all(isinstance(x, (int, float, np.floating, np.integer)) for x in coeffs)
    return list(routh_rows(coeffs, _epsilon_repair(eps) if numeric else None))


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
    # the recursion stops at the first non-positive pivot, before dividing by it
    return all(row[0] > 0.0 for row in routh_rows(list(c)))
