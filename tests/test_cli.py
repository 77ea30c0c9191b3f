"""Tests of the command line (optune.cli.main in-process, one console-script run)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import pytest

import optune
from optune import cli
from optune.cli import main

CONFIG_DIR = Path(__file__).resolve().parent.parent / "configs"
SHIPPED = sorted(CONFIG_DIR.glob("*.yaml"))
PAPER = CONFIG_DIR / "paper.yaml"
#: Shipped configs of the plant classes beyond the FOPTD (issue 15).
NEW_PLANTS = {"soptd.yaml", "iptd_level.yaml", "rhp_zero.yaml"}
TUNABLE = SHIPPED
SOPTD_GOOD = """\
plant: {type: soptd, gain: 1.0, time_constants: [10.0, 2.0], delay: 1.0}
controller: {type: pid, derivative_filter: 0.01}
objective: {criterion: itae, scenario: setpoint, horizon: 40.0}
"""

GOOD = """\
plant: {gain: 1.0, time_constant: 1.0, delay: 0.3}
controller: {type: pid, derivative_filter: 0.01}
objective: {criterion: itae, scenario: setpoint, horizon: 10.0}
constraints: {max_overshoot_pct: 0.0}
model: {pade_order: auto}
baselines: [imc, simc-pid]
"""
OUTPUT_KEYS = {"plant", "optimum", "objective", "verification", "solver", "baselines",
               "verified", "success", "starts", "notes", "config", "optune_version"}


def _run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def _flat(text: str) -> str:
    """``text`` with its line breaks as single spaces: stdout's prose is wrapped at 100
    columns (issue 24, 12), a sentence may span lines."""
    return " ".join(text.split())


def _assert_one_line_error(err: str, *needles: str) -> None:
    lines = err.strip("\n").splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("optune: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, err)


def _no_leftovers(parent: Path) -> None:
    """No temporary folder and no lock file is left beside the output folders."""
    assert not [p for p in parent.iterdir() if ".tmp-" in p.name or p.suffix == ".lock"]


# --------------------------------------------------------------------------- bad input
#: (id, config text or None for "use GOOD", extra argv, text the message must contain)
BAD: list[tuple[str, str | None, list[str], str]] = [
    ("gain-string", GOOD.replace("gain: 1.0", "gain: abc"), [], "plant.gain"),
    ("gain-zero", GOOD.replace("gain: 1.0", "gain: 0"), [], "plant.gain"),
    ("negative-delay", GOOD.replace("delay: 0.3", "delay: -0.3"), [], "plant.delay"),
    ("zero-time-constant", GOOD.replace("time_constant: 1.0", "time_constant: 0"), [],
     "plant.time_constant"),
    ("nan-delay", GOOD.replace("delay: 0.3", "delay: .nan"), [], "plant.delay"),
    ("inf-time-constant", GOOD.replace("time_constant: 1.0", "time_constant: .inf"), [],
     "plant.time_constant"),
    ("bool-gain", GOOD.replace("gain: 1.0", "gain: true"), [], "plant.gain"),
    ("missing-delay", GOOD.replace(", delay: 0.3", ""), [], "plant.delay"),
    ("missing-plant", GOOD.split("\n", 1)[1], [], "plant"),
    ("unknown-top-key", GOOD + "tuning: fast\n", [], "tuning"),
    ("unknown-plant-key", GOOD.replace("delay: 0.3", "delay: 0.3, tau: 1"), [], "tau"),
    ("empty-file", "", [], "empty file"),
    ("top-level-list", "- 1\n- 2\n", [], "top level"),
    ("bad-yaml", GOOD.replace("delay: 0.3}", "delay: 0.3"), [], "invalid YAML"),
    ("duplicate-key", GOOD + "model: {pade_order: 2}\n", [], "duplicate key 'model'"),
    ("pade-order-13", GOOD.replace("pade_order: auto", "pade_order: 13"), [],
     "model.pade_order"),
    ("pade-order-0", GOOD.replace("pade_order: auto", "pade_order: 0"), [],
     "model.pade_order"),
    ("pade-order-float", GOOD.replace("pade_order: auto", "pade_order: 2.5"), [],
     "model.pade_order"),
    ("criterion", GOOD.replace("criterion: itae", "criterion: mse"), [],
     "objective.criterion"),
    ("scenario", GOOD.replace("scenario: setpoint", "scenario: ramp"), [],
     "objective.scenario"),
    ("horizon-negative", GOOD.replace("horizon: 10.0", "horizon: -1"), [],
     "objective.horizon"),
    ("negative-overshoot", GOOD.replace("max_overshoot_pct: 0.0", "max_overshoot_pct: -1"),
     [], "constraints.max_overshoot_pct: must be >= 0 or null, got -1"),
    ("ms-below-one", GOOD.replace("max_overshoot_pct: 0.0", "max_sensitivity: 0.9"), [],
     "constraints.max_sensitivity"),
    ("controller-type", GOOD.replace("type: pid", "type: pidd"), [], "controller.type"),
    ("filter-negative", GOOD.replace("derivative_filter: 0.01", "derivative_filter: -1"), [],
     "controller.derivative_filter"),
    ("setpoint-weight", GOOD.replace("derivative_filter: 0.01",
                                     "derivative_filter: 0.01, setpoint_weights: {b: 2}"),
     [], "controller.setpoint_weights.b"),
    ("baseline-unknown", GOOD.replace("[imc, simc-pid]", "[imc, pid-magic]"), [],
     "baselines[1]"),
    ("baseline-repeated", GOOD.replace("[imc, simc-pid]", "[imc, imc]"), [], "baselines[1]"),
    ("missing-file", "<missing>", [], "file not found"),
    ("set-no-equals", None, ["--set", "constraints.max_sensitivity"], "--set"),
    ("set-empty-key", None, ["--set", "constraints..max_sensitivity=1.6"], "--set"),
    ("set-bad-yaml", None, ["--set", "plant.gain=[1,"], "--set"),
    ("set-through-scalar", None, ["--set", "plant.gain.x=1"], "--set: plant.gain"),
    ("set-invalid-value", None, ["--set", "constraints.max_sensitivity=0.5"],
     "constraints.max_sensitivity"),
    ("set-negative-delay", None, ["--set", "plant.delay=-1"], "plant.delay"),
    ("set-unknown-key", None, ["--set", "constraints.max_foo=1"], "max_foo"),
    ("set-pade-order", None, ["--set", "model.pade_order=99"], "model.pade_order"),
    ("set-horizon-beyond-limits", None, ["--set", "objective.horizon=1e6"],
     "objective.horizon: 1e+06 s"),
    ("unknown-option", None, ["--frobnicate"], "--frobnicate"),
    ("set-missing-value", None, ["--set"], "--set"),
    # the plant classes beyond the FOPTD
    ("plant-type-unknown", GOOD.replace("plant: {", "plant: {type: sopdt, "), [],
     "plant.type: must be one of foptd, soptd, iptd, tf, got 'sopdt'"),
    ("soptd-key-of-foptd", SOPTD_GOOD.replace("time_constants: [10.0, 2.0]",
                                              "time_constant: 10.0"), [],
     "plant: unknown key 'time_constant'; valid keys for type soptd are: gain, "
     "time_constants, natural_period, damping, delay, uncertainty, units, type"),
    ("soptd-negative-lag", SOPTD_GOOD.replace("2.0]", "-2]"), [],
     "plant.time_constants.1: must be > 0, got -2"),
    ("set-soptd-lag", SOPTD_GOOD, ["--set", "plant.time_constants.0=0"],
     "plant.time_constants.0: must be > 0, got 0"),
    ("set-type-without-its-keys", None, ["--set", "plant.type=tf"],
     "plant: unknown keys 'gain', 'time_constant'; valid keys for type tf are: num, den, "
     "delay, uncertainty, units, type"),
    ("tf-unstable", SOPTD_GOOD.replace("type: soptd, gain: 1.0, time_constants: [10.0, 2.0]",
                                       "type: tf, num: [1], den: [1, -2]"), [],
     "plant.den: unstable pole at s = 2; optune tunes stable plants or plants with one "
     "integrator (a pole at s = 0)"),
    ("tf-improper", SOPTD_GOOD.replace("type: soptd, gain: 1.0, time_constants: [10.0, 2.0]",
                                       "type: tf, num: [1, 1, 1], den: [1, 2]"), [],
     "plant.num: degree 2 above den's degree 1; the plant must be proper"),
    ("soptd-robust-key", SOPTD_GOOD, ["--set", "plant.uncertainty={time_constant: 0.1}"],
     "plant.uncertainty.time_constant: not a numeric field of type soptd; valid keys are "
     "gain, time_constants.0, time_constants.1, delay, grid"),
]


@pytest.mark.parametrize("command", ["tune", "compare"])
@pytest.mark.parametrize(("text", "extra", "needle"), [b[1:] for b in BAD],
                         ids=[b[0] for b in BAD])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, text: str | None,
    extra: list[str], needle: str,
) -> None:
    cfg = tmp_path / "cfg.yaml"
    if text == "<missing>":
        cfg = tmp_path / "does-not-exist.yaml"
    else:
        cfg.write_text(GOOD if text is None else text, encoding="utf-8")
    out = tmp_path / "out"
    code, stdout, err = _run(capsys, command, cfg, "--out", out, *extra)
    assert code == 2
    _assert_one_line_error(err, needle)
    assert stdout == ""
    assert not out.exists()
    _no_leftovers(tmp_path)


@pytest.mark.parametrize(("text", "extra", "needle"),
                         [b[1:] for b in BAD if "--frobnicate" not in b[2]],
                         ids=[b[0] for b in BAD if "--frobnicate" not in b[2]])
def test_validate_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                            text: str | None, extra: list[str], needle: str) -> None:
    cfg = tmp_path / ("does-not-exist.yaml" if text == "<missing>" else "cfg.yaml")
    if text != "<missing>":
        cfg.write_text(GOOD if text is None else text, encoding="utf-8")
    code, stdout, err = _run(capsys, "validate", cfg, *extra)
    assert code == 2 and stdout == ""
    _assert_one_line_error(err, needle)


@pytest.mark.parametrize("argv", [
    ["frobnicate"],                       # unknown command
    [],                                   # no command
    ["tune"],                             # missing CONFIG
    ["tune", "a.yaml", "b.yaml"],         # extra argument
    ["-q", "-v", "validate", "x.yaml"],   # mutually exclusive flags
    ["reproduce", "--svg"],               # option of another command
])
def test_usage_errors(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    code, stdout, err = _run(capsys, *argv)
    assert code == 2 and stdout == ""
    _assert_one_line_error(err)


STUDY = CONFIG_DIR / "study_theta_ratio.yaml"


@pytest.mark.parametrize("command, config", [("tune", PAPER), ("study", STUDY)])
def test_out_that_is_a_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       command: str, config: Path) -> None:
    out = tmp_path / "taken"
    out.write_text("mine", encoding="utf-8")
    code, _, err = _run(capsys, command, config, "--out", out)
    assert code == 2
    _assert_one_line_error(err, "--out")
    assert out.read_text(encoding="utf-8") == "mine"
    _no_leftovers(tmp_path)


def test_console_script_entry_point(tmp_path: Path) -> None:
    """The installed ``optune`` script runs ``optune.cli:main`` and exits with its code."""
    exe = Path(sys.executable).with_name("optune")
    script = str(exe) if exe.exists() else shutil.which("optune")
    assert script, "the optune console script is not installed"
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(GOOD.replace("delay: 0.3", "delay: -1"), encoding="utf-8")
    out = tmp_path / "out"
    proc = subprocess.run([script, "tune", str(cfg), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    _assert_one_line_error(proc.stderr, "plant.delay")
    assert not out.exists()


# --------------------------------------------------------------------------- help, version
def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "--version")
    assert code == 0 and out.strip() == f"optune {optune.__version__}"


@pytest.mark.parametrize("argv", [["--help"], ["tune", "--help"], ["compare", "-h"],
                                  ["validate", "--help"], ["reproduce", "--help"],
                                  ["app", "--help"]])
def test_help(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    code, out, _ = _run(capsys, *argv)
    assert code == 0 and "usage: optune" in out


def test_app_help_names_its_options_and_the_extra(capsys: pytest.CaptureFixture[str]
                                                  ) -> None:
    _, out, _ = _run(capsys, "app", "--help")
    for word in ("--config", "--port", "--host", "--no-browser", "pip install optune[app]",
                 "127.0.0.1"):
        assert word in _flat(out)


def test_app_without_the_extra_says_how_to_install_it() -> None:
    """The framework blocked (as if not installed): one line naming the install command,
    exit 2, no traceback."""
    code = ("import sys\nsys.modules['dash'] = None\nfrom optune.cli import main\n"
            "sys.exit(main(['app', '--no-browser']))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1],
                          capture_output=True,
                          text=True, env=_env())
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "optune: error: optune app needs the app extra (dash not installed): "
        "pip install optune[app]"]


def test_app_warns_for_a_public_host_and_refuses_a_bad_port(
        capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("dash", reason="the app extra: pip install -e .[app]")
    code, _, err = _run(capsys, "app", "--host", "0.0.0.0", "--port", "70000",
                        "--no-browser")
    assert code == 2
    assert err.splitlines() == [
        "optune: warning: --host 0.0.0.0: the page is served beyond this machine, to anyone "
        "who can reach it, without authentication",
        "optune: error: --port: an integer in 0..65535, got 70000"]


def test_app_with_a_bad_config_is_one_line(capsys: pytest.CaptureFixture[str],
                                           tmp_path: Path) -> None:
    pytest.importorskip("dash", reason="the app extra: pip install -e .[app]")
    bad = tmp_path / "bad.yaml"
    bad.write_text("plant: {gain: 1, time_constant: 1, delay: -1}\n")
    code, _, err = _run(capsys, "app", "--config", bad, "--no-browser")
    assert code == 2
    assert err.splitlines() == [f"optune: error: plant.delay: must be >= 0, got -1 (in {bad})"]


def test_help_lists_commands(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = _run(capsys, "--help")
    for word in ("tune", "compare", "validate", "reproduce", "--version", "-q", "-v",
                 "exit codes"):
        assert word in out
    _, out, _ = _run(capsys, "tune", "--help")
    for word in ("--out", "--set", "--svg", "CONFIG"):
        assert word in out


# --------------------------------------------------------------------------- validate
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_validate_shipped_configs(capsys: pytest.CaptureFixture[str], path: Path) -> None:
    code, out, err = _run(capsys, "validate", path)
    assert code == 0, err
    # one line, wrapped at 100 columns (issue 24, 12): continuation lines indented
    lines = out.splitlines()
    assert lines[0].startswith("OK: ") and all(ln.startswith("  ") for ln in lines[1:])
    assert max(map(len, lines)) <= 100
    assert "plant G(s)" in out


@pytest.mark.parametrize(("name", "plant", "horizon"), [
    ("soptd", "1 e^(-1 s)/((10 s + 1)(2 s + 1))", "56"),
    ("iptd_level", "0.2 e^(-2 s)/s", "80"),
    ("rhp_zero", "(-0.5 s + 1) e^(-0.5 s)/(2 s^2 + 3 s + 1)", "20"),
])
def test_validate_describes_every_plant_class(capsys: pytest.CaptureFixture[str], name: str,
                                              plant: str, horizon: str) -> None:
    # the automatic horizons (Plant.default_horizon): 8 theta + 4 (10 + 2); 40 theta
    # for the integrator; 8 (theta + 1/2) + 4 (2 + 1) for the RHP zero at s = 2
    code, out, err = _run(capsys, "validate", CONFIG_DIR / f"{name}.yaml")
    assert code == 0, err
    out = _flat(out)
    assert f": plant G(s) = {plant}; " in out and f" over {horizon} s; " in out


def test_the_paper_plant_reads_as_it_always_did(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "validate", PAPER)
    assert code == 0
    assert "paper: plant G(s) = 1 e^(-0.3 s)/(1 s + 1); PID, tf = 0.01 s; minimise ITAE " \
           "of the setpoint step over 10 s; constraints: overshoot <= 0 %" in _flat(out)


def test_the_half_rule_notes_name_the_config_time_unit(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    """An SOPTD plant stated in minutes (units.time: min): the FOPTD rules' rows run on
    Skogestad's half rule, tau1 = 10 + 2/2 = 11, theta = 1 + 2/2 = 2 (his eq. (8)), and
    stdout and report.md say how, in minutes."""
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(SOPTD_GOOD + "units: {time: min}\n", encoding="utf-8")
    want = "on the plant's order-1 half rule: tau1 = 10 + 2/2 = 11 min; theta = 1 + 2/2 = 2 min"
    code, out, err = _run(capsys, "compare", cfg, "--out", tmp_path / "out")
    assert code == 0, err
    assert "imc (half rule)" in out and want in _flat(out)
    report = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    assert want in report and "= 11 s" not in report and "= 2 s" not in report
    # in seconds, the same numbers in s (stdout only: no files, no figures to draw)
    cfg.write_text(SOPTD_GOOD, encoding="utf-8")
    code, out, _ = _run(capsys, "compare", cfg)
    assert code == 0 and want.replace(" min", " s") in _flat(out)


def test_validate_plans_a_study_once(capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """``optune validate`` on a study config plans its points once (it used to plan them
    in the load check and again for the summary line)."""
    import optune.study

    calls: list[int] = []
    real = optune.study.plan_points

    def counting(*a: object, **kw: object) -> object:
        calls.append(1)
        return real(*a, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(optune.study, "plan_points", counting)
    code, out, err = _run(capsys, "validate", STUDY)
    assert code == 0, err
    assert len(calls) == 1
    assert "; study: " in _flat(out)


def test_validate_applies_overrides(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "validate", PAPER, "--set", "constraints.max_sensitivity=1.6",
                        "--set", "objective.criterion=ise")
    assert code == 0
    assert "M_s <= 1.6" in _flat(out) and "ISE" in out


# --------------------------------------------------------------------------- tune
_TIMES: dict[str, float] = {}


@pytest.mark.parametrize("path", TUNABLE, ids=lambda p: p.name)
def test_tune_shipped_config(shipped_tune: Callable[[str], SimpleNamespace],
                             path: Path) -> None:
    run = shipped_tune(path.name)     # the run tests/test_cli_robust.py reads too
    code, stdout, err, out = run.code, run.stdout, run.stderr, run.out
    _TIMES[path.name] = run.seconds
    assert code in (0, 1), err
    assert "Traceback" not in err
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert OUTPUT_KEYS <= d.keys()
    deployed = d["config"]["controller"]["sample_time"] is not None
    assert d["verification"]["model"] == ("exact-hybrid" if deployed else "exact-delay")
    assert ("controller" in d) == deployed
    for key in ("kp", "ki", "kd", "tf", "b", "c", "Kc", "Ti", "Td"):
        assert key in d["optimum"]
    for key in ("criterion", "scenario", "value_model", "value_exact"):
        assert key in d["objective"]
    for key in ("status", "iterations", "wall_time_s", "pade_order", "warm_start"):
        assert key in d["solver"]
    assert d["baselines"] and all("meets_constraints" in b for b in d["baselines"])
    assert d["config"]["plant"]["delay"] == d["plant"]["delay"]
    assert (code == 0) == d["verified"]
    for name in ("report.md", "responses.csv", "step.png", "nyquist.png", "bode.png",
                 "sensitivity.png"):
        assert (out / name).stat().st_size > 0, name
    assert not (out / "step.svg").exists()
    md = (out / "report.md").read_text(encoding="utf-8")
    assert ("UNVERIFIED" in md) == (not d["verified"])
    if deployed:
        assert "re-checked on the exact hybrid loop" in stdout
    else:
        assert "independent simulator" in stdout and "e^(-jωθ)" in stdout
    assert "kp = " in stdout and "Kc = " in stdout
    # issue 24 (12): no line beyond 100 columns (they reached 326 characters)
    assert max(map(len, stdout.splitlines())) <= 100, max(stdout.splitlines(), key=len)
    _no_leftovers(out.parent)
    if path.name == "paper.yaml":
        assert code == 0
        assert d["verified"] is True
        assert d["verification"]["overshoot_pct"] <= 1e-3
        assert "VERIFIED on the exact delay" in stdout
    print(f"\n[timing] tune {path.name}: {_TIMES[path.name]:.1f} s", file=sys.__stderr__)


# --------------------------------------------------------------------------- work limits
#: Issue 24 items 17, 18 and 20: valid configs the simulation work check refused (exit 2
#: "objective.horizon: ... needs 1.2e+06 samples" for a horizon the user never set, or
#: "plant: theta/T = 50 ... use theta/T <= 31.9").
WIDE_SCALES = {
    "17-lags-100x-apart": "plant: {type: soptd, gain: 1, time_constants: [100, 1], delay: 1}\n"
                          "controller: {type: pi}\n"
                          "objective: {criterion: iae, scenario: setpoint}\n",
    "18-fast-lag-long-delay": "plant: {type: soptd, gain: 1, time_constants: [10, 0.1], "
                              "delay: 5}\ncontroller: {type: pi}\n"
                              "objective: {criterion: iae, scenario: setpoint}\n",
    "20-delay-15-horizon-400": "plant: {gain: 1, time_constant: 1, delay: 15}\n"
                               "controller: {type: pi}\n"
                               "objective: {criterion: iae, scenario: setpoint, horizon: 400}\n"
                               "constraints: {max_sensitivity: 1.6}\n",
}


@pytest.mark.parametrize("name", WIDE_SCALES)
def test_wide_time_scales_validate(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   name: str) -> None:
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(WIDE_SCALES[name], encoding="utf-8")
    code, stdout, err = _run(capsys, "validate", cfg)
    assert code == 0, err
    assert stdout.startswith("OK: ")


@pytest.mark.parametrize("name", WIDE_SCALES)
def test_wide_time_scales_tune_to_verified(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           name: str) -> None:
    """Each tunes to a verified PI (a few seconds each)."""
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(WIDE_SCALES[name], encoding="utf-8")
    code, stdout, err = _run(capsys, "tune", cfg, "--out", tmp_path / "run", "-q")
    assert code == 0, err
    d = json.loads((tmp_path / "run" / "result.json").read_text(encoding="utf-8"))
    assert d["verified"] is True and d["verification"]["model"] == "exact-delay"
    assert "VERIFIED on the exact delay" in stdout


@pytest.mark.parametrize("text, needle", [
    (WIDE_SCALES["20-delay-15-horizon-400"].replace("horizon: 400", "horizon: 1.0e+6"),
     "objective.horizon: 1e+06 s at a step of 0.0333 s needs 3.3e+07 samples"),
    ("plant: {gain: 1, time_constant: 1, delay: 50000}\ncontroller: {type: pi}\n",
     "plant: theta/tau = 5e+04 "),
], ids=["horizon", "delay"])
def test_a_genuinely_too_large_simulation_is_bad_input(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str],
                                                       text: str, needle: str) -> None:
    """Still refused before any work: one line naming the field to change and a value
    that fits; nothing written."""
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(text, encoding="utf-8")
    for command in ("validate", "tune"):
        code, stdout, err = _run(capsys, command, cfg, *(["--out", tmp_path / "run"]
                                                         if command == "tune" else []))
        assert code == 2 and stdout == ""
        _assert_one_line_error(err, needle, "above the limit of 1,000,000")
    assert not (tmp_path / "run").exists()


# --------------------------------------------------------------------------- unverified, infeasible
@pytest.fixture
def fast_unverified_tune(monkeypatch: pytest.MonkeyPatch):
    """Replace optune.tuning.tune by a fast real run whose result is flagged unverified."""
    import optune.tuning as opt

    real = opt.tune

    def fake(plant, spec, **kw):
        spec = replace(spec, pade_order=2, polish=False, baselines=("imc",))
        res = real(plant, spec, **kw)
        return replace(res, verified=False, success=False)

    monkeypatch.setattr(opt, "tune", fake)


def test_unverified_result_is_written_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    fast_unverified_tune: None,
) -> None:
    monkeypatch.chdir(tmp_path)  # default --out: out/<config stem>
    code, stdout, err = _run(capsys, "tune", CONFIG_DIR / "pi_only.yaml", "-q")
    assert code == 1
    assert err == ""  # -q: no progress
    assert "UNVERIFIED" in stdout
    out = tmp_path / "out" / "pi_only"
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert d["verified"] is False and d["status"] == "unverified"
    assert "UNVERIFIED" in (out / "report.md").read_text(encoding="utf-8")


def test_infeasible_exits_1_and_writes_nothing(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code, stdout, err = _run(capsys, "tune", CONFIG_DIR / "pi_only.yaml", "--out", out, "-q",
                             "--set", "constraints.max_settling_time=0.2")
    assert code == 1 and stdout == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("optune: infeasible: ")
    assert "max_settling_time" in lines[0] and "Traceback" not in err
    assert not out.exists()
    _no_leftovers(tmp_path)


# --------------------------------------------------------------------------- compare
def test_compare_prints_table_and_writes_nothing_without_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(capsys, "compare", PAPER)
    assert code == 0
    for name in ("zn-pade", "zn-exact", "imc", "simc-tight", "simc-smooth", "simc-pid",
                 "amigo"):
        assert name in out
    # the text table fits 100 columns; --wide prints every column
    for col in ("t_s [s]", "OV [%]", "ITAE", "M_s", "GM", "PM"):
        assert col in out
    assert "--wide shows them" in out
    code, wide, _ = _run(capsys, "compare", PAPER, "--wide", "-q")
    assert code == 0
    for col in ("t_s [s]", "t_r [s]", "OV [%]", "peak", "e_ss", "ITAE", "M_s", "GM", "PM"):
        assert col in wide
    assert "(Padé " in wide and "(Padé " not in out
    assert "optimum" not in out.split("comparison on the exact delay")[1]
    assert "independent simulator" in out
    assert "optune: " in err  # progress on stderr
    assert list(tmp_path.iterdir()) == []


def test_compare_writes_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    code, stdout, _ = _run(capsys, "compare", PAPER, "--out", out, "--svg", "-q",
                           "--set", "baselines=[imc, amigo]")
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert {"result.json", "report.md", "responses.csv", "step.png", "nyquist.png",
            "bode.png", "sensitivity.png", "step.svg", "nyquist.svg", "bode.svg",
            "sensitivity.svg"} <= names
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert d["optimum"] is None
    assert [b["name"] for b in d["baselines"]] == ["imc", "amigo"]
    assert d["config"]["baselines"] == ["imc", "amigo"]
    rows = list(csv.DictReader((out / "responses.csv").open(encoding="utf-8")))
    assert {r["controller"] for r in rows} == {"imc", "amigo"}
    assert "wrote" in stdout


def test_rerun_replaces_optune_files_only(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "keep.txt").write_text("user file", encoding="utf-8")
    (out / "step.svg").write_text("stale", encoding="utf-8")
    (out / "report.md").write_text("stale", encoding="utf-8")
    code, _, _ = _run(capsys, "compare", PAPER, "--out", out, "-q",
                      "--set", "baselines=[imc]")
    assert code == 0
    assert (out / "keep.txt").read_text(encoding="utf-8") == "user file"
    assert not (out / "step.svg").exists()  # stale optune file of an earlier --svg run
    assert (out / "report.md").read_text(encoding="utf-8").startswith("# optune")
    _no_leftovers(tmp_path)


def test_quiet_and_verbose(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(capsys, "compare", PAPER, "-q", "--set", "baselines=[imc]")
    assert code == 0 and err == ""
    code, _, err = _run(capsys, "-v", "compare", PAPER, "--set", "baselines=[imc]")
    assert code == 0 and "s] " in err  # elapsed times


# --------------------------------------------------------------------------- reproduce
def test_reproduce_writes_paper_json_and_figures(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "paper"
    code, stdout, _ = _run(capsys, "reproduce", "--out", out, "-q")
    assert code == 0
    assert "Reproduction of Enwerem & Okoro" in stdout
    names = {p.name for p in out.iterdir()}
    assert set(cli.REPRODUCE_FILES) <= names
    d = json.loads((out / "paper.json").read_text(encoding="utf-8"))
    assert "comparisons" in d
    assert str(out / "paper.json") in stdout  # final paths, not the temporary folder
    assert ".tmp-" not in stdout
    _no_leftovers(tmp_path)


# --------------------------------------------------------------------------- internal errors
def test_internal_error_is_one_line_exit_3(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    import optune.rules.rows as rows

    def boom(*args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(rows, "verify", boom)
    out = tmp_path / "out"
    code, stdout, err = _run(capsys, "compare", PAPER, "--out", out, "-q")
    assert code == 3 and stdout == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("optune: internal error: RuntimeError: boom")
    assert not out.exists()
    code, _, err = _run(capsys, "compare", PAPER, "--out", out, "-v")
    assert code == 3 and "Traceback" in err
    assert not out.exists()


# --------------------------------------------------------------------------- issue 24
def test_an_error_from_set_is_attributed_to_the_set(capsys: pytest.CaptureFixture[str]
                                                    ) -> None:
    """Issue 24 (9): ``--set plant.gian=2`` → "... (in paper.yaml)"."""
    for command in ("validate", "tune", "compare"):
        code, out, err = _run(capsys, command, PAPER, "--set", "plant.gian=2")
        assert code == 2 and out == ""
        _assert_one_line_error(err, "plant: unknown key 'gian'")
        assert err.rstrip().endswith("(in --set plant.gian=2)") and "paper.yaml" not in err
    # beyond the parser: the simulator's work limit, a study block
    code, _, err = _run(capsys, "validate", PAPER, "--set", "objective.horizon=1e6")
    assert code == 2 and err.rstrip().endswith("(in --set objective.horizon=1e6)")
    code, _, err = _run(capsys, "validate", STUDY, "--set", "study.mode=zipp")
    assert code == 2 and err.rstrip().endswith("(in --set study.mode=zipp)")
    assert cli.study_main(str(STUDY), None, ["study.mode=zipp"], True) == 2
    assert capsys.readouterr().err.rstrip().endswith("(in --set study.mode=zipp)")
    # the file's own error still names the file
    code, _, err = _run(capsys, "study", PAPER, "--set", "plant.delay=0.5")
    assert code == 2 and err.rstrip().endswith(f"(in {PAPER})")


@pytest.mark.parametrize(("config", "expected"), [
    ("configs/paper.yaml", "out/paper"),
    ("experiments/boiler/config.yaml", "out/boiler"),
    ("out/thermal_lab/config.yml", "out/thermal_lab"),
    ("lab/CONFIG.yaml", "out/lab"),
    ("lab/config_2.yaml", "out/config_2"),
])
def test_default_out_folder(config: str, expected: str) -> None:
    """Issue 24 (5): out/<stem>, and for a generic config.yaml (as optune fit writes it)
    out/<its folder>, so that two experiments never share a folder."""
    assert cli.default_out(config) == Path(expected)


def test_tune_of_two_fitted_configs_writes_two_folders(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 24 (5): ``optune tune out/X/config.yaml`` wrote out/config for every X: a
    second experiment replaced the first. Each now writes out/X."""
    monkeypatch.chdir(tmp_path)
    fast = GOOD.replace("type: pid, derivative_filter: 0.01", "type: pi") \
        .replace("baselines: [imc, simc-pid]", "baselines: [imc]")
    for name, delay in (("lab1", "0.3"), ("lab2", "0.5")):
        (tmp_path / "out" / name).mkdir(parents=True)
        (tmp_path / "out" / name / "config.yaml").write_text(
            fast.replace("delay: 0.3", f"delay: {delay}") + "name: fitted\n", encoding="utf-8")
    for name in ("lab1", "lab2"):
        code, out, err = _run(capsys, "tune", f"out/{name}/config.yaml", "-q")
        assert code == 0, err
        assert f"wrote {Path('out') / name}: result.json" in out
    assert not (tmp_path / "out" / "config").exists()
    delays = [json.loads((tmp_path / "out" / n / "result.json").read_text())["plant"]["delay"]
              for n in ("lab1", "lab2")]
    assert delays == [0.3, 0.5]
    assert (tmp_path / "out" / "lab1" / "config.yaml").exists()   # the fit's files stay


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
@pytest.mark.parametrize("out", ["/proc/optune", "/proc/optune/sub", "/proc"])
def test_out_on_a_virtual_file_system_is_not_writable(
        capsys: pytest.CaptureFixture[str], no_work: list[str], out: str) -> None:
    """Issue 24 (13): ``--out /proc/optune`` said "its lock file keeps changing" (and
    ``--out /proc`` as root ran the whole tune before failing to move the files)."""
    for command in ("tune", "compare"):
        code, stdout, err = _run(capsys, command, PAPER, "--out", out, "-q")
        assert code == 2 and stdout == ""
        _assert_one_line_error(err, "--out", "not writable")
        assert "keeps changing" not in err
    assert no_work == []


