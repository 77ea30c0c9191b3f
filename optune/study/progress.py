"""Progress of a running study: the events :func:`optune.study.run.run_study` reports
and a plain-text progress bar for them."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TextIO

__all__ = ["ProgressBar", "StudyProgress"]


@dataclass(frozen=True)
class StudyProgress:
    """A progress event (one at the start, then one per finished point).

    Attributes
    ----------
    done, total : int
        Finished points (resumed ones included) and all points.
    computed : int
        Points finished by this run.
    elapsed_s : float
    rate : float
        ``computed / elapsed_s`` (points per second; 0 at the start).
    eta_s : float or None
        Estimated seconds left (None until a point is done).
    row : dict or None
        The row just finished (None for the start event).
    """

    done: int
    total: int
    computed: int
    elapsed_s: float
    rate: float
    eta_s: float | None
    row: Mapping[str, Any] | None = None


def _duration(s: float | None) -> str:
    if s is None or not math.isfinite(s):
        return "--"
    s = int(round(s))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


class ProgressBar:
    """A plain-text progress bar on a stream (stderr): points done/total, rate, ETA.

    On a terminal it redraws one line with ``\\r``; otherwise it prints a line at most
    every ``interval`` seconds (and at the end).
    """

    def __init__(self, stream: TextIO | None = None, *, width: int = 28,
                 interval: float = 10.0) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.interval = interval
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = -math.inf
        self._shown = False

    def __call__(self, ev: StudyProgress) -> None:
        frac = ev.done / ev.total if ev.total else 1.0
        fill = int(round(frac * self.width))
        bar = "#" * fill + "-" * (self.width - fill)
        resumed = ev.done - ev.computed
        text = (f"study [{bar}] {ev.done}/{ev.total} points  {ev.rate:.2f} pt/s  "
                f"ETA {_duration(ev.eta_s)}  elapsed {_duration(ev.elapsed_s)}"
                + (f"  ({resumed} resumed)" if resumed else ""))
        now = time.monotonic()
        final = ev.done >= ev.total
        if self.tty:
            self.stream.write("\r" + text + ("\n" if final else ""))
            self.stream.flush()
            self._shown = not final
        elif final or now - self._last >= self.interval or ev.row is None:
            self.stream.write(text + "\n")
            self.stream.flush()
            self._last = now

    def close(self) -> None:
        if self.tty and self._shown:
            self.stream.write("\n")
            self.stream.flush()
            self._shown = False

