"""The checks a step test must pass before a model is fitted to it, and its rows read as
samples.

Every refusal is a :class:`~optune.errors.DataError` of one line naming the column (by
the caller's labels: the CSV's column names on the command line) and, for a bad value,
its row (1 = the first data row).

Repeated time stamps are one instant. A piecewise-constant input is usually logged at a
switch as two rows with one stamp, the value before and the value after (a TCLab file:
``0.0, …, Q1 0`` then ``0.0, …, Q1 50``): the input steps at that instant, from the
value held before the stamp to the last row's, and the change is known to the instant
(no timing uncertainty: :attr:`StepData.exact`); the rows in between are held for no
time and do not act. The output of the models fitted (strictly proper: a lag or a
delay, no feedthrough) cannot jump with the input, so the readings at one stamp are
readings of one value: their mean is the sample (keeping the later one would throw a
reading away; keeping both would put two samples at one instant into a noise model
of a sample sequence). Rows repeated with an unchanged input are duplicate readings,
averaged alike. Each is said in :attr:`StepData.notes`. Time that decreases is refused.

The data's sampling interval (:func:`sampling_interval`) is the median of the positive
time steps: a repeated stamp is one instant (no step), and a gap or a burst of fast
rows moves a median little where it would move a mean.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import DataError

__all__ = ["MIN_ROWS", "REGULAR_SPREAD", "Labels", "StepData", "SamplingInterval",
           "check_step_data", "noise_level", "sampling_interval"]

#: Fewest samples a fit accepts.
MIN_ROWS = 10
#: A log is regular when every time step is within this fraction of the median and no
#: stamp repeats (a logger's clock jitters by a few per cent; a gap is a step of two
#: or more intervals).
REGULAR_SPREAD = 0.1


@dataclass(frozen=True)
class Labels:
    """How messages name the three series (the CSV's column names on the command line).

    Parameters
    ----------
    time, input, output : str
        Names of the time, input and output series.
    """

    time: str = "t"
    input: str = "u"
    output: str = "y"


def _column(values: Sequence[float] | np.ndarray, label: str) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise DataError(f"column '{label}': values must be numbers") from None
    if a.ndim != 1:
        raise DataError(f"column '{label}': must be one-dimensional, got shape {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise DataError(f"column '{label}': row {bad[0] + 1} is {float(a[bad[0]])!r}, "
                        "not a finite number")
    return a


def noise_level(y: np.ndarray) -> float:
    """A robust estimate of the white part of the noise on ``y`` (output units).

    The median absolute first difference, scaled to a standard deviation
    (1.4826/√2): insensitive to the response itself and to a few outliers.
    """
    d = np.abs(np.diff(np.asarray(y, dtype=float)))
    return float(1.4826 * np.median(d) / np.sqrt(2.0)) if d.size else 0.0


@dataclass(frozen=True)
class StepData:
    """A step test as samples: one per distinct time stamp.

    Parameters
    ----------
    t, u, y : ndarray
        Sample times (increasing), the input held from each sample on (the last row's at
        a repeated stamp), the output (the mean of the readings at a repeated stamp).
    u0 : float
        The input before ``t[0]`` (the initial steady state): the first row's input (a
        step at the first stamp, logged as two rows, makes it differ from ``u[0]``).
    exact : ndarray
        The stamps at which the input changes between rows of that stamp: a change
        logged with its value before and after, known to the instant.
    notes : tuple of str
        How the rows were read (repeated stamps), for the fit's summary and fit.json.
    rows : int
        Data rows read.
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    u0: float
    exact: np.ndarray
    notes: tuple[str, ...] = ()
    rows: int = 0


@dataclass(frozen=True)
class SamplingInterval:
    """The time steps of a log (:func:`sampling_interval`).

    Parameters
    ----------
    median : float
        The median of the positive time steps (s): the sampling interval.
    shortest, longest : float
        The shortest and the longest positive step (s).
    steps : int
        Positive steps (distinct stamps - 1).
    repeated : int
        Steps of zero (rows at a repeated stamp: one instant, not counted).
    """

    median: float
    shortest: float
    longest: float
    steps: int
    repeated: int = 0

    @property
    def regular(self) -> bool:
        """No repeated stamp and every step within :data:`REGULAR_SPREAD` of the median."""
        return not self.irregularities()

    def irregularities(self) -> str:
        """How an irregular log was read (one phrase; empty for a regular log)."""
        parts = []
        if not (self.longest <= (1.0 + REGULAR_SPREAD) * self.median
                and self.shortest >= (1.0 - REGULAR_SPREAD) * self.median):
            parts.append(f"the median of {self.steps} time steps from {self.shortest:.6g} "
                         f"to {self.longest:.6g} s")
        if self.repeated:
            parts.append(f"{self.repeated} repeated stamp{'s' * (self.repeated != 1)} not "
                         "counted")
        return ", ".join(parts)

    def describe(self) -> str:
        """The interval and, for an irregular log, how it was read (one phrase)."""
        how = self.irregularities()
        return f"{self.median:.6g} s" + (f": {how}" if how else "")


