"""Tests of optune.io.config: YAML -> validated TuneConfig, overrides, round trip."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml

from optune.cli import main
from optune.errors import ConfigError, ParameterError
from optune.io.config import (
    ControllerSpec,
    ObjectiveSpec,
    TuneConfig,
    apply_overrides,
    config_error,
    load_config,
    parse_config,
    read_yaml,
)
from optune.io.format import plant_dict
from optune.model.controller import Structure
from optune.model.plants import FOPTD, IPTD, SOPTD, RationalPlant
from optune.spec import (
    BASELINE_NAMES,
    CONSTRAINT_KEYS,
    FIELD,
    FIELDS,
    YAML,
    Constraints,
    DisplayUnits,
    TuneSpec,
    Uncertainty,
    check_field,
    yaml_keys,
)

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"
SHIPPED = sorted(CONFIG_DIR.glob("*.yaml"))
PLANT = "plant: {gain: 1, time_constant: 1, delay: 0.3}\n"


def _write(tmp_path: Path, text: str, name: str = "cfg.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------- shipped configs


def test_all_expected_configs_are_shipped() -> None:
    names = {p.name for p in SHIPPED}
    expected = {"paper.yaml", "ise.yaml", "robust.yaml", "disturbance.yaml",
                "lag_dominant.yaml", "delay_dominant.yaml", "pi_only.yaml"}
    assert expected <= names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_config_parses_and_round_trips(path: Path) -> None:
    cfg = load_config(path)
    assert isinstance(cfg, TuneConfig)
    assert parse_config(cfg.to_dict()) == cfg
    assert parse_config(yaml.safe_load(yaml.safe_dump(cfg.to_dict()))) == cfg


def test_paper_config_values() -> None:
    cfg = load_config(CONFIG_DIR / "paper.yaml")
    assert cfg.plant == FOPTD(1.0, 1.0, 0.3)
    assert cfg.controller == ControllerSpec(Structure.PID, tf=0.01, filter_n=None)
    assert cfg.objective.criterion == "itae"
    assert cfg.objective.scenario == "setpoint"
    assert cfg.objective.horizon == 10.0
    assert cfg.constraints == Constraints(max_overshoot_pct=0.0)
    assert cfg.pade_order == "auto"
    assert cfg.baselines == ("zn-pade", "zn-exact", "imc", "simc-tight", "simc-smooth",
                             "simc-pid", "amigo")


def test_specific_shipped_values() -> None:
    robust = load_config(CONFIG_DIR / "robust.yaml")
    assert robust.constraints.max_sensitivity == 1.6
    assert robust.constraints.max_overshoot_pct == 5.0
    dist = load_config(CONFIG_DIR / "disturbance.yaml")
    assert (dist.objective.criterion, dist.objective.scenario) == ("iae", "disturbance")
    assert dist.objective.horizon == 15.0
    assert (dist.objective.weight_setpoint, dist.objective.weight_disturbance) == (0.0, 1.0)
    lag = load_config(CONFIG_DIR / "lag_dominant.yaml")
    assert lag.plant == FOPTD(2.0, 10.0, 0.5)
    assert lag.constraints.max_overshoot_pct == 2.0
    dead = load_config(CONFIG_DIR / "delay_dominant.yaml")
    assert dead.plant.theta == 5.0
    assert dead.controller.structure is Structure.PI
    assert dead.objective.horizon == 60.0
    assert load_config(CONFIG_DIR / "pi_only.yaml").controller.structure is Structure.PI
    assert load_config(CONFIG_DIR / "ise.yaml").objective.criterion == "ise"


# --------------------------------------------------------------------------- defaults


def test_defaults_with_only_a_plant() -> None:
    cfg = parse_config(yaml.safe_load(PLANT))
    assert cfg.controller == ControllerSpec()
    assert cfg.controller.structure is Structure.PID
    assert cfg.controller.tf is None and cfg.controller.filter_n == 10.0
    assert (cfg.controller.b, cfg.controller.c) == (1.0, 1.0)
    assert cfg.objective == ObjectiveSpec()
    assert (cfg.objective.criterion, cfg.objective.scenario) == ("itae", "setpoint")
    assert cfg.objective.horizon is None
    assert cfg.constraints == Constraints()
    assert cfg.constraints.max_overshoot_pct is None
    assert cfg.pade_order == "auto"
    assert cfg.baselines is None and cfg.name is None and cfg.study is None


def test_null_sections_mean_defaults() -> None:
    cfg = parse_config(yaml.safe_load(PLANT + "controller:\nobjective:\nconstraints:\nmodel:\n"))
    assert cfg == parse_config(yaml.safe_load(PLANT))


def test_scenario_both_weights() -> None:
    cfg = parse_config(yaml.safe_load(
        PLANT + "objective: {scenario: both, weights: {setpoint: 0.25, disturbance: 0.75}}"))
    assert (cfg.objective.weight_setpoint, cfg.objective.weight_disturbance) == (0.25, 0.75)
    default = parse_config(yaml.safe_load(PLANT + "objective: {scenario: both}"))
    assert (default.objective.weight_setpoint, default.objective.weight_disturbance) == (0.5, 0.5)


def test_integers_become_floats_and_names_are_normalised() -> None:
    cfg = parse_config(yaml.safe_load(
        "plant: {gain: -2, time_constant: 3, delay: 0}\n"
        "controller: {type: PI}\nobjective: {criterion: IAE}\nmodel: {pade_order: 5}\n"))
    assert cfg.plant == FOPTD(-2.0, 3.0, 0.0)
    assert isinstance(cfg.plant.k, float)
    assert cfg.controller.structure is Structure.PI
    assert cfg.objective.criterion == "iae"
    assert cfg.pade_order == 5


def test_exponent_floats_without_dot_are_numbers(tmp_path: Path) -> None:
    cfg = load_config(_write(tmp_path, PLANT + "controller: {derivative_filter: 1e-2}\n"
                             "constraints: {max_control: 1E3}\n"))
    assert cfg.controller.tf == pytest.approx(0.01)
    assert cfg.constraints.max_control == 1000.0


def test_study_and_raw_are_deep_copies() -> None:
    raw = yaml.safe_load(PLANT + "name: s\nstudy: {grid: {delay: [0.1, 0.2]}}\n")
    cfg = parse_config(raw)
    raw["study"]["grid"]["delay"].append(9.0)
    raw["plant"]["gain"] = 5
    assert cfg.study == {"grid": {"delay": [0.1, 0.2]}}
    assert cfg.raw["plant"]["gain"] == 1
    assert cfg.name == "s"


def test_raw_not_compared_and_config_hashable() -> None:
    a = parse_config(yaml.safe_load(PLANT))
    b = parse_config(yaml.safe_load(PLANT + "constraints: {max_control: null}\n"))
    assert a == b and a.raw != b.raw
    assert hash(a) == hash(b)


def test_merge_keys_may_be_overridden(tmp_path: Path) -> None:
    text = ("base: &b {gain: 1, time_constant: 1, delay: 0.3}\n"
            "plant: {<<: *b, delay: 0.5}\n")
    raw = read_yaml(_write(tmp_path, text))
    raw.pop("base")
    assert parse_config(raw).plant.theta == 0.5


# --------------------------------------------------------------------------- bad inputs

MISSING = object()  # marker: do not create the file

BAD = [
    # (id, yaml text, regex the message must match)
    ("gain-string", "plant: {gain: '1', time_constant: 1, delay: 0.3}",
     r"^plant\.gain: must be a finite number, got '1'"),
    ("gain-zero", "plant: {gain: 0, time_constant: 1, delay: 0.3}",
     r"^plant\.gain: must be non-zero, got 0"),
    ("delay-negative", "plant: {gain: 1, time_constant: 1, delay: -0.1}",
     r"^plant\.delay: must be >= 0, got -0\.1"),
    ("tau-zero", "plant: {gain: 1, time_constant: 0, delay: 0.3}",
     r"^plant\.time_constant: must be > 0, got 0"),
    ("gain-nan", "plant: {gain: .nan, time_constant: 1, delay: 0.3}",
     r"^plant\.gain: must be a finite number, got nan"),
    ("delay-inf", "plant: {gain: 1, time_constant: 1, delay: .inf}",
     r"^plant\.delay: must be a finite number, got inf"),
    ("tau-bool", "plant: {gain: 1, time_constant: true, delay: 0.3}",
     r"^plant\.time_constant: must be a finite number, got true"),
    ("gain-list", "plant: {gain: [1], time_constant: 1, delay: 0.3}",
     r"^plant\.gain: must be a finite number, got list"),
    ("delay-missing", "plant: {gain: 1, time_constant: 1}",
     r"^plant\.delay: required"),
    ("plant-missing", "objective: {criterion: ise}",
     r"^plant: required section is missing"),
    ("plant-list", "plant: [1, 1, 0.3]",
     r"^plant: must be a mapping, got list"),
    ("plant-unknown", "plant: {gain: 1, time_constant: 1, delay: 0.3, lag: 2}",
     r"^plant: unknown key 'lag'; valid keys are: gain, time_constant, delay"),
    ("top-unknown", PLANT + "plnt: {}",
     r"^config: unknown key 'plnt'; valid keys are: name, plant, controller"),
    ("controller-unknown", PLANT + "controller: {typ: pid}",
     r"^controller: unknown key 'typ'; valid keys are: type, derivative_filter, "
     r"setpoint_weights, sample_time, discretisation, output_limits, anti_windup, "
     r"tracking_time \(in "),
    ("setpoint-weights-unknown", PLANT + "controller: {setpoint_weights: {b: 1, d: 0}}",
     r"^controller\.setpoint_weights: unknown key 'd'; valid keys are: b, c"),
    ("controller-list", PLANT + "controller: [pid]",
     r"^controller: must be a mapping, got list"),
    ("objective-string", PLANT + "objective: itae",
     r"^objective: must be a mapping, got 'itae'"),
    ("type-bad", PLANT + "controller: {type: pidd}",
     r"^controller\.type: must be one of p, pi, pd, pid, got 'pidd'"),
    ("b-two", PLANT + "controller: {setpoint_weights: {b: 2}}",
     r"^controller\.setpoint_weights\.b: must be a number in \[0, 1\] or 'tune', got 2"),
    ("c-negative", PLANT + "controller: {setpoint_weights: {c: -0.5}}",
     r"^controller\.setpoint_weights\.c: must be a number in \[0, 1\] or 'tune', got -0\.5"),
    ("filter-n-negative", PLANT + "controller: {derivative_filter: {n: -1}}",
     r"^controller\.derivative_filter\.n: must be > 0, got -1"),
    ("filter-string", PLANT + "controller: {derivative_filter: abc}",
     r"^controller\.derivative_filter: must be a time constant > 0 \(in units\.time, s by "
     r"default\) or \{n: N\}, "
     r"got 'abc'"),
    ("filter-zero", PLANT + "controller: {derivative_filter: 0}",
     r"^controller\.derivative_filter: must be > 0, got 0"),
    ("filter-null", PLANT + "controller: {derivative_filter: null}",
     r"^controller\.derivative_filter: must be a time constant"),
    ("filter-unknown", PLANT + "controller: {derivative_filter: {N: 10}}",
     r"^controller\.derivative_filter: unknown key 'N'; valid keys are: n"),
    ("filter-n-missing", PLANT + "controller: {derivative_filter: {}}",
     r"^controller\.derivative_filter\.n: required"),
    ("criterion-bad", PLANT + "objective: {criterion: foo}",
     r"^objective\.criterion: must be one of ise, iae, itae, itse, got 'foo'"),
    ("scenario-bad", PLANT + "objective: {scenario: sideways}",
     r"^objective\.scenario: must be one of setpoint, disturbance, both, got 'sideways'"),
    ("horizon-zero", PLANT + "objective: {horizon: 0}",
     r"^objective\.horizon: must be > 0 or null, got 0"),
    ("horizon-string", PLANT + "objective: {horizon: '10'}",
     r"^objective\.horizon: must be a finite number or null, got '10'"),
    ("weights-zero", PLANT + "objective: {scenario: both, weights: {setpoint: 0, disturbance: 0}}",
     r"^objective\.weights: must not both be 0, got \{setpoint: 0, disturbance: 0\}"),
    ("weight-negative", PLANT + "objective: {scenario: both, weights: {setpoint: -1}}",
     r"^objective\.weights\.setpoint: must be >= 0, got -1"),
    ("weights-unknown", PLANT + "objective: {scenario: both, weights: {sp: 1}}",
     r"^objective\.weights: unknown key 'sp'; valid keys are: setpoint, disturbance"),
    ("overshoot-negative", PLANT + "constraints: {max_overshoot_pct: -1}",
     r"^constraints\.max_overshoot_pct: must be >= 0 or null, got -1"),
    ("sensitivity-low", PLANT + "constraints: {max_sensitivity: 0.9}",
     r"^constraints\.max_sensitivity: must be > 1 or null, got 0\.9"),
    ("control-zero", PLANT + "constraints: {max_control: 0}",
     r"^constraints\.max_control: must be > 0 or null, got 0"),
    ("settling-negative", PLANT + "constraints: {max_settling_time: -2}",
     r"^constraints\.max_settling_time: must be > 0 or null, got -2"),
    ("rise-bool", PLANT + "constraints: {max_rise_time: false}",
     r"^constraints\.max_rise_time: must be a finite number or null, got false"),
    ("constraints-unknown", PLANT + "constraints: {overshoot: 5}",
     r"^constraints: unknown key 'overshoot'; valid keys are: max_overshoot_pct"),
    ("pade-zero", PLANT + "model: {pade_order: 0}",
     r"^model\.pade_order: must be an integer 1\.\.12 or 'auto', got 0"),
    ("pade-13", PLANT + "model: {pade_order: 13}",
     r"^model\.pade_order: must be an integer 1\.\.12 or 'auto', got 13"),
    ("pade-fraction", PLANT + "model: {pade_order: 2.5}",
     r"^model\.pade_order: must be an integer 1\.\.12 or 'auto', got 2\.5"),
    ("pade-word", PLANT + "model: {pade_order: five}",
     r"^model\.pade_order: must be an integer 1\.\.12 or 'auto', got 'five'"),
    ("pade-bool", PLANT + "model: {pade_order: true}",
     r"^model\.pade_order: must be an integer 1\.\.12 or 'auto', got true"),
    ("model-unknown", PLANT + "model: {order: 3}",
     r"^model: unknown key 'order'; valid keys are: pade_order"),
    ("baseline-bad", PLANT + "baselines: [imc, ziegler]",
     r"^baselines\[1\]: must be one of zn-pade, zn-exact, .*, got 'ziegler'"),
    ("baselines-string", PLANT + "baselines: imc",
     r"^baselines: must be a list of names"),
    ("baseline-repeated", PLANT + "baselines: [imc, amigo, imc]",
     r"^baselines\[2\]: must not repeat a name"),
    ("name-number", PLANT + "name: 42",
     r"^name: must be a non-empty string or null, got 42"),
    ("study-list", PLANT + "study: [1, 2]",
     r"^study: must be a mapping, got list"),
    ("duplicate-key", "plant:\n  gain: 1\n  gain: 2\n  time_constant: 1\n  delay: 0.3\n",
     r"(^|/)cfg\.yaml:3: invalid YAML: duplicate key 'plant\.gain' \(first defined on line 2\)"),
    ("duplicate-top-key", PLANT + PLANT,
     r"(^|/)cfg\.yaml:2: invalid YAML: duplicate key 'plant'"),
    ("yaml-syntax", "plant:\n  gain: 1\n  time_constant: 1: 2\n  delay: 0.3\n",
     r"(^|/)cfg\.yaml:3: invalid YAML: mapping values are not allowed here"),
    ("yaml-unclosed", PLANT + "baselines: [imc, amigo\n",
     r"(^|/)cfg\.yaml:\d+: invalid YAML: "),
    ("yaml-two-documents", PLANT + "---\n" + PLANT,
     r"(^|/)cfg\.yaml:\d+: invalid YAML: but found another document \(expected a single document"),
    ("empty-file", "",
     r"(^|/)cfg\.yaml: must be a mapping with at least a 'plant' section, got an empty file"),
    ("only-comments", "# nothing here\n",
     r"(^|/)cfg\.yaml: must be a mapping .*empty file"),
    ("top-list", "- plant\n- controller\n",
     r"(^|/)cfg\.yaml: top level must be a mapping, got list"),
    ("top-scalar", "hello\n",
     r"(^|/)cfg\.yaml: top level must be a mapping, got 'hello'"),
    ("missing-file", MISSING,
     r"^CONFIG: file not found: .*cfg\.yaml$"),
]


@pytest.mark.parametrize(("text", "pattern"), [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_config_is_refused(tmp_path: Path, text: object, pattern: str) -> None:
    path = tmp_path / "cfg.yaml"
    if text is not MISSING:
        path.write_text(str(text), encoding="utf-8")
    with pytest.raises(ConfigError, match=pattern) as info:
        load_config(path)
    message = str(info.value)
    assert "\n" not in message
    assert isinstance(info.value, ParameterError) and isinstance(info.value, ValueError)


def test_bad_table_is_large_enough() -> None:
    assert len(BAD) >= 25


def test_validation_error_names_source_file(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANT + "constraints: {max_sensitivity: 0.5}\n", "robust.yaml")
    with pytest.raises(ConfigError, match=r"\(in .*robust\.yaml\)$"):
        load_config(path)


def test_parse_config_without_source_has_plain_message() -> None:
    raw = yaml.safe_load(PLANT + "constraints: {max_overshoot_pct: -1}")
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert str(info.value) == "constraints.max_overshoot_pct: must be >= 0 or null, got -1"


def test_parse_config_refuses_non_mapping() -> None:
    with pytest.raises(ConfigError, match=r"^config: must be a mapping, got list"):
        parse_config([1, 2])  # type: ignore[arg-type]


def test_read_yaml_directory(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^CONFIG: (not a file|cannot read)"):
        read_yaml(tmp_path)


def test_unsafe_yaml_tags_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANT + "name: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(ConfigError, match=r"(^|/)cfg\.yaml:\d+: invalid YAML: "):
        read_yaml(path)


# --------------------------------------------------------------------------- dataclasses


def test_dataclasses_validate_when_built_directly() -> None:
    # Constraints belongs to the spec (optune.spec): a ParameterError for Python callers
    with pytest.raises(ParameterError, match=r"^constraints\.max_sensitivity: must be > 1"):
        Constraints(max_sensitivity=1.0)
    with pytest.raises(ConfigError, match=r"^objective\.criterion: must be one of"):
        ObjectiveSpec(criterion="mse")
    with pytest.raises(ConfigError, match=r"^controller\.setpoint_weights\.b"):
        ControllerSpec(b=1.5)
    with pytest.raises(ConfigError, match=r"^controller\.derivative_filter"):
        ControllerSpec(tf=None, filter_n=None)
    plant = FOPTD(1, 1, 0.3)
    with pytest.raises(ConfigError, match=r"^model\.pade_order"):
        TuneConfig(plant, ControllerSpec(), ObjectiveSpec(), Constraints(), pade_order=0)
    with pytest.raises(ConfigError, match=r"^plant: must be a FOPTD"):
        TuneConfig("plant", ControllerSpec(), ObjectiveSpec(), Constraints())  # type: ignore


def test_controller_spec_tf_takes_precedence() -> None:
    spec = ControllerSpec(structure="pd", tf=0.05)
    assert spec.structure is Structure.PD
    assert (spec.tf, spec.filter_n) == (0.05, None)


def test_objective_weights_follow_scenario() -> None:
    assert (ObjectiveSpec().weight_setpoint, ObjectiveSpec().weight_disturbance) == (1.0, 0.0)
    dist = ObjectiveSpec(scenario="disturbance")
    assert (dist.weight_setpoint, dist.weight_disturbance) == (0.0, 1.0)


def test_baseline_names() -> None:
    assert len(BASELINE_NAMES) == len(set(BASELINE_NAMES)) == 11
    cfg = parse_config({**yaml.safe_load(PLANT), "baselines": list(BASELINE_NAMES)})
    assert cfg.baselines == BASELINE_NAMES
    assert parse_config({**yaml.safe_load(PLANT), "baselines": []}).baselines == ()


# --------------------------------------------------------------------------- overrides


def test_override_sets_nested_value() -> None:
    raw = yaml.safe_load(PLANT + "constraints: {max_sensitivity: null}\n")
    out = apply_overrides(raw, ["constraints.max_sensitivity=1.6", "plant.delay=0.5"])
    assert out["constraints"]["max_sensitivity"] == 1.6
    assert out["plant"]["delay"] == 0.5
    assert raw["constraints"]["max_sensitivity"] is None  # input untouched
    assert raw["plant"]["delay"] == 0.3


def test_override_creates_values() -> None:
    raw = yaml.safe_load(PLANT)
    out = apply_overrides(raw, [
        "objective.weights.setpoint=0.7",
        "objective.scenario=both",
        "controller.derivative_filter={n: 20}",
        "baselines=[imc, amigo]",
        "name=run 1",
    ])
    assert "objective" not in raw
    cfg = parse_config(out)
    assert cfg.objective.weight_setpoint == 0.7 and cfg.objective.weight_disturbance == 0.5
    assert cfg.controller.filter_n == 20.0
    assert cfg.baselines == ("imc", "amigo")
    assert cfg.name == "run 1"


def test_override_null_and_later_wins() -> None:
    raw = yaml.safe_load(PLANT + "constraints: {max_overshoot_pct: 0}\n")
    out = apply_overrides(raw, ["constraints.max_overshoot_pct=null",
                                "model.pade_order=3", "model.pade_order=4"])
    cfg = parse_config(out)
    assert cfg.constraints.max_overshoot_pct is None
    assert cfg.pade_order == 4


@pytest.mark.parametrize("item", [
    "constraints.max_sensitivity",  # no '='
    "=1.6",                          # empty path
    " =1.6",                         # blank path
    "constraints..max_sensitivity=1.6",
    "constraints.=1.6",
    "plant.gain=[1,",                # unreadable value
])
def test_bad_override_syntax(item: str) -> None:
    with pytest.raises(ConfigError, match=r"^--set: ") as info:
        apply_overrides(yaml.safe_load(PLANT), [item])
    assert item.strip() in str(info.value) or repr(item) in str(info.value)
    assert "\n" not in str(info.value)


def test_override_through_a_scalar_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"^--set: plant\.gain must be a mapping"):
        apply_overrides(yaml.safe_load(PLANT), ["plant.gain.x=1"])


def test_override_producing_invalid_value_names_field(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANT)
    with pytest.raises(ConfigError, match=r"^constraints\.max_sensitivity: must be > 1 or null, "
                                          r"got 0\.9"):
        load_config(path, ["constraints.max_sensitivity=0.9"])
    with pytest.raises(ConfigError, match=r"^objective: unknown key 'horizn'"):
        load_config(path, ["objective.horizn=10"])


def test_an_error_from_a_set_is_attributed_to_that_set() -> None:
    """Issue 24 (9): ``--set plant.gian=2`` was reported "(in paper.yaml)". The error
    names the override that caused it; an error of the file itself still names the
    file, whatever else is overridden."""
    paper = CONFIG_DIR / "paper.yaml"
    with pytest.raises(ConfigError) as info:
        load_config(paper, ["plant.gian=2"])
    msg = str(info.value)
    assert msg.startswith("plant: unknown key 'gian'") and msg.endswith(
        "(in --set plant.gian=2)") and "paper.yaml" not in msg
    # the culprit among several overrides (the others are fine, before or after it)
    with pytest.raises(ConfigError) as info:
        load_config(paper, ["plant.delay=0.5", "plant.gain=abc", "constraints.max_sensitivity=2"])
    assert str(info.value) == ("plant.gain: must be a finite number, got 'abc' "
                               "(in --set plant.gain=abc)")
    # an override that a later one replaces is not the culprit
    with pytest.raises(ConfigError, match=r"\(in --set plant\.delay=-2\)$"):
        load_config(paper, ["plant.delay=-1", "plant.delay=-2"])
    # a type switch without its keys: the type's --set
    with pytest.raises(ConfigError, match=r"^plant: unknown key 'time_constant'.*"
                                          r"\(in --set plant\.type=soptd\)$"):
        load_config(paper, ["plant.type=soptd"])
    # a check beyond the parser (the simulator's work limit) is attributed the same way
    from optune.analysis import check_spec_work

    with pytest.raises(ConfigError, match=r"^objective\.horizon: 1e\+06 s .*"
                                          r"\(in --set objective\.horizon=1e6\)$"):
        load_config(paper, ["objective.horizon=1e6"],
                    check=lambda c: check_spec_work(c.plant, c.spec()))


def test_an_error_of_the_file_still_names_the_file(tmp_path: Path) -> None:
    path = _write(tmp_path, PLANT.replace("gain: 1", "gian: 1"))
    with pytest.raises(ConfigError) as info:
        load_config(path, ["plant.delay=0.5"])
    assert str(info.value).endswith(f"(in {path})")
    # an override that repairs the file's error and another that breaks something else
    bad = _write(tmp_path, PLANT.replace("delay: 0.3", "delay: -0.3"), "bad.yaml")
    with pytest.raises(ConfigError) as info:
        load_config(bad, ["plant.delay=0.3", "plant.gain=0"])
    assert str(info.value).startswith("plant.gain: ") and str(info.value).endswith(
        "(in --set plant.gain=0)")
    cfg = load_config(bad, ["plant.delay=0.3"])
    assert cfg.plant.theta == 0.3


def test_load_config_with_overrides_keeps_raw(tmp_path: Path) -> None:
    cfg = load_config(CONFIG_DIR / "paper.yaml", ["constraints.max_sensitivity=1.6"])
    assert cfg.constraints.max_sensitivity == 1.6
    assert cfg.raw["constraints"]["max_sensitivity"] == 1.6
    assert cfg.raw["name"] == "paper"


def test_single_string_override_is_one_item() -> None:
    out = apply_overrides(yaml.safe_load(PLANT), "plant.gain=2")  # type: ignore[arg-type]
    assert out["plant"]["gain"] == 2


# --------------------------------------------------------------------------- round trip


@pytest.mark.parametrize("extra", [
    "",
    "controller: {type: pd, derivative_filter: 0.02, setpoint_weights: {b: 0.5, c: 0}}\n",
    "controller: {type: p}\nobjective: {criterion: itse, horizon: 3}\n",
    "objective: {scenario: both, weights: {setpoint: 0.2, disturbance: 0.8}}\n",
    "objective: {scenario: disturbance, weights: {setpoint: 0.2, disturbance: 0.8}}\n",
    "constraints: {max_overshoot_pct: 1, max_sensitivity: 1.4, max_control: 10,"
    " max_settling_time: 5, max_rise_time: 2}\nmodel: {pade_order: 7}\n",
    "baselines: []\nname: x\nstudy: {sweep: {plant.delay: [0.1, 1.0]}, seed: 3}\n",
    "controller: {sample_time: 0.05, discretisation: tustin, output_limits: [-2, .inf],"
    " anti_windup: back_calculation, tracking_time: tune, setpoint_weights: {b: tune, c: 0}}\n"
    "objective: {setpoint_step: 0.5, load_step: 2}\n",
])
def test_round_trip(extra: str) -> None:
    cfg = parse_config(yaml.safe_load(PLANT + extra))
    canon = cfg.to_dict()
    again = parse_config(canon)
    assert again == cfg
    assert again.to_dict() == canon
    assert parse_config(yaml.safe_load(yaml.safe_dump(canon))) == cfg


def test_to_dict_is_fully_defaulted() -> None:
    canon = parse_config(yaml.safe_load(PLANT)).to_dict()
    assert canon == {
        "name": None,
        "plant": {"gain": 1.0, "time_constant": 1.0, "delay": 0.3, "uncertainty": None,
                  "units": {"output_span": None, "input_span": None}},
        "plants": [],
        "controller": {"type": "pid", "derivative_filter": {"n": 10.0},
                       "setpoint_weights": {"b": 1.0, "c": 1.0}, "sample_time": None,
                       "discretisation": "backward", "output_limits": None,
                       "anti_windup": "none", "tracking_time": "rule"},
        "objective": {"criterion": "itae", "scenario": "setpoint", "horizon": None,
                      "robust": "nominal", "setpoint_step": 1.0, "load_step": 1.0},
        "constraints": {"max_overshoot_pct": None, "max_sensitivity": None,
                        "max_control": None, "max_settling_time": None,
                        "max_rise_time": None, "min_phase_margin": None,
                        "min_gain_margin": None, "min_delay_margin": None,
                        "max_complementary_sensitivity": None,
                        "max_control_sensitivity": None},
        "model": {"pade_order": "auto"},
        "baselines": None,
        "units": {"time": "s"},
        "study": None,
    }
    assert not any(isinstance(v, float) and math.isnan(v) for v in canon["plant"].values())


# --------------------------------------------------------------------------- one table
# optune.spec.FIELDS is the one table of what each spec field allows: the Python API
# (TuneSpec, Constraints: ParameterError naming the field) and the YAML layer
# (ConfigError naming the YAML path) read it alike.

#: (table key, the Python call with a bad value, the same value as --set overrides)
SAME_RULE: list[tuple[str, Callable[[], object], list[str]]] = [
    ("structure", lambda: TuneSpec(structure="pidd"), ["controller.type=pidd"]),
    ("tf", lambda: TuneSpec(tf=0), ["controller.derivative_filter=0"]),
    ("filter_n", lambda: TuneSpec(filter_n=-1), ["controller.derivative_filter={n: -1}"]),
    ("b", lambda: TuneSpec(b=2), ["controller.setpoint_weights.b=2"]),
    ("c", lambda: TuneSpec(c=-0.5), ["controller.setpoint_weights.c=-0.5"]),
    ("sample_time", lambda: TuneSpec(sample_time=0), ["controller.sample_time=0"]),
    ("sample_time", lambda: TuneSpec(sample_time=math.inf), ["controller.sample_time=.inf"]),
    ("discretisation", lambda: TuneSpec(discretisation="zoh"), ["controller.discretisation=zoh"]),
    ("output_limits", lambda: TuneSpec(sample_time=1, output_limits=(2, -2)),
     ["controller.sample_time=1", "controller.output_limits=[2, -2]"]),
    ("output_limits", lambda: TuneSpec(sample_time=1, output_limits=(0.5, 2)),
     ["controller.sample_time=1", "controller.output_limits=[0.5, 2]"]),
    ("output_limits", lambda: TuneSpec(sample_time=1, output_limits=(1, 2, 3)),
     ["controller.sample_time=1", "controller.output_limits=[1, 2, 3]"]),
    ("output_limits", lambda: TuneSpec(output_limits=(-1, 1)),
     ["controller.output_limits=[-1, 1]"]),
    ("anti_windup", lambda: TuneSpec(anti_windup="reset"), ["controller.anti_windup=reset"]),
    ("tracking_time", lambda: TuneSpec(tracking_time=0), ["controller.tracking_time=0"]),
    ("tracking_time", lambda: TuneSpec(tracking_time="fast"), ["controller.tracking_time=fast"]),
    ("setpoint_step", lambda: TuneSpec(setpoint_step=0), ["objective.setpoint_step=0"]),
    ("load_step", lambda: TuneSpec(load_step=-1), ["objective.load_step=-1"]),
    ("b", lambda: TuneSpec(b="tune"), ["controller.setpoint_weights.b=tune"]),
    ("criterion", lambda: TuneSpec(criterion="foo"), ["objective.criterion=foo"]),
    ("scenario", lambda: TuneSpec(scenario="sideways"), ["objective.scenario=sideways"]),
    ("horizon", lambda: TuneSpec(horizon=0), ["objective.horizon=0"]),
    ("horizon", lambda: TuneSpec(horizon="10"), ["objective.horizon='10'"]),
    ("weights", lambda: TuneSpec(scenario="both", weights=(0, 0)),
     ["objective.scenario=both", "objective.weights={setpoint: 0, disturbance: 0}"]),
    ("weights.setpoint", lambda: TuneSpec(weights=(-1, 0.5)),
     ["objective.weights.setpoint=-1"]),
    ("weights.disturbance", lambda: TuneSpec(weights=(0.5, True)),
     ["objective.weights.disturbance=true"]),
    ("max_overshoot_pct", lambda: Constraints(max_overshoot_pct=-1),
     ["constraints.max_overshoot_pct=-1"]),
    ("max_sensitivity", lambda: Constraints(max_sensitivity=0.9),
     ["constraints.max_sensitivity=0.9"]),
    ("max_control", lambda: Constraints(max_control=0), ["constraints.max_control=0"]),
    ("max_settling_time", lambda: Constraints(max_settling_time="x"),
     ["constraints.max_settling_time=x"]),
    ("max_rise_time", lambda: Constraints(max_rise_time=-2), ["constraints.max_rise_time=-2"]),
    ("min_phase_margin", lambda: Constraints(min_phase_margin=90),
     ["constraints.min_phase_margin=90"]),
    ("min_gain_margin", lambda: Constraints(min_gain_margin=1), ["constraints.min_gain_margin=1"]),
    ("min_delay_margin", lambda: Constraints(min_delay_margin=0),
     ["constraints.min_delay_margin=0"]),
    ("max_complementary_sensitivity", lambda: Constraints(max_complementary_sensitivity=0.5),
     ["constraints.max_complementary_sensitivity=0.5"]),
    ("max_control_sensitivity", lambda: Constraints(max_control_sensitivity=-3),
     ["constraints.max_control_sensitivity=-3"]),
    ("pade_order", lambda: TuneSpec(pade_order=13), ["model.pade_order=13"]),
    ("pade_order", lambda: TuneSpec(pade_order=2.5), ["model.pade_order=2.5"]),
    ("baselines", lambda: TuneSpec(baselines="imc"), ["baselines=imc"]),
    ("baselines", lambda: TuneSpec(baselines=["imc", "ziegler"]), ["baselines=[imc, ziegler]"]),
    ("baselines", lambda: TuneSpec(baselines=["imc", "imc"]), ["baselines=[imc, imc]"]),
    ("robust", lambda: TuneSpec(robust="best"), ["objective.robust=best"]),
    ("uncertainty", lambda: TuneSpec(uncertainty=3), ["plant.uncertainty=3"]),
    ("uncertainty.gain", lambda: Uncertainty(gain=1.5), ["plant.uncertainty.gain=1.5"]),
    ("uncertainty.time_constant", lambda: Uncertainty(time_constant=[1.2, 0.8]),
     ["plant.uncertainty.time_constant=[1.2, 0.8]"]),
    ("uncertainty.delay", lambda: Uncertainty(delay="x"), ["plant.uncertainty.delay=x"]),
    ("uncertainty.grid", lambda: Uncertainty(gain=0.1, grid=3),
     ["plant.uncertainty={gain: 0.1, grid: 3}"]),
    ("plants", lambda: TuneSpec(plants=[{"gain": 0, "time_constant": 1, "delay": 1}]),
     ["plants=[{gain: 0, time_constant: 1, delay: 1}]"]),
    # the time unit (TuneSpec.time_unit, the config's units.time) and the display units
    ("time_unit", lambda: TuneSpec(time_unit="d"), ["units.time=d"]),
    ("time_unit", lambda: DisplayUnits(time="ms"), ["units.time=ms"]),
    ("units.output_span", lambda: DisplayUnits(output_span=0, input_span=1),
     ["plant.units={output_span: 0, input_span: 1}"]),
    ("units.input_span", lambda: DisplayUnits(output_span=1, input_span="x"),
     ["plant.units={output_span: 1, input_span: x}"]),
    ("units.input_span", lambda: DisplayUnits(output_span=1),
     ["plant.units.output_span=1"]),
    # cross-field rules name their field the same way
    ("b", lambda: TuneSpec(structure="p", b=0),
     ["controller.type=p", "controller.setpoint_weights.b=0"]),
    ("b", lambda: TuneSpec(structure="pd", b=0, scenario="disturbance",
                           constraints=Constraints(max_rise_time=2.0)),
     ["controller.type=pd", "controller.setpoint_weights.b=0", "objective.scenario=disturbance",
      "constraints.max_rise_time=2"]),
]


def _after_name(message: str, name: str) -> str:
    """The message without the field's name: its rule and the given value."""
    assert message.startswith((f"{name}:", f"{name}[")), (message, name)
    return message[len(name):]


