"""Executors: the chunks of a study run in-process, in forked worker processes or on Dask.

Points are cut into contiguous chunks along the sweep (:func:`split_chunks`), each a
warm-started chain solved by :func:`optune.study.solve.run_chunk`. Every executor hands
the finished rows, as soon as they are done, to a :class:`RowSink` in the parent process
(the collector of :func:`optune.study.run.run_study`, which appends them to
``study.csv``) and turns a lost chunk into ``error`` rows, so no point is ever dropped.

* :func:`run_inprocess` (``workers: 1``): the chunks in order, in this process.
* :func:`run_processes` (``executor: processes``): worker processes (``fork`` on Linux,
  else ``spawn``), each limited to one BLAS/OpenMP thread
  (:func:`optune.threads.limit_threads`) and with its own
  :func:`~optune.study.solve.worker_cache`; rows come back through a queue. A worker
  that dies (SIGKILL, OOM) turns its chunk's missing points into ``error: WorkerDied``
  rows; on Linux the workers die with the parent (``PR_SET_PDEATHSIG``).
* :func:`run_dask` (``executor: dask``): chunks submitted to an existing Dask
  ``distributed`` scheduler (``pip install 'optune[dask]'``); rows stream back through a
  ``distributed.Queue`` and again with each chunk's result.
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing as mp
import os
import queue as queue_mod
import signal
import sys
import time
import traceback
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

from ..errors import ConfigError
from ..io.config import one_line
from ..threads import limit_threads
from .plan import Point
from .solve import SolveOptions, run_chunk

if TYPE_CHECKING:   # ForkContext does not exist on Windows
    from multiprocessing.context import ForkContext, SpawnContext

__all__ = [
    "DASK_CONNECT_TIMEOUT",
    "Chunk",
    "RowSink",
    "run_dask",
    "run_inprocess",
    "run_processes",
    "split_chunks",
    "with_seeds",
]

#: How long to wait for a Dask scheduler.
DASK_CONNECT_TIMEOUT = "20s"

#: A chunk of points and the gains (kp, ki, kd, tf) to warm-start its head from, if any.
Chunk = tuple[list[Point], dict | None]


class RowSink(Protocol):
    """Where an executor puts the finished rows (the parent process's collector)."""

    def add(self, row: Mapping[str, Any]) -> None:
        """Take one finished row (duplicates and unknown point ids are ignored)."""

    def error_rows(self, points: Iterable[Point], status: str, message: str = "") -> None:
        """Give every point of ``points`` still without a row an error row."""


def split_chunks(points: Sequence[Point], n: int) -> list[list[Point]]:
    """Cut into ``n`` contiguous chunks of near-equal size."""
    n = max(1, min(n, len(points)))
    size, extra = divmod(len(points), n)
    out, k = [], 0
    for i in range(n):
        m = size + (1 if i < extra else 0)
        if m:
            out.append(list(points[k:k + m]))
        k += m
    return out


def with_seeds(chunks: Sequence[list[Point]], seeds: Mapping[str, dict]) -> list[Chunk]:
    """Each chunk with the seed gains of its first point (``seeds`` by point id), if any."""
    return [(c, seeds.get(c[0].id)) for c in chunks]


# ---------------------------------------------------------------- in-process
def run_inprocess(chunks: Sequence[Chunk], opts: SolveOptions, col: RowSink) -> None:
    """Solve the chunks one after the other in this process."""
    for pts, seed in chunks:
        run_chunk(pts, opts, seed, emit=col.add)


# ---------------------------------------------------------------- forked processes
def _set_pdeathsig() -> None:
    """Linux: the worker gets SIGKILL when the parent dies (kill -9 of the study)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _worker_main(tasks: Any, results: Any, opts: SolveOptions, parent: int) -> None:
    limit_threads()   # a worker process of the study's own (optune.threads)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _set_pdeathsig()
    if os.getppid() != parent:
        os._exit(0)
    wid = os.getpid()
    try:
        while True:
            task = tasks.get()
            if task is None:
                break
            cid, pts, seed = task
            results.put(("start", wid, cid))

            def emit(row: dict[str, Any]) -> None:
                results.put(("row", wid, row))
                if os.getppid() != parent:  # orphaned: stop
                    os._exit(0)

            run_chunk(pts, opts, seed, emit=emit)
            results.put(("done", wid, cid))
    except BaseException:  # noqa: BLE001 - report and die
        results.put(("fatal", wid, one_line(traceback.format_exc(limit=4))[-800:]))
        raise
    finally:
        results.put(("exit", wid, None))


def _context() -> ForkContext | SpawnContext:
    """The workers' start method: fork on Linux (where it exists), else spawn."""
    if sys.platform.startswith("linux") and "fork" in mp.get_all_start_methods():
        return mp.get_context("fork")
    return mp.get_context("spawn")


def run_processes(chunks: Sequence[Chunk], opts: SolveOptions, col: RowSink,
                  workers: int) -> None:
    """Solve the chunks in ``workers`` worker processes (see the module docstring).

    Returns when every worker has exited; points left without a row (a worker died or
    failed) get an ``error: WorkerDied`` / ``error: WorkerFailed`` row. The workers are
    stopped (terminate, then kill) on the way out, KeyboardInterrupt included.
    """
    ctx = _context()
    tasks, results = ctx.Queue(), ctx.Queue()
    for cid, (pts, seed) in enumerate(chunks):
        tasks.put((cid, pts, seed))
    for _ in range(workers):
        tasks.put(None)
    procs = [ctx.Process(target=_worker_main, args=(tasks, results, opts, os.getpid()),
                         daemon=True, name=f"optune-study-{i}") for i in range(workers)]
    for p in procs:
        p.start()
    current: dict[int, int] = {}      # worker pid -> chunk id
    exited: set[int | None] = set()   # Process.pid is None only before start()
    try:
        while len(exited) < len(procs):
            try:
                kind, wid, data = results.get(timeout=0.5)
            except queue_mod.Empty:
                for p in procs:
                    if p.pid not in exited and not p.is_alive():
                        exited.add(p.pid)  # died without a word (SIGKILL, OOM)
                        _worker_died(p, current, chunks, col)
                continue
            if kind == "row":
                col.add(data)
            elif kind == "start":
                current[wid] = data
            elif kind == "done":
                current.pop(wid, None)
            elif kind == "fatal":
                failed = current.pop(wid, None)
                if failed is not None:
                    col.error_rows(chunks[failed][0],
                                   "error: WorkerFailed: worker process failed", data)
            elif kind == "exit":
                exited.add(wid)
        for p in procs:
            p.join(timeout=5)
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()
                p.join(timeout=5)
        for q in (tasks, results):
            q.cancel_join_thread()
            q.close()
    left = [pt for pts, _ in chunks for pt in pts]
    col.error_rows(left, "error: WorkerDied: no worker left to run this point")


def _worker_died(p: Any, current: dict[int, int], chunks: Sequence[Chunk],
                 col: RowSink) -> None:
    cid = current.pop(p.pid, None)
    if cid is not None:
        col.error_rows(chunks[cid][0], f"error: WorkerDied: worker process exited with code "
                                       f"{p.exitcode}")



# ---------------------------------------------------------------- dask
def _import_distributed() -> Any:
    try:  # the optional dependency dask[distributed], imported only when asked for
        import distributed
    except ImportError:
        raise ConfigError("study.executor: dask needs the optional dependency "
                          "dask[distributed] (pip install 'optune[dask]'), which is not "
                          "installed") from None
    return distributed


def _dask_slots(client: Any) -> int:
    try:
        return max(1, int(sum(client.nthreads().values())))
    except Exception:  # noqa: BLE001
        return 1


def run_dask(points: Sequence[Point], seeds: Mapping[str, dict], opts: SolveOptions,
             col: RowSink, address: str, chunk_size: int | None) -> int:
    """Solve the points on the Dask scheduler at ``address``; returns its thread count.

    The points are cut into one chunk per scheduler thread (or into chunks of
    ``chunk_size``); a chunk that fails (``KilledWorker``, ...) gives error rows.

    Raises
    ------
    ConfigError
        dask[distributed] is not installed, or the scheduler cannot be reached within
        :data:`DASK_CONNECT_TIMEOUT`.
    """
    distributed = _import_distributed()
    try:
        client = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT,
                                    set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"study.scheduler: cannot connect to {address}: "
                          f"{one_line(exc)}") from None
    futures: dict[Any, list[Point]] = {}
    qname = f"optune-study-{os.getpid()}-{time.time_ns()}"
    try:
        slots = _dask_slots(client)
        n = slots if chunk_size is None else math.ceil(len(points) / chunk_size)
        chunks = with_seeds(split_chunks(points, n), seeds)
        try:
            q = distributed.Queue(qname, client=client)
        except Exception:  # noqa: BLE001 - streaming is best effort
            q = None
        for pts, seed in chunks:
            fut = client.submit(run_chunk, pts, opts, seed, None, qname if q else None,
                                pure=False, key=f"optune-study-chunk-{pts[0].id}-{qname}")
            futures[fut] = pts
        pending = set(futures)
        while pending:
            if q is not None:
                try:
                    for row in q.get(batch=True, timeout=1):
                        col.add(row)
                except Exception:  # noqa: BLE001
                    pass
            done = [f for f in pending if f.done()]
            for f in done:
                pending.discard(f)
                try:
                    for row in f.result():
                        col.add(row)
                except Exception as exc:  # noqa: BLE001 - KilledWorker, ...
                    col.error_rows(futures[f], f"error: {type(exc).__name__}: "
                                               f"{one_line(exc)}"[:500])
            if not done:
                time.sleep(0.2)
        return slots
    finally:
        try:
            client.cancel(list(futures), force=True)
        except Exception:  # noqa: BLE001
            pass
        client.close()
