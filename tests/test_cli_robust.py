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


# --------------------------------------------------------------------------- every class
# robust tuning of every plant class (issue 25): an SOPTD in either parametrisation, an
# IPTD, a transfer function with delay; bad input exits 2 naming the field
SOPTD_PI = """\
plant:
  type: soptd
  gain: 1.0
  time_constants: [10, 2]
  delay: 1.0
controller: {type: pi}
objective: {criterion: iae, scenario: setpoint}
constraints: {max_sensitivity: 1.6}
model: {pade_order: 2}
baselines: [simc-tight, imc, zn-exact]
"""
IPTD_PI = """\
plant: {type: iptd, gain: 0.5, delay: 2.0}
controller: {type: pi}
objective: {criterion: iae, scenario: disturbance}
constraints: {max_sensitivity: 1.6}
model: {pade_order: 2}
"""
TF_PI = """\
plant: {type: tf, num: [1.0], den: [2.0, 3.0, 1.0], delay: 0.5}
controller: {type: pi}
objective: {criterion: iae, scenario: setpoint}
constraints: {max_sensitivity: 1.6}
model: {pade_order: 2}
"""
PERIOD_PI = SOPTD_PI.replace("  time_constants: [10, 2]\n",
                             "  natural_period: 3.0\n  damping: 0.6\n")