@pytest.mark.parametrize(("key", "python", "overrides"), SAME_RULE,
                         ids=[f"{c[0]}-{i}" for i, c in enumerate(SAME_RULE)])
def test_python_and_yaml_give_the_same_rule(key: str, python: Callable[[], object],
                                            overrides: list[str]) -> None:
    field = FIELD[key]
    with pytest.raises(ParameterError) as py:
        python()
    assert type(py.value) is ParameterError  # not a ConfigError: no YAML in sight
    with pytest.raises(ConfigError) as cfg:
        parse_config(apply_overrides(yaml.safe_load(PLANT), overrides))
    py_rule = _after_name(str(py.value), field.name)
    yaml_rule = _after_name(str(cfg.value), str(field.path))
    if field.kind == "pair":  # the given pair shows as given: a tuple, or a mapping
        py_rule, yaml_rule = py_rule.rsplit(", got ", 1)[0], yaml_rule.rsplit(", got ", 1)[0]
    # a cross-field rule names the other field as its naming does
    yaml_rule = yaml_rule.replace(str(FIELD["sample_time"].path), FIELD["sample_time"].name)
    assert py_rule == yaml_rule


#: The plant's fields of the table: their Python API is the plant classes (model layer),
#: covered by PLANT_BAD and PLANT_MAPPED below.
PLANT_TABLE = {f.key for f in FIELDS if f.key == "plant" or f.key.startswith("plant.")}
SPEC_YAML = {f.key for f in FIELDS if f.path is not None} - PLANT_TABLE


