"""Tests of the plant hierarchy (optune.model.plants): every class is a :class:`Plant`, and
its methods (kind, time_scales, default_horizon, with_gain, same_as, to_config, parameters,
ratio_time_constant, evaluator) against independent values.

References: the closed forms written out by hand (the poles and zeros of each transfer
function, the horizon rules of the docstrings evaluated by hand), python-control
(``control.tf``, ``control.poles``, ``control.zeros``, ``control.stability_margins`` on a
Padé(12) loop) as the oracle of the rational part and of the ultimate point, and the
generic base-class algorithms as an independent check of the FOPTD's closed-form
overrides (the same plant written as a :class:`RationalPlant`).
"""

from __future__ import annotations

import cmath
import math

import control as ct
import numpy as np
import pytest

from optune.analysis.frequency import ultimate_point
from optune.errors import ParameterError
from optune.model import (
    FOPTD,
    IPTD,
    KINDS,
    SOPTD,
    Plant,
    PlantBox,
    RationalPlant,
    as_foptd,
    is_plant,
)
from optune.rules.classic import zn_exact
from optune.spec import check_plant

#: (plant, num, den, kind) with num/den the delay-free part written out by hand
CASES = [
    (FOPTD(2.0, 3.0, 0.5), [2.0], [3.0, 1.0], "foptd"),
    (FOPTD(-1.5, 0.2, 0.0), [-1.5], [0.2, 1.0], "foptd"),
    (SOPTD(2.0, (3.0, 10.0), delay=1.0), [2.0], [30.0, 13.0, 1.0], "soptd"),
    (SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0), [1.0], [16.0, 4.0, 1.0], "soptd"),
    (IPTD(0.2, 2.0), [0.2], [1.0, 0.0], "iptd"),
    (IPTD(0.2, 2.0, time_constant=3.0), [0.2], [3.0, 1.0, 0.0], "iptd"),
    (RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5), [-0.5, 1.0], [2.0, 3.0, 1.0], "tf"),
    (RationalPlant([3.0], [1.0, 7.0, 14.0, 8.0], 0.3), [3.0], [1.0, 7.0, 14.0, 8.0], "tf"),
]
IDS = ["foptd", "foptd-neg", "lags", "under", "iptd", "iptd-lag", "rhp", "lag3"]


# --------------------------------------------------------------------------- the hierarchy
@pytest.mark.parametrize("plant, num, den, kind", CASES, ids=IDS)
def test_every_class_is_a_plant_with_its_kind(plant, num, den, kind) -> None:
    assert isinstance(plant, Plant) and is_plant(plant)
    assert plant.kind == kind and kind in KINDS
    n, d = plant.rational()
    np.testing.assert_allclose(n, num, rtol=1e-15)
    np.testing.assert_allclose(d, den, rtol=1e-15)
    assert not is_plant(ct.tf(num, den)) and not is_plant(num)


def test_every_kind_has_a_class() -> None:
    assert {c.kind for c in (FOPTD, SOPTD, IPTD, RationalPlant)} == set(KINDS)
    assert Plant.kind == "" and not issubclass(PlantBox, Plant)


# --------------------------------------------------------------------------- time scales
# (a pure integrator has no time constant: test_time_scales_by_hand)
@pytest.mark.parametrize("plant, num, den, kind", CASES[:4] + CASES[5:],
                         ids=IDS[:4] + IDS[5:])
def test_time_scales_are_python_controls_pole_and_zero_time_constants(plant, num, den,
                                                                      kind) -> None:
    G = ct.tf(num, den)
    roots = np.concatenate([ct.poles(G), ct.zeros(G)])
    tc = 1.0 / np.abs(roots[np.abs(roots) > 0.0])
    assert plant.time_scales() == pytest.approx((tc.min(), tc.max()), rel=1e-12)


def test_time_scales_by_hand() -> None:
    assert FOPTD(1.0, 4.0, 0.5).time_scales() == (4.0, 4.0)
    assert SOPTD(1.0, (3.0, 1.0), delay=0.5).time_scales() == pytest.approx((1.0, 3.0))
    # a complex pair of modulus 1/tau0
    assert SOPTD(1.0, natural_period=2.0, damping=0.3).time_scales() == pytest.approx((2, 2))
    # a pure integrator has none: the delay, else 1 s
    assert IPTD(1.0, 0.7).time_scales() == (0.7, 0.7)
    assert IPTD(1.0, 0.0).time_scales() == (1.0, 1.0)
    # the RHP zero at s = 2 (0.5 s) and the poles at -1, -0.5 (1 s, 2 s)
    assert RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0]).time_scales() == pytest.approx((0.5, 2))


