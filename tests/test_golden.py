"""A refactor changes no number: ``optune tune configs/paper.yaml`` against its golden
result.json (tests/golden/paper_result.json, written by ``scripts/golden.py --write``
when the fuzzing defects of issue 10 were fixed and before the package was layered).

Every value must agree to 1e-6 relative (the printed figures have 4 to 6 digits), every
string, count and flag exactly; timing fields are skipped. ``scripts/golden.py --compare``
checks three more shipped configs and a 5-point study the same way, to 1e-9.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

from script_loader import load_script

ROOT = Path(__file__).resolve().parents[1]


def _golden_module():
    return load_script("golden")


def test_paper_result_is_the_golden_one(
        shipped_tune: Callable[[str], SimpleNamespace]) -> None:
    run = shipped_tune("paper.yaml")          # the run tests/test_cli.py checks
    assert run.code == 0, run.stderr
    new = json.loads((run.out / "result.json").read_text(encoding="utf-8"))
    old = json.loads((ROOT / "tests" / "golden" / "paper_result.json").read_text(
        encoding="utf-8"))
    diffs = _golden_module().diff(old, new, 1e-6)
    assert not diffs, "\n".join(diffs[:30])