def test_same_rule_covers_every_yaml_field() -> None:
    assert {c[0] for c in SAME_RULE} == SPEC_YAML


def test_python_names_and_yaml_paths_of_the_table() -> None:
    paths = {f.key: f.path for f in FIELDS}
    assert paths["b"] == "controller.setpoint_weights.b"
    assert paths["criterion"] == "objective.criterion"
    assert paths["weights.setpoint"] == "objective.weights.setpoint"
    assert paths["weights.disturbance"] == "objective.weights.disturbance"
    assert paths["horizon"] == "objective.horizon"
    assert paths["tf"] == "controller.derivative_filter"
    assert paths["filter_n"] == "controller.derivative_filter.n"
    assert paths["structure"] == "controller.type"
    assert paths["pade_order"] == "model.pade_order"
    assert paths["baselines"] == "baselines"
    assert all(paths[k] == f"constraints.{k}" for k in CONSTRAINT_KEYS)
    assert {f.key for f in FIELDS if f.path is None} == {"gain_bounds", "polish", "n_steps"}
    spec_fields = {f.name for f in dataclasses.fields(TuneSpec)} - {"constraints"}
    assert spec_fields <= set(FIELD)
    names = [f.name for f in FIELDS]
    yaml_paths = [f.path for f in FIELDS if f.path is not None]
    assert len(set(names)) == len(names) and len(set(yaml_paths)) == len(yaml_paths)


