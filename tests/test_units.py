"""``units.time`` is the unit of every time of a config and of every time optune reports
(issue 24, item 6: it was display only, a silent 60x trap).

The reference is physics, not the code: a problem stated in minutes is the same problem
as the one whose times are 60 times larger in seconds, so its answer must be that
answer's, every time divided by 60 (ki times 60, ITAE by 3600), and every time printed
must carry the unit ``min``.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pytest
import yaml

from optune import TuneSpec
from optune.analysis import check_spec_work
from optune.cli import main
from optune.errors import ParameterError
from optune.model.plants import FOPTD, SOPTD

#: The issue's plant, meant in minutes: tau = 5 min, theta = 1 min.
MINUTES = {
    "name": "lab",
    "plant": {"gain": 2.0, "time_constant": 5.0, "delay": 1.0},
    "controller": {"type": "pid", "derivative_filter": {"n": 10}},
    "objective": {"criterion": "iae", "scenario": "disturbance"},
    "constraints": {"max_sensitivity": 1.6, "max_settling_time": 30.0},
    "units": {"time": "min"},
}
#: The same plant, filter and limits written in seconds.
SECONDS = {**MINUTES,
           "plant": {"gain": 2.0, "time_constant": 300.0, "delay": 60.0},
           "constraints": {"max_sensitivity": 1.6, "max_settling_time": 1800.0},
           "units": {"time": "s"}}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[dict, str]]:
    """result.json and stdout of ``optune tune`` on the two configs (one tune each for
    the module: stdout is captured here, capsys being per test)."""
    tmp = tmp_path_factory.mktemp("units")
    out: dict[str, tuple[dict, str]] = {}
    for name, raw in (("min", MINUTES), ("s", SECONDS)):
        cfg = tmp / f"{name}.yaml"
        cfg.write_text(yaml.safe_dump(raw), encoding="utf-8")
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(["tune", str(cfg), "--out", str(tmp / name), "-q"]) == 0
        out[name] = (json.loads((tmp / name / "result.json").read_text(encoding="utf-8")),
                     buf.getvalue())
    return out


def test_a_problem_in_minutes_has_the_seconds_answer_in_minutes(runs) -> None:
    m, s = runs["min"][0], runs["s"][0]
    assert (m["time_unit"], s["time_unit"]) == ("min", "s")
    rel = 1e-6   # the tuner's own reproducibility between two runs (a change of unit)
    om, os_ = m["optimum"], s["optimum"]
    assert om["kp"] == pytest.approx(os_["kp"], rel=rel)
    assert om["ki"] == pytest.approx(os_["ki"] * 60.0, rel=rel)      # 1/min
    assert om["kd"] == pytest.approx(os_["kd"] / 60.0, rel=rel)      # min
    assert om["tf"] == pytest.approx(os_["tf"] / 60.0, rel=rel)
    for form in ("ideal", "series"):
        for key in ("Ti", "Td"):
            assert m["forms"][form][key] == pytest.approx(s["forms"][form][key] / 60.0,
                                                          rel=rel)
    assert m["forms"]["time_unit"] == "min"
    assert m["forms"]["reset_repeats_per_min"] == pytest.approx(
        s["forms"]["reset_repeats_per_min"], rel=rel)              # a rate per real minute
    vm, vs = m["verification"], s["verification"]
    assert vm["settling_time"] == pytest.approx(vs["settling_time"] / 60.0, rel=1e-4)
    assert vm["delay_margin"] == pytest.approx(vs["delay_margin"] / 60.0, rel=1e-4)
    assert vm["frequency"]["w_gc"] == pytest.approx(vs["frequency"]["w_gc"] * 60.0, rel=1e-4)
    assert vm["ms"] == pytest.approx(vs["ms"], rel=1e-6)
    # IAE of a unit load step: output x time
    assert m["objective"]["value_exact"] == pytest.approx(s["objective"]["value_exact"] / 60.0,
                                                          rel=rel)
    assert m["objective"]["horizon"] == pytest.approx(s["objective"]["horizon"] / 60.0)
    assert m["config"]["units"]["time"] == "min"


def test_the_minutes_run_prints_every_time_in_minutes(runs) -> None:
    m, text = runs["min"]
    ideal = m["forms"]["ideal"]
    assert re.search(rf"Ti = {ideal['Ti']:.6g} min, Td = {ideal['Td']:.6g} min", text)
    assert "1/min" in text and "t_s [min]" in text and "t_s <= 30 min" in text
    solver = False
    for line in text.splitlines():
        # the solver's paragraph (its continuation lines indented) ends with the wall
        # time: seconds of this machine
        solver = line.startswith("solver:") or (solver and line.startswith("  "))
        if solver:
            continue
        body = line.split("plant G(s) = ", 1)[-1]
        body = re.sub(r"e\^\(-[^)]*\)/\([^)]*\)", "", body)   # s of G(s): the Laplace variable
        assert not re.search(r"\d s\b|\[s\]|1/s\b|rad/s", body), line


def test_a_minutes_config_tunes_the_issues_plant_to_minutes_not_seconds(runs) -> None:
    """The issue's trap: Ti came out as the answer for a 5-second plant (0.05 min)."""
    m, s = runs["min"][0], runs["s"][0]
    assert m["forms"]["ideal"]["Ti"] > 1.0                         # minutes, for tau = 5 min
    assert m["forms"]["ideal"]["Ti"] == pytest.approx(s["forms"]["ideal"]["Ti"] / 60.0,
                                                      rel=1e-6)


