"""Exceptions raised by optune.

Hierarchy::

    OptuneError                       base of everything optune raises on purpose
    ├── ParameterError(ValueError)    a plant, controller or option value is not allowed
    │   ├── ConfigError               a YAML config or --set override is invalid
    │   └── DataError                 measured data cannot be read or identify nothing
    ├── InfeasibleSpecError(ValueError)  no controller can meet the specification
    ├── SolverError(RuntimeError)     a numerical solver failed (carries ``status``)
    └── OptionalDependencyError(ImportError)  an optional extra (python-control) is missing

The ValueError / RuntimeError / ImportError bases let callers catch them generically.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["OptuneError", "ParameterError", "ConfigError", "DataError", "InfeasibleSpecError",
    "SolverError", "OptionalDependencyError", "require_finite", "NUMBER_RULES", "require_number"]


class OptuneError(Exception):
    """Base class of optune's exceptions."""


class ParameterError(OptuneError, ValueError):
    """A parameter value is outside what is allowed; the message names it."""


class ConfigError(ParameterError):
    """A configuration file or override is invalid.

    The message has the form ``path.to.field: what is allowed, got X``.
    """


class DataError(ParameterError):
    """Measured data (a step test) cannot be used: the message names the column and,
    where there is one, the row (``column 'T1': row 17 is not a number: 'abc'``)."""


class InfeasibleSpecError(OptuneError, ValueError):
    """The specification cannot be met by any controller of the structure.

    Attributes
    ----------
    constraint : str
        The name of the constraint found to be unattainable.
    """

    def __init__(self, message: str, *, constraint: str = "") -> None:
        super().__init__(message)
        self.constraint = constraint


class SolverError(OptuneError, RuntimeError):
    """A numerical solver did not succeed.

    Attributes
    ----------
    status : str
        The solver's own return status (e.g. IPOPT's ``return_status``).
    """

    def __init__(self, message: str, *, status: str = "") -> None:
        super().__init__(message)
        self.status = status


class OptionalDependencyError(OptuneError, ImportError):
    """An optional dependency is not installed; the message says what needs it and the
    ``pip install`` that provides it (``python-control is needed for PID.to_control:
    pip install optune[control]``). ``name`` is the missing module's name."""


def require_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`ParameterError` if it is not finite."""
    if isinstance(value, (bool, str, bytes)):
        raise ParameterError(f"{name}: must be a finite number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: must be a finite number, got {value!r}") from None
    if not (x == x and abs(x) != float("inf")):
        raise ParameterError(f"{name}: must be a finite number, got {value!r}")
    return x


#: The numeric rules a value may have to satisfy, by the words the messages use: one
#: table, read by :func:`require_number` and by the field table of :mod:`optune.spec`
#: (the Python API and the YAML layer alike).
NUMBER_RULES: dict[str, Callable[[float], bool]] = {
    "> 0": lambda x: x > 0.0,
    ">= 0": lambda x: x >= 0.0,
    "> 1": lambda x: x > 1.0,
    "non-zero": lambda x: x != 0.0,
    "in [0, 1]": lambda x: 0.0 <= x <= 1.0,
    "in (0, 90)": lambda x: 0.0 < x < 90.0,
}


def require_number(name: str, value: float, rule: str | None = None) -> float:
    """``float(value)`` if it is finite and satisfies ``rule`` (a key of
    :data:`NUMBER_RULES`), else :class:`ParameterError` ``name: must be RULE, got X``."""
    if rule is not None and isinstance(value, float) and value != value:
        raise ParameterError(f"{name}: must be {rule}, got {value!r}")
    x = require_finite(name, value)
    if rule is not None and not NUMBER_RULES[rule](x):
        raise ParameterError(f"{name}: must be {rule}, got {value!r}")
    return x
