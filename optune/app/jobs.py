"""Long work of ``optune app`` (a robust tune, a fit) in a worker process.

A :class:`Job` runs one function in a fresh process (``spawn``: no state of the server's
threads is inherited), reports progress messages through a queue and ends with a
result or the error's one-line message. The page polls it (:meth:`Job.poll`) with the
job's id; :meth:`Job.cancel` terminates the process at once (the work is lost, nothing
else is: the worker writes no file). One job at a time per session: the page refuses a
second while one runs.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Job", "JobState", "run_tune", "run_fit"]


@dataclass
class JobState:
    """What the page shows of a job."""

    id: str
    kind: str
    status: str = "running"          # running | done | failed | cancelled
    messages: list[str] = field(default_factory=list)
    result: Any = None
    error: str | None = None
    started: float = field(default_factory=time.perf_counter)
    seconds: float = 0.0


def run_tune(raw: Mapping[str, Any], progress: Any) -> Any:
    """A worker's tune of the raw config ``raw`` (as ``optune tune``): the TuneResult."""
    from ..io.config import parse_config
    from ..threads import limit_threads
    from ..tuning import tune

    limit_threads()
    cfg = parse_config(raw)
    return tune(cfg.plant, cfg.spec(), progress=progress)


def run_fit(path: str, columns: Mapping[str, str], model: str, progress: Any) -> Any:
    """A worker's fit of a step-test file (as ``optune fit``): a dict of the fit's
    summary, its data and fitted curve, the config text and its raw mapping."""
    from pathlib import Path

    from ..identification import Labels, fit_model, sampling_interval
    from ..io.config import read_yaml
    from ..io.fit_report import config_text, fit_config
    from ..io.measurements import read_step_test
    from ..threads import limit_threads

    limit_threads()
    cols = read_step_test(path, columns["time"], columns["input"], columns["output"])
    progress(f"fitting a {model.upper()} model ({cols.t.size} rows)")
    fit = fit_model(model, cols.t, cols.u, cols.y,
                    labels=Labels(columns["time"], columns["input"], columns["output"]))
    sampling = sampling_interval(cols.t)
    out: dict[str, Any] = {"summary": fit.summary(), "identified": bool(fit.identified),
                           "t": fit.t.tolist(),
                           "y": fit.y.tolist(), "fitted": fit.fitted.tolist(),
                           "u": fit.u.tolist(), "u0": float(fit.u0),
                           "columns": dict(columns), "config": None, "raw": None}
    if fit.identified:
        raw, _ = fit_config(fit, None, name="step_test", sampling=sampling)
        text = config_text(raw, fit, source="the uploaded file", sampling=sampling)
        out["config"] = text
        written = Path(path).with_name("config.yaml")   # the session's folder
        written.write_text(text, encoding="utf-8")
        out["raw"] = read_yaml(written)   # as `optune tune config.yaml` reads it
    return out


def _main(target: str, args: tuple[Any, ...], q: Any) -> None:   # pragma: no cover - child
    def progress(message: str) -> None:
        q.put(("progress", str(message)))

    try:
        fn: Callable[..., Any] = run_tune if target == "tune" else run_fit
        q.put(("done", fn(*args, progress)))
    except Exception as exc:   # the one-line message goes to the page
        q.put(("failed", " ".join(f"{type(exc).__name__}: {exc}".split())))


class Job:
    """One job in a worker process (see the module docstring)."""

    def __init__(self, kind: str, target: str, *args: Any) -> None:
        ctx = mp.get_context("spawn")
        self._q = ctx.Queue()
        self.state = JobState(id=uuid.uuid4().hex[:12], kind=kind)
        self._proc = ctx.Process(target=_main, args=(target, args, self._q), daemon=True)
        self._proc.start()

    @property
    def running(self) -> bool:
        return self.state.status == "running"

    def poll(self) -> JobState:
        """Collect the worker's messages; the job's state."""
        while self.running:
            try:
                kind, payload = self._q.get_nowait()
            except queue.Empty:
                if not self._proc.is_alive():
                    self._proc.join(0.1)
                    try:   # the last message may arrive just after the process ends
                        kind, payload = self._q.get(timeout=0.5)
                    except queue.Empty:
                        self.state.status = "failed"
                        self.state.error = (f"the worker process ended (exit code "
                                            f"{self._proc.exitcode}) without a result")
                        break
                else:
                    break
            if kind == "progress":
                self.state.messages.append(payload)
            elif kind == "done":
                self.state.status, self.state.result = "done", payload
            else:
                self.state.status, self.state.error = "failed", payload
        if not self.running and not self.state.seconds:
            self.state.seconds = time.perf_counter() - self.state.started
            self._proc.join(1.0)
        return self.state

    def cancel(self) -> JobState:
        """Stop the job now (the worker process is terminated)."""
        if self.running:
            self._proc.terminate()
            self._proc.join(5.0)
            self.state.status = "cancelled"
            self.state.seconds = time.perf_counter() - self.state.started
        return self.state
