"""Tests of optune.analysis.envelope: the band of step responses over a set of plants."""

from __future__ import annotations

import numpy as np
import pytest

from optune.analysis import PlantSet, set_envelope, simulate
from optune.analysis.envelope import band_plants
from optune.model.controller import PID
from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec, Uncertainty

PLANT = FOPTD(k=1.0, tau=1.0, theta=0.3)
EXTRA = FOPTD(k=1.02, tau=1.1, theta=0.3)
SPEC = TuneSpec(structure="pi", criterion="iae", horizon=10.0,
                constraints=Constraints(max_overshoot_pct=0.0),
                uncertainty=Uncertainty(gain=0.1, delay=0.1), plants=(EXTRA,), robust="mean")
PSET = PlantSet.of(PLANT, SPEC)
#: fails on the box (overshoots on the high-gain plants), meets it on the nominal plant?
AGGRESSIVE = PID(kp=0.9, ki=0.9)
GENTLE = PID(kp=0.4, ki=0.4)


def test_the_envelope_bounds_every_plant_of_the_band() -> None:
    worst = PSET.box.vertices()[-1]
    env = set_envelope(PSET, GENTLE, SPEC, label="gentle", worst=worst, worst_why="worst x",
                       n=501)
    plants = band_plants(PSET)
    assert env.plants == len(plants) == 25 + 1     # the grid (nominal = centre on it), extra
    assert plants[0] == PLANT and EXTRA in plants
    assert env.t[0] == 0.0 and env.t[-1] == pytest.approx(10.0) and env.t.size == 501
    for p in (PLANT, EXTRA, worst, FOPTD(0.9, 1.0, 0.33)):
        resp = simulate(p, GENTLE, 10.0)
        y = np.asarray(resp.y_at(env.t))
        u = np.interp(env.t, resp.t, resp.u)
        assert np.all(env.y_lo <= y + 1e-12) and np.all(y <= env.y_hi + 1e-12)
        assert np.all(env.u_lo <= u + 1e-12) and np.all(u <= env.u_hi + 1e-12)
    assert env.worst_plant == worst and env.worst is not None
    assert env.scenario == "setpoint" and env.reference == 1.0
    # the band is a band: the plants differ
    assert float(np.max(env.y_hi - env.y_lo)) > 0.05


def test_an_envelope_as_deployed_is_the_band_of_the_exact_hybrid_loops() -> None:
    """With the deployed simulator the band is that of the sampled loops (re-run here on
    every plant of the band), and it differs from the continuous band."""
    from optune.analysis.deployed import simulate_deployed
    from optune.model.discrete import Implementation

    impl = Implementation(0.1)

    def deployed(p, pid, h, scen):
        return simulate_deployed(p, pid, impl, h, scenario=scen).as_response()

    env = set_envelope(PSET, AGGRESSIVE, SPEC, label="as deployed", n=401,
                       simulator=deployed)
    ys = [np.asarray(simulate_deployed(p, AGGRESSIVE, impl, 10.0).as_response().y_at(env.t))
          for p in band_plants(PSET)]
    np.testing.assert_allclose(env.y_hi, np.max(ys, axis=0), atol=1e-9)
    np.testing.assert_allclose(env.y_lo, np.min(ys, axis=0), atol=1e-9)
    assert env.nominal.model == "sampled-exact"
    continuous = set_envelope(PSET, AGGRESSIVE, SPEC, n=401)
    assert np.max(np.abs(continuous.y_hi - env.y_hi)) > 1e-3