# --------------------------------------------------------------------------- horizons
def test_default_horizon_by_hand() -> None:
    # FOPTD: 8 theta + 4 tau, at least 10 theta
    assert FOPTD(1.0, 2.0, 0.5).default_horizon() == 8 * 0.5 + 4 * 2.0
    assert FOPTD(1.0, 0.1, 2.0).default_horizon() == 10 * 2.0
    # two lags: T_sum = tau1 + tau2
    assert SOPTD(1.0, (3.0, 1.0), delay=0.5).default_horizon() == pytest.approx(4 + 16)
    # an underdamped pair decays like e^(-zeta t/tau0): T_sum = 2 tau0/zeta
    assert SOPTD(1.0, natural_period=2.0, damping=0.25).default_horizon() == \
        pytest.approx(4 * 2 * 2.0 / 0.25)
    # integrating: 40 (theta + T_sum/2); a pure integrator without delay: 40 s
    assert IPTD(0.3, 1.0, time_constant=4.0).default_horizon() == pytest.approx(40 * 3.0)
    assert IPTD(0.3, 0.0).default_horizon() == 40.0
    # a RHP zero z = 2 counts as 1/z of delay: 8 (0.5 + 0.5) + 4 (1 + 2)
    assert RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5).default_horizon() == \
        pytest.approx(8 * 1.0 + 4 * 3.0)


@pytest.mark.parametrize("k, tau, theta", [(1.0, 1.0, 0.3), (-2.0, 10.0, 0.5),
                                           (0.5, 0.2, 4.0), (3.0, 7.0, 0.0)])
def test_the_foptd_overrides_are_the_base_class_algorithms(k, tau, theta) -> None:
    """The FOPTD's closed forms against the generic code on the same G(s) written as a
    RationalPlant (its poles by np.roots)."""
    p, r = FOPTD(k, tau, theta), RationalPlant([k], [tau, 1.0], theta)
    assert p.time_scales() == pytest.approx(r.time_scales(), rel=1e-14)
    assert p.default_horizon() == pytest.approx(r.default_horizon(), rel=1e-14)
    assert p.integrating is r.integrating is False and p.order == r.order == 1
    np.testing.assert_allclose(p.poles(), r.poles(), rtol=1e-14)
    assert p.zeros().size == r.zeros().size == 0
    w = np.array([0.0, 1e-3, 0.4, 3.0, 70.0])
    np.testing.assert_allclose(p.frequency_response(w), r.frequency_response(w), rtol=1e-14)
    gp, gr = p.evaluator(), r.evaluator()
    for s in (0.3 + 0j, 2j, -0.1 + 5j):
        assert gp(s) == pytest.approx(gr(s), rel=1e-14)


# --------------------------------------------------------------------------- evaluator
@pytest.mark.parametrize("plant, num, den, kind", CASES, ids=IDS)
def test_evaluator_is_g_of_s(plant, num, den, kind) -> None:
    G = plant.evaluator()
    for s in (0.5 + 0j, 1.3j, -0.2 + 4j):
        ref = np.polyval(num, s) / np.polyval(den, s) * cmath.exp(-s * plant.theta)
        assert G(s) == pytest.approx(ref, rel=1e-13)
    w = np.array([0.01, 0.7, 9.0])
    np.testing.assert_allclose([G(1j * x) for x in w], plant.frequency_response(w),
                               rtol=1e-13)


# --------------------------------------------------------------------------- with_gain
@pytest.mark.parametrize("plant, num, den, kind", CASES, ids=IDS)
@pytest.mark.parametrize("k", [4.0, -0.25])
def test_with_gain_scales_g0_and_keeps_the_rest(plant, num, den, kind, k) -> None:
    q = plant.with_gain(k)
    assert type(q) is type(plant) and q.k == pytest.approx(k, rel=1e-15)
    assert q.theta == plant.theta and q.time_scales() == pytest.approx(plant.time_scales())
    w = np.array([0.0 if not plant.integrating else 1e-3, 0.2, 1.0, 30.0])
    np.testing.assert_allclose(q.frequency_response(w),
                               k / plant.k * plant.frequency_response(w), rtol=1e-14)
    assert plant.with_gain(plant.k).same_as(plant, rel=0.0)


def test_with_gain_of_minus_k_is_exact() -> None:
    p = RationalPlant([-0.3, 0.7], [2.0, 3.0, 1.0], 0.5)
    assert p.with_gain(-p.k) == RationalPlant([0.3, -0.7], [2.0, 3.0, 1.0], 0.5)
    s = SOPTD(-2.0, natural_period=1.5, damping=0.4, delay=0.2)
    assert s.with_gain(2.0) == SOPTD(2.0, natural_period=1.5, damping=0.4, delay=0.2)


@pytest.mark.parametrize("plant", [c[0] for c in CASES], ids=IDS)
@pytest.mark.parametrize("k", [0.0, math.nan, math.inf])
def test_with_gain_refuses_a_bad_gain_naming_it(plant, k) -> None:
    with pytest.raises(ParameterError, match=r"^gain: "):
        plant.with_gain(k)


