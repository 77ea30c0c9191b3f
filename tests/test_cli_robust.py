"""Tests of robust tuning from the command line (optune.cli.main in-process): tune and
compare on a set of plants, the robust section of result.json, report.md, envelope.png,
exit codes and one-line errors for bad uncertainty input."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import pytest

from optune.cli import main

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"
ROBUST_BOX = CONFIG_DIR / "robust_box.yaml"

GOOD = """\
plant: {gain: 1.0, time_constant: 1.0, delay: 0.3}
controller: {type: pid, derivative_filter: 0.01}
objective: {criterion: itae, scenario: setpoint, horizon: 10.0}
constraints: {max_overshoot_pct: 0.0}
model: {pade_order: auto}
baselines: [imc, simc-pid]
"""
#: A small robust PI problem (about 1 s warm).
PI_BOX = ["--set", "controller.type=pi", "--set", "objective.criterion=iae",
          "--set", "model.pade_order=2", "--set", "constraints.max_overshoot_pct=5"]


def _run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _assert_one_line_error(err: str, *needles: str) -> None:
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("optune: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, err)


@pytest.fixture
def good(tmp_path: Path) -> Path:
    path = tmp_path / "good.yaml"
    path.write_text(GOOD, encoding="utf-8")
    return path


def _in_box(p: dict, box: dict) -> bool:
    return all(box[k][0] - 1e-12 <= p[k] <= box[k][1] + 1e-12
               for k in ("gain", "time_constant", "delay"))


# --------------------------------------------------------------------------- the paper box
@pytest.fixture(scope="module")
def paper_box(shipped_tune: Callable[[str], SimpleNamespace]) -> tuple[int, str, Path]:
    """``optune tune configs/robust_box.yaml`` (the paper plant, +-10 % each, zero
    overshoot): a few seconds; the run tests/test_cli.py checks as a shipped config."""
    run = shipped_tune(ROBUST_BOX.name)
    return run.code, run.stdout, run.out


def test_robust_box_is_verified_with_a_price_above_one(paper_box) -> None:
    code, stdout, out = paper_box
    assert code == 0, stdout
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    r = d["robust"]
    assert d["verified"] is True and r["verified"] is True
    box = r["set"]["box"]
    assert box["gain"] == pytest.approx([0.9, 1.1])
    assert box["time_constant"] == pytest.approx([0.9, 1.1])
    assert box["delay"] == pytest.approx([0.27, 0.33])
    assert r["grid_size"] == 125
    # zero overshoot on the whole box costs nominal performance
    assert r["price_of_robustness"] > 1.0
    assert r["price"]["nominal_optimum_objective"] == pytest.approx(0.112129, rel=1e-3)
    for q, w in r["worst_case"].items():
        assert _in_box(w["plant"], box), q
    assert r["worst_case"]["max_overshoot_pct"]["value"] <= 1e-3
    # the nominal optimum is not robustly feasible: it overshoots on a corner of the box
    nom = r["nominal_optimum"]
    assert nom["robustly_feasible"] is False and nom["worst_overshoot_pct"] > 10.0
    assert _in_box(nom["worst_on_set"]["overshoot_pct"]["plant"], box)
    assert r["design"][0]["role"] == "nominal"
    assert sum(x["role"] == "vertex" for x in r["design"]) == 8


def test_robust_box_stdout_report_and_envelope(paper_box) -> None:
    code, stdout, out = paper_box
    assert "VERIFIED (robust) on the exact delay" in stdout
    assert "price of robustness" in stdout and "rules robustly feasible:" in stdout
    assert "nominal optimum on the set:" in stdout and "robustly feasible: NO" in stdout
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "## Robustness" in md and "envelope.png" in md
    assert md.index("## Robustness") < md.index("## Solver")
    png = (out / "envelope.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_nominal_runs_have_no_robust_section(tmp_path: Path, good: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, err = _run(capsys, "tune", good, "--out", tmp_path / "n",
                             "--set", "controller.type=pi", "--set", "model.pade_order=2",
                             "--set", "plant.uncertainty={gain: 0, delay: 0}")
    assert code == 0, err
    d = json.loads((tmp_path / "n" / "result.json").read_text(encoding="utf-8"))
    assert "robust" not in d
    assert not (tmp_path / "n" / "envelope.png").exists()
    assert "(robust)" not in stdout


# --------------------------------------------------------------------------- infeasible
def test_an_infeasible_box_exits_1_with_the_binding_plant(
        tmp_path: Path, good: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "inf"
    code, stdout, err = _run(capsys, "tune", good, "--out", out, *PI_BOX,
                             "--set", "constraints.max_overshoot_pct=0",
                             "--set", "constraints.max_settling_time=1.5",
                             "--set", "plant.uncertainty={gain: 0.3, delay: 0.3}")
    assert code == 1, err
    assert "UNVERIFIED (robust)" in stdout
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    r = d["robust"]
    assert d["verified"] is False and r["verified"] is False
    b = r["binding_plant"]
    assert b is not None and b["violations"]
    assert _in_box(b["plant"], r["set"]["box"])
    k, theta = b["plant"]["gain"], b["plant"]["delay"]
    assert f"worst plant k = {k:.4g}" in stdout and f"theta = {theta:.4g}" in stdout
    assert b["violations"][0].split(":")[0] in stdout
    assert "UNVERIFIED" in (out / "report.md").read_text(encoding="utf-8")


# --------------------------------------------------------------------------- bad input
BAD = [
    ("plant.uncertainty.gain=-0.1", "plant.uncertainty.gain:"),
    ("plant.uncertainty.delay=1", "plant.uncertainty.delay:"),
    ("plant.uncertainty.time_constant=[1.2, 0.8]", "plant.uncertainty.time_constant:"),
    ("plant.uncertainty.delay=[0.31, 0.4]", "plant.uncertainty.delay:"),
    ("plant.uncertainty.delay=[-0.1, 0.4]", "plant.uncertainty.delay:"),
    ("objective.robust=best", "objective.robust:"),
    ("plants=[{gain: 1, time_constant: 1, delay: 0.3}, {gain: 1, time_constant: -1, delay: 0}]",
     "plants[1].time_constant:"),
    ("plants=[{gain: 1, time_constant: 1, delay: 0.3}, {gain: 1, tau: 1, delay: 0.3}]",
     "plants[1]:"),
    ("plant.uncertainty={gain: 0.1, time_constant: 0.1, delay: 0.1, grid: 11}",
     "plant.uncertainty.grid:"),
]


@pytest.mark.parametrize("override,field", BAD, ids=[f for _, f in BAD])
@pytest.mark.parametrize("command", ["tune", "compare"])
def test_bad_uncertainty_input_exits_2_naming_the_field_and_keeps_old_files(
        tmp_path: Path, good: Path, capsys: pytest.CaptureFixture[str], command: str,
        override: str, field: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json").write_text('{"old": true}\n', encoding="utf-8")
    code, stdout, err = _run(capsys, command, good, "--out", out, "--set", override)
    assert code == 2
    _assert_one_line_error(err, field)
    assert stdout == ""
    assert (out / "result.json").read_text(encoding="utf-8") == '{"old": true}\n'
    assert sorted(p.name for p in out.iterdir()) == ["result.json"]


def test_validate_names_a_bad_extra_plant(good: Path, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    code, _, err = _run(capsys, "validate", good, "--set",
                        "plants=[{gain: 0, time_constant: 1, delay: 0.3}]")
    assert code == 2
    _assert_one_line_error(err, "plants[0].gain:")


# --------------------------------------------------------------------------- compare
def test_compare_evaluates_the_rules_on_the_box(tmp_path: Path, good: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    code, stdout, err = _run(capsys, "compare", good, "--out", out, *PI_BOX,
                             "--set", "baselines=[imc, simc-tight, zn-exact]",
                             "--set", "plant.uncertainty={gain: 0.1, delay: 0.1}")
    assert code == 0, err
    assert "the rules on the set" in stdout and "rules robustly feasible:" in stdout
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    r = d["robust"]
    assert r["grid_size"] == 25 and r["set"]["box"]["uncertain"] == ["gain", "delay"]
    rows = {b["name"]: b for b in r["baselines"]}
    assert set(rows) == {"imc", "simc-tight", "zn-exact"}
    # imc (slow, no overshoot) passes the whole box; Z-N overshoots on the nominal plant
    assert rows["imc"]["robustly_feasible"] is True and rows["imc"]["checked"] == "set"
    assert rows["imc"]["counts"]["grid"] == 25
    assert rows["zn-exact"]["robustly_feasible"] is False
    assert rows["zn-exact"]["worst_overshoot_pct"] > 5.0
    for b in rows.values():
        for w in b["worst_case"].values():
            assert _in_box(w["plant"], r["set"]["box"])
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "## Robustness" in md and "| imc |" in md.split("## Robustness", 1)[1]


def test_compare_with_extra_plants_only(good: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    code, stdout, err = _run(capsys, "compare", good, *PI_BOX,
                             "--set", "baselines=[imc, simc-tight]",
                             "--set", "plants=[{gain: 1.5, time_constant: 1, delay: 0.3}]")
    assert code == 0, err
    assert "1 extra plant" in stdout and "grid of 0 plants" in stdout
    table = stdout.split("the rules on the set", 1)[1]
    # simc-tight (4 % overshoot nominally) overshoots more than 5 % at k = 1.5
    line = next(ln for ln in table.splitlines() if ln.startswith("simc-tight"))
    assert line.rstrip().endswith("NO")


def test_compare_without_a_set_is_unchanged(good: Path, capsys: pytest.CaptureFixture[str]
                                            ) -> None:
    code, stdout, _ = _run(capsys, "compare", good, *PI_BOX)
    assert code == 0
    assert "the rules on the set" not in stdout
