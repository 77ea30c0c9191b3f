"""Measured data: named columns of a CSV or TSV file with a header row.

The delimiter is found from the header (a tab, else ``;`` when it has no comma, else a
comma); values are numbers. A time column (:func:`read_step_test`) may also hold
date-times, as a historian exports them: ISO 8601, ``2026-03-01 12:00:00`` or
``2026-03-01T12:00:00.250``, with or without a time zone (``Z``, ``+01:00``, ``+0100``;
all stamps with one, or none: a zone-less stamp is wall-clock time, so a daylight-saving
change shows as a jump or as time going back). They are read as seconds from the first
stamp (with time zones, the true elapsed time). Numbers are read in a unit
(:data:`TIME_UNITS`: ``s``, ``ms`` for an Arduino's ``millis()``, ``min``, ``h``) and
converted to seconds.

Every problem is a :class:`~optune.errors.DataError` of one line naming the file, the
column and, for a bad value, the row (1 = the first data row); a column not in the
header is named with its near match (``time`` for ``Time``).
"""

from __future__ import annotations

import csv
import difflib
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone

import numpy as np

from ..errors import DataError, ParameterError

__all__ = ["TIME_UNITS", "ARGUMENTS", "StepTestColumns", "read_columns", "read_step_test",
           "read_header", "parse_datetime"]

#: The units of a numeric time column, in seconds.
TIME_UNITS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0}

_ISO = re.compile(r"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2})(?::(\d{2})(?:[.,](\d+))?)?"
                  r"\s*(Z|[+-]\d{2}(?::?\d{2})?)?")