# --------------------------------------------------------------------------- same_as
def test_same_as_compares_class_and_parameters() -> None:
    p = FOPTD(1.0, 2.0, 0.3)
    assert p.same_as(FOPTD(1.0 + 1e-12, 2.0, 0.3))
    assert not p.same_as(FOPTD(1.0 + 1e-6, 2.0, 0.3))
    assert p.same_as(FOPTD(1.0 + 1e-6, 2.0, 0.3), rel=1e-5)
    # the same G(s) as another class, or another parametrisation, is another plant
    assert not p.same_as(RationalPlant([1.0], [2.0, 1.0], 0.3))
    assert not SOPTD(1.0, (1.0, 1.0)).same_as(SOPTD(1.0, natural_period=1.0, damping=1.0))
    assert not IPTD(1.0, 0.5).same_as(IPTD(1.0, 0.5, time_constant=1.0))
    r = RationalPlant([1.0, 2.0], [1.0, 3.0, 1.0])
    assert r.same_as(RationalPlant([1.0, 2.0 * (1 + 1e-11)], [1.0, 3.0, 1.0]))
    assert not r.same_as(RationalPlant([2.0], [1.0, 3.0, 1.0]))
    assert not p.same_as("FOPTD(1, 2, 0.3)")


# --------------------------------------------------------------------------- to_config
@pytest.mark.parametrize("plant, num, den, kind", CASES, ids=IDS)
def test_to_config_is_the_yaml_mapping_that_builds_the_plant(plant, num, den, kind) -> None:
    cfg = plant.to_config()
    assert ("type" in cfg) is (kind != "foptd")   # the FOPTD's, as always: no type
    assert cfg.get("type", "foptd") == kind and cfg["delay"] == plant.theta
    assert check_plant(cfg) == plant


def test_parameters_are_the_symbols() -> None:
    assert FOPTD(1.0, 2.0, 0.3).parameters() == {"k": 1.0, "tau": 2.0, "theta": 0.3}
    assert SOPTD(2.0, (1.0, 3.0), delay=0.5).parameters() == {
        "k": 2.0, "time_constants": [3.0, 1.0], "theta": 0.5}
    assert IPTD(0.2, 1.0, time_constant=4.0).parameters() == {
        "k": 0.2, "theta": 1.0, "time_constant": 4.0}
    assert RationalPlant([1.0], [2.0, 1.0], 0.1).parameters() == {
        "num": [1.0], "den": [2.0, 1.0], "theta": 0.1}


def test_ratio_time_constant() -> None:
    assert FOPTD(1.0, 2.0, 0.3).ratio_time_constant() == 2.0
    assert SOPTD(1.0, (1.0, 3.0)).ratio_time_constant() == 3.0
    assert SOPTD(1.0, natural_period=4.0, damping=0.3).ratio_time_constant() == 4.0
    assert IPTD(1.0, 1.0).ratio_time_constant() is None
    assert RationalPlant([1.0], [2.0, 1.0]).ratio_time_constant() is None


def test_plant_box_serves_every_plant_class() -> None:
    """Boxes (robust tuning) are defined for every class (issue 25), nothing else."""
    assert PlantBox.serves(FOPTD(1.0, 1.0, 0.3))
    assert all(PlantBox.serves(c[0]) for c in CASES)
    assert not PlantBox.serves((1.0, 1.0, 0.3)) and not PlantBox.serves(None)
    assert as_foptd(FOPTD(1.0, 1.0, 0.3)) == FOPTD(1.0, 1.0, 0.3)
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD"):
        as_foptd(SOPTD(1.0, (1.0, 3.0)))


# --------------------------------------------------------------------------- ultimate point
ULTIMATE = [
    SOPTD(1.0, (3.0, 1.0), delay=0.5),
    SOPTD(2.0, (10.0, 0.2), delay=0.05),
    SOPTD(-1.5, natural_period=1.0, damping=0.2, delay=0.3),
    IPTD(0.7, 0.4),
    IPTD(0.5, 1.0, time_constant=3.0),
    RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5),
    RationalPlant([1.0, 0.1, 1.0], [1.0, 2.0, 2.5, 1.0], 1.0),
    RationalPlant([0.2, 1.0], [1.0, 1.0], 0.3),
]


@pytest.mark.parametrize("plant", ULTIMATE, ids=lambda p: p.describe())
def test_ultimate_point_is_python_controls_gain_margin(plant) -> None:
    """k_u and w_c of sign(k) G against python-control's stability_margins on the
    Padé(12) loop (the Padé error is below 1e-9 up to w theta ~ 5)."""
    up = ultimate_point(plant)
    G = np.sign(plant.k) * plant.to_control(pade=12)
    gm, _, _, wpc, _, _ = ct.stability_margins(G)
    assert up.ku == pytest.approx(gm, rel=1e-7)
    assert up.wc == pytest.approx(wpc, rel=1e-7)
    assert up.tu == pytest.approx(2 * math.pi / up.wc, rel=1e-15)


@pytest.mark.parametrize("plant", ULTIMATE, ids=lambda p: p.describe())
def test_the_rules_use_the_same_ultimate_point(plant) -> None:
    """One algorithm: Z-N's P row is 0.5 k_u (signed) of analysis.ultimate_point."""
    assert zn_exact(plant, "p").kp == 0.5 * ultimate_point(plant).ku * np.sign(plant.k)
