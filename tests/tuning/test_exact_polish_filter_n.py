"""The exact-gradient polish for a filter that moves with the gains, tf = kd/(N kp)
(issue 22; :data:`optune.tuning.exact_polish.EXACT_FILTER_N`, off by default).

Oracles: central differences of the polish's own objective and constraints (with tf
recomputed from the perturbed gains: they never use the analytic derivative), and the
independent verification for the polish's result.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from optune.io.config import Constraints
from optune.model.controller import Structure
from optune.model.plants import PAPER_PLANT as PAPER
from optune.tuning import exact_polish as pm
from optune.tuning.pipeline import TuneSpec, verify
from optune.tuning.selection import polish_candidate

N_SPEC = TuneSpec(structure=Structure.PID, criterion="itae", tf=None, filter_n=10.0,
                  horizon=10.0, constraints=Constraints(max_overshoot_pct=0.0))


@pytest.fixture
def exact_n(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(pm, "EXACT_FILTER_N", True)


def _terms(spec: TuneSpec, x: np.ndarray):
    pid = spec.pid_from(*x)
    w = np.geomspace(0.01, 40.0, 400) / PAPER.theta
    return pm._exact_terms(PAPER, pid, spec, 10.0, w, 1e-3)


def test_the_switch_is_off_by_default() -> None:
    """Off, tf = kd/(N kp) keeps its finite-difference polish (the shipped results)."""
    assert pm.EXACT_FILTER_N is False
    assert not pm.exact_gradients_available(PAPER, N_SPEC)


@pytest.mark.parametrize("spec", [
    N_SPEC,
    replace(N_SPEC, criterion="iae", scenario="both", constraints=Constraints(
        max_overshoot_pct=5.0, max_sensitivity=1.6, max_control=20.0,
        max_control_sensitivity=40.0, min_phase_margin=45.0)),
])
def test_polish_gradients_through_tf_match_finite_differences(exact_n, spec: TuneSpec) -> None:
    """Objective gradient and constraint Jacobian along tf = kd/(N kp) are the
    derivatives of the polish's own objective and constraints. At these gains tf =
    0.0104 s is above the simulator's step (0.01 s), so the nodes do not move with tf."""
    assert pm.exact_gradients_available(PAPER, spec)
    x = np.array([2.4, 2.1, 0.25])
    J, dJ, g, G = _terms(spec, x)
    assert g.size > 0
    for i in range(x.size):
        h = 1e-6 * max(abs(x[i]), 1.0)
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        Jp, _, gp, _ = _terms(spec, xp)
        Jm, _, gm, _ = _terms(spec, xm)
        assert dJ[i] == pytest.approx((Jp - Jm) / (2 * h), rel=1e-5, abs=1e-9)
        assert gp.size == g.size
        fd = (gp - gm) / (2 * h)
        ok = np.abs(fd - G[:, i]) <= 1e-4 * max(np.abs(fd).max(), 1.0)
        assert ok.mean() > 0.95, i


def test_polish_through_tf_converges_to_a_verified_optimum(exact_n) -> None:
    """From an overshooting start the exact polish converges, with exact gradients, to
    gains the independent verification accepts; the finite-difference polish of the same
    problem (switch off) ends no better."""
    start = N_SPEC.pid_from(2.8, 2.6, 0.3)
    v0 = verify(PAPER, start, N_SPEC)
    assert not v0.feasible
    out = polish_candidate(PAPER, start, N_SPEC, v0.objective)
    assert out is not None and out.gradients == "exact" and out.converged
    assert out.pid.tf == pytest.approx(out.pid.kd / (10.0 * out.pid.kp), rel=1e-12)
    v = verify(PAPER, out.pid, N_SPEC)
    assert v.feasible, v.violations
    pm.EXACT_FILTER_N = False
    fd = polish_candidate(PAPER, start, N_SPEC, v0.objective)
    assert fd is not None and fd.gradients == "finite differences"
    v_fd = verify(PAPER, fd.pid, N_SPEC)
    assert v.objective <= v_fd.objective * (1 + 1e-6) or not v_fd.feasible


def test_a_start_without_derivative_action_is_polished_with_exact_gradients(exact_n) -> None:
    """kd = 0 (a PI rule's start) would make tf = 0: the exact polish starts it just
    above 0 and keeps kd > 0 (its end point, a proposal, is verified by the tuner)."""
    start = N_SPEC.pid_from(1.0, 1.0, 0.0)
    out = polish_candidate(PAPER, start, N_SPEC, verify(PAPER, start, N_SPEC).objective)
    assert out is not None and out.gradients == "exact" and out.iterations > 0
    assert out.pid.kd > 0.0 and out.pid.tf > 0.0
