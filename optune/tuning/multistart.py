"""Which starts of a multi-start deserve a local solve: the hill-valley test.

The tuner starts IPOPT from every applicable tuning rule, because a local search from
one rule can stop in a poor local optimum. On most plants the rules' starts lie in one
basin and their runs end at the same point, so most of those runs repeat the first.
The hill-valley test [1]_ [2]_ tells such starts apart before solving: a start is in the
basin of an optimum already found if the merit function never rises above the value at
both ends along the straight segment between them. Only starts that show a hill (or
whose segment leaves the feasible set) get their own local solve.

The test is a heuristic on a few points of the segment: it can call two basins one, and
so miss a local optimum that only a skipped start would have found. That is why the
starts run best-first (the deepest basin is found first), why every skipped start is
reported with the optimum it was judged to share, and why the result is checked
against an independent global search (``scripts/check_optimality.py``).

References
----------
.. [1] R. K. Ursem, "Multinational evolutionary algorithms", Proc. Congress on
       Evolutionary Computation (CEC), 1999, pp. 1633-1640.
.. [2] S. C. Maree, T. Alderliesten, D. Thierens, P. A. N. Bosman, "Real-valued
       evolutionary multi-modal optimization driven by hill-valley clustering", Proc.
       GECCO 2018, pp. 857-864.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["HILL_POINTS", "HILL_TOL", "same_basin", "basin_of"]

#: Interior points of a segment at which the merit is evaluated.
HILL_POINTS = 7
#: A rise of the merit above both ends by less than this (relative) is not a hill.
HILL_TOL = 1e-9


def same_basin(merit: Callable[[np.ndarray], float], xa: np.ndarray, fa: float,
               xb: np.ndarray, fb: float, n_points: int = HILL_POINTS) -> bool:
    """True if the segment from ``xa`` to ``xb`` has no hill of ``merit``.

    Parameters
    ----------
    merit : callable
        x -> merit value; ``inf`` outside the feasible set.
    xa, xb : ndarray
        The ends (a start and an optimum found).
    fa, fb : float
        ``merit(xa)`` and ``merit(xb)``.
    n_points : int
        Equally spaced interior points tested.

    Returns
    -------
    bool
        False if an end is infeasible (nothing can be said) or some interior point
        rises above ``max(fa, fb)`` by more than :data:`HILL_TOL` (relative).
    """
    if not (math.isfinite(fa) and math.isfinite(fb)):
        return False
    top = max(fa, fb)
    top += HILL_TOL * max(1.0, abs(top))
    for i in range(1, n_points + 1):
        t = i / (n_points + 1)
        if not merit(xa + t * (xb - xa)) <= top:
            return False
    return True


def basin_of(merit: Callable[[np.ndarray], float], x: np.ndarray, fx: float,
             optima: Sequence[tuple[str, np.ndarray, float]],
             n_points: int = HILL_POINTS) -> str | None:
    """The name of the first optimum in ``optima`` that shares ``x``'s basin, else None.

    ``optima`` holds (name, x*, merit(x*)) of the local solutions found so far.
    """
    for name, xo, fo in optima:
        if same_basin(merit, x, fx, xo, fo, n_points):
            return name
    return None
