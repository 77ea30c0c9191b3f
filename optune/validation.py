"""The validation vocabulary: one-line checks of given values, named in their messages.

The generic pieces the specification's table (:mod:`optune.spec`) and the YAML layer
(:mod:`optune.io.config`) are written with: :func:`show_value` renders a given value for
a message, :func:`check_finite`, :func:`check_number`, :func:`check_optional_number` and
:func:`check_choice` check one value against a rule (a key of
:data:`~optune.errors.NUMBER_RULES`) or a list of words, :func:`check_keys` refuses the
unknown keys of a mapping. Each raises the error class it is given (a
:class:`~optune.errors.ParameterError` or a subclass) with ``NAME: must be ..., got VALUE``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

from .errors import NUMBER_RULES, ConfigError, ParameterError

__all__ = ["MAX_SHOWN", "check_choice", "check_finite", "check_keys", "check_limits",
           "check_number", "check_optional_number", "show_value"]

#: Longest rendering of a given value in a message.
MAX_SHOWN = 60


def show_value(value: Any) -> str:
    """Render a given value for an error message, YAML-like and on one line."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Mapping):
        return "mapping"
    if isinstance(value, (list, tuple)):
        return "list"
    text = repr(value)
    if len(text) > MAX_SHOWN:
        text = text[: MAX_SHOWN - 3] + "..."
    return text


def check_finite(value: Any, path: str, *, nullable: bool = False,
                 error: type[ParameterError] = ParameterError) -> float:
    """Return ``float(value)`` for a finite real number (bools refused)."""
    allowed = "a finite number or null" if nullable else "a finite number"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{path}: must be {allowed}, got {show_value(value)}")
    try:
        x = float(value)
    except (OverflowError, ValueError, TypeError):
        raise error(f"{path}: must be {allowed}, got {show_value(value)}") from None
    if not math.isfinite(x):
        raise error(f"{path}: must be {allowed}, got {show_value(value)}")
    return x


def check_number(value: Any, path: str, rule: str,
                 error: type[ParameterError] = ParameterError) -> float:
    """A finite number satisfying ``rule`` (a key of ``NUMBER_RULES``)."""
    x = check_finite(value, path, error=error)
    if not NUMBER_RULES[rule](x):
        raise error(f"{path}: must be {rule}, got {show_value(value)}")
    return x


def check_optional_number(value: Any, path: str, rule: str,
                 error: type[ParameterError] = ParameterError) -> float | None:
    """``None`` or a finite number satisfying ``rule``."""
    if value is None:
        return None
    x = check_finite(value, path, nullable=True, error=error)
    if not NUMBER_RULES[rule](x):
        raise error(f"{path}: must be {rule} or null, got {show_value(value)}")
    return x


def check_limits(value: Any, path: str, error: type[ParameterError] = ParameterError
                 ) -> tuple[float, float]:
    """An actuator range in deviation variables: two numbers (lo, hi), lo < hi, lo <= 0 <= hi
    (u = 0 at rest before the step); an end may be infinite (no limit on that side)."""
    what = f"{path}: must be two numbers [lo, hi] with lo < hi and lo <= 0 <= hi"
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__") \
            or len(value) != 2:
        raise error(f"{what}, got {show_value(value)}")
    ends = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or v != v:
            raise error(f"{what}, got {show_value(v)} in {list(value)!r}")
        ends.append(float(v))
    lo, hi = ends
    if not lo < hi:
        raise error(f"{path}: reversed or empty, lo must be < hi, got [{lo:g}, {hi:g}]")
    if not lo <= 0.0 <= hi:
        raise error(f"{path}: must contain 0 (u = 0 at rest before the step, in deviation "
                    f"variables), got [{lo:g}, {hi:g}]")
    return lo, hi


def check_choice(value: Any, path: str, allowed: Sequence[str],
                 error: type[ParameterError] = ParameterError) -> str:
    """One of ``allowed`` (case-insensitive, returned in lower case)."""
    if isinstance(value, str) and value.strip().lower() in allowed:
        return value.strip().lower()
    raise error(f"{path}: must be one of {', '.join(allowed)}, got {show_value(value)}")


def check_keys(mapping: Mapping[Any, Any], path: str, allowed: Sequence[str],
               error: type[ParameterError] = ConfigError, *, listed: str = "valid keys are",
               hint: str = "") -> None:
    """Refuse keys of ``mapping`` that are not in ``allowed``: ``PATH: unknown key 'x';
    valid keys are: a, b`` (``listed`` replaces "valid keys are", ``hint`` is appended)."""
    unknown = [key for key in mapping if key not in allowed]
    if unknown:
        noun = "key" if len(unknown) == 1 else "keys"
        shown = ", ".join(show_value(key) for key in unknown)
        raise error(f"{path}: unknown {noun} {shown}; {listed}: {', '.join(allowed)}{hint}")
