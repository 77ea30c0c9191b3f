"""Robust tuning of every plant class (issue 25): an SOPTD in either parametrisation, an
IPTD and a transfer function with delay, each with an uncertainty box on its own numeric
fields (``time_constants.1``, ``damping``, ``den.1``, ...) and extra plants of its class.

Oracles, independent of the code under test: the boxes' corners and grids by hand from
the definitions (a relative +- r is x (1 -+ r), an absolute range as given); M_s of the
answer on the box's vertices, random interior plants and the plant the checks found
worst, from the loop's exact frequency response written out here (numpy's polyval of the
plant's coefficients times e^(-j w theta), the PI's kp + ki/(j w), on a dense grid), not
optune's frequency metrics; the price of robustness (the robust answer on the nominal
plant is no better than the nominal optimum). The slow tests compare with the
independent global search (``tests/tuning/test_reference_robust.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from optune import tune
from optune.analysis.verification import RELATIVE_TOL
from optune.model.controller import PID
from optune.model.plants import IPTD, SOPTD, Plant, PlantBox, RationalPlant
from optune.spec import Constraints, TuneSpec, Uncertainty

MS = 1.6


def _ms(plant: Plant, pid: PID) -> float:
    """max |1/(1 + C G)| on 60001 frequencies over eight decades about 1/theta."""
    num, den = (np.asarray(c, dtype=float) for c in plant.rational())
    w = np.logspace(-5.0, 3.0, 60001) / max(plant.theta, 1e-3)
    jw = 1j * w
    G = np.polyval(num, jw) / np.polyval(den, jw) * np.exp(-jw * plant.theta)
    C = pid.kp + pid.ki / jw
    return float(np.max(np.abs(1.0 / (1.0 + C * G))))


# --------------------------------------------------------------------------- the boxes
def test_an_soptd_box_spans_its_lags_and_reads_swapped_lags_back() -> None:
    plant = SOPTD(1.0, (10.0, 2.0), delay=1.0)
    box = Uncertainty(gain=0.1, **{"time_constants.1": (1.5, 3.0)}).box(plant)
    assert box.uncertain == ("gain", "time_constants.1") and box.axes == ("k", "time_constants.1")
    corners = {(p.k, p.time_constants) for p in box.vertices()}
    assert corners == {(0.9, (10.0, 1.5)), (0.9, (10.0, 3.0)), (1.1, (10.0, 1.5)),
                       (1.1, (10.0, 3.0))}
    assert len(box.grid(5)) == 25
    # the second lag may pass the first: the plant stores them largest first, the box
    # reads its own coordinates back
    box = PlantBox(SOPTD(1.0, (3.0, 2.5), delay=1.0), ranges={"time_constants.1": (2.0, 3.5)})
    p = box.at([0.9])
    assert p.time_constants == pytest.approx((3.35, 3.0))
    assert box.unit(p) == pytest.approx((0.9,))


def test_a_period_iptd_and_tf_box_by_hand() -> None:
    period = SOPTD(2.0, natural_period=3.0, damping=0.6, delay=1.0)
    box = Uncertainty(damping=0.25, natural_period=(2.5, 3.5)).box(period)
    assert sorted((p.natural_period, round(p.damping, 12)) for p in box.vertices()) == [
        (2.5, 0.45), (2.5, 0.75), (3.5, 0.45), (3.5, 0.75)]
    iptd = IPTD(-0.5, 2.0, time_constant=4.0)
    box = Uncertainty(gain=0.2, time_constant=0.5).box(iptd)
    assert box.k == pytest.approx((-0.6, -0.4)) and box.tau == pytest.approx((2.0, 6.0))
    tf = RationalPlant([1.0], [2.0, 3.0, 1.0], 0.5)
    box = Uncertainty(delay=0.2, **{"den.1": (2.0, 4.0)}).box(tf)
    assert box.uncertain == ("den.1", "delay")
    assert sorted((p.den[1], round(p.theta, 12)) for p in box.vertices()) == [
        (2.0, 0.4), (2.0, 0.6), (4.0, 0.4), (4.0, 0.6)]
    assert box.as_dict() == {"num.0": [1.0, 1.0], "den.0": [2.0, 2.0], "den.1": [2.0, 4.0],
                             "den.2": [1.0, 1.0], "delay": [0.4, pytest.approx(0.6)],
                             "uncertain": ["den.1", "delay"]}


# --------------------------------------------------------------------------- tuning
CASES = {
    # (plant, uncertainty, extra plants, robust mode, scenario)
    "soptd-lags": (SOPTD(1.0, (10.0, 2.0), delay=1.0),
                   Uncertainty(gain=0.1, **{"time_constants.1": (1.5, 3.0)}),
                   (SOPTD(1.3, (12.0, 2.0), delay=1.2),), "worst", "setpoint"),
    "iptd": (IPTD(0.5, 2.0), Uncertainty(gain=0.2, delay=0.2), (), "nominal",
             "disturbance"),
    "soptd-period": (SOPTD(1.0, natural_period=3.0, damping=0.6, delay=1.0),
                     Uncertainty(damping=0.2, delay=0.2), (), "mean", "setpoint"),
    "tf": (RationalPlant([1.0], [2.0, 3.0, 1.0], 0.5),
           Uncertainty(delay=0.2, **{"den.1": 0.2}), (), "worst", "setpoint"),
}


@pytest.mark.parametrize("name", ["soptd-lags", "iptd",
                                  pytest.param("soptd-period", marks=pytest.mark.slow),
                                  pytest.param("tf", marks=pytest.mark.slow)])
def test_every_class_is_tuned_robustly_and_verified_on_its_box(name: str) -> None:
    plant, unc, extras, mode, scenario = CASES[name]
    spec = TuneSpec(structure="pi", criterion="iae", scenario=scenario, robust=mode,
                    constraints=Constraints(max_sensitivity=MS), uncertainty=unc,
                    plants=extras, pade_order=2)
    r = tune(plant, spec)
    rr = r.robust
    rv = rr.verification
    assert r.verified and rv.verified, r.notes
    assert rv.grid_size == 25 and rv.searches >= 1
    assert all(type(c.plant) is type(plant) for c in rv.checks)
    assert {c.how for c in rv.checks} >= {"nominal", "vertex", "grid", "search"}
    if extras:
        assert any(c.how == "extra" and c.plant == extras[0] for c in rv.checks)
    # M_s from the exact frequency response written out here, on the vertices, random
    # interior plants, the extra plants and the plant the checks found worst
    box = rr.plants.box
    rng = np.random.default_rng(7)
    plants = [*box.vertices(), *(box.at(u) for u in rng.uniform(size=(8, 2))), *extras,
              rv.worst["max_sensitivity"][1].plant]
    assert max(_ms(q, r.pid) for q in plants) <= MS * (1.0 + RELATIVE_TOL) + 1e-6
    # the objective of the mode, over what was checked
    js = [c.verification.objective for c in rv.checks]
    nominal = next(c for c in rv.checks if c.how == "nominal").verification.objective
    if mode == "worst":
        assert r.objective_exact == pytest.approx(max(js), rel=1e-12)
    elif mode == "nominal":
        assert r.objective_exact == pytest.approx(nominal, rel=1e-12)
    # robustness has a price: on the nominal plant no better than the nominal optimum
    assert nominal >= rr.nominal.objective_exact * (1.0 - 1e-6)
    assert rr.price >= 1.0 - 1e-6