# --------------------------------------------------------------------------- --out: check, lock
#: Every command that writes, with arguments that make it write to the --out that follows.
WRITERS: dict[str, list[object]] = {
    "tune": ["tune", PAPER],
    "compare": ["compare", PAPER],
    "reproduce": ["reproduce"],
    "study": ["study", STUDY, "--set", "study.workers=1"],
}


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Make every command's computation record its call and fail (exit 3 if reached)."""
    import optune.paper as rep
    import optune.rules as rules
    import optune.study.run as st  # run_study looks these up in optune.study.run
    import optune.tuning as opt

    calls: list[str] = []

    def forbid(name: str):
        def fail(*args, **kwargs):
            calls.append(name)
            raise AssertionError(f"{name} ran although --out was refused")
        return fail

    for mod, name in [(opt, "tune"), (rules, "baseline_rows"), (rep, "reproduce"),
                      (st, "run_inprocess"), (st, "run_processes"), (st, "prepare_csv")]:
        monkeypatch.setattr(mod, name, forbid(name))
    return calls


@pytest.mark.parametrize("command", list(WRITERS))
def test_uncreatable_out_fails_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_work: list[str], command: str,
) -> None:
    """--out below a regular file: one line naming --out, exit 2, before any computation."""
    (tmp_path / "file.txt").write_text("mine", encoding="utf-8")
    out = tmp_path / "file.txt" / "sub" / "out"
    code, stdout, err = _run(capsys, *WRITERS[command], "--out", out, "-q")
    assert code == 2, err
    _assert_one_line_error(err, "--out", "cannot create", "is a file, not a folder")
    assert no_work == [] and stdout == ""
    assert (tmp_path / "file.txt").read_text(encoding="utf-8") == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


