"""Tests of optune.spec's uncertainty: the intervals of a box around a plant, what is
refused (one line naming the field), and TuneSpec's robust fields; TuneSpec on every
plant class (the automatic horizon, robust tuning for an FOPTD only).

Reference values are the intervals computed here from the definitions (relative: the
nominal value x times 1 -+ r, by magnitude for a negative gain; absolute: as given).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from optune.errors import ConfigError, ParameterError
from optune.io.config import apply_overrides, parse_config
from optune.model.plants import FOPTD, IPTD, SOPTD, PlantBox, RationalPlant
from optune.spec import MAX_GRID_POINTS, TuneSpec, Uncertainty, plant_horizon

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


# --------------------------------------------------------------------------- any plant
# TuneSpec takes any plant class: the automatic horizon (optune.spec.plant_horizon), what
# the spec can do on it (check_plant), robust tuning for an FOPTD only.

@pytest.mark.parametrize("plant", [PAPER, FOPTD(2.0, 10.0, 0.5), FOPTD(1.0, 1.0, 5.0),
                                   FOPTD(-2.0, 3.0, 0.6), FOPTD(1.0, 1.0, 0.0)])
def test_the_horizon_of_an_foptd_is_as_it_always_was(plant: FOPTD) -> None:
    tau, theta = plant.tau, plant.theta
    expected = max(max(8.0 * theta + 4.0 * tau, 10.0 * theta, 1e-6),
                   10.0 * (theta + tau) / 1.3)
    assert TuneSpec().horizon_for(plant) == expected       # bit for bit
    assert TuneSpec(horizon=7.0).horizon_for(plant) == 7.0


# (plant, T_sum, theta_e) of Plant.default_horizon's rule by hand: T_sum the sum of
# the poles' decay times 1/|Re p|, theta_e the delay plus 1/z of a RHP zero; 8 theta_e +
# 4 T_sum (at least 10 theta_e) for a stable plant, 40 (theta_e + T_sum/2) if integrating
@pytest.mark.parametrize(("plant", "t_sum", "theta_e"), [
    (SOPTD(1.0, (10.0, 2.0), delay=1.0), 12.0, 1.0),
    (SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0), 2 * 4.0 / 0.5, 1.0),
    (IPTD(0.2, 2.0), 0.0, 2.0),
    (IPTD(0.2, 2.0, time_constant=5.0), 5.0, 2.0),
    (RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5), 2.0 + 1.0, 0.5 + 0.5),
    (RationalPlant([0.5, 1.0], [2.0, 3.0, 1.0], 0.5), 3.0, 0.5),
])
def test_the_horizon_of_another_plant(plant, t_sum: float, theta_e: float) -> None:
    expected = (40.0 * (theta_e + t_sum / 2.0) if plant.integrating
                else max(8.0 * theta_e + 4.0 * t_sum, 10.0 * theta_e))
    assert TuneSpec().horizon_for(plant) == pytest.approx(expected, rel=1e-12)
    assert TuneSpec(horizon=3.0).horizon_for(plant) == 3.0


def _settling_time(sys, horizon: float) -> float:
    """The last time the step response of ``sys`` is outside 2 % of its final value (of
    its peak for a response returning to 0), by python-control."""
    t = np.linspace(0.0, 4.0 * horizon, 40001)
    _, y = ct.step_response(sys, t)
    y = np.asarray(y).ravel()
    final = y[-1]
    band = 0.02 * max(abs(final), float(np.max(np.abs(y))))
    outside = np.nonzero(np.abs(y - final) > band)[0]
    return float(t[outside[-1]]) if outside.size else 0.0


@pytest.mark.parametrize("plant", [IPTD(0.2, 2.0), IPTD(1.0, 1.0, time_constant=3.0),
                                   SOPTD(1.0, (10.0, 2.0), delay=1.0)])
def test_the_horizon_covers_a_simc_loop_settling(plant) -> None:
    # Skogestad (2003), tau_c = theta: integrating k e^(-theta s)/(s (tau2 s + 1)):
    # Kc = 1/(k (tau_c + theta)), tau_I = 4 (tau_c + theta), tau_D = tau2 (series PID);
    # SOPTD: Kc = tau1/(k (tau_c + theta)), tau_I = min(tau1, 4 (tau_c + theta)),
    # tau_D = tau2. Simulated with python-control, the delay a Pade(10).
    theta, k, tau_c = plant.theta, plant.k, plant.theta
    if isinstance(plant, IPTD):
        tau2 = plant.time_constant or 0.0
        Kc, tauI = 1.0 / (k * (tau_c + theta)), 4.0 * (tau_c + theta)
    else:
        tau1, tau2 = plant.time_constants
        Kc, tauI = tau1 / (k * (tau_c + theta)), min(tau1, 4.0 * (tau_c + theta))
    C = Kc * ct.tf([tauI, 1.0], [tauI, 0.0])
    if tau2:   # the series derivative (tau_D s + 1), filtered at tau_D/100 to be proper
        C = C * ct.tf([tau2, 1.0], [0.01 * tau2, 1.0])
    num, den = plant.rational()
    G = ct.tf(list(num), list(den)) * ct.tf(*ct.pade(theta, 10))
    H = TuneSpec().horizon_for(plant)
    for loop in (ct.feedback(C * G, 1), ct.feedback(G, C)):    # setpoint, load at input
        assert _settling_time(loop, H) < H


def test_a_plant_without_a_time_scale_needs_a_horizon() -> None:
    with pytest.raises(ParameterError, match=r"^horizon: the plant 1/s has no time scale"):
        TuneSpec().horizon_for(IPTD(1.0, 0.0))
    assert TuneSpec(horizon=5.0).horizon_for(IPTD(1.0, 0.0)) == 5.0
    assert plant_horizon(IPTD(1.0, 0.0, time_constant=2.0)) == pytest.approx(
        40.0 * (0.0 + 2.0 / 2))   # 40 (theta + T_sum/2)


def test_check_plant_takes_any_plant_and_a_box_of_its_fields() -> None:
    soptd = SOPTD(1.0, (10.0, 2.0), delay=1.0)
    for plant in (PAPER, soptd, IPTD(0.2, 2.0), RationalPlant([1.0], [1.0, 1.0], 0.1)):
        TuneSpec().check_plant(plant)
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD, SOPTD, IPTD or "
                                             r"RationalPlant, got tuple$"):
        TuneSpec().check_plant((1.0, 1.0, 0.3))
    robust = TuneSpec(uncertainty=Uncertainty(gain=0.1, **{"time_constants.1": (1.5, 3.0)}))
    robust.check_plant(soptd)
    box = robust.plant_box(soptd)
    assert box is not None and box.uncertain == ("gain", "time_constants.1")
    assert box.k == pytest.approx((0.9, 1.1)) and box.interval("time_constants.1") == (1.5, 3.0)
    assert box.interval("time_constants.0") == (10.0, 10.0)
    message = ("uncertainty.time_constant: not a numeric field of type soptd; valid keys are "
               "gain, time_constants.0, time_constants.1, delay, grid")
    for call in (lambda: TuneSpec(uncertainty=Uncertainty(time_constant=0.1)).check_plant(soptd),
                 lambda: Uncertainty(time_constant=0.1).box(soptd)):
        with pytest.raises(ParameterError) as info:
            call()
        assert str(info.value) == message
    with pytest.raises(ParameterError, match=r"^plants\[0\]: must be a plant of the nominal's "
                                             r"type iptd \(extra plants share its class\), got "
                                             r"type foptd$"):
        TuneSpec(plants=[FOPTD(1.0, 1.0, 0.3)]).check_plant(IPTD(0.2, 2.0))


def test_extra_plants_are_plants() -> None:
    spec = TuneSpec(plants=[{"type": "foptd", "gain": 2, "time_constant": 1, "delay": 0.5}])
    assert spec.plants == (FOPTD(2.0, 1.0, 0.5),)
    assert TuneSpec(plants=[SOPTD(1.0, (1.0, 2.0), delay=1.0)]).plants == (
        SOPTD(1.0, (2.0, 1.0), delay=1.0),)
    with pytest.raises(ParameterError, match=r"^plants\[0\]: unknown key 'x'; valid keys "
                                             r"are: gain, time_constant, delay, type$"):
        TuneSpec(plants=[{"gain": 2, "time_constant": 1, "delay": 0.5, "x": 1}])


@pytest.mark.parametrize("field", ["b", "c", "tracking_time"])
def test_an_integer_beyond_the_floats_is_the_fields_message_not_an_overflow(field):
    """A 400-digit integer where a number or a word is allowed (was an OverflowError)."""
    with pytest.raises(ParameterError, match=rf"^{field}: must be a number") as info:
        TuneSpec(**{field: int("1" * 400)}, sample_time=0.1)
    assert "\n" not in str(info.value)
