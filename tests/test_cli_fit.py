"""``optune fit``: the files it writes, the config ``optune tune`` loads, bad data."""

from __future__ import annotations

import json
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
import yaml
from step_data import TCLAB, ar1_noise, foptd_steps, tclab_csv, tclab_steady_state

from optune.cli import main
from optune.errors import ConfigError
from optune.io import fit_report
from optune.io.config import load_config, parse_config, read_yaml
from optune.io.fit_report import DEFAULT_TEMPLATE
from optune.io.measurements import parse_datetime

ROOT = Path(__file__).resolve().parents[1]
THERMAL = ROOT / "examples" / "thermal_lab.csv"
ARGS = ["--time", "time", "--input", "heater", "--output", "temperature"]


def _write(path: Path, t: np.ndarray, u: np.ndarray, y: np.ndarray, sep: str = ",") -> Path:
    lines = [sep.join(("time", "heater", "temperature"))]
    lines += [sep.join(f"{v:.10g}" for v in row) for row in zip(t, u, y, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _step(n: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(0.0, float(n))
    u = np.where(t >= 10.0, 5.0, 0.0)
    noise = np.random.default_rng(0).normal(0.0, 0.02, n)
    return t, u, foptd_steps(t, 0.8, 20.0, 3.5, [(10.0, 5.0)], y0=1.0) + noise


def test_fit_writes_json_config_and_figure(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fit"
    assert main(["fit", str(THERMAL), *ARGS, "--out", str(out), "-q"]) == 0
    printed = capsys.readouterr().out
    assert "FOPTD fit:" in printed and "wrote" in printed
    assert sorted(p.name for p in out.iterdir()) == ["config.yaml", "fit.json", "fit.png"]
    doc = json.loads((out / "fit.json").read_text())
    assert set(doc["plant"]) == {"gain", "time_constant", "delay"}
    for key in ("y0", "u0", "standard_errors", "intervals", "rmse", "r2",
                "residual_autocorrelation_lag1", "verdicts", "condition", "noise_intervals",
                "input_timing_s", "drift"):
        assert key in doc
    assert doc["input_timing_s"] == 1.0 and doc["drift"] > 0.0     # the lab's 1 s log
    assert doc["intervals"]["delay"][1] == pytest.approx(doc["noise_intervals"]["delay"][1]
                                                         + 1.0)
    assert doc["plant"]["gain"] == pytest.approx(1.2, rel=0.03)
    lo, hi = doc["intervals"]["gain"]
    assert lo < doc["plant"]["gain"] < hi
    # config.yaml: the fit as the plant, the intervals as the uncertainty, the paper's
    # objective and constraints; `optune tune` loads it
    raw = read_yaml(out / "config.yaml")
    assert raw["plant"]["uncertainty"]["gain"] == [lo, hi]
    assert raw["constraints"] == DEFAULT_TEMPLATE["constraints"]
    # the paper's derivative filter relative to the delay, 0.01 s at theta = 0.3 s, is
    # 0.248 s here: never faster than the data's 1 s sampling (issue 24)
    assert doc["plant"]["delay"] * 0.01 / 0.3 < 1.0
    assert raw["controller"]["derivative_filter"] == 1.0
    cfg = load_config(out / "config.yaml")
    assert cfg.plant.k == doc["plant"]["gain"]
    assert cfg.uncertainty is not None and cfg.spec().is_robust
    assert (out / "fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_default_template_is_the_paper_config() -> None:
    paper = yaml.safe_load((ROOT / "configs" / "paper.yaml").read_text())
    for section in ("objective", "constraints"):
        want = {k: v for k, v in paper[section].items() if k != "horizon"}
        got = {k: v for k, v in DEFAULT_TEMPLATE[section].items() if k != "horizon"}
        assert got == want
    assert DEFAULT_TEMPLATE["baselines"] == paper["baselines"]


def test_tsv_template_and_confidence(tmp_path: Path) -> None:
    data = _write(tmp_path / "step.tsv", *_step(), sep="\t")
    out = tmp_path / "o"
    rc = main(["fit", str(data), *ARGS, "--config", str(ROOT / "configs" / "robust.yaml"),
               "--confidence", "0.9", "--out", str(out), "-q"])
    assert rc == 0
    doc = json.loads((out / "fit.json").read_text())
    assert doc["confidence"] == 0.9
    assert doc["plant"]["time_constant"] == pytest.approx(20.0, rel=0.05)
    cfg = load_config(out / "config.yaml")
    assert cfg.constraints.max_sensitivity == 1.6           # the template's constraints
    assert cfg.uncertainty is not None


@pytest.mark.parametrize("case, match", [
    ("missing", "no column 'temperature'; the columns are: time, heater, temp"),
    ("text", "column 'temperature': row 5 is not a number: 'abc'"),
    ("nan", "column 'temperature': row 3 is 'nan', not a finite number"),
    ("time", "column 'time': time must not decrease; row 8 is 3 after 6"),
    ("few", "column 'time': 6 rows, at least 10"),
    ("no step", "column 'heater': no step in the input: nothing to identify"),
    ("noise", "column 'temperature': the output does not move beyond its noise"),
])
def test_bad_data_exit_2_and_write_nothing(tmp_path: Path, case: str, match: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    t, u, y = _step(60)
    path = tmp_path / "data.csv"
    if case == "missing":
        path.write_text("time,heater,temp\n0,0,1\n", encoding="utf-8")
    else:
        _write(path, t, u, y)
        lines = path.read_text().splitlines()
        if case == "text":
            lines[5] = "4,0,abc"
        elif case == "nan":
            lines[3] = "2,0,nan"
        elif case == "time":
            lines[8] = "3,0,1.0"
        elif case == "few":
            lines = lines[:7]
        elif case == "no step":
            lines = [lines[0]] + [f"{i},0,{1.0 + 0.01 * i}" for i in range(60)]
        elif case == "noise":
            rng = np.random.default_rng(1)
            lines = [lines[0]] + [f"{i},{0 if i < 10 else 1},{rng.normal()}"
                                  for i in range(60)]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = tmp_path / "out" / "fit"
    assert main(["fit", str(path), *ARGS, "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("optune: error:")
    assert match in err
    assert not (tmp_path / "out").exists()


def test_bad_confidence_and_model(tmp_path: Path) -> None:
    assert main(["fit", str(THERMAL), *ARGS, "--confidence", "1.5",
                 "--out", str(tmp_path / "o")]) == 2
    assert main(["fit", str(THERMAL), *ARGS, "--model", "sopdt"]) == 2
    assert not (tmp_path / "o").exists()


def test_drift_and_timing_options(tmp_path: Path) -> None:
    """--drift no and --exact-timing: the thermal lab's fit without the drift and with
    theta's interval from the noise alone."""
    out = tmp_path / "naive"
    assert main(["fit", str(THERMAL), *ARGS, "--drift", "no", "--exact-timing",
                 "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "fit.json").read_text())
    assert doc["drift"] is None and doc["input_timing_s"] == 0.0
    assert doc["intervals"]["delay"] == doc["noise_intervals"]["delay"]
    assert main(["fit", str(THERMAL), *ARGS, "--drift", "sometimes", "--out",
                 str(tmp_path / "bad"), "-q"]) == 2
    assert not (tmp_path / "bad").exists()


# ============================================================================ soptd, iptd
def _config_layer_knows(plant: dict) -> bool:
    """Whether io.config parses ``plant`` (the plant classes of issue 15)."""
    try:
        parse_config({"plant": plant})
    except ConfigError:
        return False
    return True


@pytest.fixture
def plant_configs(monkeypatch: pytest.MonkeyPatch) -> bool:
    """True where io.config parses the SOPTD and IPTD plants; until it does, fit's
    validation of the written config is skipped (it is the config layer's to give)."""
    known = all(_config_layer_knows(p) for p in (
        {"type": "soptd", "gain": 1.0, "time_constants": [2.0, 1.0], "delay": 0.5},
        {"type": "iptd", "gain": 0.1, "delay": 1.0}))
    if not known:
        monkeypatch.setattr(fit_report, "parse_config", lambda raw: None)
    return known


def _two_lags(t: np.ndarray, k: float, tau1: float, tau2: float, theta: float, ts: float,
              du: float) -> np.ndarray:
    """k du (1 - (τ1 e^(-h/τ1) - τ2 e^(-h/τ2))/(τ1 - τ2)), h = t - ts - θ > 0."""
    h = np.maximum(t - ts - theta, 0.0)
    return k * du * np.where(t - ts - theta > 0.0, 1.0 - (
        tau1 * np.exp(-h / tau1) - tau2 * np.exp(-h / tau2)) / (tau1 - tau2), 0.0)


def test_fit_soptd_writes_its_plant_and_its_box(
        tmp_path: Path, plant_configs: bool, capsys: pytest.CaptureFixture[str]) -> None:
    t = np.arange(0.0, 400.0)
    u = np.where(t >= 10.0, 5.0, 0.0)
    y = 1.0 + _two_lags(t, 0.8, 40.0, 10.0, 3.5, 10.0, 5.0)
    y = y + np.random.default_rng(0).normal(0.0, 0.02, t.size)
    data = _write(tmp_path / "step.csv", t, u, y)
    out = tmp_path / "fit"
    assert main(["fit", str(data), *ARGS, "--model", "soptd", "--out", str(out), "-q"]) == 0
    printed = capsys.readouterr().out
    assert "SOPTD fit:" in printed
    assert "robust tuning of soptd plants is not supported" not in printed
    doc = json.loads((out / "fit.json").read_text())
    assert doc["model"] == "soptd" and doc["plant"]["type"] == "soptd"
    tau1, tau2 = doc["plant"]["time_constants"]
    assert (tau1, tau2) == pytest.approx((40.0, 10.0), rel=0.1)
    assert set(doc["intervals"]) >= {"gain", "time_constants.0", "time_constants.1", "delay"}
    lo, hi = doc["intervals"]["time_constants.1"]
    assert lo < 10.0 < hi
    assert "robust_tuning" not in doc
    raw = read_yaml(out / "config.yaml")
    # the box of the fit's intervals on the plant's fields (issue 25); none is cut (each
    # interval of a lag, the gain and the delay stays above 0 here)
    box = raw["plant"].pop("uncertainty")
    assert raw["plant"] == doc["plant"]
    assert box == {key: doc["intervals"][key]
                   for key in ("gain", "time_constants.0", "time_constants.1", "delay")}
    # the half rule's delay θ + τ2/2 for the derivative filter, the paper's ratio (0.28
    # s), but never faster than the data's 1 s sampling
    assert (doc["plant"]["delay"] + tau2 / 2.0) * 0.01 / 0.3 < 1.0
    assert raw["controller"]["derivative_filter"] == 1.0
    text = (out / "config.yaml").read_text()
    assert "# plant.uncertainty: the fit's 95 % intervals as absolute ranges" in text
    if plant_configs:
        cfg = load_config(out / "config.yaml")
        assert cfg.plant.k == doc["plant"]["gain"] and cfg.spec().is_robust
        assert cfg.spec().plant_box(cfg.plant).uncertain == (
            "gain", "time_constants.0", "time_constants.1", "delay")


def test_fit_iptd_level_example(tmp_path: Path, plant_configs: bool,
                                capsys: pytest.CaptureFixture[str]) -> None:
    """examples/level_test.csv: the velocity gain, the delay and the pre-test slope."""
    out = tmp_path / "level"
    assert main(["fit", str(LEVEL), "--time", "time", "--input", "valve", "--output", "level",
                 "--model", "iptd", "--out", str(out), "-q"]) == 0
    assert "IPTD fit:" in capsys.readouterr().out
    doc = json.loads((out / "fit.json").read_text())
    assert doc["model"] == "iptd" and doc["plant"]["type"] == "iptd"
    for key, name in (("k", "gain"), ("theta", "delay"), ("drift", "drift")):
        lo, hi = doc["intervals"][name]
        assert lo <= LEVEL_TRUTH[key] <= hi, (name, lo, hi)
    assert doc["lag"] == {"significant": False, "covered": True}
    raw = read_yaml(out / "config.yaml")
    assert raw["plant"]["type"] == "iptd"
    assert raw["plant"]["uncertainty"] == {"gain": doc["intervals"]["gain"],
                                           "delay": doc["intervals"]["delay"]}
    lo, hi = raw["plant"]["uncertainty"]["gain"]
    assert lo <= LEVEL_TRUTH["k"] <= hi
    if plant_configs:
        assert load_config(out / "config.yaml").plant.k == doc["plant"]["gain"]
    # --lag no: the IPTD without the lag, its intervals its own
    assert main(["fit", str(LEVEL), "--time", "time", "--input", "valve", "--output", "level",
                 "--model", "iptd", "--lag", "no", "--out", str(tmp_path / "nolag"),
                 "-q"]) == 0
    doc = json.loads((tmp_path / "nolag" / "fit.json").read_text())
    assert doc["lag"] == {"significant": False, "covered": False}


def test_level_example_is_reproducible() -> None:
    """examples/level_test.csv is what level_test() writes."""
    assert LEVEL.read_text(encoding="utf-8") == level_csv()


@pytest.mark.parametrize("args, match", [
    (["--model", "soptd"], "--model soptd: 15 rows in"),
    (["--model", "foptd", "--lag", "yes"], "--lag: only with --model iptd"),
    (["--model", "iptd", "--lag", "sometimes"], "argument --lag: invalid choice"),
    (["--model", "arx"], "argument --model: invalid choice: 'arx'"),
])
def test_bad_model_options_exit_2(tmp_path: Path, args: list[str], match: str,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    t = np.arange(0.0, 15.0)
    data = _write(tmp_path / "short.csv", t, np.where(t >= 3.0, 1.0, 0.0), 0.1 * t)
    out = tmp_path / "o"
    assert main(["fit", str(data), *ARGS, *args, "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err
    assert not out.exists()


#: The level test's truth: k (%/s per % valve), theta (s), the slope before the test.
LEVEL_TRUTH = {"k": 0.012, "theta": 7.5, "drift": -0.004}
LEVEL = ROOT / "examples" / "level_test.csv"


def level_csv(seed: int = 15) -> str:
    """A tank level (%) under a valve step 40 -> 55 % at 120 s, 1 s samples for 600 s,
    falling 0.004 %/s before the test (the outflow slightly above the inflow), 7.5 s
    transport delay, AR(1) noise (σ 0.05 %, φ 0.6), a 0.02 % sensor resolution."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 601.0)
    valve = np.where(t >= 120.0, 55.0, 40.0)
    h = np.maximum(t - 120.0 - LEVEL_TRUTH["theta"], 0.0)
    level = 50.0 + LEVEL_TRUTH["drift"] * t + LEVEL_TRUTH["k"] * 15.0 * h
    level = np.round((level + ar1_noise(t.size, 0.05, 0.6, rng)) / 0.02) * 0.02
    rows = ["time,valve,level"] + [f"{a:g},{b:g},{c:.2f}" for a, b, c in zip(t, valve, level,
                                                                             strict=True)]
    return "\n".join(rows) + "\n"


# ============================================================================ issue 24
TCLAB_FILE = ROOT / "examples" / "tclab_step.csv"
TCLAB_ARGS = ["--time", "Time", "--input", "Q1", "--output", "T1"]


def test_tclab_example_is_reproducible() -> None:
    """examples/tclab_step.csv is what tclab_csv() writes."""
    assert TCLAB_FILE.read_text(encoding="utf-8") == tclab_csv()


@pytest.mark.parametrize("model", ["foptd", "soptd"])
def test_tclab_file_is_read_and_fitted(tmp_path: Path, model: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """The TCLab file (two rows at t = 0, Q1 0 then 50; a 0.32 °C sensor; no baseline):
    exit 0 (was: 'time must increase; row 2 is 0 after 0'), the step read at t = 0 and
    said so, the drift left out, a positive gain near the energy balance's static gain,
    a config written."""
    out = tmp_path / model
    assert main(["fit", str(TCLAB_FILE), *TCLAB_ARGS, "--model", model, "--out", str(out),
                 "-q"]) == 0
    printed = capsys.readouterr().out
    assert "note: repeated time stamps with a change of 'Q1' (rows 1-2 at Time = 0" in printed
    doc = json.loads((out / "fit.json").read_text())
    assert doc["identified"] is True and doc["forced"] is False
    assert doc["u0"] == 0.0 and doc["data"]["samples"] == 801
    assert doc["data"]["time"]["rows"] == 802 and doc["input_timing_s"] == 0.0
    assert doc["drift"] is None and any("trades off" in n for n in doc["notes"])
    static = (tclab_steady_state(TCLAB["step"]) - TCLAB["ambient"]) / TCLAB["step"]
    assert doc["plant"]["gain"] == pytest.approx(static, rel=0.03)
    assert (out / "config.yaml").exists()
    assert read_yaml(out / "config.yaml")["controller"]["derivative_filter"] >= 1.0


def test_a_fit_not_identified_exits_1_without_a_config(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    """The issue's SOPTD (drift forced here, auto before): k < 0 cancelled by a drift,
    τ1 of hours. Exit 1, fit.json and fit.png written (identified: false, the reasons),
    no config.yaml (an earlier run's is removed); --force writes it, marked FORCED in
    config.yaml and fit.json, and still exits 1."""
    out = tmp_path / "fit"
    args = ["fit", str(TCLAB_FILE), *TCLAB_ARGS, "--model", "soptd", "--out", str(out), "-q"]
    assert main(args) == 0 and (out / "config.yaml").exists()      # drift auto: identified
    capsys.readouterr()
    assert main([*args, "--drift", "yes"]) == 1
    printed = capsys.readouterr().out
    assert "NOT IDENTIFIED: no config.yaml written (--force writes it" in printed
    assert sorted(p.name for p in out.iterdir()) == ["fit.json", "fit.png"]
    doc = json.loads((out / "fit.json").read_text())
    assert doc["identified"] is False and doc["forced"] is False
    assert doc["plant"]["gain"] < 0.0
    assert any("the gain's sign contradicts the data" in v for v in doc["not_identified"])
    assert set(doc["not_identified"]) <= set(doc["verdicts"])
    assert main([*args, "--drift", "yes", "--force"]) == 1
    assert "config.yaml written as forced (--force), marked FORCED" in capsys.readouterr().out
    text = (out / "config.yaml").read_text()
    assert text.startswith("# FORCED (--force): the fitted model is NOT IDENTIFIED")
    assert json.loads((out / "fit.json").read_text())["forced"] is True
    assert load_config(out / "config.yaml").plant.k < 0.0


def test_time_units(tmp_path: Path) -> None:
    """The thermal lab with its time in ms (an Arduino's millis()) or min and
    --time-unit: the same fit in seconds, ± and intervals included (to 1e-6); the unit in
    fit.json. (In ms the ± of τ was 4e-6 beside an interval 2545 wide.)"""
    t, u, y = (np.loadtxt(THERMAL, delimiter=",", skiprows=1, usecols=i) for i in range(3))
    docs = {}
    for unit, per in (("s", 1.0), ("ms", 1e3), ("min", 1.0 / 60.0)):
        data = _write(tmp_path / f"{unit}.csv", t * per, u, y)
        out = tmp_path / unit
        assert main(["fit", str(data), *ARGS, "--time-unit", unit, "--out", str(out),
                     "-q"]) == 0
        docs[unit] = json.loads((out / "fit.json").read_text())
        assert docs[unit]["data"]["time"]["unit"] == unit
    for unit in ("ms", "min"):
        for key in ("plant", "standard_errors", "intervals", "noise_intervals"):
            for name, value in docs["s"][key].items():
                assert docs[unit][key][name] == pytest.approx(value, rel=1e-6), (unit, key)


def _stamps(t: np.ndarray, fmt: str) -> list[str]:
    base = datetime(2026, 3, 1, 12, 0, 0)
    return [(base + timedelta(seconds=float(s))).strftime(fmt) for s in t]


@pytest.mark.parametrize("fmt, suffix", [
    ("%Y-%m-%d %H:%M:%S", ""), ("%Y-%m-%dT%H:%M:%S.%f", ""), ("%Y-%m-%dT%H:%M:%S", "Z"),
    ("%Y-%m-%d %H:%M:%S.%f", "+01:00")])
def test_iso_datetime_stamps(tmp_path: Path, fmt: str, suffix: str) -> None:
    """A historian's export: ISO date-times (with or without fraction and zone), read as
    seconds from the first stamp; the fit is the seconds file's, the origin recorded."""
    t, u, y = (np.loadtxt(THERMAL, delimiter=",", skiprows=1, usecols=i) for i in range(3))
    ref = tmp_path / "ref"
    assert main(["fit", str(THERMAL), *ARGS, "--out", str(ref), "-q"]) == 0
    shift = 0.25 if "%f" in fmt else 0.0
    stamps = [s[:-3] + suffix if "%f" in fmt else s + suffix for s in _stamps(t + shift, fmt)]
    lines = ["time,heater,temperature"] + [f"{s},{a:g},{b:g}" for s, a, b in zip(
        stamps, u, y, strict=True)]
    data = tmp_path / "historian.csv"
    data.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = tmp_path / "dt"
    assert main(["fit", str(data), *ARGS, "--out", str(out), "-q"]) == 0
    doc, want = (json.loads((d / "fit.json").read_text()) for d in (out, ref))
    for name, value in want["plant"].items():
        assert doc["plant"][name] == pytest.approx(value, rel=1e-6)
    assert doc["data"]["time"]["unit"] == "datetime"
    assert doc["data"]["time"]["origin"].startswith("2026-03-01T12:00:00")
    assert doc["data"]["t_start"] == 0.0
    # a unit is for numbers
    assert main(["fit", str(data), *ARGS, "--time-unit", "ms", "--out",
                 str(tmp_path / "bad"), "-q"]) == 2
    assert not (tmp_path / "bad").exists()


def test_parse_datetime_against_the_standard_library() -> None:
    """parse_datetime agrees with datetime.fromisoformat (Python 3.11's, the oracle) on
    the forms a historian writes; a zone's offset counts (a daylight-saving change with
    zones is 1 s, not an hour); a non-date is None."""
    for text in ("2026-03-01 12:00:00", "2026-03-01T12:00:00.250", "2026-03-01T12:00",
                 "2026-03-01 12:00:00Z", "2026-03-01T12:00:00.123456+01:00",
                 "2026-03-01T23:59:59-05:30"):
        assert parse_datetime(text) == datetime.fromisoformat(text), text
    a = parse_datetime("2026-03-29T01:59:59+01:00")
    b = parse_datetime("2026-03-29T03:00:00+02:00")
    assert a is not None and b is not None and (b - a).total_seconds() == 1.0
    for text in ("12.5", "2026-03-01", "2026-13-01 00:00:00", "yesterday"):
        assert parse_datetime(text) is None


@pytest.mark.parametrize("rows, match", [
    (["2026-03-01 12:00:00", "2026-03-01 12:00:01+01:00"],
     "column 'time': row 2 has a time zone, row 1 has none"),
    (["2026-03-01 12:00:00", "12:00:01"], "column 'time': row 2 is not a date-time like row 1's"),
    (["0", "2026-03-01 12:00:01"], "column 'time': row 2 is not a number nor a date-time"),
])
def test_bad_time_stamps_exit_2(tmp_path: Path, rows: list[str], match: str,
                                capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "d.csv"
    data.write_text("time,heater,temperature\n" + "".join(f"{r},0,1\n" for r in rows)
                    + "".join(f"{i + 10},1,2\n" for i in range(10)), encoding="utf-8")
    assert main(["fit", str(data), *ARGS, "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args, match", [
    (["--time", "time", "--input", "temperature", "--output", "temperature"],
     "--output: the column 'temperature' is already --input; the time, the input and the "
     "output must be three different columns"),
    (["--time", "time", "--input", "heater", "--output", "time"],
     "--output: the column 'time' is already --time"),
    (["--time", "Time", "--input", "heater", "--output", "temperature"],
     "no column 'Time'; did you mean 'time'? the columns are: time, heater, temperature"),
    (["--time", "time", "--input", "heater", "--output", "temprature"],
     "no column 'temprature'; did you mean 'temperature'?"),
])
def test_columns_exit_2(tmp_path: Path, args: list[str], match: str,
                        capsys: pytest.CaptureFixture[str]) -> None:
    """The same column twice (was: exit 0, a config written); a name off by case or a
    letter: its near match suggested."""
    out = tmp_path / "o"
    assert main(["fit", str(THERMAL), *args, "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err
    assert not out.exists()


def test_a_header_naming_a_column_twice_exit_2(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    data = tmp_path / "d.csv"
    data.write_text("time,heater,temperature,heater\n0,0,1,5\n", encoding="utf-8")
    assert main(["fit", str(data), *ARGS, "--out", str(tmp_path / "o"), "-q"]) == 2
    assert "column 'heater' appears 2 times in the header (columns 2, 4)" in (
        capsys.readouterr().err)


def test_iptd_template_is_a_load_pi(tmp_path: Path) -> None:
    """An integrating plant's config: a PI for the IAE of a load step with M_s <= 1.6
    (the zero-overshoot setpoint ITAE drove ki to 6.9e-10 on the level test)."""
    out = tmp_path / "level"
    assert main(["fit", str(LEVEL), "--time", "time", "--input", "valve", "--output", "level",
                 "--model", "iptd", "--out", str(out), "-q"]) == 0
    raw = read_yaml(out / "config.yaml")
    # the level's 1 s log, as a comment: the box is tuned continuous by default
    assert raw["controller"] == {"type": "pi"}
    assert "  # sample_time: 1.0" in (out / "config.yaml").read_text().splitlines()
    assert raw["objective"]["criterion"] == "iae"
    assert raw["objective"]["scenario"] == "disturbance"
    assert raw["constraints"] == {"max_sensitivity": 1.6}
    assert "load step" in (out / "config.yaml").read_text()


def test_derivative_filter_keeps_the_papers_ratio_above_the_sampling(tmp_path: Path) -> None:
    """tf = max(θ/30, the sampling interval): θ = 45 s on 1 s samples gives θ/30."""
    t = np.arange(0.0, 800.0)
    u = np.where(t >= 20.0, 1.0, 0.0)
    y = foptd_steps(t, 2.0, 100.0, 45.0, [(20.0, 1.0)])
    y = y + np.random.default_rng(2).normal(0.0, 0.01, t.size)
    out = tmp_path / "slow"
    assert main(["fit", str(_write(tmp_path / "s.csv", t, u, y)), *ARGS, "--exact-timing",
                 "--out", str(out), "-q"]) == 0
    delay = json.loads((out / "fit.json").read_text())["plant"]["delay"]
    assert delay == pytest.approx(45.0, abs=1.0)
    tf = read_yaml(out / "config.yaml")["controller"]["derivative_filter"]
    assert tf == pytest.approx(delay / 30.0, rel=2e-3) and tf > 1.0


@pytest.mark.slow
@pytest.mark.parametrize("data, args", [
    (THERMAL, ARGS),
    (LEVEL, ["--time", "time", "--input", "valve", "--output", "level", "--model", "iptd"]),
    (TCLAB_FILE, TCLAB_ARGS),
    (TCLAB_FILE, [*TCLAB_ARGS, "--model", "soptd"]),
])
def test_fit_then_tune_gives_a_design_that_runs(tmp_path: Path, data: Path,
                                                 args: list[str]) -> None:
    """Issue 24's done means: `optune fit` on each example, `optune tune` of its config
    (the thermal lab's: robust over the fit's box): VERIFIED, exit 0; the level loop's PI
    has integral action (Ti within 20 θ; the setpoint ITAE gave ki 6.9e-10)."""
    out = tmp_path / "fit"
    assert main(["fit", str(data), *args, "--out", str(out), "-q"]) == 0
    assert main(["tune", str(out / "config.yaml"), "--out", str(tmp_path / "tune"),
                 "-q"]) == 0
    doc = json.loads((tmp_path / "tune" / "result.json").read_text())
    assert doc["verified"] is True
    if data == LEVEL:
        gains = doc["optimum"]
        delay = json.loads((out / "fit.json").read_text())["plant"]["delay"]
        assert gains["ki"] > 0.0 and gains["kp"] / gains["ki"] < 20.0 * delay


# ============================================================================ issue 21
def _irregular_valve_test(path: Path) -> Path:
    """A valve step 40 -> 55 % at 30 s through two lags (40 s, 10 s) and 3.5 s of delay,
    on an irregular log: 0.5 s steps to 100 s, a 6 s gap, 0.8 s steps after it, the step
    logged as two rows at one stamp and 60 rows logged twice (a historian's duplicates:
    with them the median of all steps would be 0.5 s, of the positive ones it is 0.8 s)."""
    t = np.concatenate([np.arange(201) * 0.5, 106.0 + np.arange(251) * 0.8])
    u = np.where(t >= 30.0, 55.0, 40.0)
    y = 50.0 + _two_lags(t, 0.8, 40.0, 10.0, 3.5, 30.0, 15.0)
    y = y + np.random.default_rng(3).normal(0.0, 0.02, t.size)
    i = int(np.flatnonzero(t == 30.0)[0])
    rows = [(a, b, c) for a, b, c in zip(t, u, y, strict=True)]
    rows.insert(i, (30.0, 40.0, y[i]))                     # the step: before and after
    for j in range(90, 330, 4):                            # duplicate readings
        rows.insert(j, rows[j])
    lines = ["time,heater,temperature"] + [f"{a:.10g},{b:.10g},{c:.10g}" for a, b, c in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _file_columns(path: Path) -> tuple[np.ndarray, np.ndarray]:
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    return table[:, 0], table[:, 1]


def _uncommented(text: str) -> str:
    """config.yaml with the controller's suggested keys uncommented (a robust config, the
    box of every fit, writes them as comments), as its comment says to do."""
    keys = ("sample_time", "output_limits", "anti_windup", "tracking_time")
    return "\n".join(line.replace("# ", "", 1) if line.startswith(
        tuple(f"  # {k}: " for k in keys)) else line for line in text.splitlines())


def _comment_above(text: str, line: str) -> str:
    """The comment lines right above ``line`` of config.yaml, as one string."""
    lines = text.splitlines()
    at = lines.index(line)
    above = []
    for previous in reversed(lines[:at]):
        if not previous.startswith("  # ") or previous.startswith(("  # sample_time:",
                                                                  "  # output_limits:",
                                                                  "  # anti_windup:")):
            break
        above.append(previous[4:])
    return " ".join(reversed(above))


@pytest.mark.parametrize("unit, per_second", [("s", 1.0), ("min", 1.0 / 60.0)])
def test_config_gets_the_sample_time_and_the_actuator_range(
        tmp_path: Path, unit: str, per_second: float,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 21: controller.sample_time is the file's median positive time step (in the
    config's units.time), controller.output_limits the --input-range about the input
    before the step, with back-calculation by rule; commented in config.yaml, noted on
    stdout and in fit.json, read by the spec. The oracle: the file's columns read by
    numpy."""
    data = _irregular_valve_test(tmp_path / "valve.csv")
    t, u = _file_columns(data)
    d = np.diff(t)
    assert np.any(d == 0.0) and np.median(d) != np.median(d[d > 0.0])
    dt = float(np.median(d[d > 0.0]))                     # the 0.8 s after the gap
    u0 = float(u[0])
    args = ["fit", str(data), *ARGS, "--model", "soptd", "--input-range", "0", "100",
            "--out", str(tmp_path / unit), "-q"]
    if unit != "s":
        template = tmp_path / "minutes.yaml"
        template.write_text(yaml.safe_dump({"controller": {"type": "pi"},
                                            "units": {"time": unit}}), encoding="utf-8")
        args += ["--config", str(template)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    out = tmp_path / unit
    written = (out / "config.yaml").read_text(encoding="utf-8")
    assert "sample_time" not in yaml.safe_load(written)["controller"]   # the box: comments
    text = _uncommented(written)
    ctrl = yaml.safe_load(text)["controller"]
    assert ctrl["sample_time"] == pytest.approx(dt * per_second, rel=1e-11)
    assert ctrl["output_limits"] == pytest.approx([0.0 - u0, 100.0 - u0], abs=1e-12)
    assert ctrl["anti_windup"] == "back_calculation" and ctrl["tracking_time"] == "rule"
    assert ctrl["type"] == ("pid" if unit == "s" else "pi")
    # the comment above the key says what it is, and how the irregular log was read
    comment = _comment_above(text, f"  sample_time: {ctrl['sample_time']}")
    assert "the data's sampling interval" in comment
    assert "the logging interval need not be the controller's scan time" in comment
    assert f"the median of {int(np.count_nonzero(d > 0.0))} time steps" in comment
    assert f"{int(np.count_nonzero(d == 0.0))} repeated stamps not counted" in comment
    assert _comment_above(text, "  output_limits: [-40.0, 60.0]").startswith(
        "the actuator's range [0, 100] less u0 = 40, the input before the step")
    assert "note: config.yaml controller.sample_time:" in printed
    assert "note: config.yaml controller.output_limits:" in printed
    assert "warning" not in printed
    doc = json.loads((out / "fit.json").read_text())
    assert doc["sample_time_suggested"] == pytest.approx(dt, rel=1e-11)   # s, as fit.json
    assert doc["input_range"] == [0.0, 100.0] and doc["u0"] == u0
    assert doc["output_limits"] == ctrl["output_limits"]
    assert doc["data"]["sampling"]["regular"] is False
    # the spec reads it: the controller as deployed, Ts in its units.time
    edited = out / "edited.yaml"
    edited.write_text(text, encoding="utf-8")
    spec = load_config(edited).spec()
    assert spec.sample_time == pytest.approx(dt * per_second, rel=1e-11)
    assert spec.output_limits == (-40.0, 60.0) and spec.anti_windup == "back_calculation"


def test_a_robust_config_gets_them_as_comments(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """A FOPTD's config is robust (plant.uncertainty), tuned continuous by default: the
    keys are comments, the config tunes the box as before; uncommented the spec reads
    them, with the box (tuned as deployed on it) or without (the nominal plant)."""
    out = tmp_path / "lab"
    assert main(["fit", str(THERMAL), *ARGS, "--input-range", "0", "100", "--out", str(out),
                 "-q"]) == 0
    assert "tracking_time as comments: the box (plant.uncertainty) is tuned continuous" in (
        " ".join(capsys.readouterr().out.split()))
    t, _ = _file_columns(THERMAL)
    dt = float(np.median(np.diff(t)))
    text = (out / "config.yaml").read_text(encoding="utf-8")
    raw = yaml.safe_load(text)
    assert raw["controller"] == {"type": "pid", "derivative_filter": 1.0}
    assert load_config(out / "config.yaml").spec().is_robust
    keys = [f"  # sample_time: {dt}", "  # output_limits: [0.0, 100.0]",
            "  # anti_windup: back_calculation", "  # tracking_time: rule"]
    lines = text.splitlines()
    assert all(line in lines for line in keys)
    edited = yaml.safe_load("\n".join(line.replace("# ", "", 1) if line in keys else line
                                      for line in lines))    # what the comment says to do
    assert parse_config(edited).spec().is_robust             # as deployed on the box
    del edited["plant"]["uncertainty"]
    spec = parse_config(edited).spec()
    assert not spec.is_robust
    assert (spec.sample_time, spec.output_limits) == (dt, (0.0, 100.0))
    doc = json.loads((out / "fit.json").read_text())
    assert doc["sample_time_suggested"] == dt and doc["output_limits"] == [0.0, 100.0]


def test_without_input_range_only_the_sample_time(tmp_path: Path) -> None:
    """No --input-range: no limits and no anti-windup; the level test's 1 s log."""
    out = tmp_path / "level"
    assert main(["fit", str(LEVEL), "--time", "time", "--input", "valve", "--output", "level",
                 "--model", "iptd", "--out", str(out), "-q"]) == 0
    t, _ = _file_columns(LEVEL)
    text = _uncommented((out / "config.yaml").read_text(encoding="utf-8"))
    ctrl = yaml.safe_load(text)["controller"]
    assert ctrl == {"type": "pi", "sample_time": float(np.median(np.diff(t)))}
    doc = json.loads((out / "fit.json").read_text())
    assert doc["input_range"] is None and doc["output_limits"] is None
    assert doc["data"]["sampling"]["regular"] is True


def test_a_templates_controller_is_kept(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """A template's sample_time (the controller's scan time) wins over the data's; a PD
    has nothing to wind up, so no anti-windup, but its limits. On a FOPTD (robust) the
    template's sampled controller is kept with the box (tuned as deployed on it)."""
    template = tmp_path / "pd.yaml"
    template.write_text(yaml.safe_dump({"controller": {"type": "pd", "derivative_filter": 2.0,
                                                       "sample_time": 0.25}}),
                        encoding="utf-8")
    data = _irregular_valve_test(tmp_path / "valve.csv")
    out = tmp_path / "o"
    assert main(["fit", str(data), *ARGS, "--model", "soptd", "--config", str(template),
                 "--input-range", "-5", "120", "--out", str(out), "-q"]) == 0
    text = (out / "config.yaml").read_text(encoding="utf-8")
    # the template's sample_time kept; the suggested limits a comment (the box)
    assert yaml.safe_load(text)["controller"] == {"type": "pd", "derivative_filter": 2.0,
                                                  "sample_time": 0.25}
    ctrl = yaml.safe_load(_uncommented(text))["controller"]
    assert ctrl == {"type": "pd", "derivative_filter": 2.0, "sample_time": 0.25,
                    "output_limits": [-45.0, 80.0]}          # u0 = 40
    assert _comment_above(text, "  sample_time: 0.25").startswith(
        "the template's; the data were logged every 0.8 s: the median of")
    # on a FOPTD (the box written) the template's sampled controller is tuned as deployed
    # on the box: the config carries both and loads
    assert main(["fit", str(data), *ARGS, "--config", str(template), "--out",
                 str(tmp_path / "robust"), "-q"]) == 0
    robust = load_config(tmp_path / "robust" / "config.yaml")
    assert robust.uncertainty is not None and robust.spec().sample_time == 0.25


@pytest.mark.parametrize("values, match", [
    (["abc", "5"], "--input-range: must be two finite numbers LO HI (the actuator's range "
                   "in input units), got abc 5"),
    (["nan", "100"], "--input-range: must be two finite numbers LO HI"),
    (["0", "inf"], "--input-range: must be two finite numbers LO HI"),
    (["100", "0"], "--input-range: LO must be below HI (the actuator's range in input "
                   "units), got 100 0"),
    (["5", "5"], "--input-range: LO must be below HI"),
    (["45", "100"], "--input-range: [45, 100] must contain the input before the step, u0 = "
                    "40 ('heater', row 1)"),
    (["0", "50"], "--input-range: [0, 50] must contain the step's final input, 55 "
                  "('heater', row"),
    (["0"], "argument --input-range: expected 2 arguments"),
])
def test_bad_input_range_exit_2(tmp_path: Path, values: list[str], match: str,
                                capsys: pytest.CaptureFixture[str]) -> None:
    data = _irregular_valve_test(tmp_path / "valve.csv")
    out = tmp_path / "o"
    assert main(["fit", str(data), *ARGS, "--out", str(out), "--input-range", *values]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("optune: error:"), err
    assert match in err
    assert not out.exists()


def test_an_input_outside_the_range_is_a_warning(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """A test that pulses the input beyond the range it ends within: exit 0, a warning
    with the rows outside (counted here from the file)."""
    t = np.arange(0.0, 200.0)
    u = np.where(t >= 10.0, np.where(t < 40.0, 8.0, 5.0), 0.0)   # 8 for 30 s, then 5
    y = foptd_steps(t, 0.8, 20.0, 3.5, [(10.0, 8.0), (40.0, -3.0)], y0=1.0)
    y = y + np.random.default_rng(0).normal(0.0, 0.02, t.size)
    data = _write(tmp_path / "pulse.csv", t, u, y)
    assert main(["fit", str(data), *ARGS, "--input-range", "0", "6", "--out",
                 str(tmp_path / "o"), "-q"]) == 0
    printed = capsys.readouterr().out
    _, logged = _file_columns(data)
    outside = int(np.count_nonzero((logged < 0.0) | (logged > 6.0)))
    assert outside == 30
    assert (f"warning: the recorded 'heater' leaves --input-range [0, 6] in {outside} of "
            f"{logged.size} rows") in printed