def test_figures_label_their_axes_in_the_time_unit() -> None:
    import matplotlib

    matplotlib.use("Agg")
    from optune.analysis import loop_frequency_responses, simulate
    from optune.io.plot import bode_figure, sensitivity_figure, step_figure
    from optune.model.controller import PID

    plant, pid = FOPTD(1.0, 5.0, 1.0), PID(1.0, 0.3)
    fig = step_figure([("pi", simulate(plant, pid, 40.0))], time_unit="min")
    assert fig.axes[-1].get_xlabel() == "t [min]"
    loops = loop_frequency_responses(plant, [("pi", pid)])
    assert bode_figure(loops, time_unit="h").axes[1].get_xlabel() == "ω [rad/h]"
    assert sensitivity_figure(loops, time_unit="min").axes[-1].get_xlabel() == "ω [rad/min]"


def test_a_work_limit_refusal_names_the_problems_unit() -> None:
    spec = TuneSpec(structure="pi", criterion="iae", horizon=1e7, time_unit="min")
    with pytest.raises(ParameterError, match=r"^horizon: 1e\+07 min at a step of .* min"):
        check_spec_work(SOPTD(1.0, (10.0, 2.0), delay=1.0), spec)


@pytest.mark.parametrize("unit", ["ms", "hours", "", 60])
def test_a_bad_time_unit_is_one_line_naming_the_field(tmp_path: Path, unit: object,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump({**MINUTES, "units": {"time": unit}}), encoding="utf-8")
    assert main(["validate", str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("optune: error: units.time: must be one of "
                                               "s, min, h"), err


def test_a_violation_names_the_problems_unit() -> None:
    from optune import Constraints, verify
    from optune.model.controller import PID

    spec = TuneSpec(structure="pi", criterion="iae", time_unit="min",
                    constraints=Constraints(max_settling_time=2.0))
    ver = verify(FOPTD(1.0, 5.0, 1.0), PID(0.5, 0.1), spec)
    assert not ver.feasible
    assert any(re.fullmatch(r"max_settling_time: t_s = [\d.]+ min > 2 min", v)
               for v in ver.violations), ver.violations


def test_fit_writes_the_plant_in_the_templates_time_unit(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """optune fit is in seconds; a template in minutes gets the plant in minutes."""
    data = Path(__file__).resolve().parents[1] / "examples" / "thermal_lab.csv"
    template = tmp_path / "t.yaml"
    template.write_text(yaml.safe_dump({"controller": {"type": "pi"},
                                        "units": {"time": "min"}}), encoding="utf-8")
    cols = ["--time", "time", "--input", "heater", "--output", "temperature", "-q"]
    assert main(["fit", str(data), *cols, "--out", str(tmp_path / "s")]) == 0
    assert main(["fit", str(data), *cols, "--config", str(template),
                 "--out", str(tmp_path / "m")]) == 0
    capsys.readouterr()
    s = yaml.safe_load((tmp_path / "s" / "config.yaml").read_text(encoding="utf-8"))
    m = yaml.safe_load((tmp_path / "m" / "config.yaml").read_text(encoding="utf-8"))
    assert m["units"]["time"] == "min"
    assert m["plant"]["gain"] == s["plant"]["gain"]
    for key in ("time_constant", "delay"):
        assert m["plant"][key] == pytest.approx(s["plant"][key] / 60.0, rel=1e-12)
        assert m["plant"]["uncertainty"][key] == pytest.approx(
            [x / 60.0 for x in s["plant"]["uncertainty"][key]], rel=1e-12)
    assert "units.time, min" in (tmp_path / "m" / "config.yaml").read_text(encoding="utf-8")
