"""The package's shape: layers, cycles, CasADi, private names, ``__all__`` (issue 11).

Walks every module's imports with :mod:`ast` (function-level imports included), so a
cycle or a wrong-direction import cannot hide behind a lazy import. The layers, lowest
first (``docs/architecture.md``)::

    errors, version, lazy -> validation, threads -> model -> spec -> analysis -> identification
    -> rules -> tuning -> io -> study, paper -> app (the web page, issue 23)
    -> cli -> optune/__init__ (the public API)

A module may import its own package and the layers below its own; CasADi only inside
``optune/tuning``.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import types
from pathlib import Path

import pytest

import optune

PKG = Path(optune.__file__).resolve().parent
#: Layer of each top-level unit of the package (a module or a subpackage).
LAYERS = {
    "errors": 0, "version": 0, "lazy": 0, "validation": 0.5, "threads": 0.5, "model": 1, "spec": 2,
    "analysis": 3, "identification": 3.5, "rules": 4,
    "tuning": 5, "io": 6, "study": 7, "paper": 7, "app": 7.5, "cli": 8, "__init__": 9,
    "__main__": 9,
}


def _modules() -> dict[str, Path]:
    """Dotted name -> file of every module of optune."""
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _unit(mod: str) -> str:
    """The top-level unit (``model``, ``spec``, ``__init__`` for optune itself)."""
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _resolve(mod: str, path: Path, node: ast.ImportFrom) -> str:
    """Absolute module of a ``from X import ...`` in ``mod``."""
    if node.level == 0:
        return node.module or ""
    is_pkg = path.name == "__init__.py"
    base = mod.split(".")
    base = base if is_pkg else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(mod: str) -> list[tuple[str, str, int]]:
    """(imported module, imported name or '', line) of every import in ``mod``."""
    path = MODULES[mod]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, "", node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(mod, path, node)
            for a in node.names:
                sub = f"{target}.{a.name}"
                # ``from . import x``: x is a module if one exists by that name
                out.append((sub, "", node.lineno) if sub in MODULES
                           else (target, a.name, node.lineno))
    return out


def _internal_edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for mod in MODULES:
        for target, _, _ in _imports(mod):
            if target in MODULES and target != mod:
                edges[mod].add(target)
    return edges


def test_no_import_cycles() -> None:
    edges = _internal_edges()
    # a package's __init__ re-exports its modules: the edge package -> its own module is
    # the package's definition, not a dependency of anything on it
    for mod in list(edges):
        edges[mod] = {t for t in edges[mod] if not t.startswith(mod + ".")}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:   # Tarjan
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strong(v)
    assert not cycles, f"import cycles: {cycles}"


def test_every_import_goes_down_the_layers() -> None:
    bad = []
    for mod in MODULES:
        unit = _unit(mod)
        for target, _, line in _imports(mod):
            if not target.startswith("optune"):
                continue
            tunit = _unit(target) if target != "optune" else "__init__"
            if tunit == unit:
                continue
            if not LAYERS[tunit] < LAYERS[unit]:
                bad.append(f"{mod}:{line} imports {target} (layer {tunit} above or beside "
                           f"{unit})")
    assert not bad, "\n".join(bad)


def test_casadi_is_imported_only_in_tuning() -> None:
    bad = [f"{mod}:{line}" for mod in MODULES for target, _, line in _imports(mod)
           if target.split(".")[0] == "casadi" and _unit(mod) != "tuning"]
    assert not bad, f"casadi imported outside optune.tuning: {bad}"


def test_no_private_name_is_imported_across_modules() -> None:
    bad = []
    for mod in MODULES:
        for target, name, line in _imports(mod):
            if not target.startswith("optune") or target == mod:
                continue
            private_name = name.startswith("_") and not name.startswith("__")
            private_mod = any(p.startswith("_") and not p.startswith("__")
                              for p in target.split("."))
            if private_name or private_mod:
                bad.append(f"{mod}:{line} imports {target}.{name or ''}")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("mod", sorted(MODULES))
def test_every_module_declares_its_public_names(mod: str) -> None:
    m = importlib.import_module(mod)
    assert isinstance(getattr(m, "__all__", None), (list, tuple)), f"{mod} has no __all__"
    missing = [n for n in m.__all__ if not hasattr(m, n)]
    assert not missing, f"{mod}.__all__ names what it does not define: {missing}"


def test_no_module_shares_its_name_with_an_export_beside_it() -> None:
    """``optune.analysis.simulation`` the module, ``optune.simulate`` the function: a
    package must not export a function under the name of one of its modules (the
    function would shadow the module attribute)."""
    bad = []
    for mod, path in MODULES.items():
        if path.name != "__init__.py":
            continue
        pkg = importlib.import_module(mod)
        for info in pkgutil.iter_modules([str(path.parent)]):
            obj = getattr(pkg, info.name, None)
            if obj is not None and not isinstance(obj, types.ModuleType):
                bad.append(f"{mod}.{info.name} is a {type(obj).__name__}, and a module")
    assert not bad, bad