def _leaves(tree: object, prefix: str = "") -> set[str]:
    if not isinstance(tree, dict):
        return {prefix}
    return set().union(*(_leaves(v, f"{prefix}.{k}" if prefix else str(k))
                         for k, v in tree.items()))


def test_table_paths_are_exactly_the_keys_the_parser_accepts() -> None:
    # every key a fully-defaulted config writes (both filter forms, both weights) ...
    written: set[str] = set()
    for extra in ("controller: {derivative_filter: 0.01}\nobjective: {scenario: both}\n",
                  "controller: {derivative_filter: {n: 5}}\n"):
        written |= _leaves(parse_config(yaml.safe_load(PLANT + extra)).to_dict())
    raw = yaml.safe_load(PLANT)
    raw["plant"]["uncertainty"] = {"gain": 0.1}     # the uncertainty's own keys
    written |= _leaves(parse_config(raw).to_dict())
    for plant in PLANTS.values():                   # every plant type's keys (a list: a leaf)
        written |= _leaves(parse_config({"plant": plant}).to_dict())
    written -= {"name", "study"}
    # ... is a leaf path of the table, and the other way round ("plant" is the section)
    pairs = {f.path for f in FIELDS if f.kind == "pair"}
    assert written == {f.path for f in FIELDS if f.path is not None} - pairs - {"plant"}
    # the keys each section accepts are the table's, in the messages' order
    sections = {"controller": "type, derivative_filter, setpoint_weights, sample_time, "
                              "discretisation, output_limits, anti_windup, tracking_time",
                "controller.setpoint_weights": "b, c",
                "controller.derivative_filter": "n",
                "objective": "criterion, scenario, horizon, setpoint_step, load_step, weights, "
                             "robust",
                "objective.weights": "setpoint, disturbance",
                "constraints": ", ".join(CONSTRAINT_KEYS),
                "model": "pade_order"}
    for section, listed in sections.items():
        assert ", ".join(yaml_keys(section)) == listed
        with pytest.raises(ConfigError, match=rf"^{re.escape(section)}: unknown key 'zz'; "
                                              rf"valid keys are: {re.escape(listed)}$"):
            parse_config(apply_overrides(yaml.safe_load(PLANT), [f"{section}.zz=1"]))
    assert set(yaml_keys("")) <= {"name", "plant", "controller", "objective", "constraints",
                                  "model", "baselines", "plants", "units", "study"}


