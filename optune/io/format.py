"""Generic formatting: strict JSON, numbers for table cells, Markdown and text tables, prose
wrapped for a terminal, and the JSON forms of a plant and of a controller.

Pure functions returning strings (or JSON-ready objects); nothing is printed or written.
Used by the report (:mod:`optune.io.report`), the study (:mod:`optune.study`) and the
paper's reproduction (:mod:`optune.paper`).
"""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model.controller import PID
from ..model.plants import Plant

__all__ = [
    "MISSING",
    "clean_json",
    "dumps_json",
    "format_number",
    "with_model",
    "markdown_table",
    "text_table",
    "TEXT_WIDTH",
    "wrap_line",
    "wrap_lines",
    "plant_dict",
    "pid_dict",
]

#: The text of a missing or undefined number (None, NaN) in a table cell.
MISSING = "-"


#: Columns of the terminal output: the tables fit it (unless ``--wide``), prose is wrapped
#: to it (:func:`wrap_line`).
TEXT_WIDTH = 100


# ============================================================================ prose
def wrap_line(text: str, width: int = TEXT_WIDTH, *, indent: str = "  ") -> list[str]:
    """One line of prose as lines of at most ``width`` columns.

    The first line keeps the text's own start (``warning: ...``, a leading indent);
    continuation lines are indented by that indent plus ``indent``. Words are never
    broken (nor at hyphens: ``zn-pade``, ``e^(-jωθ)``), so a single word longer than the
    width, such as a long path, stays whole on its line.
    """
    lead = text[:len(text) - len(text.lstrip(" "))]
    if len(text) <= width:
        return [text]
    lines = textwrap.wrap(_bind(text), width=width, initial_indent="",
                          subsequent_indent=lead + indent, break_long_words=False,
                          break_on_hyphens=False) or [text]
    return [ln.replace(_NBSP, " ") for ln in lines]


_NBSP = "\u00a0"   # not a break point for textwrap (it breaks at ASCII whitespace only)
#: Parenthesised groups up to this long are kept on one line: ``(1 s + 1)``,
#: ``((10 s + 1)(2 s + 1))``, ``(finite differences)``; longer ones may break.
_BIND_GROUP = 24


def _bind(text: str) -> str:
    """``text`` with the spaces that must not end a line made non-breaking: around ``=``
    (``kp = 2.5``) and inside short parenthesised groups (a transfer function's factors)."""
    text = text.replace(" = ", f"{_NBSP}={_NBSP}")
    chars, opened = list(text), []
    for i, c in enumerate(chars):
        if c == "(":
            opened.append(i)
        elif c == ")" and opened:
            start = opened.pop()
            if i - start + 1 <= _BIND_GROUP:
                for j in range(start, i):
                    if chars[j] == " ":
                        chars[j] = _NBSP
    return "".join(chars)


def wrap_lines(lines: Iterable[str], width: int = TEXT_WIDTH, *, indent: str = "  "
               ) -> list[str]:
    """:func:`wrap_line` of each of ``lines`` (each may hold newlines: wrapped one by one)."""
    out: list[str] = []
    for line in lines:
        for part in str(line).split("\n"):
            out += wrap_line(part, width, indent=indent)
    return out


