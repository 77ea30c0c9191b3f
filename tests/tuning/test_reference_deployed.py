"""The independent global search on the deployed loop
(optune.tuning.reference.global_search_deployed): its answer is the best feasible point it
evaluated, re-checked here on the exact hybrid loop, and no worse than a brute-force grid
of the same box; bad arguments name the field. (Its comparisons with the deployed tuner, slow:
tests/tuning/test_deployed.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optune.analysis.deployed import sampled_loop, sampled_sensitivity, simulate_deployed
from optune.analysis.verification import OVERSHOOT_TOL_PCT
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.discrete import Implementation
from optune.model.plants import PAPER_PLANT
from optune.tuning.reference import global_search_deployed

IMPL = Implementation(0.1)
BOX = [(0.2, 3.0), (0.1, 3.0)]
H = 8.0


def _pi(x):
    return PID(x[0], x[1]), IMPL


def test_answer_is_feasible_and_beats_a_grid_of_the_box():
    ref = global_search_deployed(PAPER_PLANT, _pi, BOX, max_overshoot_pct=2.0, horizon=H,
                                 maxiter=10, popsize=8, nm_evaluations=200)
    assert ref.feasible and ref.refused == 0 and ref.evaluations > 160
    # re-checked on the exact hybrid loop: what it reports is what the loop does
    m = simulate_deployed(PAPER_PLANT, ref.pid, IMPL, H).metrics
    assert m.itae == pytest.approx(ref.objective, rel=1e-12)
    assert m.overshoot_pct == pytest.approx(ref.overshoot_pct, rel=1e-12)
    assert ref.overshoot_pct <= 2.0 + OVERSHOOT_TOL_PCT
    assert sampled_loop(PAPER_PLANT, ref.pid, IMPL).stable
    assert ref.pid == PID(*ref.x)
    # the best feasible point of a 15 x 15 grid of the box is not better
    best = math.inf
    for kp in np.linspace(*BOX[0], 15):
        for ki in np.linspace(*BOX[1], 15):
            pid = PID(kp, ki)
            if sampled_loop(PAPER_PLANT, pid, IMPL).stable:
                mg = simulate_deployed(PAPER_PLANT, pid, IMPL, H).metrics
                if mg.overshoot_pct <= 2.0:
                    best = min(best, mg.itae)
    assert math.isfinite(best)
    assert ref.objective <= best


def test_an_ms_bound_is_met_and_binds():
    """A load step, IAE: the free optimum of the box has M_s 2.9 (measured), the bound
    M_s <= 1.4 is met (within the verification's 1e-3) at a larger IAE."""
    kw = dict(criterion="iae", scenario="disturbance", horizon=H, maxiter=8, popsize=8,
              nm_evaluations=150)
    free = global_search_deployed(PAPER_PLANT, _pi, BOX, **kw)
    ref = global_search_deployed(PAPER_PLANT, _pi, BOX, max_sensitivity=1.4, **kw)
    assert free.feasible and ref.feasible
    assert math.isnan(ref.overshoot_pct) and free.ms is None
    assert ref.ms == sampled_sensitivity(PAPER_PLANT, ref.pid, IMPL).ms <= 1.4 * 1.001
    assert sampled_sensitivity(PAPER_PLANT, free.pid, IMPL).ms > 1.4
    assert ref.objective > free.objective


def test_no_feasible_point_is_said():
    """Gains that all overshoot (or are unstable): not feasible, the winner returned."""
    ref = global_search_deployed(PAPER_PLANT, _pi, [(3.0, 4.0), (3.0, 4.0)],
                                 max_overshoot_pct=0.0, horizon=H, maxiter=3, popsize=5,
                                 nm_evaluations=30)
    assert not ref.feasible
    assert ref.overshoot_pct > 0.0 or not sampled_loop(PAPER_PLANT, ref.pid, IMPL).stable


def test_a_refused_candidate_is_counted():
    def make(x):
        if x[0] > 2.5:
            raise ParameterError("kp: refused for the test")
        return _pi(x)

    ref = global_search_deployed(PAPER_PLANT, make, BOX, horizon=H, maxiter=3, popsize=5,
                                 nm_evaluations=30)
    assert ref.refused > 0 and ref.feasible and ref.x[0] <= 2.5


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"bounds": [(1.0, 0.5), (0.1, 3.0)]}, "bounds"),
    ({"bounds": [(0.2, math.inf)]}, "bounds"),
    ({"bounds": []}, "bounds"),
    ({"criterion": "ise2"}, "criterion"),
    ({"scenario": "both"}, "scenario"),
    ({"sizes": ()}, "sizes"),
    ({"sizes": (1.0, 0.0)}, "sizes"),
    ({"scenario": "disturbance", "max_overshoot_pct": 0.0}, "max_overshoot_pct"),
    ({"max_overshoot_pct": -1.0}, "max_overshoot_pct"),
    ({"max_sensitivity": 0.9}, "max_sensitivity"),
    ({"seed": -1}, "seed"),
    ({"maxiter": 0}, "maxiter"),
    ({"popsize": 2.5}, "popsize"),
    ({"penalty": math.nan}, "penalty"),
    ({"candidate": lambda x: (PID(x[0], x[1]), Implementation())}, "candidate"),
])
def test_bad_arguments_name_the_field(kwargs, field):
    args = {"candidate": _pi, "bounds": BOX, "horizon": H, "maxiter": 1, "popsize": 2,
            **kwargs}
    with pytest.raises(ParameterError, match=f"^{field}:"):
        global_search_deployed(PAPER_PLANT, **args)
