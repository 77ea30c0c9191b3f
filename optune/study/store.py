"""The resumable ``study.csv``: typed cells, complete lines, reading back and resuming.

``study.csv`` is the artefact a study resumes from: one complete line per finished point,
appended by the parent process with a single ``write`` + ``fsync``
(:class:`CsvWriter`). On restart it is read back (:func:`read_study_csv`: a partial
last line, from a kill mid-write, is dropped; so are malformed lines) and
:func:`prepare_csv` matches the rows to the points by ``point_id`` (a hash of the point's
effective configuration, :mod:`optune.study.plan`). ``error`` rows are retried;
``verified``, ``unverified`` and ``infeasible`` rows are results and are kept. A CSV from
a different study (other columns, or ids that are not points of this study) is refused.
When every point is done the caller rewrites the CSV sorted by ``index``
(:func:`csv_bytes`, atomically). The columns are :func:`optune.study.rows.columns`.
"""

from __future__ import annotations

import csv
import io
import math
import numbers
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError
from ..io.config import one_line
from ..io.publish import atomic_write  # one implementation for every output folder
from .plan import Point
from .schema import plain_value

__all__ = ["CsvState", "CsvWriter", "csv_bytes", "prepare_csv", "read_study_csv", "roundtrip"]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    return one_line(value)


def _parse_cell(text: str, kind: str) -> Any:
    if text == "":
        return None
    if kind == "str":
        return text
    if kind == "int":
        return int(text)
    if kind == "float":
        return float(text)
    if kind == "bool":
        if text not in ("true", "false"):
            raise ValueError(f"not a boolean: {text!r}")
        return text == "true"
    # any: the swept values (restored from the plan when the id matches)
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text, text)


def _csv_line(cells: Sequence[str]) -> bytes:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(cells)
    return buf.getvalue().encode("utf-8")


def _line(cols: Sequence[tuple[str, str]], row: Mapping[str, Any]) -> bytes:
    return _csv_line([_cell(row.get(c)) for c, _ in cols])


def _header(cols: Sequence[tuple[str, str]]) -> bytes:
    return _csv_line([c for c, _ in cols])


def csv_bytes(cols: Sequence[tuple[str, str]], rows: Iterable[Mapping[str, Any]]) -> bytes:
    """A whole study CSV: the header and one line per row, in the given order."""
    return _header(cols) + b"".join(_line(cols, r) for r in rows)


@dataclass(frozen=True)
class CsvState:
    """What :func:`read_study_csv` found.

    Attributes
    ----------
    header : list of str or None
        The column names (None: no file, or nothing in it).
    rows : list of dict
        The complete, well-formed lines.
    dropped : int
        Partial or malformed lines.
    partial_last : bool
        The last line was cut (a kill mid-write).
    """

    header: list[str] | None
    rows: list[dict[str, Any]]
    dropped: int
    partial_last: bool


def read_study_csv(path: Path, cols: Sequence[tuple[str, str]] | None = None) -> CsvState:
    """Read a study CSV, dropping a partial last line and malformed lines.

    With ``cols`` the cells are converted to their types; otherwise they stay strings.
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return CsvState(None, [], 0, False)
    partial = bool(data) and not data.endswith(b"\n")
    text = data.decode("utf-8", errors="replace")
    lines = text.split("\n")
    if partial:
        lines = lines[:-1]
    elif lines and lines[-1] == "":
        lines = lines[:-1]
    if not lines:
        return CsvState(None, [], int(partial), partial)
    header = next(csv.reader([lines[0]]))
    kinds = dict(cols) if cols is not None else {}
    rows: list[dict[str, Any]] = []
    dropped = int(partial)
    for ln in lines[1:]:
        try:
            cells = next(csv.reader([ln]))
        except (csv.Error, StopIteration):
            dropped += 1
            continue
        if len(cells) != len(header) or not cells[0]:
            dropped += 1
            continue
        try:
            row = {h: _parse_cell(c, kinds.get(h, "str")) for h, c in zip(header, cells,
                                                                          strict=True)}
        except ValueError:
            dropped += 1
            continue
        rows.append(row)
    return CsvState(header, rows, dropped, partial)



class CsvWriter:
    """Appends complete lines to study.csv: one ``write`` + ``fsync`` per row."""

    def __init__(self, path: Path, cols: Sequence[tuple[str, str]]) -> None:
        self.path, self.cols = path, list(cols)
        self.fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        if os.fstat(self.fd).st_size == 0:
            self._write(_header(self.cols))

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self.fd, view)
            view = view[n:]
        os.fsync(self.fd)

    def append(self, row: Mapping[str, Any]) -> None:
        self._write(_line(self.cols, row))

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def roundtrip(cols: Sequence[tuple[str, str]], row: Mapping[str, Any]) -> dict[str, Any]:
    """The row as it will read back from the CSV (same types fresh or resumed)."""
    cells = next(csv.reader([_line(cols, row).decode("utf-8").rstrip("\n")]))
    return {c: _parse_cell(x, k) for (c, k), x in zip(cols, cells, strict=True)}


def prepare_csv(csv_path: Path, cols: Sequence[tuple[str, str]], plan: Mapping[str, Point]
                ) -> tuple[dict[str, dict[str, Any]], int]:
    """Read and repair an existing CSV for a resumed run.

    Parameters
    ----------
    csv_path : Path
    cols : sequence of (name, type)
        The study's columns (:func:`optune.study.rows.columns`).
    plan : mapping of point id to Point
        Every point of the study.

    Returns
    -------
    rows : dict
        The finished rows (verified, unverified, infeasible) by point id, with the
        plan's index and swept values.
    dropped : int
        Partial, malformed or duplicate lines dropped.

    Raises
    ------
    ConfigError
        The CSV holds another study (other columns, or ids not in ``plan``).
    """
    state = read_study_csv(csv_path, cols)
    dropped = state.dropped
    if state.header is None:
        if csv_path.exists() and csv_path.stat().st_size:
            atomic_write(csv_path, _header(cols))
        return {}, dropped
    names = [c for c, _ in cols]
    if state.header != names:
        raise ConfigError(f"--out: {csv_path} holds a study with other columns (the config or "
                          f"the sweep changed); use another --out or delete it, got "
                          f"{len(state.header)} columns instead of {len(names)}")
    keep: dict[str, dict[str, Any]] = {}
    foreign = 0
    retry = 0
    for row in state.rows:
        pid = row.get("point_id")
        if not isinstance(pid, str) or pid not in plan:
            foreign += 1
            continue
        if str(row.get("status") or "").startswith("error") or not row.get("status"):
            retry += 1
            continue
        if pid in keep:
            dropped += 1
            continue
        pt = plan[pid]
        row["index"] = pt.index
        row.update({f: plain_value(v) for f, v in pt.values})
        keep[pid] = row
    if foreign:
        raise ConfigError(f"--out: {csv_path} holds {foreign} rows that are not points of this "
                          f"study (the config or the sweep changed); use another --out or delete "
                          f"it, got {foreign} unknown point ids")
    if dropped or retry:
        atomic_write(csv_path, csv_bytes(cols, sorted(keep.values(),
                                                      key=lambda r: r["index"])))
    return keep, dropped