# ============================================================================ JSON
def clean_json(obj: Any) -> Any:
    """Plain JSON types: dicts (str keys), lists, str, int, float, bool, None.

    NaN and ±inf become ``None``; numpy scalars and arrays, tuples, Paths and enums
    are converted. The result passes ``json.dumps(..., allow_nan=False)``.
    """
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Mapping):
        return {str(k): clean_json(v) for k, v in obj.items()}
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.ndarray):
        return [clean_json(v) for v in obj.tolist()]
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [clean_json(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    value = getattr(obj, "value", None)  # enums (Structure)
    if isinstance(value, str):
        return value
    return str(obj)


def dumps_json(obj: Any) -> str:
    """Strict, indented JSON text of ``obj`` (cleaned by :func:`clean_json`), newline-ended.

    Non-ASCII characters (ω, θ, é) are kept: write the text as UTF-8.
    """
    return json.dumps(clean_json(obj), indent=2, allow_nan=False, ensure_ascii=False) + "\n"


# ============================================================================ numbers
def _as_float(x: Any) -> float | None:
    if x is None or isinstance(x, bool):
        return None
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v


def format_number(x: Any, *, sig: int | None = None, decimals: int | None = None) -> str:
    """One number for a table cell.

    Parameters
    ----------
    x : float or None
        ``None`` and NaN give ``"-"``, ±inf ``"inf"`` / ``"-inf"``.
    sig : int, optional
        Significant digits (fixed-point notation for 1e-5 <= |x| < 1e7, else
        scientific). Default 4 when neither ``sig`` nor ``decimals`` is given.
    decimals : int, optional
        Fixed number of decimals instead (``-0.000`` is written ``0.000``).

    Returns
    -------
    str
        Text that :func:`float` reads back (except ``"-"``).
    """
    v = _as_float(x)
    if v is None or math.isnan(v):
        return MISSING
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if decimals is not None:
        text = f"{v:.{decimals}f}"
    else:
        digits = 4 if sig is None else max(int(sig), 1)
        if v == 0.0:
            return "0"
        e = math.floor(math.log10(abs(v)))
        if -5 <= e < 7:
            text = f"{v:.{max(digits - 1 - e, 0)}f}"
        else:
            text = f"{v:.{digits - 1}e}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text


def with_model(exact: str, model: str | None, label: str = "Padé") -> str:
    """``exact`` alone, or ``"exact (label model)"`` where the two texts differ."""
    if model is None or model == exact or model == MISSING:
        return exact
    return f"{exact} ({label} {model})"


# ============================================================================ tables
def _align_of(align: Sequence[str] | str | None, n: int) -> list[str]:
    if align is None:
        return ["l"] + ["r"] * (n - 1)
    if isinstance(align, str):
        return list(align) if len(align) == n else [align] * n
    return list(align)


def markdown_table(headers: Sequence[str], rows: Iterable[Sequence[Any]],
                   align: Sequence[str] | str | None = None) -> str:
    """A GitHub-flavoured Markdown table (newline-ended).

    Parameters
    ----------
    headers : sequence of str
    rows : iterable of sequences
        Cells (converted with ``str``; ``|`` is escaped, newlines become spaces).
    align : sequence of "l"/"r"/"c", or a string of them, optional
        Default: first column left, the others right.
    """
    hdr = [str(h) for h in headers]
    al = _align_of(align, len(hdr))
    marks = {"l": ":--", "r": "--:", "c": ":-:"}

    def cell(x: Any) -> str:
        return " ".join(str(x).split()).replace("|", "\\|")

    lines = ["| " + " | ".join(cell(h) for h in hdr) + " |",
             "|" + "|".join(marks.get(a, "---") for a in al) + "|"]
    for row in rows:
        cells = [cell(c) for c in row]
        if len(cells) != len(hdr):
            raise ParameterError(
                f"rows: every row must have {len(hdr)} cells, got {len(cells)}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def text_table(headers: Sequence[str], rows: Iterable[Sequence[Any]],
               align: Sequence[str] | str | None = None, *, indent: str = "") -> str:
    """A plain-text table with aligned columns (newline-ended)."""
    hdr = [str(h) for h in headers]
    body = [[" ".join(str(c).split()) for c in row] for row in rows]
    for row in body:
        if len(row) != len(hdr):
            raise ParameterError(
                f"rows: every row must have {len(hdr)} cells, got {len(row)}")
    al = _align_of(align, len(hdr))
    widths = [max([len(hdr[j])] + [len(r[j]) for r in body]) for j in range(len(hdr))]

    def line(cells: Sequence[str]) -> str:
        parts = [c.ljust(w) if a == "l" else (c.center(w) if a == "c" else c.rjust(w))
                 for c, w, a in zip(cells, widths, al, strict=True)]
        return (indent + "  ".join(parts)).rstrip()

    out = [line(hdr), indent + "  ".join("-" * w for w in widths)]
    out += [line(r) for r in body]
    return "\n".join(out) + "\n"


# ============================================================================ plant, gains
def plant_dict(plant: Plant) -> dict[str, Any]:
    """The plant in the YAML names: an FOPTD's ``{gain, time_constant, delay}`` (as it
    always was, no ``type``), another plant's :meth:`to_config` (``type`` first)."""
    return plant.to_config()


def pid_dict(pid: PID, *, ideal: bool = True) -> dict[str, float | None]:
    """Parallel gains (kp, ki, kd, tf, b, c) and, with ``ideal``, Kc, Ti, Td.

    Ti = inf (no integral action) becomes null in JSON.
    """
    out: dict[str, float | None] = dict(pid.as_dict())
    if ideal:
        Kc: float | None
        Ti: float | None
        Td: float | None
        try:
            Kc, Ti, Td = pid.ideal()
        except ParameterError:
            Kc = Ti = Td = None
        out.update({"Kc": Kc, "Ti": Ti, "Td": Td})
    return out