@pytest.mark.parametrize("command", ["tune", "study"])
def test_unwritable_out_fails_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    no_work: list[str], command: str,
) -> None:
    """An existing --out this user may not write (simulated: the tests may run as root,
    who may write anywhere) is refused before the tune."""
    import optune.io.publish

    out = tmp_path / "ro"
    out.mkdir()
    real = optune.io.publish.os.access
    monkeypatch.setattr(optune.io.publish.os, "access",
                        lambda p, mode, **kw: False if Path(p) == out else real(p, mode, **kw))
    code, _, err = _run(capsys, *WRITERS[command], "--out", out, "-q")
    assert code == 2, err
    _assert_one_line_error(err, "--out", "not writable", str(out))
    assert no_work == [] and list(out.iterdir()) == []
    _no_leftovers(tmp_path)


def _main_unprivileged(argv: Sequence[object]) -> tuple[int, str]:
    """``main(argv)`` as a user without root's right to write anywhere: (code, stderr).

    As root (CI) it runs in a forked child that becomes ``nobody`` first."""
    if os.geteuid() != 0:
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = main([str(a) for a in argv])
        return code, err.getvalue()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            os.close(r)
            os.setgid(65534)
            os.setuid(65534)
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = main([str(a) for a in argv])
            os.write(w, json.dumps([code, err.getvalue()]).encode())
        finally:
            os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as fh:
        data = fh.read()
    os.waitpid(pid, 0)
    code, err = json.loads(data or b'[-1, "the child died"]')
    return code, err


