"""Shared fixtures: paper data, python-control oracles, a Hermite sampler of responses;
the bound on the solver caches that keeps one test process small; the shipped configs'
``optune tune`` runs, made once per test process.

Everything here is *independent* of the code under test: the python-control loops are
built from ``control.pade`` / ``control.tf`` / ``control.feedback`` only, and the sampler
uses nothing but the arrays of a :class:`optune.Response`.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import io
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import control as ct
import numpy as np
import pytest

import optune
from optune.model.controller import PID
from optune.model.plants import FOPTD

# the test process is ours: one BLAS/OpenMP thread, as the command line runs
# (tests/test_threads.py checks the limit and that importing optune alone sets none)
optune.limit_threads()


# --------------------------------------------------------------------------- memory
#: Built NLPs kept from one test to the next, the most recently used (the tests of a
#: module share a few): each holds tens to hundreds of MB of CasADi graphs and IPOPT
#: workspace, and the suite builds over a hundred (all kept, they took one pytest process
#: to 7.9 GiB). 6 kept and none across modules: a peak of 1.3 GiB, for about 5 % more
#: CPU in rebuilds. Trimming only above 1 GiB of RSS saved no measurable time and let the
#: peak reach 2.3 GiB (the heap between the NLPs kept is not handed back); 16 kept: 3.3 GiB.
KEEP_BUILT = 6


def _solver_caches() -> list[Any]:
    """The process-wide solver caches that exist (none is created, nothing imported)."""
    caches = []
    if (solver := sys.modules.get("optune.tuning.solver")) is not None:
        caches.append(solver.DEFAULT_CACHE)
    if (solve := sys.modules.get("optune.study.solve")) is not None:
        caches.append(solve.worker_cache())
    return caches


@pytest.fixture(autouse=True)
def _bounded_solver_caches() -> Iterator[None]:
    """After each test: keep the :data:`KEEP_BUILT` most recently used NLPs."""
    yield
    for cache in _solver_caches():
        cache.trim(KEEP_BUILT)


@pytest.fixture(autouse=True, scope="module")
def _release_memory_after_module() -> Iterator[None]:
    """After each test module (its fixtures are gone by then): drop every built NLP and
    hand the freed heap back to the system (glibc's malloc_trim; elsewhere a no-op)."""
    yield
    for cache in _solver_caches():
        cache.clear()
    gc.collect()
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass


# --------------------------------------------------------------------------- paper data
#: The paper's plant e^(-0.3 s)/(s + 1), built here (not imported) so that a change of
#: optune.model.plants.PAPER_PLANT cannot silently change the reference.
PAPER = FOPTD(k=1.0, tau=1.0, theta=0.3)
#: Case 1 (1/1 Padé + Routh, Z-N PID): Kp = 4.6, Ki = 11.194, Kd = 0.473.
ZN_PADE = dict(kp=4.6, ki=11.194, kd=0.473)
#: Case 2 (exact delay, Nyquist ultimate point, Z-N PID): 3.5341, 6.5301, 0.4782.
ZN_EXACT = dict(kp=3.5341, ki=6.5301, kd=0.4782)
#: SIMC-PI tight (tau_c = theta): Kp = Ki = 1.67 as printed (exact 1/0.6).
SIMC_TIGHT = dict(kp=1.67, ki=1.67)
SIMC_SMOOTH = dict(kp=1.33, ki=1.33)
IMC = dict(kp=0.555, ki=0.555)


@pytest.fixture(scope="session")
def paper() -> SimpleNamespace:
    """Paper plant and controllers (dicts of gains: build PIDs with ``PID(**d, tf=...)``)."""
    return SimpleNamespace(plant=PAPER, zn_pade=ZN_PADE, zn_exact=ZN_EXACT,
                           simc_tight=SIMC_TIGHT, simc_smooth=SIMC_SMOOTH, imc=IMC)


# --------------------------------------------------------------------------- oracles
def _controller_tf(pid: PID) -> ct.TransferFunction:
    """C(s) = kp + ki/s + kd s/(tf s + 1) assembled term by term with python-control."""
    s = ct.tf("s")
    C = ct.tf([pid.kp], [1.0])
    if pid.ki != 0.0:
        C = C + pid.ki / s
    if pid.kd != 0.0:
        C = C + pid.kd * s / (pid.tf * s + 1.0) if pid.tf > 0 else C + pid.kd * s
    return C


def build_ct_loop(plant: FOPTD, pid: PID, order: int) -> SimpleNamespace:
    """The Padé(order) loop built with python-control only.

    Returns L (open loop C G), T (r -> y for b = c = 1), Gd (d -> y = G/(1 + C G)),
    Ryw (r -> y for any setpoint weights b, c) and G (the Padé plant).
    """
    G = ct.tf([plant.k], [plant.tau, 1.0])
    if plant.theta > 0:
        G = G * ct.tf(*ct.pade(plant.theta, order))
    C = _controller_tf(pid)
    L = C * G
    T = ct.feedback(L, 1)
    Gd = ct.feedback(G, C)
    s = ct.tf("s")
    Cr = ct.tf([pid.kp * pid.b], [1.0])
    if pid.ki != 0.0:
        Cr = Cr + pid.ki / s
    if pid.kd != 0.0 and pid.c != 0.0:
        Cr = Cr + (pid.kd * pid.c * s / (pid.tf * s + 1.0) if pid.tf > 0 else pid.kd * pid.c * s)
    Ryw = Gd * Cr
    return SimpleNamespace(G=G, C=C, L=L, T=T, Gd=Gd, Ryw=Ryw)


@pytest.fixture(scope="session")
def ct_loop() -> Callable[[FOPTD, PID, int], SimpleNamespace]:
    """Factory of python-control Padé loops (see :func:`build_ct_loop`)."""
    return build_ct_loop


def exact_ultimate(plant: FOPTD) -> tuple[float, float]:
    """(w_c, k_u) of the exact-delay P loop by brute force: dense scan + bisection."""
    from scipy.optimize import brentq

    def phase_err(w: float) -> float:
        return w * plant.theta + math.atan(w * plant.tau) - math.pi

    w = np.linspace(1e-9, 2 * math.pi / plant.theta, 20001)
    f = w * plant.theta + np.arctan(w * plant.tau) - math.pi
    i = int(np.nonzero(np.sign(f[:-1]) != np.sign(f[1:]))[0][0])
    wc = brentq(phase_err, w[i], w[i + 1], xtol=1e-15)
    ku = math.hypot(1.0, wc * plant.tau) / abs(plant.k)
    return wc, ku


@pytest.fixture(scope="session")
def exact_ultimate_point() -> Callable[[FOPTD], tuple[float, float]]:
    return exact_ultimate


# --------------------------------------------------------------------------- sampling
def hermite_sample(resp, times: np.ndarray) -> np.ndarray:
    """y of a Response at arbitrary times (cubic Hermite on the response's own samples).

    At a time listed twice (a jump) the right limit is returned.
    """
    t, y, dy = resp.t, resp.y, resp.dy
    out = np.empty(np.size(times))
    for n, x in enumerate(np.atleast_1d(times)):
        i = int(np.searchsorted(t, x, side="right")) - 1
        i = min(max(i, 0), t.size - 2)
        h = t[i + 1] - t[i]
        if h <= 0:
            out[n] = y[i + 1]
            continue
        s = (x - t[i]) / h
        out[n] = ((2 * s**3 - 3 * s**2 + 1) * y[i] + (s**3 - 2 * s**2 + s) * h * dy[i]
                  + (-2 * s**3 + 3 * s**2) * y[i + 1] + (s**3 - s**2) * h * dy[i + 1])
    return out


@pytest.fixture(scope="session")
def sample() -> Callable:
    return hermite_sample


# --------------------------------------------------------------------------- shipped runs
CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@contextlib.contextmanager
def _exclusive(lock: Path) -> Iterator[None]:
    """Hold an exclusive lock on the file ``lock`` (POSIX ``flock``; where there is none, a
    test run has one process and needs none)."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    with open(lock, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def shipped_tune(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], SimpleNamespace]:
    """``optune tune configs/NAME --out DIR`` (optune.cli.main in-process), run once per
    test run and shared by the test files that read it (tests/test_cli.py checks every
    shipped config's run; test_cli_robust, test_readme, test_golden and tuning/test_result
    read robust_box's, margins' and paper's): code, stdout, stderr, out (the output
    folder, alone in its parent) and seconds (the run's wall time). The readers only read.

    With pytest-xdist the processes of one run share the runs: the first to ask for one
    makes it under a file lock in the folder common to the workers' temporary folders,
    the others wait for it and read its record."""
    from optune.cli import main

    base = tmp_path_factory.getbasetemp()
    root = (base.parent if "PYTEST_XDIST_WORKER" in os.environ else base) / "shipped-runs"
    root.mkdir(exist_ok=True)

    def run(name: str) -> SimpleNamespace:
        folder = root / Path(name).stem
        record = folder / "run.json"
        with _exclusive(root / f"{Path(name).stem}.lock"):
            if not record.exists():
                folder.mkdir(exist_ok=True)
                stdout, stderr = io.StringIO(), io.StringIO()
                t0 = time.perf_counter()
                with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
                    code = main(["tune", str(CONFIGS / name), "--out", str(folder / "run")])
                done = dict(code=code, stdout=stdout.getvalue(), stderr=stderr.getvalue(),
                            seconds=time.perf_counter() - t0)
                partial = folder / "run.json.part"
                partial.write_text(json.dumps(done), encoding="utf-8")
                partial.replace(record)
        return SimpleNamespace(**json.loads(record.read_text(encoding="utf-8")),
                               out=folder / "run")

    return run