def _config(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "cfg.yaml"
    path.write_text(text, encoding="utf-8")
    return path


BAD_CLASS = [
    # (config, override, the message's start)
    (SOPTD_PI, "plant.uncertainty={time_constant: 0.1}",
     "plant.uncertainty.time_constant: not a numeric field of type soptd; valid keys are "
     "gain, time_constants.0, time_constants.1, delay, grid"),
    (SOPTD_PI, "plant.uncertainty={time_constants.2: 0.1}",
     "plant.uncertainty.time_constants.2: index out of range; type soptd has "
     "time_constants.0, time_constants.1"),
    (PERIOD_PI, "plant.uncertainty={time_constants.0: 0.1}",
     "plant.uncertainty.time_constants.0: not a numeric field of type soptd; valid keys are "
     "gain, natural_period, damping, delay, grid"),
    (PERIOD_PI, "plant.uncertainty={damping: [0, 0.8]}",
     "plant.uncertainty.damping: the range must stay > 0, got lo = 0"),
    (IPTD_PI, "plant.uncertainty={gain: [-0.1, 0.6]}",
     "plant.uncertainty.gain: the range [-0.1, 0.6] must not contain 0"),
    (IPTD_PI, "plant.uncertainty={time_constant: 0.1}",
     "plant.uncertainty.time_constant: not a numeric field of type iptd; valid keys are "
     "gain, delay, grid"),
    (TF_PI, "plant.uncertainty={den.3: 0.1}",
     "plant.uncertainty.den.3: index out of range; type tf has den.0, den.1, den.2"),
    (TF_PI, "plant.uncertainty={den.1: [-1, 4]}",
     "plant.uncertainty.den.1: the range [-1, 4] leaves type tf at lo = -1 (den: unstable "
     "pole at s = "),
    (TF_PI, "plant.uncertainty={num.0: [-1, 2]}",
     "plant.uncertainty.num.0: the range [-1, 2] must not contain 0"),
    (TF_PI, "plant.uncertainty={den.1: [1.0, 3.5], den.0: [0.5, 3], den.2: [-0.5, 2]}",
     "plant.uncertainty.den.2: the range [-0.5, 2] leaves type tf at lo = -0.5"),
    (SOPTD_PI, "plants=[{type: foptd, gain: 1, time_constant: 10, delay: 1}]",
     "plants[0]: must be a plant of the nominal's type soptd (extra plants share its class), "
     "got type foptd"),
    (TF_PI, "plants=[{num: [1], den: [1, 1], delay: 0.5}]",
     "plants[0]: must have the nominal's order 2, no integrator and no feedthrough"),
]


@pytest.mark.parametrize("text,override,message", BAD_CLASS,
                         ids=[f"{t.split()[2]}-{o.split('=')[0]}-{i}"
                              for i, (t, o, _) in enumerate(BAD_CLASS)])
@pytest.mark.parametrize("command", ["validate", "tune"])
def test_bad_robust_input_of_any_class_exits_2_naming_the_field(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, text: str,
        override: str, message: str) -> None:
    cfg = _config(tmp_path, text)
    extra = ["--out", tmp_path / "out"] if command == "tune" else []
    code, stdout, err = _run(capsys, command, cfg, *extra, "--set", override)
    assert code == 2, err
    _assert_one_line_error(err, message)
    assert not (tmp_path / "out").exists()


def test_a_corner_of_a_tf_box_that_is_unstable_is_named(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # s^3 + a2 s^2 + a1 s + 0.5 is stable iff a2 a1 > 0.5 (Routh-Hurwitz): each range's
    # ends with the other coefficient nominal (0.6 x 1, 1 x 0.6) are, the corner
    # (0.6, 0.6) is not
    text = TF_PI.replace("den: [2.0, 3.0, 1.0]", "den: [1.0, 1.0, 1.0, 0.5]")
    cfg = _config(tmp_path, text)
    code, _, err = _run(capsys, "validate", cfg, "--set",
                        "plant.uncertainty={den.1: [0.6, 1.2], den.2: [0.6, 1.2]}")
    assert code == 2
    _assert_one_line_error(err, "plant.uncertainty: the corner den.1 = 0.6, den.2 = 0.6 is "
                                "not a plant of type tf (den: unstable pole at s = ")


def test_compare_on_an_soptd_box_with_an_extra_plant(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _config(tmp_path, SOPTD_PI)
    out = tmp_path / "cmp"
    code, stdout, err = _run(
        capsys, "compare", cfg, "--out", out,
        "--set", "plant.uncertainty={gain: 0.1, time_constants.1: [1.5, 3]}",
        "--set", "plants=[{gain: 1.3, time_constants: [12, 2], delay: 1.2}]")
    assert code == 0, err
    assert "the rules on the set" in stdout and "1 extra plant" in stdout
    r = json.loads((out / "result.json").read_text(encoding="utf-8"))["robust"]
    box = r["set"]["box"]
    assert box["uncertain"] == ["gain", "time_constants.1"] and r["grid_size"] == 25
    assert box["gain"] == pytest.approx([0.9, 1.1]) and box["time_constants.1"] == [1.5, 3.0]
    assert box["time_constants.0"] == [10.0, 10.0] and box["delay"] == [1.0, 1.0]
    assert r["set"]["plants"] == [{"type": "soptd", "gain": 1.3, "time_constants": [12.0, 2.0],
                                   "delay": 1.2}]
    rows = {b["name"]: b for b in r["baselines"]}
    assert set(rows) == {"simc-tight (half rule)", "imc (half rule)", "zn-exact"}
    for b in rows.values():
        assert b["checked"] in ("set", "base")
        for w in b["worst_case"].values():
            if w["plant"] is not None:
                p = w["plant"]
                assert p["type"] == "soptd" and p["delay"] in (1.0, 1.2)


def test_tune_a_tf_box_writes_the_robust_result_report_and_envelope(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _config(tmp_path, TF_PI)
    out = tmp_path / "tf"
    code, stdout, err = _run(capsys, "tune", cfg, "--out", out, "--set",
                             "plant.uncertainty={den.1: 0.2, delay: 0.2}", "--set",
                             "objective.robust=worst")
    assert code == 0, err
    assert "VERIFIED (robust)" in stdout
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    r = d["robust"]
    assert r["verified"] is True and r["grid_size"] == 25
    assert r["set"]["nominal"] == {"type": "tf", "num": [1.0], "den": [2.0, 3.0, 1.0],
                                   "delay": 0.5}
    assert r["set"]["box"]["uncertain"] == ["den.1", "delay"]
    assert r["set"]["box"]["den.1"] == pytest.approx([2.4, 3.6])
    assert r["price"]["value"] >= 1.0 - 1e-9
    # the worst plants are of the class, inside the box (by hand: den.1 in [2.4, 3.6],
    # theta in [0.4, 0.6], the other coefficients as given)
    for w in r["worst_case"].values():
        p = w["plant"]
        if p is None:
            continue
        assert p["type"] == "tf" and p["num"] == [1.0]
        assert p["den"][0] == 2.0 and p["den"][2] == 1.0
        assert 2.4 - 1e-9 <= p["den"][1] <= 3.6 + 1e-9 and 0.4 - 1e-9 <= p["delay"] <= 0.6 + 1e-9
    md = (out / "report.md").read_text(encoding="utf-8")
    robust = md.split("## Robustness", 1)[1]
    assert "| plant | num.0 | den.0 | den.1 | den.2 | theta [s] |" in robust
    assert "den.1 in [2.4, 3.6]" in robust
    assert (out / "envelope.png").stat().st_size > 0