@pytest.mark.parametrize("where", ["in", "below", "is"])
def test_out_in_a_read_only_folder_fails_before_any_work(no_work: list[str], where: str
                                                         ) -> None:
    """A real read-only folder (in the system's temporary folder, which every user may
    enter): --out inside it, below it, or it itself is refused before any work."""
    base = Path(tempfile.mkdtemp(prefix="optune-ro-"))
    try:
        ro = base / "ro"
        ro.mkdir()
        os.chmod(base, 0o755)
        os.chmod(ro, 0o555)
        out = {"in": ro / "out", "below": ro / "a" / "b" / "out", "is": ro}[where]
        code, err = _main_unprivileged(["tune", PAPER, "--out", out, "-q"])
        assert code == 2, err
        _assert_one_line_error(err, "--out", str(out))
        assert "Permission denied" in err or "not writable" in err
        assert no_work == [] and list(ro.iterdir()) == []
    finally:
        os.chmod(base / "ro", 0o755)
        shutil.rmtree(base)


@pytest.mark.parametrize("command", list(WRITERS))
def test_a_held_lock_refuses_a_second_writer_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_work: list[str], command: str,
) -> None:
    """While another optune run holds DIR, a writer exits 2 at once and DIR is unchanged."""
    from optune.io.publish import OutputDir, lock_path

    out = tmp_path / "busy"
    out.mkdir()
    (out / "result.json").write_text("the other run's", encoding="utf-8")
    (out / "study.csv").write_text("the other run's", encoding="utf-8")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with OutputDir(out) as held:
        assert held.locked and lock_path(out).exists()
        code, stdout, err = _run(capsys, *WRITERS[command], "--out", out, "-q")
        assert code == 2, err
        _assert_one_line_error(err, "--out", str(out), "in use by another optune run",
                               f"pid {os.getpid()}")
        assert no_work == [] and stdout == ""
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        assert lock_path(out).exists()  # the refused run did not take the lock file away
    assert not lock_path(out).exists()  # deleted by its holder on release
    _no_leftovers(tmp_path)


