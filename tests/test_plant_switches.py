"""The plant classes carry their own behaviour (issue 20, section 2): the switches on the
FOPTD class that stay are few, and each says why.

Walks every module of optune with :mod:`ast`: a call ``isinstance(x, FOPTD)`` (or with
FOPTD in a tuple of classes) is such a switch. What varies by plant class is a method of
:class:`optune.model.plants.Plant` (kind, time_scales, default_horizon, with_gain,
same_as, to_config, ...); the FOPTD-only rules and guards stay, with a comment on their
line giving the reason.
"""

from __future__ import annotations

import ast
from pathlib import Path

import optune

PKG = Path(optune.__file__).resolve().parent
#: At most this many FOPTD switches (issue 20: from 54 to <= 15).
MAX_SWITCHES = 15


def _names(node: ast.expr) -> list[str]:
    items = node.elts if isinstance(node, ast.Tuple) else [node]
    return [n.id for n in items if isinstance(n, ast.Name)]


def _switches() -> list[tuple[Path, int, str]]:
    """(file, line, source line) of every ``isinstance(..., FOPTD)`` in optune."""
    out = []
    for path in sorted(PKG.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text)):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id == "isinstance" and len(node.args) == 2
                    and "FOPTD" in _names(node.args[1])):
                out.append((path, node.lineno, lines[node.lineno - 1]))
    return out


def test_few_foptd_switches_remain() -> None:
    found = _switches()
    assert found, "the walk finds none: it no longer sees the FOPTD-only rules"
    where = "\n".join(f"{p.relative_to(PKG.parent)}:{n}" for p, n, _ in found)
    assert len(found) <= MAX_SWITCHES, f"{len(found)} isinstance(..., FOPTD):\n{where}"


def test_every_foptd_switch_says_why() -> None:
    bare = [f"{p.relative_to(PKG.parent)}:{n}: {line.strip()}" for p, n, line in _switches()
            if "#" not in line]
    assert not bare, "an isinstance(..., FOPTD) without its reason:\n" + "\n".join(bare)
