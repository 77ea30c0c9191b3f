"""Tests of optune.spec's uncertainty: the intervals of a box around a plant, what is
refused (one line naming the field), and TuneSpec's robust fields.

Reference values are the intervals computed here from the definitions (relative: the
nominal value x times 1 -+ r, by magnitude for a negative gain; absolute: as given).
"""

from __future__ import annotations

import pytest

from optune.errors import ConfigError, ParameterError
from optune.io.config import apply_overrides, parse_config
from optune.model.plant import FOPTD, PlantBox
from optune.spec import MAX_GRID_POINTS, TuneSpec, Uncertainty

PAPER = FOPTD(1.0, 1.0, 0.3)


def test_relative_and_absolute_intervals() -> None:
    box = Uncertainty(gain=0.1, time_constant=(0.8, 1.5), delay=0.2).box(PAPER)
    assert box.k == pytest.approx((0.9, 1.1))
    assert box.tau == (0.8, 1.5)
    assert box.theta == pytest.approx((0.24, 0.36))
    assert box.axes == ("k", "tau", "theta")


def test_a_negative_gain_keeps_its_sign_and_a_certain_parameter_no_axis() -> None:
    box = Uncertainty(gain=0.25).box(FOPTD(-2.0, 3.0, 0.6))
    assert box.k == pytest.approx((-2.5, -1.5))
    assert (box.tau, box.theta) == ((3.0, 3.0), (0.6, 0.6))
    assert box.axes == ("k",)


def test_no_uncertain_parameter_is_no_box() -> None:
    spec = TuneSpec(uncertainty=Uncertainty(gain=0.0, delay=(0.3, 0.3)))
    assert spec.plant_box(PAPER) is None
    assert not spec.is_robust
    assert TuneSpec(plants=[FOPTD(2.0, 1.0, 0.5)]).is_robust
    assert TuneSpec(uncertainty=Uncertainty(delay=0.1)).is_robust


@pytest.mark.parametrize("kwargs, match", [
    (dict(gain=-0.1), r"^uncertainty\.gain: must be a relative \+- in \[0, 1\)"),
    (dict(gain=1.0), r"^uncertainty\.gain: must be a relative"),
    (dict(time_constant="x"), r"^uncertainty\.time_constant: must be a relative"),
    (dict(delay=(0.4, 0.2)), r"^uncertainty\.delay: an absolute range must have lo <= hi"),
    (dict(delay=(0.1, float("nan"))), r"^uncertainty\.delay\[1\]: must be a finite number"),
    (dict(gain=0.1, grid=4), r"^uncertainty\.grid: must be an integer >= 5"),
    (dict(gain=0.1, time_constant=0.1, delay=0.1, grid=11),
     r"^uncertainty\.grid: 11 points per parameter over 3 uncertain parameters make 1331 "
     r"plants, above the limit of 1000; use grid <= 10"),
])
def test_bad_uncertainty_is_refused_naming_the_field(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        Uncertainty(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(delay=(0.31, 0.4)), r"^uncertainty\.delay: the range \[0\.31, 0\.4\] must contain "
                              r"the nominal value 0\.3$"),
    (dict(gain=(-1.0, 2.0)), r"^uncertainty\.gain: the range \[-1, 2\] must not contain 0"),
    (dict(delay=(-0.1, 0.4)), r"^uncertainty\.delay: the range must stay >= 0 s"),
    (dict(time_constant=(0.0, 2.0)), r"^uncertainty\.time_constant: the range must stay > 0 s"),
])
def test_an_interval_that_does_not_fit_the_plant_is_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        TuneSpec(uncertainty=Uncertainty(**kwargs)).plant_box(PAPER)


@pytest.mark.parametrize("override, path", [
    ("plant.uncertainty.delay=[0.31, 0.4]", "plant.uncertainty.delay: the range"),
    ("plant.uncertainty.gain=[-1, 2]", "plant.uncertainty.gain: the range"),
    ("plant.uncertainty={gain: 0.1, grid: 3}", "plant.uncertainty.grid: must be"),
    ("plants=[{gain: 1, time_constant: 1}]", "plants[0].delay: required"),
    ("plants=[{gain: 1, time_constant: -1, delay: 0}]", "plants[0].time_constant: must be > 0"),
    ("objective.robust=best", "objective.robust: must be one of nominal, worst, mean"),
])
def test_the_yaml_layer_names_the_yaml_path(override: str, path: str) -> None:
    raw = {"plant": {"gain": 1, "time_constant": 1, "delay": 0.3}}
    with pytest.raises(ConfigError) as info:
        parse_config(apply_overrides(raw, [override]))
    assert str(info.value).startswith(path), str(info.value)


def test_the_grid_limit_is_stated_and_met_by_the_largest_allowed_grid() -> None:
    u = Uncertainty(gain=0.1, time_constant=0.1, delay=0.1, grid=10)
    assert len(u.box(PAPER).grid(u.grid)) == 1000 <= MAX_GRID_POINTS


def test_spec_round_trips_through_the_config() -> None:
    raw = {"plant": {"gain": 1, "time_constant": 1, "delay": 0.3,
                     "uncertainty": {"gain": 0.1, "delay": [0.25, 0.4]}},
           "plants": [{"gain": 1.2, "time_constant": 1.0, "delay": 0.36}],
           "objective": {"robust": "worst"}}
    cfg = parse_config(raw)
    spec = cfg.spec()
    assert spec.uncertainty == Uncertainty(gain=0.1, delay=(0.25, 0.4))
    assert spec.plants == (FOPTD(1.2, 1.0, 0.36),)
    assert spec.robust == "worst"
    assert parse_config(cfg.to_dict()) == cfg
    assert spec.nominal().is_robust is False


def test_plant_box_geometry() -> None:
    box = PlantBox(PAPER, k=(0.9, 1.1), tau=(1.0, 1.0), theta=(0.2, 0.4))
    assert box.axes == ("k", "theta")
    assert len(box.vertices()) == 4 and len(box.grid(5)) == 25
    assert {(p.k, p.theta) for p in box.vertices()} == {(0.9, 0.2), (0.9, 0.4), (1.1, 0.2),
                                                         (1.1, 0.4)}
    c = box.centre()
    assert (c.k, c.tau, c.theta) == pytest.approx((1.0, 1.0, 0.3))
    p = box.at([0.25, 0.75])
    assert (p.k, p.theta) == pytest.approx((0.95, 0.35))
    assert box.unit(p) == pytest.approx((0.25, 0.75))
    with pytest.raises(ParameterError, match=r"^theta: interval \[0\.31, 0\.4\] must contain"):
        PlantBox(PAPER, k=(1, 1), tau=(1, 1), theta=(0.31, 0.4))