_HOLDER = """
import sys
from optune.io.publish import OutputDir
dest = OutputDir(sys.argv[1]).acquire()
print("locked", flush=True)
sys.stdin.read()
"""


def test_lock_of_another_process_and_of_a_killed_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    """A lock held by another process refuses the run; once that process is killed
    (SIGKILL: no clean-up) the kernel has released it and its lock file blocks nothing."""
    from optune.io.publish import lock_path

    out = tmp_path / "cmp"
    proc = subprocess.Popen([sys.executable, "-c", _HOLDER, str(out)], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, env=_env())
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "locked\n"
        code, _, err = _run(capsys, "compare", PAPER, "--out", out, "-q",
                            "--set", "baselines=[imc]")
        assert code == 2
        _assert_one_line_error(err, "in use by another optune run", f"pid {proc.pid}")
        assert not out.exists()
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert lock_path(out).exists()  # stale: left by the killed holder
    code, _, err = _run(capsys, "compare", PAPER, "--out", out, "-q",
                        "--set", "baselines=[imc]")
    assert code == 0, err
    assert (out / "result.json").exists()
    _no_leftovers(tmp_path)  # the stale lock file is gone too


def test_parent_folders_made_for_a_failed_run_are_removed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Missing parents of --out are created before the work (to hold the lock) and
    removed again when the run writes nothing."""
    import optune.tuning as opt
    from optune.errors import InfeasibleSpecError

    def infeasible(*args, **kwargs):
        raise InfeasibleSpecError("no controller can", constraint="max_overshoot_pct")

    monkeypatch.setattr(opt, "tune", infeasible)
    code, _, err = _run(capsys, "tune", PAPER, "--out", tmp_path / "new" / "deep" / "out")
    assert code == 1 and "infeasible" in err
    assert list(tmp_path.iterdir()) == []


def _env() -> dict[str, str]:
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                else "")
    return env


#: ``optune`` that, after moving its first file into DIR, says so (creates MID) and
#: waits for GO before moving the others: a second run can then be started exactly in
#: the middle of this one's publishing.
_PAUSED_MID_PUBLISH = """
import os, sys, time
out, mid, go = sys.argv[1:4]
_replace = os.replace
def replace(src, dst, **kw):
    done = _replace(src, dst, **kw)
    if os.path.dirname(os.path.abspath(dst)) == out and not os.path.exists(mid):
        open(mid, "w").close()
        deadline = time.monotonic() + 120
        while not os.path.exists(go) and time.monotonic() < deadline:
            time.sleep(0.02)
    return done
