"""The README's "Python" section, pasted into ``python``, runs as shown (issue 14).

Each ``python`` block of the section is fed line by line to an interactive console (what
pasting into the REPL does); the plain block that follows it is what it must print (a
trailing ``...`` line: the rest is left out).

The text must match exactly and every number to :data:`REL_TOL` or one unit of its last
shown digit (issue 24: the 11th digit of a gain moves with the machine's BLAS kernel, e.g.
``OPENBLAS_CORETYPE``; the tuner guarantees far fewer digits than a ``repr`` shows).
"""

from __future__ import annotations

import code
import contextlib
import io
import json
import re
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Relative agreement of a number shown in the README with the one printed (the golden
#: files' tolerance, tests/test_golden.py).
REL_TOL = 1e-6
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _last_digit(token: str) -> float:
    """The value of one unit in the last digit of the number written as ``token``."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def _mismatch(shown: str, printed: str) -> str | None:
    """None if ``printed`` reads as ``shown`` (numbers to their tolerance), else why not."""
    s_parts, p_parts = _NUMBER.split(shown), _NUMBER.split(printed)
    if s_parts != p_parts:
        return "the text differs"
    for a, b in zip(_NUMBER.findall(shown), _NUMBER.findall(printed), strict=True):
        tol = max(REL_TOL * abs(float(a)), _last_digit(a))
        if not abs(float(a) - float(b)) <= tol * (1.0 + 1e-9):
            return f"{b} is not {a} (to {tol:.1g})"
    return None


@pytest.mark.parametrize(("shown", "printed", "same"), [
    ("kp=2.5981890894400785", "kp=2.5981890894094697", True),   # the two machines
    ("kp = 2.59819,", "kp = 2.59820,", True),                   # one unit of the last digit
    ("kp = 2.59819,", "kp = 2.59822,", False),
    ("ITAE 0.112129 on", "ITAE 0.112129 in", False),
    ("VERIFIED (0.1)", "UNVERIFIED (0.1)", False),
])
def test_numbers_compare_to_their_tolerance(shown: str, printed: str, same: bool) -> None:
    assert (_mismatch(shown, printed) is None) == same


def _section(text: str, heading: str) -> str:
    start = text.index(f"\n## {heading}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else None]


def _blocks(section: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced block, in order."""
    return [(m.group(1), m.group(2))
            for m in re.finditer(r"^```(\w*)\n(.*?)^```$", section, re.S | re.M)]


def test_python_section_runs_as_shown(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    section = _section((ROOT / "README.md").read_text(encoding="utf-8"), "Python")
    blocks = _blocks(section)
    assert [lang for lang, _ in blocks].count("python") >= 3
    # run from a scratch folder that sees the repository's configs (figures land there)
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    monkeypatch.chdir(tmp_path)
    console = code.InteractiveConsole()
    for i, (lang, body) in enumerate(blocks):
        if lang != "python":
            continue
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            for line in body.splitlines() + [""]:
                console.push(line)
        printed = out.getvalue()
        assert "Traceback" not in printed, printed
        if i + 1 < len(blocks) and blocks[i + 1][0] == "":
            shown = blocks[i + 1][1]
            if shown.rstrip("\n").endswith("\n..."):
                head = shown.rstrip("\n")[:-3]
                printed = "".join(printed.splitlines(keepends=True)[:head.count("\n")])
                shown = head
            why = _mismatch(shown, printed)
            assert why is None, (why, shown, printed)
    assert (tmp_path / "step.png").stat().st_size > 0


def test_configuration_states_what_margins_yaml_gives(
        shipped_tune: Callable[[str], SimpleNamespace]) -> None:
    """The Configuration section's numbers for configs/margins.yaml are what tuning it
    gives now (issue 20): the objective and the five frequency figures on the exact
    delay, each to one unit of its last shown digit (from result.json of ``optune tune
    configs/margins.yaml``, the run tests/test_cli.py checks as a shipped config)."""
    section = _section((ROOT / "README.md").read_text(encoding="utf-8"), "Configuration")
    m = re.search(r"VERIFIED with IAE (\S+), PM (\S+)°, GM (\S+), delay margin (\S+) s, "
                  r"M_t (\S+) and ‖KS‖∞ (\S+?) ", " ".join(section.split()))
    assert m is not None
    run = shipped_tune("margins.yaml")
    d = json.loads((run.out / "result.json").read_text(encoding="utf-8"))
    f = d["verification"]["frequency"]
    assert run.code == 0 and d["verified"] is True
    for shown, value in zip(m.groups(), (d["objective"]["value_exact"], f["phase_margin"],
                                         f["gain_margin"], f["delay_margin"], f["mt"],
                                         f["ks"]), strict=True):
        assert _mismatch(shown, f"{value:.{len(shown.partition('.')[2])}f}") is None, \
            (shown, value)