#: (table key, --set overrides giving it a value, where that value lands in the TuneSpec)
MAPPED: list[tuple[str, list[str], Callable[[TuneSpec], object], object]] = [
    ("structure", ["controller.type=PD"], lambda s: s.structure, Structure.PD),
    ("tf", ["controller.derivative_filter=0.02"], lambda s: s.tf, 0.02),
    ("filter_n", ["controller.derivative_filter={n: 5}"], lambda s: s.filter_n, 5.0),
    ("b", ["controller.setpoint_weights.b=0.25"], lambda s: s.b, 0.25),
    ("c", ["controller.setpoint_weights.c=0"], lambda s: s.c, 0.0),
    ("sample_time", ["controller.sample_time=0.05"], lambda s: s.sample_time, 0.05),
    ("discretisation", ["controller.sample_time=0.05", "controller.discretisation=Tustin"],
     lambda s: s.discretisation, "tustin"),
    ("output_limits", ["controller.sample_time=0.1", "controller.output_limits=[-1, .inf]"],
     lambda s: s.output_limits, (-1.0, math.inf)),
    ("anti_windup", ["controller.anti_windup=clamping"], lambda s: s.anti_windup, "clamping"),
    ("tracking_time", ["controller.tracking_time=TUNE"], lambda s: s.tracking_time, "tune"),
    ("setpoint_step", ["objective.setpoint_step=0.5"], lambda s: s.setpoint_step, 0.5),
    ("load_step", ["objective.load_step=3"], lambda s: s.load_step, 3.0),
    ("criterion", ["objective.criterion=ISE"], lambda s: s.criterion, "ise"),
    ("scenario", ["objective.scenario=both"], lambda s: s.scenario, "both"),
    ("horizon", ["objective.horizon=7"], lambda s: s.horizon, 7.0),
    ("weights", ["objective.scenario=both", "objective.weights={setpoint: 1, disturbance: 3}"],
     lambda s: s.weights, (1.0, 3.0)),
    ("weights.setpoint", ["objective.scenario=both", "objective.weights.setpoint=0.2"],
     lambda s: s.weights, (0.2, 0.5)),
    ("weights.disturbance", ["objective.scenario=both", "objective.weights.disturbance=0.8"],
     lambda s: s.weights, (0.5, 0.8)),
    *((key, [f"constraints.{key}={value}"], (lambda s, k=key: getattr(s.constraints, k)),
       float(value)) for key, value in zip(CONSTRAINT_KEYS, (5, 1.4, 10, 6, 2, 50, 2.5, 0.2, 1.3,
                                                             15), strict=True)),
    ("pade_order", ["model.pade_order=7"], lambda s: s.pade_order, 7),
    ("baselines", ["baselines=[IMC, amigo]"], lambda s: s.baselines, ("imc", "amigo")),
    ("robust", ["objective.robust=Worst"], lambda s: s.robust, "worst"),
    ("uncertainty", ["plant.uncertainty={delay: 0.1}"], lambda s: s.uncertainty,
     Uncertainty(delay=0.1)),
    ("uncertainty.gain", ["plant.uncertainty.gain=[0.8, 1.3]"],
     lambda s: s.uncertainty.gain, (0.8, 1.3)),
    ("uncertainty.time_constant", ["plant.uncertainty.time_constant=0.2"],
     lambda s: s.uncertainty.time_constant, 0.2),
    ("uncertainty.delay", ["plant.uncertainty.delay=0.1"], lambda s: s.uncertainty.delay, 0.1),
    ("uncertainty.grid", ["plant.uncertainty={gain: 0.1, grid: 7}"],
     lambda s: s.uncertainty.grid, 7),
    ("plants", ["plants=[{gain: 2, time_constant: 1, delay: 0.5}]"], lambda s: s.plants,
     (FOPTD(2.0, 1.0, 0.5),)),
]

#: (table key, --set overrides, where the value lands in the TuneConfig's display units)
DISPLAY: list[tuple[str, list[str], Callable[[DisplayUnits], object], object]] = [
    ("time_unit", ["units.time=MIN"], lambda u: u.time, "min"),
    ("units.output_span", ["plant.units={output_span: 200, input_span: 100}"],
     lambda u: u.output_span, 200.0),
    ("units.input_span", ["plant.units={output_span: 200, input_span: 100}"],
     lambda u: u.input_span, 100.0),
]


@pytest.mark.parametrize(("key", "overrides", "get", "expected"), DISPLAY,
                         ids=[c[0] for c in DISPLAY])
def test_each_display_path_maps_onto_the_config_units(
        key: str, overrides: list[str], get: Callable[[DisplayUnits], object],
        expected: object) -> None:
    cfg = parse_config(apply_overrides(yaml.safe_load(PLANT), overrides))
    assert get(cfg.units) == expected
    assert parse_config(cfg.to_dict()) == cfg    # written out and read back


@pytest.mark.parametrize(("key", "overrides", "get", "expected"), MAPPED,
                         ids=[f"{c[0]}-{i}" for i, c in enumerate(MAPPED)])
def test_each_yaml_path_maps_onto_its_spec_field(key: str, overrides: list[str],
                                                 get: Callable[[TuneSpec], object],
                                                 expected: object) -> None:
    spec = parse_config(apply_overrides(yaml.safe_load(PLANT), overrides)).spec()
    assert get(spec) == expected


def test_mapped_covers_every_yaml_field() -> None:
    # the spec's fields land in the TuneSpec, the display units in TuneConfig.units
    assert {c[0] for c in MAPPED} | {c[0] for c in DISPLAY} == SPEC_YAML


def test_check_field_names_the_field_as_asked() -> None:
    assert check_field("b", 0.5) == 0.5
    with pytest.raises(ParameterError,
                       match=r"^b: must be a number in \[0, 1\] or 'tune', got -3$") as info:
        check_field("b", -3)
    assert type(info.value) is ParameterError
    with pytest.raises(ConfigError,
                       match=r"^controller\.setpoint_weights\.b: must be a number in "
                             r"\[0, 1\] or 'tune', got 2$"):
        check_field("b", 2, YAML)
    with pytest.raises(ParameterError, match=r"^horizon: must be > 0 or null, got 0$"):
        check_field("horizon", 0)
    assert check_field("horizon", None) is None