@dataclass(frozen=True)
class StepTestColumns:
    """A step test's three columns as read (:func:`read_step_test`).

    Parameters
    ----------
    t : ndarray
        Time in seconds (numbers in ``unit`` converted; date-times: from the first stamp).
    u, y : ndarray
        The input and output columns.
    unit : str
        The time column's unit (one of :data:`TIME_UNITS`), or ``"datetime"``.
    origin : str or None
        Date-times: the first stamp in ISO form (``t`` counts seconds from it); None for
        numbers.
    rows : int
        Data rows read.
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    unit: str
    origin: str | None
    rows: int

    def time_info(self) -> dict[str, str | float | int | None]:
        """How the time column was read (fit.json's ``data.time``): ``unit``,
        ``seconds_per_unit`` (None for date-times), ``origin`` (the first date-time: the
        fit's times count seconds from it; None for numbers), ``rows`` read."""
        return {"unit": self.unit, "seconds_per_unit": TIME_UNITS.get(self.unit),
                "origin": self.origin, "rows": self.rows}


def parse_datetime(text: str) -> datetime | None:
    """An ISO 8601 date-time (``YYYY-MM-DD[T ]HH:MM[:SS[.fff…]]``, an optional zone ``Z``
    or ``±HH[:MM]``), or None if ``text`` is not one. Fractions of any length (to the
    microsecond); the same result on every Python version (no ``fromisoformat``)."""
    m = _ISO.fullmatch(text.strip())
    if m is None:
        return None
    year, month, day, hour, minute = (int(m.group(i)) for i in range(1, 6))
    second = int(m.group(6) or 0)
    frac = m.group(7) or ""
    micro = int((frac + "000000")[:6]) if frac else 0
    zone = m.group(8)
    tz = None
    if zone is not None:
        if zone == "Z":
            tz = timezone.utc
        else:
            digits = zone[1:].replace(":", "")
            hours, minutes = int(digits[:2]), int(digits[2:] or 0)
            sign = -1 if zone[0] == "-" else 1
            try:
                tz = timezone(sign * timedelta(hours=hours, minutes=minutes))
            except ValueError:
                return None
    try:
        return datetime(year, month, day, hour, minute, second, micro, tzinfo=tz)
    except ValueError:
        return None


def _delimiter(header: str) -> str:
    if "\t" in header:
        return "\t"
    if ";" in header and "," not in header:
        return ";"
    return ","


def _table(path: str | os.PathLike[str]) -> tuple[str, list[str], list[list[str]]]:
    """The file's name in messages, its header (stripped) and its non-empty rows."""
    source = os.fsdecode(path)
    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            text = fh.read()
    except OSError as exc:
        raise DataError(f"{source}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise DataError(f"{source}: not a UTF-8 text file") from None
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise DataError(f"{source}: empty; expected a header row naming the columns")
    rows = list(csv.reader(lines, delimiter=_delimiter(lines[0])))
    header = [h.strip() for h in rows[0]]
    return source, header, [r for r in rows[1:] if any(cell.strip() for cell in r)]


def read_header(path: str | os.PathLike[str]) -> list[str]:
    """The column names of a CSV or TSV file (its header row, as :func:`read_columns`
    reads it; for ``optune app``'s column pickers).

    Raises
    ------
    DataError
        If the file cannot be read, is not UTF-8 text or is empty.
    """
    return _table(path)[1]


def _near(name: str, header: Sequence[str]) -> str | None:
    """The header's column closest to ``name``: the same but for case, else difflib's
    closest match (None if none is close)."""
    same = [h for h in header if h.casefold() == name.strip().casefold()]
    if same:
        return same[0]
    close = difflib.get_close_matches(name, list(header), n=1, cutoff=0.6)
    return close[0] if close else None


def _where(source: str, header: Sequence[str], names: Sequence[str]) -> list[int]:
    """The columns' positions; a missing one is named with its near match, a name the
    header has twice is refused (which column would be meant?)."""
    where = []
    for name in names:
        key = name.strip()
        if key not in header:
            near = _near(key, header)
            hint = f"; did you mean '{near}'?" if near is not None else ";"
            raise DataError(f"{source}: no column '{name}'{hint} the columns are: "
                            f"{', '.join(header)}")
        at = [i for i, h in enumerate(header) if h == key]
        if len(at) > 1:
            raise DataError(f"{source}: column '{key}' appears {len(at)} times in the header "
                            f"(columns {', '.join(str(i + 1) for i in at)}): rename one")
        where.append(at[0])
    return where


def _cells(source: str, body: Sequence[Sequence[str]], j: int, name: str) -> list[str]:
    out = []
    for i, row in enumerate(body):
        if j >= len(row):
            raise DataError(f"{source}: column '{name}': row {i + 1} has no value")
        out.append(row[j].strip())
    return out


def _numbers(source: str, cells: Sequence[str], name: str, what: str = "a number"
             ) -> np.ndarray:
    arr = np.empty(len(cells))
    for i, cell in enumerate(cells):
        try:
            x = float(cell)
        except ValueError:
            raise DataError(f"{source}: column '{name}': row {i + 1} is not {what}: "
                            f"{cell!r}") from None
        if not np.isfinite(x):
            raise DataError(f"{source}: column '{name}': row {i + 1} is {cell!r}, not "
                            "a finite number")
        arr[i] = x
    return arr


def read_columns(path: str | os.PathLike[str], names: Sequence[str]) -> list[np.ndarray]:
    """The columns ``names`` of the delimited text file ``path``, as float arrays.

    Parameters
    ----------
    path : str or os.PathLike
        A CSV (comma or semicolon) or TSV file whose first row names the columns.
    names : sequence of str
        The columns to read, by header name (surrounding spaces ignored).

    Returns
    -------
    list of ndarray
        One array per name, in order.

    Raises
    ------
    DataError
        The file cannot be read, has no header, lacks a column (the message names the
        near match and lists the columns it has), names a column twice, has a row too
        short for a column or a value that is not a finite number (the row and the
        column are named).
    """
    source, header, body = _table(path)
    return [_numbers(source, _cells(source, body, j, name), name)
            for j, name in zip(_where(source, header, names), names, strict=True)]


def _datetimes(source: str, cells: Sequence[str], name: str) -> tuple[np.ndarray, str]:
    """Seconds from the first stamp, and the first stamp in ISO form."""
    stamps: list[datetime] = []
    for i, cell in enumerate(cells):
        d = parse_datetime(cell)
        if d is None:
            raise DataError(f"{source}: column '{name}': row {i + 1} is not a date-time "
                            f"like row 1's (YYYY-MM-DD HH:MM:SS[.fff][zone]): {cell!r}")
        if stamps and (d.tzinfo is None) != (stamps[0].tzinfo is None):
            has = "has no time zone, row 1 has one" if d.tzinfo is None else (
                "has a time zone, row 1 has none")
            raise DataError(f"{source}: column '{name}': row {i + 1} {has}: {cell!r}")
        stamps.append(d)
    first = stamps[0]
    seconds = np.array([(d - first) / timedelta(seconds=1) for d in stamps])
    return seconds, first.isoformat()


#: How :func:`read_step_test`'s messages name its arguments by default.
ARGUMENTS: dict[str, str] = {"time": "time", "input": "input", "output": "output",
                             "time_unit": "time_unit"}


def read_step_test(path: str | os.PathLike[str], time: str, input: str, output: str, *,
                   time_unit: str | None = None, arguments: Mapping[str, str] = ARGUMENTS
                   ) -> StepTestColumns:
    """A step test's time, input and output columns, the time in seconds.

    Parameters
    ----------
    path : str or os.PathLike
        A CSV or TSV file whose first row names the columns.
    time, input, output : str
        The columns (three different ones).
    time_unit : str, optional
        The unit of a numeric time column, one of :data:`TIME_UNITS` (default ``s``);
        not for date-time stamps (they carry their own).
    arguments : Mapping, optional
        How messages name ``time``, ``input``, ``output`` and ``time_unit`` (the command
        line's ``--time`` ...).

    Returns
    -------
    StepTestColumns

    Raises
    ------
    DataError
        As :func:`read_columns`; a time column of neither numbers nor date-times (the
        first row decides which), date-times with and without a time zone.
    ParameterError
        A ``time_unit`` not in :data:`TIME_UNITS`, or one given for date-times; a column
        named twice among the three.
    """
    arg = {**ARGUMENTS, **arguments}
    if time_unit is not None and time_unit not in TIME_UNITS:
        raise ParameterError(f"{arg['time_unit']}: must be one of {', '.join(TIME_UNITS)}, "
                             f"got {time_unit!r}")
    seen: dict[str, str] = {}
    for role, name in (("time", time), ("input", input), ("output", output)):
        if name.strip() in seen:
            raise ParameterError(f"{arg[role]}: the column '{name.strip()}' is already "
                                 f"{arg[seen[name.strip()]]}; the time, the input and the "
                                 "output must be three different columns")
        seen[name.strip()] = role
    source, header, body = _table(path)
    jt, ju, jy = _where(source, header, (time, input, output))
    cells = _cells(source, body, jt, time)
    u = _numbers(source, _cells(source, body, ju, input), input)
    y = _numbers(source, _cells(source, body, jy, output), output)
    if cells and parse_datetime(cells[0]) is not None:
        if time_unit is not None:
            raise ParameterError(f"{arg['time_unit']}: the column '{time}' holds date-times "
                                 "(read as seconds from the first); a unit is for numbers, "
                                 f"got {time_unit!r}")
        t, origin = _datetimes(source, cells, time)
        return StepTestColumns(t=t, u=u, y=y, unit="datetime", origin=origin, rows=len(body))
    unit = time_unit or "s"
    t = _numbers(source, cells, time, "a number nor a date-time (YYYY-MM-DD HH:MM:SS)")
    return StepTestColumns(t=t * TIME_UNITS[unit], u=u, y=y, unit=unit, origin=None,
                           rows=len(body))
