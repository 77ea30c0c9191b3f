"""Thread limits for the numerical libraries, where optune owns the process.

optune's matrices are tiny (3 to 20 states): multithreaded BLAS only adds overhead, and
on a loaded 2-core machine its spinning threads made one simulation 10x slower; the
OpenMP threads of the MUMPS solver inside CasADi's IPOPT doubled the CPU time of a solve
for no gain in wall time. The command line (:func:`optune.cli.main`) and the study's
worker processes call :func:`limit_threads`; importing optune changes nothing in the
host process. A library user who wants the same speed calls it once, before the first
tune::

    import optune
    optune.limit_threads()      # BLAS and OpenMP pools to one thread

Set ``OPTUNE_KEEP_BLAS_THREADS=1`` to make :func:`limit_threads` a no-op (e.g. to measure
with the libraries' own defaults).
"""

from __future__ import annotations

import os

from .errors import ParameterError

__all__ = ["THREAD_VARIABLES", "limit_threads"]

#: Environment variables read by OpenBLAS, OpenMP (libgomp, MUMPS) and MKL when they load.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def limit_threads(n: int = 1) -> bool:
    """Limit BLAS and OpenMP to ``n`` threads, now and for libraries loaded later.

    Sets :data:`THREAD_VARIABLES` (unless the user set them: their values win) for the
    libraries loaded from now on (CasADi's IPOPT plugin loads at the first solve), and
    limits the thread pools already loaded (numpy's and scipy's BLAS) through
    threadpoolctl.

    Parameters
    ----------
    n : int
        Threads per pool, >= 1.

    Returns
    -------
    bool
        False if ``OPTUNE_KEEP_BLAS_THREADS`` is set (nothing was changed), else True.

    Raises
    ------
    ParameterError
        If ``n`` is not an integer >= 1.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"n: must be an integer >= 1, got {n!r}")
    if os.environ.get("OPTUNE_KEEP_BLAS_THREADS"):
        return False
    for var in THREAD_VARIABLES:
        os.environ.setdefault(var, str(n))
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS, so that its pool is limited too)
    from threadpoolctl import threadpool_limits

    threadpool_limits(n)
    return True