def test_the_python_api_normalises_like_the_yaml() -> None:
    spec = TuneSpec(structure="PD", criterion=" ISE ", scenario="Both", pade_order="AUTO",
                    baselines=["IMC"], tf=0.02, filter_n=5.0)
    assert (spec.structure, spec.criterion, spec.scenario) == (Structure.PD, "ise", "both")
    assert (spec.pade_order, spec.baselines) == ("auto", ("imc",))
    assert (spec.tf, spec.filter_n) == (0.02, None)  # a given tf takes precedence
    assert TuneSpec(structure="pid").filter_n == 10.0
    assert TuneSpec(structure="pi", filter_n=None).filter_n is None


def test_config_error_maps_python_names_onto_yaml_paths() -> None:
    cases = {
        "horizon: 1e+06 s at a step of 0.001 s exceeds": "objective.horizon: 1e+06 s at a "
                                                         "step of 0.001 s exceeds",
        "weights[0] (setpoint): must be >= 0, got -1": "objective.weights.setpoint: must be "
                                                       ">= 0, got -1",
        "baselines[1]: must be one of imc, got 'x'": "baselines[1]: must be one of imc, got 'x'",
        "tf: must be > 0, got 0": "controller.derivative_filter: must be > 0, got 0",
        "step: 1e-05 s is too small": "step: 1e-05 s is too small",  # not a field: kept
        "polish: must be True or False, got 1": "polish: must be True or False, got 1",
    }
    for given, expected in cases.items():
        exc = config_error(ParameterError(given))
        assert isinstance(exc, ConfigError) and str(exc) == expected
    assert str(config_error(ParameterError("b: x"), source="a.yaml")) == \
        "controller.setpoint_weights.b: x (in a.yaml)"
    same = ConfigError("plant.gain: must be non-zero, got 0")
    assert config_error(same, source="a.yaml") is same


B_ZERO = ("controller.setpoint_weights.b: must be > 0 for a P controller when the setpoint "
          "step counts (objective or overshoot/rise-time limit): without integral action "
          "and with b = 0 the output never moves towards the setpoint")


def test_b_zero_on_a_p_controller_is_refused_when_the_config_is_parsed() -> None:
    raw = yaml.safe_load(PLANT + "controller: {type: p, setpoint_weights: {b: 0}}\n")
    with pytest.raises(ConfigError) as info:
        parse_config(raw)
    assert str(info.value) == B_ZERO
    with pytest.raises(ConfigError, match=r"^controller\.setpoint_weights\.b: must be > 0"):
        TuneConfig(FOPTD(1, 1, 0.3), ControllerSpec("p", b=0.0), ObjectiveSpec(), Constraints())
    # the load step alone does not need the setpoint to move
    raw["objective"] = {"scenario": "disturbance"}
    assert parse_config(raw).spec().b == 0.0


