"""Importing optune does not change the host process; ``optune.limit_threads()`` (what
the command line and the study's workers call) keeps CasADi's IPOPT on one thread.

Each check runs in a fresh interpreter (``subprocess``), so that this test process's
own imports cannot decide the outcome.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from optune.errors import ParameterError

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _run(code: str) -> str:
    env = {k: v for k, v in os.environ.items()
           if k not in THREAD_VARS and k != "OPTUNE_KEEP_BLAS_THREADS"}
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_importing_optune_leaves_the_environment_and_the_blas_pools_alone() -> None:
    """A notebook user's own numpy keeps its threads: no variable set, no pool limited."""
    out = _run("""
        import os
        import numpy, scipy.linalg
        from threadpoolctl import threadpool_info
        def pools():
            return sorted((p["filepath"], p["num_threads"]) for p in threadpool_info())
        before, env = pools(), dict(os.environ)
        import optune, optune.cli, optune.study
        print(dict(os.environ) == env, pools() == before)
    """)
    assert out.split() == ["True", "True"]


def threads_of_a_tune(setup: str) -> tuple[int, int]:
    out = _run(setup + """
        from optune import FOPTD, Constraints, TuneSpec, tune
        def threads():
            for line in open("/proc/self/status"):
                if line.startswith("Threads:"):
                    return int(line.split()[1])
        before = threads()
        tune(FOPTD(1.0, 1.0, 0.3), TuneSpec(tf=0.01, horizon=10.0,
             constraints=Constraints(max_overshoot_pct=0.0), baselines=("simc-pid",)))
        print(before, threads())
    """)
    before, after = map(int, out.split())
    return before, after


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc")
def test_limit_threads_keeps_ipopt_on_one_thread_even_after_numpy() -> None:
    """numpy imported before optune: CasADi's IPOPT plugin (MUMPS with OpenMP) loads at
    the first solve and must still run on one thread after ``limit_threads()``; its
    spinning OpenMP threads doubled a solve's CPU time for nothing."""
    before, after = threads_of_a_tune("""
        import numpy
        import optune
        assert optune.limit_threads() is True
        import os
        assert os.environ["OMP_NUM_THREADS"] == "1"
    """)
    assert after == before


def test_limit_threads_respects_the_opt_out_and_refuses_bad_counts(monkeypatch) -> None:
    import optune

    monkeypatch.setenv("OPTUNE_KEEP_BLAS_THREADS", "1")
    assert optune.limit_threads() is False
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ParameterError, match=r"^n: must be an integer >= 1"):
            optune.limit_threads(bad)