os.replace = replace
from optune.cli import main
sys.exit(main(sys.argv[4:]))
"""


def _compare_argv(out: Path, name: str, baselines: str) -> list[str]:
    return ["compare", str(PAPER), "--out", str(out), "-q", "--set", f"name={name}",
            "--set", f"baselines=[{baselines}]"]


def _files_of_one_run(out: Path, runs: Mapping[str, str]) -> str:
    """The name of the run that wrote every file of DIR (fails if they are mixed)."""
    d = json.loads((out / "result.json").read_text(encoding="utf-8"))
    winner = d["config"]["name"]
    assert [b["name"] for b in d["baselines"]] == [runs[winner]]
    md = (out / "report.md").read_text(encoding="utf-8")
    assert md.startswith(f"# optune: {winner}\n"), md[:80]
    for other, baseline in runs.items():
        if other != winner:
            assert baseline not in md
    rows = list(csv.DictReader((out / "responses.csv").open(encoding="utf-8")))
    assert {r["controller"] for r in rows} == {runs[winner]}
    return winner


def test_concurrent_compares_into_one_folder_never_mix(tmp_path: Path) -> None:
    """A second compare started while the first is half-way through moving its files
    into DIR is refused (exit 2, DIR untouched) and the first completes: every file
    in DIR is the first run's. (Without the lock the second run would publish in the
    middle and the first would then overwrite only some of its files.)"""
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "result.json").write_text("{}", encoding="utf-8")  # DIR exists: file by file
    runs = {"run-a": "imc", "run-b": "amigo"}
    mid, go = tmp_path / "mid", tmp_path / "go"
    first = subprocess.Popen(
        [sys.executable, "-c", _PAUSED_MID_PUBLISH, str(out.resolve()), str(mid), str(go),
         *_compare_argv(out, "run-a", runs["run-a"])],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    try:
        deadline = time.monotonic() + 300
        while not mid.exists() and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert mid.exists(), first.communicate(timeout=60)
        second = subprocess.run(
            [sys.executable, "-m", "optune.cli", *_compare_argv(out, "run-b", runs["run-b"])],
            capture_output=True, text=True, env=_env(), timeout=300)
        assert second.returncode == 2, second.stderr
        _assert_one_line_error(second.stderr, "--out", str(out), "in use by another optune run",
                               f"pid {first.pid}")
        assert second.stdout == ""
    finally:
        go.touch()
        _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert _files_of_one_run(out, runs) == "run-a"
    _no_leftovers(tmp_path)


def test_compares_started_together_never_mix(tmp_path: Path) -> None:
    """Two compares started at the same moment on one DIR: one wins, the other is
    refused or runs after it; the files all belong to one run."""
    out = tmp_path / "cmp"
    runs = {"run-a": "imc", "run-b": "amigo"}
    procs = {name: subprocess.Popen([sys.executable, "-m", "optune.cli",
                                     *_compare_argv(out, name, bl)],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True, env=_env())
             for name, bl in runs.items()}
    codes = {}
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=300)
        codes[name] = proc.returncode
        assert proc.returncode in (0, 2), err
        if proc.returncode == 2:
            _assert_one_line_error(err, "--out", "in use by another optune run")
    assert codes[_files_of_one_run(out, runs)] == 0
    _no_leftovers(tmp_path)


def test_no_figures_writes_the_results_only(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """``--no-figures`` (batch use): result.json, report.md and responses.csv, the same
    gains, and no figure (a figure of an earlier run in DIR is not left to mismatch)."""
    out = tmp_path / "run"
    code, _, err = _run(capsys, "tune", PAPER, "--out", out)
    assert code == 0, err
    first = json.loads((out / "result.json").read_text(encoding="utf-8"))["optimum"]
    code, _, err = _run(capsys, "tune", PAPER, "--out", out,
                        "--no-figures")
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "responses.csv",
                                                      "result.json"]
    again = json.loads((out / "result.json").read_text(encoding="utf-8"))["optimum"]
    assert again["kp"] == first["kp"] and again["ki"] == first["ki"]