def test_validate_refuses_b_zero_on_a_p_controller(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, PLANT + "controller: {type: p, setpoint_weights: {b: 0}}\n")
    assert main(["validate", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err == f"optune: error: {B_ZERO} (in {path})\n"


# --------------------------------------------------------------------------- plant types
# plant.type (optional, default foptd) and each type's keys (optune.spec.PLANT_KEYS).
# References: the transfer functions of the issue's public contract, expanded by hand
# ((10 s + 1)(2 s + 1) = 20 s^2 + 12 s + 1; Seborg's tau0^2 s^2 + 2 zeta tau0 s + 1 for
# tau0 = 4, zeta = 0.5 is 16 s^2 + 4 s + 1) and evaluated at s = j w with numpy here.

#: YAML plant mappings of every type (and shape).
PLANTS: dict[str, dict[str, object]] = {
    "foptd": {"gain": 1, "time_constant": 1, "delay": 0.3},
    "foptd-typed": {"type": "FOPTD", "gain": 1, "time_constant": 1, "delay": 0.3},
    "soptd-lags": {"type": "soptd", "gain": 1, "time_constants": [10, 2], "delay": 1},
    "soptd-period": {"type": "soptd", "gain": 1, "natural_period": 4, "damping": 0.5,
                     "delay": 1},
    "iptd": {"type": "iptd", "gain": 0.2, "delay": 2},
    "iptd-lag": {"type": "iptd", "gain": 0.2, "delay": 2, "time_constant": 5},
    "tf": {"type": "tf", "num": [0.5, 1], "den": [2, 3, 1], "delay": 0.5},
    "tf-rhp-zero": {"type": "tf", "num": [-0.5, 1], "den": [2, 3, 1], "delay": 0.5},
    "tf-integrating": {"type": "tf", "num": [2], "den": [3, 1, 0], "delay": 0.1},
}
#: (num, den) of G0 in descending powers of s, the delay, and the class, by hand.
EXPECTED: dict[str, tuple[list[float], list[float], float, type]] = {
    "foptd": ([1], [1, 1], 0.3, FOPTD),
    "foptd-typed": ([1], [1, 1], 0.3, FOPTD),
    "soptd-lags": ([1], [20, 12, 1], 1.0, SOPTD),
    "soptd-period": ([1], [16, 4, 1], 1.0, SOPTD),
    "iptd": ([0.2], [1, 0], 2.0, IPTD),
    "iptd-lag": ([0.2], [5, 1, 0], 2.0, IPTD),
    "tf": ([0.5, 1], [2, 3, 1], 0.5, RationalPlant),
    "tf-rhp-zero": ([-0.5, 1], [2, 3, 1], 0.5, RationalPlant),
    "tf-integrating": ([2], [3, 1, 0], 0.1, RationalPlant),
}


@pytest.mark.parametrize("name", list(PLANTS))
def test_every_plant_type_parses_to_its_transfer_function(name: str) -> None:
    plant = parse_config({"plant": PLANTS[name]}).plant
    num, den, theta, cls = EXPECTED[name]
    assert type(plant) is cls and plant.theta == theta
    n, d = plant.rational()
    assert np.allclose(n / d[0], np.array(num) / den[0]) and \
        np.allclose(d / d[0], np.array(den) / den[0])
    w = np.array([0.05, 0.7, 3.0])
    jw = 1j * w
    expected = np.polyval(num, jw) / np.polyval(den, jw) * np.exp(-jw * theta)
    assert np.allclose(plant.frequency_response(w), expected, rtol=1e-12)


def test_the_soptd_shapes_and_the_iptd_lag_land_in_their_attributes() -> None:
    lags = parse_config({"plant": {**PLANTS["soptd-lags"], "time_constants": [2, 10]}}).plant
    assert lags == SOPTD(1.0, (10.0, 2.0), delay=1.0) and lags.time_constants == (10.0, 2.0)
    period = parse_config({"plant": PLANTS["soptd-period"]}).plant
    assert (period.natural_period, period.damping, period.time_constants) == (4.0, 0.5, None)
    assert parse_config({"plant": PLANTS["iptd"]}).plant.time_constant is None
    assert parse_config({"plant": PLANTS["iptd-lag"]}).plant.time_constant == 5.0
    # an optional key written as null is not given
    assert parse_config({"plant": {**PLANTS["iptd"], "time_constant": None}}).plant == \
        IPTD(0.2, 2.0)
    assert parse_config({"plant": {**PLANTS["soptd-lags"], "natural_period": None,
                                   "damping": None}}).plant == lags


@pytest.mark.parametrize("name", list(PLANTS))
def test_a_plant_round_trips_through_its_config(name: str) -> None:
    plant = parse_config({"plant": PLANTS[name]}).plant
    assert parse_config({"plant": plant.to_config()}).plant == plant
    cfg = parse_config({"plant": PLANTS[name], "controller": {"type": "pi"}})
    canon = cfg.to_dict()
    assert parse_config(canon) == cfg and parse_config(canon).to_dict() == canon
    assert parse_config(yaml.safe_load(yaml.safe_dump(canon))) == cfg


def test_the_config_of_an_foptd_is_written_as_it_always_was() -> None:
    # result.json's config.plant and the study point ids read this: no type key
    for name in ("foptd", "foptd-typed"):
        canon = parse_config({"plant": PLANTS[name]}).to_dict()["plant"]
        assert canon == {"gain": 1.0, "time_constant": 1.0, "delay": 0.3, "uncertainty": None,
                         "units": {"output_span": None, "input_span": None}}
    assert plant_dict(FOPTD(1.0, 1.0, 0.3)) == {"gain": 1.0, "time_constant": 1.0,
                                                 "delay": 0.3}


def test_the_config_of_another_plant_is_its_to_config() -> None:
    cfg = parse_config({"plant": PLANTS["soptd-lags"]})
    assert cfg.to_dict()["plant"] == {"type": "soptd", "gain": 1.0,
                                      "time_constants": [10.0, 2.0], "delay": 1.0,
                                      "units": {"output_span": None, "input_span": None}}
    assert plant_dict(cfg.plant) == cfg.plant.to_config() == {
        "type": "soptd", "gain": 1.0, "time_constants": [10.0, 2.0], "delay": 1.0}
    tf = parse_config({"plant": PLANTS["tf-rhp-zero"]}).plant
    assert plant_dict(tf) == {"type": "tf", "num": [-0.5, 1.0], "den": [2.0, 3.0, 1.0],
                              "delay": 0.5}


SOPTD_KEYS = "gain, time_constants, natural_period, damping, delay, uncertainty, units, type"
UNSTABLE = ("optune tunes stable plants or plants with one integrator (a pole at s = 0)")

#: (id, the plant field the message names, config text, the exact message)
PLANT_BAD: list[tuple[str, str, str, str]] = [
    ("type-unknown", "plant.type", "plant: {type: fopdt, gain: 1, time_constant: 1, delay: 1}",
     "plant.type: must be one of foptd, soptd, iptd, tf, got 'fopdt'"),
    ("type-null", "plant.type", "plant: {type: null, gain: 1, time_constant: 1, delay: 1}",
     "plant.type: must be one of foptd, soptd, iptd, tf, got null"),
    ("soptd-unknown-key", "plant", "plant: {type: soptd, gain: 1, tau: [10, 2], delay: 1}",
     f"plant: unknown key 'tau'; valid keys for type soptd are: {SOPTD_KEYS}"),
    ("iptd-key-of-tf", "plant", "plant: {type: iptd, gain: 1, delay: 1, num: [1]}",
     "plant: unknown key 'num'; valid keys for type iptd are: gain, delay, time_constant, "
     "uncertainty, units, type (num is a key of type tf: give type: tf)"),
    ("foptd-key-of-soptd", "plant", "plant: {gain: 1, time_constants: [10, 2], delay: 1}",
     "plant: unknown key 'time_constants'; valid keys are: gain, time_constant, delay, "
     "uncertainty, units, type (time_constants is a key of type soptd: give type: soptd)"),
    ("tf-not-proper", "plant.num", "plant: {type: tf, num: [1, 0.5, 1], den: [3, 1], delay: 1}",
     "plant.num: degree 2 above den's degree 1; the plant must be proper"),
    ("tf-unstable", "plant.den", "plant: {type: tf, num: [1], den: [1, -1, -2], delay: 1}",
     f"plant.den: unstable pole at s = 2; {UNSTABLE}"),
    ("tf-double-integrator", "plant.den", "plant: {type: tf, num: [1], den: [1, 0, 0], "
     "delay: 1}", "plant.den: 2 poles at s = 0; optune tunes stable plants or plants with "
     "one integrator"),
    ("tf-den-leading-zero", "plant.den", "plant: {type: tf, num: [1], den: [0, 1, 1], "
     "delay: 1}", "plant.den: leading coefficient must be non-zero"),
    ("tf-den-constant", "plant.den", "plant: {type: tf, num: [1], den: [2], delay: 1}",
     "plant.den: must have degree >= 1 (a plant with dynamics)"),
    ("tf-den-empty", "plant.den", "plant: {type: tf, num: [1], den: [], delay: 1}",
     "plant.den: must be a list of numbers, got 0 numbers"),
    ("tf-zero-gain", "plant.num", "plant: {type: tf, num: [1, 0], den: [1, 1], delay: 1}",
     "plant.num: has a zero at s = 0 (no steady-state gain); optune needs num(0) != 0"),
    ("tf-num-zero", "plant.num", "plant: {type: tf, num: [0, 0], den: [1, 1], delay: 1}",
     "plant.num: must not be all zeros (the plant would be G = 0)"),
    ("tf-num-scalar", "plant.num", "plant: {type: tf, num: 1, den: [1, 1], delay: 1}",
     "plant.num: must be a list of numbers, got 1"),
    ("tf-num-item", "plant.num", "plant: {type: tf, num: [1, true], den: [1, 1], delay: 1}",
     "plant.num.1: must be a finite number, got true"),
    ("tf-delay-missing", "plant.delay", "plant: {type: tf, num: [1], den: [1, 1]}",
     "plant.delay: required (a time in units.time (s by default), >= 0), got nothing"),
    ("soptd-negative-lag", "plant.time_constants",
     "plant: {type: soptd, gain: 1, time_constants: [10, -2], delay: 1}",
     "plant.time_constants.1: must be > 0, got -2"),
    ("soptd-three-lags", "plant.time_constants",
     "plant: {type: soptd, gain: 1, time_constants: [10, 2, 1], delay: 1}",
     "plant.time_constants: must be a list of 2 numbers > 0, got 3 numbers"),
    ("soptd-lag-scalar", "plant.time_constants",
     "plant: {type: soptd, gain: 1, time_constants: 10, delay: 1}",
     "plant.time_constants: must be a list of 2 numbers > 0, got 10"),
    ("soptd-negative-damping", "plant.damping",
     "plant: {type: soptd, gain: 1, natural_period: 4, damping: -0.5, delay: 1}",
     "plant.damping: must be > 0, got -0.5"),
    ("soptd-zero-damping", "plant.damping",
     "plant: {type: soptd, gain: 1, natural_period: 4, damping: 0, delay: 1}",
     "plant.damping: must be > 0, got 0"),
    ("soptd-negative-period", "plant.natural_period",
     "plant: {type: soptd, gain: 1, natural_period: -4, damping: 0.5, delay: 1}",
     "plant.natural_period: must be > 0, got -4"),
    ("soptd-zero-gain", "plant.gain",
     "plant: {type: soptd, gain: 0, time_constants: [10, 2], delay: 1}",
     "plant.gain: must be non-zero, got 0"),
    ("soptd-negative-delay", "plant.delay",
     "plant: {type: soptd, gain: 1, time_constants: [10, 2], delay: -1}",
     "plant.delay: must be >= 0, got -1"),
    ("soptd-both-shapes", "plant",
     "plant: {type: soptd, gain: 1, time_constants: [10, 2], damping: 0.5, delay: 1}",
     "plant: give time_constants or natural_period and damping, not both, got "
     "time_constants, damping"),
    ("soptd-no-shape", "plant.time_constants", "plant: {type: soptd, gain: 1, delay: 1}",
     "plant.time_constants: required (two lags [tau1, tau2] in units.time (s by default), "
     "> 0; or "
     "natural_period and damping), got nothing"),
    ("soptd-half-shape", "plant.damping",
     "plant: {type: soptd, gain: 1, natural_period: 4, delay: 1}",
     "plant.damping: required with natural_period (zeta, > 0), got nothing"),
    ("iptd-zero-gain", "plant.gain", "plant: {type: iptd, gain: 0, delay: 2}",
     "plant.gain: must be non-zero, got 0"),
    ("iptd-no-gain", "plant.gain", "plant: {type: iptd, delay: 2}",
     "plant.gain: required (gain k, non-zero), got nothing"),
    ("iptd-negative-lag", "plant.time_constant",
     "plant: {type: iptd, gain: 0.2, delay: 2, time_constant: -3}",
     "plant.time_constant: must be > 0, got -3"),
    ("iptd-no-time-scale", "plant",
     "plant: {type: iptd, gain: 0.2, delay: 0}",
     "objective.horizon: the plant 0.2/s has no time scale (no delay, no lag): give a "
     "horizon (in units.time, s by default), got null"),
    # robust tuning of every class (issue 25): a key that is not a field of the class, an
    # index out of range, a list without an index, a range or corner leaving the class,
    # an extra plant of another class or form
    ("soptd-uncertainty-key", "plant",
     "plant: {type: soptd, gain: 1, time_constants: [10, 2], delay: 1, "
     "uncertainty: {time_constant: 0.1}}",
     "plant.uncertainty.time_constant: not a numeric field of type soptd; valid keys are "
     "gain, time_constants.0, time_constants.1, delay, grid"),
    ("soptd-uncertainty-index", "plant",
     "plant: {type: soptd, gain: 1, time_constants: [10, 2], delay: 1, "
     "uncertainty: {time_constants.2: 0.1}}",
     "plant.uncertainty.time_constants.2: index out of range; type soptd has "
     "time_constants.0, time_constants.1"),
    ("soptd-uncertainty-list", "plant",
     "plant: {type: soptd, gain: 1, time_constants: [10, 2], delay: 1, "
     "uncertainty: {time_constants: 0.1}}",
     "plant.uncertainty.time_constants: a list; give its items by index (time_constants.0, "
     "time_constants.1, ...)"),
    ("iptd-uncertainty-zero-gain", "plant",
     "plant: {type: iptd, gain: 0.2, delay: 2, uncertainty: {gain: [-0.1, 0.3]}}",
     "plant.uncertainty.gain: the range [-0.1, 0.3] must not contain 0 (the loop would "
     "change sign)"),
    ("soptd-uncertainty-damping", "plant",
     "plant: {type: soptd, gain: 1, natural_period: 4, damping: 0.5, delay: 1, "
     "uncertainty: {damping: [0, 1]}}",
     "plant.uncertainty.damping: the range must stay > 0, got lo = 0"),
    ("tf-uncertainty-unstable-end", "plant",
     "plant: {type: tf, num: [1], den: [1, 3, 3, 1], delay: 0.5, uncertainty: {den.2: [-1, 4]}}",
     "plant.uncertainty.den.2: the range [-1, 4] leaves type tf at lo = -1 (den: unstable "
     f"pole at s = 0.1915+0.5089j; {UNSTABLE})"),
    # s^3 + a2 s^2 + a1 s + 0.5 is stable iff a2 a1 > 0.5 (Routh): (0.6, 1) and (1, 0.6)
    # are, the corner (0.6, 0.6) is not (numpy.roots: 0.06223 +- 0.8284j, -0.7245)
    ("tf-uncertainty-unstable-corner", "plant",
     "plant: {type: tf, num: [1], den: [1, 1, 1, 0.5], delay: 0.5, "
     "uncertainty: {den.1: [0.6, 1.2], den.2: [0.6, 1.2]}}",
     "plant.uncertainty: the corner den.1 = 0.6, den.2 = 0.6 is not a plant of type tf (den: "
     "unstable pole at s = 0.06223+0.8284j; " + UNSTABLE + ")"),
    ("tf-uncertainty-zero-gain", "plant",
     "plant: {type: tf, num: [1, 1], den: [1, 3, 3, 1], delay: 0.5, "
     "uncertainty: {num.1: [-1, 4]}}",
     "plant.uncertainty.num.1: the range [-1, 4] must not contain 0 (num: has a zero at s = "
     "0 (no steady-state gain); optune needs num(0) != 0)"),
    ("iptd-extra-plant-of-another-type", "plant",
     "plant: {type: iptd, gain: 0.2, delay: 2}\n"
     "plants: [{type: foptd, gain: 1, time_constant: 1, delay: 1}]",
     "plants[0]: must be a plant of the nominal's type iptd (extra plants share its class), "
     "got type foptd"),
    ("extra-plant-of-another-type", "plant",
     "plant: {gain: 1, time_constant: 1, delay: 1}\n"
     "plants: [{type: soptd, gain: 1, time_constants: [1, 2], delay: 1}]",
     "plants[0]: must be a plant of the nominal's type foptd (extra plants share its class), "
     "got type soptd"),
    ("tf-extra-plant-of-another-order", "plant",
     "plant: {type: tf, num: [1], den: [1, 3, 1], delay: 0.5}\n"
     "plants: [{num: [1], den: [1, 3, 3, 1], delay: 1.2}]",
     "plants[0]: must have the nominal's order 2, no integrator and no feedthrough (extra "
     "plants share its form), got (1) e^(-1.2 s)/(s^3 + 3 s^2 + 3 s + 1)"),
]


@pytest.mark.parametrize(("text", "message"), [c[2:] for c in PLANT_BAD],
                         ids=[c[0] for c in PLANT_BAD])
def test_a_bad_plant_is_one_line_naming_the_field(tmp_path: Path, text: str,
                                                  message: str) -> None:
    path = _write(tmp_path, text + "\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"{message} (in {path})"
    with pytest.raises(ConfigError) as info:
        parse_config(yaml.safe_load(text))
    assert str(info.value) == message


@pytest.mark.parametrize(("text", "message"), [c[2:] for c in PLANT_BAD],
                         ids=[c[0] for c in PLANT_BAD])
def test_validate_refuses_a_bad_plant_with_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str) -> None:
    path = _write(tmp_path, text + "\n")
    assert main(["validate", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err == f"optune: error: {message} (in {path})\n"


def test_plant_bad_covers_every_plant_field() -> None:
    assert {c[1] for c in PLANT_BAD} == PLANT_TABLE


#: (plant field, a plant mapping giving it, where it lands, the value there)
PLANT_MAPPED: list[tuple[str, dict[str, object], Callable[[object], object], object]] = [
    ("plant", PLANTS["foptd"], lambda p: p, FOPTD(1.0, 1.0, 0.3)),
    ("plant.type", {"type": "iptd", "gain": 1, "time_constant": 1, "delay": 0.3}, type, IPTD),
    ("plant.gain", PLANTS["soptd-lags"], lambda p: p.k, 1.0),
    ("plant.time_constant", PLANTS["iptd-lag"], lambda p: p.time_constant, 5.0),
    ("plant.delay", PLANTS["tf"], lambda p: p.theta, 0.5),
    ("plant.time_constants", {**PLANTS["soptd-lags"], "time_constants": [2, 10]},
     lambda p: p.time_constants, (10.0, 2.0)),
    ("plant.natural_period", PLANTS["soptd-period"], lambda p: p.natural_period, 4.0),
    ("plant.damping", PLANTS["soptd-period"], lambda p: p.damping, 0.5),
    ("plant.num", PLANTS["tf-rhp-zero"], lambda p: p.num, (-0.5, 1.0)),
    ("plant.den", PLANTS["tf-rhp-zero"], lambda p: p.den, (2.0, 3.0, 1.0)),
]


@pytest.mark.parametrize(("key", "plant", "get", "expected"), PLANT_MAPPED,
                         ids=[c[0] for c in PLANT_MAPPED])
def test_each_plant_path_maps_onto_the_plant(key: str, plant: dict[str, object],
                                             get: Callable[[object], object],
                                             expected: object) -> None:
    assert get(parse_config({"plant": plant}).plant) == expected


def test_plant_mapped_covers_every_plant_field() -> None:
    assert {c[0] for c in PLANT_MAPPED} == PLANT_TABLE


def test_set_overrides_change_the_type_and_list_items() -> None:
    # an FOPTD's keys are an IPTD's with a lag: the type alone changes the plant
    raw = yaml.safe_load(PLANT)
    assert parse_config(apply_overrides(raw, ["plant.type=iptd"])).plant == \
        IPTD(1.0, 0.3, time_constant=1.0)
    soptd = {"plant": PLANTS["soptd-lags"]}
    out = apply_overrides(soptd, ["plant.time_constants.1=3", "plant.delay=0.5"])
    assert parse_config(out).plant == SOPTD(1.0, (10.0, 3.0), delay=0.5)
    assert soptd["plant"]["time_constants"] == [10, 2]            # input untouched
    tf = apply_overrides({"plant": PLANTS["tf"]}, ["plant.num.0=-0.5", "plant.den.2=2"])
    assert parse_config(tf).plant == RationalPlant([-0.5, 1.0], [2.0, 3.0, 2.0], 0.5)
    whole = apply_overrides(raw, ["plant={type: tf, num: [1], den: [1, 1], delay: 0.3}"])
    assert parse_config(whole).plant == RationalPlant([1.0], [1.0, 1.0], 0.3)
    with pytest.raises(ConfigError) as info:
        apply_overrides(soptd, ["plant.time_constants.2=1"])
    assert str(info.value) == ("--set: plant.time_constants is a list of 2 items: '2' must "
                               "be an index 0..1 (from 'plant.time_constants.2=1')")
    with pytest.raises(ConfigError, match=r"^plant\.time_constants\.0: must be > 0, got -1$"):
        parse_config(apply_overrides(soptd, ["plant.time_constants.0=-1"]))


def test_config_error_maps_a_plant_class_message_onto_its_path() -> None:
    # the plant classes name their keyword (and a list item by .i), the config the path
    cases = {"time_constants.1: must be > 0 s, got -2": "plant.time_constants.1: must be > 0 "
                                                       "s, got -2",
             "den: unstable pole at s = 2": "plant.den: unstable pole at s = 2",
             "damping: must be > 0, got -1": "plant.damping: must be > 0, got -1"}
    for given, expected in cases.items():
        assert str(config_error(ParameterError(given))) == expected
    with pytest.raises(ParameterError) as info:
        SOPTD(1.0, (10.0, -2.0), delay=1.0)
    assert str(config_error(info.value)) == "plant.time_constants.1: must be > 0 s, got -2.0"


def test_a_tune_config_takes_any_plant_and_a_box_of_its_fields() -> None:
    plant = SOPTD(1.0, (10.0, 2.0), delay=1.0)
    cfg = TuneConfig(plant, ControllerSpec(), ObjectiveSpec(), Constraints())
    assert cfg.plant is plant and cfg.spec().horizon_for(plant) == pytest.approx(56.0)  # 8 + 4 12
    unc = Uncertainty(gain=0.1, **{"time_constants.0": (8.0, 12.0)})
    cfg = TuneConfig(plant, ControllerSpec(), ObjectiveSpec(), Constraints(), uncertainty=unc,
                     plants=({"gain": 1.3, "time_constants": [12, 2], "delay": 1.2},))
    assert cfg.plants == (SOPTD(1.3, (12.0, 2.0), delay=1.2),)   # of the plant's type
    assert cfg.to_dict()["plant"]["uncertainty"] == {"gain": 0.1,
                                                     "time_constants.0": [8.0, 12.0], "grid": 5}
    assert parse_config(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError) as info:
        TuneConfig(plant, ControllerSpec(), ObjectiveSpec(), Constraints(),
                   uncertainty=Uncertainty(delay=0.1, time_constant=0.1))
    assert str(info.value) == ("plant.uncertainty.time_constant: not a numeric field of type "
                               "soptd; valid keys are gain, time_constants.0, "
                               "time_constants.1, delay, grid")
    with pytest.raises(ConfigError, match=r"^plant: must be a FOPTD, SOPTD, IPTD or "
                                          r"RationalPlant, got str$"):
        TuneConfig("plant", ControllerSpec(), ObjectiveSpec(), Constraints())  # type: ignore


@pytest.mark.parametrize("name", ["soptd", "iptd_level", "rhp_zero"])
def test_the_shipped_configs_of_the_new_plant_types(name: str) -> None:
    cfg = load_config(CONFIG_DIR / f"{name}.yaml")
    expected = {"soptd": SOPTD(1.0, (10.0, 2.0), delay=1.0),
                "iptd_level": IPTD(0.2, 2.0),
                "rhp_zero": RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5)}[name]
    assert cfg.plant == expected
    spec = cfg.spec()
    if name == "soptd":
        assert (spec.criterion, spec.scenario, spec.constraints.max_overshoot_pct) == \
            ("itae", "setpoint", 0.0)
        assert spec.structure is Structure.PID
    elif name == "iptd_level":
        assert (spec.criterion, spec.scenario, spec.structure) == \
            ("iae", "disturbance", Structure.PI)
    else:
        assert cfg.plant.zeros() == pytest.approx([2.0])      # the RHP zero of 1 - 0.5 s


def test_a_result_names_every_plant_class_in_one_line() -> None:
    # TuneResult's repr and the reports read the plant through these helpers
    from optune.tuning.result import _plant_text
    assert _plant_text(FOPTD(1.0, 1.0, 0.3)) == "FOPTD(k=1, tau=1, theta=0.3)"
    assert _plant_text(SOPTD(1.0, (2.0, 10.0), delay=1.0)) == \
        "SOPTD(k=1, time_constants=(10, 2), theta=1)"
    assert _plant_text(SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0)) == \
        "SOPTD(k=1, natural_period=4, damping=0.5, theta=1)"
    assert _plant_text(IPTD(0.2, 2.0, time_constant=5.0)) == \
        "IPTD(k=0.2, theta=2, time_constant=5)"
    assert _plant_text(RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5)) == \
        "RationalPlant(num=(-0.5, 1), den=(2, 3, 1), theta=0.5)"
