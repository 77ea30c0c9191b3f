"""Lazy re-exports for a package's ``__init__``: names resolved on first use (PEP 562).

A package lists what it re-exports once, as the imports of an ``if TYPE_CHECKING:`` block
(what type checkers and readers see); :func:`attach` reads that block from the package's
own source and returns the module ``__getattr__`` and ``__dir__`` that import a name's
module the first time the name is asked for. So ``import optune`` costs no more than its
first use needs: a command that only validates a config never imports CasADi or
scipy.stats.
"""

from __future__ import annotations

import ast
import importlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["attach", "exports_of"]


def exports_of(path: str | Path) -> dict[str, str]:
    """Name -> relative module (``.pipeline``) of every ``from .x import name`` in the
    ``if TYPE_CHECKING:`` blocks of the module at ``path``."""
    tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    out: dict[str, str] = {}
    for node in tree.body:
        if not (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
                and node.test.id == "TYPE_CHECKING"):
            continue
        for imp in node.body:
            if isinstance(imp, ast.ImportFrom):
                module = "." * imp.level + (imp.module or "")
                for alias in imp.names:
                    out[alias.asname or alias.name] = module
    return out


def attach(package: str, path: str | Path
           ) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """(``__getattr__``, ``__dir__``, ``__all__``) of the package ``package`` whose
    ``__init__`` is at ``path`` (:func:`exports_of`): a name's module is imported on the
    first access and the name kept in the package's namespace."""
    exports = exports_of(path)

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__, sorted(exports)