def sampling_interval(t: Sequence[float] | np.ndarray) -> SamplingInterval:
    """The sampling interval of a log: the median of its positive time steps.

    Parameters
    ----------
    t : array_like
        Sample times (s), non-decreasing (a repeated stamp is one instant).

    Returns
    -------
    SamplingInterval
        The median step, the shortest and longest, how many, how many repeated stamps.

    Raises
    ------
    DataError
        Fewer than two distinct stamps (no step to measure).
    """
    d = np.diff(np.asarray(t, dtype=float))
    positive = d[d > 0.0]
    if positive.size == 0:
        raise DataError("time: fewer than two distinct time stamps, no sampling interval")
    return SamplingInterval(median=float(np.median(positive)),
                            shortest=float(positive.min()), longest=float(positive.max()),
                            steps=int(positive.size),
                            repeated=int(np.count_nonzero(d == 0.0)))


def _rows(first: np.ndarray, last: np.ndarray) -> str:
    """'rows 1-2' / 'rows 5-7' of the first repeated stamp."""
    return f"rows {first + 1}-{last + 1}"


def _merge(ta: np.ndarray, ua: np.ndarray, ya: np.ndarray, lab: Labels) -> StepData:
    """One sample per stamp (see the module's description)."""
    start = np.r_[0, np.flatnonzero(np.diff(ta) > 0.0) + 1]
    stop = np.r_[start[1:], ta.size]
    count = stop - start
    y = np.add.reduceat(ya, start) / count
    u, t = ua[stop - 1], ta[start]
    u0 = float(ua[0])
    repeated = np.flatnonzero(count > 1)
    if repeated.size == 0:
        return StepData(t=ta, u=ua, y=ya, u0=u0, exact=np.zeros(0), rows=ta.size)
    moves = np.array([np.any(ua[start[g]:stop[g]] != ua[start[g]]) for g in repeated])
    notes = []
    for chosen, what in ((repeated[moves], "step"), (repeated[~moves], "same")):
        if chosen.size == 0:
            continue
        g = chosen[0]
        where = (f"{_rows(start[g], stop[g] - 1)} at {lab.time} = {ta[start[g]]:g}" +
                 (f" and {chosen.size - 1} more" if chosen.size > 1 else ""))
        if what == "step":
            before = float(ua[start[g] - 1]) if start[g] > 0 else u0
            notes.append(
                f"repeated time stamps with a change of '{lab.input}' ({where}; there "
                f"{before:g} -> {float(ua[stop[g] - 1]):g}): read as a step at that "
                f"instant (the value before and after, the change's time exact); the "
                f"'{lab.output}' readings at one stamp averaged (the output cannot jump "
                "with the input)")
        else:
            notes.append(
                f"repeated time stamps, one value of '{lab.input}' at each ({where}): "
                f"duplicate readings, '{lab.output}' averaged")
    return StepData(t=t, u=u, y=y, u0=u0, exact=t[repeated[moves]], notes=tuple(notes),
                    rows=ta.size)


def check_step_data(t: Sequence[float] | np.ndarray, u: Sequence[float] | np.ndarray,
                    y: Sequence[float] | np.ndarray, labels: Labels | None = None
                    ) -> StepData:
    """The three series as samples, or the first reason they identify nothing.

    Parameters
    ----------
    t, u, y : array_like
        Sample times (s; non-decreasing: rows at a repeated stamp are one instant, see
        the module's description), the input held from each sample to the next, the
        output.
    labels : Labels, optional
        The series' names in messages.

    Returns
    -------
    StepData
        One sample per distinct stamp, the input before the first, the notes.

    Raises
    ------
    DataError
        A value that is not a finite number (its row), series of different lengths,
        fewer than :data:`MIN_ROWS` distinct time stamps, time decreasing (its row), no
        change in the input ("no step in the input: nothing to identify").
    """
    lab = Labels() if labels is None else labels
    ta, ua, ya = (_column(v, n) for v, n in ((t, lab.time), (u, lab.input), (y, lab.output)))
    if not ta.size == ua.size == ya.size:
        raise DataError(f"columns '{lab.time}', '{lab.input}', '{lab.output}': must have the "
                        f"same length, got {ta.size}, {ua.size}, {ya.size}")
    bad = np.flatnonzero(np.diff(ta) < 0.0)
    if bad.size:
        i = bad[0] + 1
        raise DataError(f"column '{lab.time}': time must not decrease; row {i + 1} is "
                        f"{ta[i]:g} after {ta[i - 1]:g}")
    distinct = 1 + int(np.count_nonzero(np.diff(ta) > 0.0)) if ta.size else 0
    if distinct < MIN_ROWS:
        what = "rows" if distinct == ta.size else f"distinct time stamps ({ta.size} rows)"
        raise DataError(f"column '{lab.time}': {distinct} {what}, at least {MIN_ROWS} are "
                        "needed")
    if np.all(ua == ua[0]):
        raise DataError(f"column '{lab.input}': no step in the input: nothing to identify "
                        f"(constant {ua[0]:g})")
    if np.all(ya == ya[0]):
        raise DataError(f"column '{lab.output}': the output never moves (constant "
                        f"{ya[0]:g}): nothing to identify")
    return _merge(ta, ua, ya, lab)
