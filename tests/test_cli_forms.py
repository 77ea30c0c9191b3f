"""The command line's manners (issue 14): a closed pipe, the table's width, the solver
line, validate's point count, the display-unit keys, the faceplate, README and CITATION."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import yaml

from optune.cli import EXIT_PIPE, main
from optune.io.report import TEXT_WIDTH, solver_line

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "configs" / "paper.yaml"


def _run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


# --------------------------------------------------------------------------- closed pipe
def test_closed_stdout_exits_quietly() -> None:
    # the reader is gone before optune writes a byte: every write to stdout fails (EPIPE)
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run([sys.executable, "-m", "optune.cli", "validate", str(PAPER)],
                              stdout=w, stderr=subprocess.PIPE, cwd=ROOT, timeout=120)
    finally:
        os.close(w)
    err = proc.stderr.decode()
    assert proc.returncode == EXIT_PIPE == 141, err
    assert "Traceback" not in err and "BrokenPipe" not in err and err == ""


def test_tune_piped_into_head_is_quiet(tmp_path: Path) -> None:
    cmd = (f"{sys.executable} -m optune.cli tune {PAPER} --out {tmp_path / 'p'} -q | head -2;"
           " echo \"status=${PIPESTATUS[0]}\"")
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, cwd=ROOT,
                          timeout=600)
    lines = proc.stdout.splitlines()
    assert lines[0] == "optune tune: paper" and len(lines) == 3, proc.stdout
    # 0 if optune wrote everything before head left, else 141; never a traceback (3)
    assert lines[2] in ("status=0", "status=141"), proc.stdout
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr
    assert (tmp_path / "p" / "result.json").is_file()   # written before anything printed


# --------------------------------------------------------------------------- tune output
@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, str, Path]:
    out = tmp_path_factory.mktemp("forms") / "paper"
    proc = subprocess.run(
        [sys.executable, "-m", "optune.cli", "tune", str(PAPER), "--out", str(out), "-q",
         "--set", "units.time=min",
         "--set", "plant.units={output_span: 200, input_span: 100}"],
        capture_output=True, text=True, cwd=ROOT, timeout=600)
    return proc.returncode, proc.stdout, out


def _after(lines: list[str], start: int) -> int:
    """The line after the prose line ``start`` and its continuation lines (wrapped at 100
    columns, continued indented)."""
    i = start + 1
    while i < len(lines) and lines[i].startswith("  "):
        i += 1
    return i


def _table(text: str) -> list[str]:
    lines = text.splitlines()
    start = _after(lines, next(i for i, line in enumerate(lines)
                               if line.startswith("comparison on the")))
    end = next((i for i in range(start, len(lines))
                if not lines[i].strip() or lines[i].startswith(("(", "wrote"))), len(lines))
    return lines[start:end]


def test_tune_table_fits_100_columns(tuned: tuple[int, str, Path]) -> None:
    code, out, _ = tuned
    assert code == 0
    table = _table(out)
    assert len(table) == 2 + 8                     # header, rule, optimum and 7 rules
    assert max(len(line) for line in table) <= TEXT_WIDTH


@pytest.mark.parametrize("config", ["paper", "lag_dominant", "disturbance", "pi_only"])
def test_compare_table_fits_100_columns_and_wide_has_all(
        config: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = ROOT / "configs" / f"{config}.yaml"
    code, out, _ = _run(capsys, "compare", path, "-q")
    assert code == 0
    assert max(len(line) for line in _table(out)) <= TEXT_WIDTH
    code, wide, _ = _run(capsys, "compare", path, "-q", "--wide")
    assert code == 0 and "meets constraints" in _table(wide)[0]


def test_faceplate_on_stdout_report_and_json(tuned: tuple[int, str, Path]) -> None:
    # units.time = min: the paper's plant with tau = 1 min and theta = 0.3 min (issue 24:
    # the unit of every time of the config), so its optimum in minutes: the seconds
    # figures, Ti = 1.12560, Td = 0.110468, now in min; the reset rate 1/Ti per minute
    _, out, folder = tuned
    assert "ideal (ISA): Kc = 2.59819, Ti = 1.12560 min, Td = 0.110468 min" in out
    assert "ki = 2.30826 1/min, kd = 0.287016 min (tf = 0.01000 min" in out
    assert "series:      Kc' = 2.31159" in out
    assert "PB = 19.24 % (spans of plant.units)" in out
    assert "reset 0.8884 repeats/min" in out
    assert "warning: setpoint kick" in out and "setpoint_weights.c: 0" in out
    assert "solver: IPOPT from the simc-pid start (Solve_Succeeded" in out
    md = (folder / "report.md").read_text(encoding="utf-8")
    assert "## Controller faceplate" in md and "Kc' = 2.31159" in md
    assert "> **Warning:** setpoint kick" in md
    forms = json.loads((folder / "result.json").read_text(encoding="utf-8"))["forms"]
    assert forms["time_unit"] == "min" and forms["spans"] == "given"
    assert forms["ideal"]["Ti"] == pytest.approx(1.125605, rel=1e-5)
    assert forms["ideal"]["N"] == pytest.approx(11.04677, rel=1e-5)
    assert forms["series"]["Kc"] == pytest.approx(2.311585, rel=1e-5)
    assert forms["proportional_band_pct"] == pytest.approx(19.24417, rel=1e-5)
    assert forms["reset_repeats_per_min"] == pytest.approx(1 / 1.125605, rel=1e-5)


def test_solver_line_says_a_polished_baseline_won() -> None:
    from optune.model import FOPTD
    from optune.spec import Constraints, TuneSpec
    from optune.tuning import tune

    result = tune(FOPTD(1.0, 1.0, 0.3), TuneSpec(
        criterion="itae", horizon=10.0, tf=0.01,
        constraints=Constraints(max_overshoot_pct=0.0)))
    line = solver_line(result)
    assert line.startswith("solver: IPOPT from the ") and "start (" in line
    assert "not an IPOPT result" not in line
    won = replace(result, warm_start="baseline simc-pid", iterations=0,
                  status="not an IPOPT result; polished on the exact delay (SLSQP: done)")
    line = solver_line(won)
    assert line.startswith("solver: a polished baseline (simc-pid) won: polished on the "
                           "exact delay (SLSQP: done); IPOPT's best was the run from ")
    assert "not an IPOPT result" not in line and "; 0 iterations" not in line


# --------------------------------------------------------------------------- validate, keys
@pytest.mark.parametrize(("config", "points"), [("study_overshoot", 6),
                                                ("study_pareto_ms", 9)])
def test_validate_counts_a_studys_points(config: str, points: int,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "validate", ROOT / "configs" / f"{config}.yaml")
    assert code == 0 and out.startswith("OK: ")
    assert f"; study: {points} points (" in " ".join(out.split())   # wrapped at 100 columns
    code, out, _ = _run(capsys, "validate", PAPER)
    assert code == 0 and "study:" not in out


@pytest.mark.parametrize(("override", "message"), [
    ("units.time=hours", "units.time: must be one of s, min, h, got 'hours'"),
    ("units={time: s, width: 3}", "units: unknown key 'width'; valid keys are: time"),
    ("plant.units.output_span=-1", "plant.units.output_span: must be > 0 or null, got -1"),
    ("plant.units.output_span=2", "plant.units.input_span: required with output_span"),
    ("plant.units={output_span: 1, input_span: 1, zero: 0}",
     "plant.units: unknown key 'zero'; valid keys are: output_span, input_span"),
])
def test_display_keys_are_validated(override: str, message: str,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "validate", PAPER, "--set", override)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"optune: error: {message}"), err


# --------------------------------------------------------------------------- docs
def test_citation_cff_cites_the_paper() -> None:
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    tex = (ROOT.parent / "shared" / "paper" / "paper.tex")
    (ref,) = cff["references"]
    assert [a["family-names"] for a in ref["authors"]] == ["Enwerem", "Okoro"]
    if tex.is_file():    # the title as the paper gives it
        title = re.search(r"\\title\{([^\\}]*)", tex.read_text(encoding="utf-8"))
        assert title is not None and ref["title"] == title.group(1)


def test_readme_venv_test_command_and_environment() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    test_cmd = ('python -m pip install -e ".[test,app]" && python -m ruff check optune tests '
                'scripts && python -m mypy && python -m pytest -q -n 2 --dist loadfile')
    assert test_cmd in ci and test_cmd in readme
    # ruff and mypy are pinned in the test extras, so the command lints the same everywhere;
    # pytest-xdist too (the command's -n 2)
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    extras = re.search(r"^test = \[(.*?)\]$", pyproject, re.S | re.M).group(1)
    assert re.search(r'"ruff==[\d.]+"', extras) and re.search(r'"mypy==[\d.]+"', extras)
    assert re.search(r'"pytest-xdist==[\d.]+"', extras)
    quick = readme.index("## Quickstart")
    assert quick < readme.index("python3 -m venv .venv") < readme.index(test_cmd)
    assert "PEP 668" in readme
    assert "Enwerem" in readme and "Optimal Controller Tuning Technique" in readme
    # every environment variable optune reads is documented
    pattern = re.compile(r"(?:environ\.get|environ\[|getenv)\(?\s*[\"']([A-Z0-9_]+)[\"']")
    read = {name for path in (ROOT / "optune").rglob("*.py")
            for name in pattern.findall(path.read_text(encoding="utf-8"))}
    assert "OPTUNE_KEEP_BLAS_THREADS" in read
    for name in read:
        assert f"`{name}`" in readme, name


def test_robust_compare_tables_fit_100_columns(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "compare", ROOT / "configs" / "robust_box.yaml", "-q")
    assert code == 0
    lines = out.splitlines()
    start = _after(lines, next(i for i, line in enumerate(lines)
                               if line.startswith("the rules on the set")))
    table = lines[start:-1]                      # up to "rules robustly feasible: ..."
    assert table[0].split()[:2] == ["controller", "checked"] and len(table) > 3
    assert max(len(line) for line in _table(out) + table) <= TEXT_WIDTH
    assert max(len(line) for line in lines) <= TEXT_WIDTH     # and so does every prose line
    code, wide, _ = _run(capsys, "compare", ROOT / "configs" / "robust_box.yaml", "-q",
                         "--wide")
    assert code == 0 and "robustly feasible" in wide.split("the rules on the set")[1]
