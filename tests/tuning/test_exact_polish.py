"""Tests of the exact-delay sensitivities (optune.analysis.simulation.simulate_sensitivity)
and of the exact-delay polish (optune.tuning.exact_polish).

Oracles: central finite differences of the reference simulator (:func:`simulate`) for the
sensitivities and of the polish's own objective/constraints for their gradients (finite
differences never use the analytic derivative), and the independent verification
(:func:`optune.tuning.pipeline.verify`) for the polish's results.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from optune.analysis.simulation import simulate, simulate_sensitivity
from optune.errors import ParameterError
from optune.io.config import Constraints
from optune.model.controller import PID, Structure
from optune.model.plants import FOPTD
from optune.model.plants import PAPER_PLANT as PAPER
from optune.tuning import exact_polish as pm
from optune.tuning.pipeline import TuneSpec, verify
from optune.tuning.selection import polish_candidate as _polish

PID0 = PID(kp=2.5, ki=2.2, kd=0.27, tf=0.01, b=0.8, c=0.5)


def _fd(plant: FOPTD, pid: PID, gain: str, scenario: str, h: float = 1e-6):
    up = replace(pid, **{gain: getattr(pid, gain) + h})
    dn = replace(pid, **{gain: getattr(pid, gain) - h})
    ra = simulate(plant, up, 10.0, scenario=scenario)
    rb = simulate(plant, dn, 10.0, scenario=scenario)
    return ((ra.y - rb.y) / (2 * h), (ra.dy - rb.dy) / (2 * h), (ra.u - rb.u) / (2 * h),
            (ra.y_final - rb.y_final) / (2 * h))


@pytest.mark.parametrize("plant", [PAPER, FOPTD(k=-2.0, tau=0.5, theta=1.5),
                                   FOPTD(k=0.3, tau=4.0, theta=0.2)])
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
@pytest.mark.parametrize("pid", [PID0, PID(kp=0.4, ki=0.3)])
def test_sensitivities_match_finite_differences_of_the_simulator(plant, scenario, pid) -> None:
    gains = ("kp", "ki", "kd") if pid.tf > 0 else ("kp", "ki")
    resp, S = simulate_sensitivity(plant, pid, gains, 10.0, scenario=scenario)
    ref = simulate(plant, pid, 10.0, scenario=scenario)
    # the response itself is the reference simulator's, node for node
    np.testing.assert_array_equal(resp.t, ref.t)
    np.testing.assert_allclose(resp.y, ref.y, rtol=0, atol=1e-12 * max(1.0, np.abs(ref.y).max()))
    for j, g in enumerate(gains):
        dy, ddy, du, dyf = _fd(plant, pid, g, scenario)
        for name, an, fd in (("y", S.dy[:, j], dy), ("dy", S.ddy[:, j], ddy),
                             ("u", S.du[:, j], du)):
            scale = max(np.abs(fd).max(), 1e-8)
            assert np.abs(an - fd).max() <= 1e-6 * scale, (g, name)
        assert S.dy_final[j] == pytest.approx(dyf, abs=1e-7)


def test_sensitivity_of_y_final_without_integral_action() -> None:
    pid = PID(kp=0.7, kd=0.1, tf=0.02, b=0.6)
    for scenario in ("setpoint", "disturbance"):
        _, S = simulate_sensitivity(PAPER, pid, ("kp", "kd"), 10.0, scenario=scenario)
        *_, dyf = _fd(PAPER, pid, "kp", scenario)
        assert S.dy_final[0] == pytest.approx(dyf, rel=1e-6)
        assert S.dy_final[1] == 0.0


@pytest.mark.parametrize("plant, pid, gains, match", [
    (FOPTD(1.0, 1.0, 0.0), PID0, ("kp",), "theta"),
    (PAPER, PID(kp=1.0, ki=1.0, kd=0.2, tf=0.0), ("kp",), "tf > 0"),
    (PAPER, PID(kp=1.0, ki=1.0), ("kd",), "tf > 0"),
    (PAPER, PID0, ("kp", "kq"), "gains"),
    (PAPER, PID0, ("kp", "kp"), "gains"),
])
def test_sensitivity_rejects_what_it_cannot_differentiate(plant, pid, gains, match) -> None:
    with pytest.raises(ParameterError, match=match):
        simulate_sensitivity(plant, pid, gains, 10.0)


# --------------------------------------------------------------------------- polish
PAPER_SPEC = TuneSpec(structure=Structure.PID, criterion="itae", tf=0.01, horizon=10.0,
                      constraints=Constraints(max_overshoot_pct=0.0))


def _terms(spec: TuneSpec, x: np.ndarray, ms_lim: float | None):
    pid = spec.pid_from(*x) if spec.structure is Structure.PID else spec.pid_from(x[0], x[1], 0)
    pid = pm._with_filter(spec, pid)
    w = np.geomspace(0.01, 40.0, 400) / PAPER.theta
    return pm._exact_terms(PAPER, pid, spec, 10.0, w, 1e-3)  # M_s: the spec's limit


@pytest.mark.parametrize("spec, ms_lim", [
    (PAPER_SPEC, None),
    (replace(PAPER_SPEC, criterion="ise", constraints=Constraints(
        max_overshoot_pct=5.0, max_sensitivity=1.6, max_control=20.0)), 1.6),
    (replace(PAPER_SPEC, criterion="iae", scenario="both", constraints=Constraints(
        max_sensitivity=1.8)), 1.8),
    (replace(PAPER_SPEC, structure=Structure.PI, tf=None, criterion="itse",
             scenario="disturbance", constraints=Constraints(max_control=3.0)), None),
])
def test_polish_gradients_match_finite_differences(spec: TuneSpec, ms_lim) -> None:
    """The exact-gradient polish's objective gradient and constraint Jacobian are the
    derivatives of its own objective and constraints (central differences). The
    constraint rows are compared for the sample set chosen at x (held fixed)."""
    x = np.array([2.4, 2.1, 0.25] if spec.structure is Structure.PID else [0.9, 1.1])
    J, dJ, g, G = _terms(spec, x, ms_lim)
    assert g.size > 0 or spec.constraints.max_overshoot_pct is None
    for i in range(x.size):
        h = 1e-6 * max(abs(x[i]), 1.0)
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        Jp, _, gp, _ = _terms(spec, xp, ms_lim)
        Jm, _, gm, _ = _terms(spec, xm, ms_lim)
        assert dJ[i] == pytest.approx((Jp - Jm) / (2 * h), rel=1e-5, abs=1e-9)
        if gp.size == g.size and g.size:
            fd = (gp - gm) / (2 * h)
            # rows whose sample (block maximum, top-|u|) did not switch between x +- h
            ok = np.abs(fd - G[:, i]) <= 1e-4 * max(np.abs(fd).max(), 1.0)
            assert ok.mean() > 0.95


def test_polish_restores_zero_overshoot_from_a_near_optimal_infeasible_start() -> None:
    """A start with about 1 % overshoot (the kind of point a Padé(2) optimum gives):
    the polish returns gains that the independent verification accepts, with exact
    gradients, converged, and a lower ITAE than the best feasible rule (0.2997)."""
    start = PAPER_SPEC.pid_from(2.8, 2.6, 0.3)
    v0 = verify(PAPER, start, PAPER_SPEC)
    assert not v0.feasible and v0.metrics.overshoot_pct > 0.5
    out = _polish(PAPER, start, PAPER_SPEC, v0.objective)
    assert out is not None and out.gradients == "exact" and out.converged
    v = verify(PAPER, out.pid, PAPER_SPEC)
    assert v.feasible, v.violations
    # the global optimum (check_optimality.py, differential evolution) is 0.11204
    assert v.objective < 0.1125


def test_polish_meets_ms_and_overshoot_limits_on_the_exact_loop() -> None:
    spec = replace(PAPER_SPEC, constraints=Constraints(max_overshoot_pct=5.0,
                                                       max_sensitivity=1.6))
    start = spec.pid_from(2.0, 2.0, 0.2)
    out = _polish(PAPER, start, spec, verify(PAPER, start, spec).objective)
    assert out is not None and out.gradients == "exact"
    v = verify(PAPER, out.pid, spec)
    assert v.feasible, v.violations
    assert v.frequency.ms <= 1.6 * (1 + 1e-3)


@pytest.mark.parametrize("spec", [
    replace(PAPER_SPEC, constraints=Constraints(max_overshoot_pct=5.0, max_settling_time=3.0)),
    replace(PAPER_SPEC, tf=None, filter_n=10.0),
])
def test_polish_falls_back_to_finite_differences(spec: TuneSpec) -> None:
    """Settling-time limits and tf = kd/(N kp) have no exact gradient here: the polish
    says so and still returns a proposal."""
    assert not pm.exact_gradients_available(PAPER, spec)
    start = spec.pid_from(2.0, 2.0, 0.2)
    out = _polish(PAPER, start, spec, 0.2)
    assert out is not None and out.gradients == "finite differences"
    assert "finite differences" in out.message
    assert all(math.isfinite(getattr(out.pid, g)) for g in ("kp", "ki", "kd"))


def test_block_argmax_partitions_and_finds_each_block_maximum() -> None:
    rng = np.random.default_rng(1)
    v = rng.normal(size=1003)
    idx = pm._block_argmax(v, 10)
    m = -(-1003 // 10)
    assert idx.size == -(-1003 // m)
    for b, i in enumerate(idx):
        blk = v[b * m:(b + 1) * m]
        assert v[i] == blk.max() and b * m <= i < (b + 1) * m
    assert v[idx].max() == v.max()


def test_polish_evaluates_a_pid_with_kd_on_its_zero_bound() -> None:
    """kd = 0 is a bound of the search: the exact-gradient evaluation keeps the filter
    there (a PID built by the spec drops it) and gives finite values and gradients."""
    J, dJ, g, G = _terms(PAPER_SPEC, np.array([1.2, 1.0, 0.0]), None)
    assert math.isfinite(J) and np.all(np.isfinite(dJ)) and np.all(np.isfinite(G))
    assert dJ[2] != 0.0  # the derivative with respect to kd exists and is used


def test_derivative_time_bound_holds_for_a_reverse_acting_plant() -> None:
    """Td = kd/kp <= td_max for either sign of k (for k < 0 the polish used to force
    Td >= td_max: kp, kd < 0 turn the inequality round). The mirror start on k = -3 must
    end where the k = +3 start does, with negated gains."""
    spec = TuneSpec(criterion="itae", tf=0.05,
                    constraints=Constraints(max_overshoot_pct=2.0, max_sensitivity=1.8))
    out = {}
    for k in (3.0, -3.0):
        plant = FOPTD(k, 5.0, 1.0)
        start = spec.pid_from(1.0 / k, 0.2 / k, 0.3 / k)       # Td = 0.3 s << td_max = 2 s
        v0 = verify(plant, start, spec)
        res = _polish(plant, start, spec, v0.objective)
        assert res is not None
        Td = res.pid.kd / res.pid.kp
        assert 0.0 <= Td <= 2.0 * (1 + 1e-6), Td                # max(2 theta, 0.1 tau)
        out[k] = res.pid
    for g in ("kp", "ki", "kd"):
        assert getattr(out[-3.0], g) == pytest.approx(-getattr(out[3.0], g), rel=1e-6)


# 300 s: the same check on a six-times longer record, 28 s of CPU: slow
@pytest.mark.parametrize("horizon", [50.0, pytest.param(300.0, marks=pytest.mark.slow)])
def test_polish_from_a_rule_reaches_the_optimum_on_a_long_horizon(horizon: float) -> None:
    """On a long horizon the settled tail, y = 1 to rounding, sat exactly on the
    zero-overshoot bound: SLSQP stalled ('inequality constraints incompatible') or
    stepped into an unstable loop. From SIMC-PID it must reach the 10 s optimum's
    objective (the README's gains, checked here on the same horizon)."""
    spec = TuneSpec(criterion="itae", horizon=horizon, tf=0.01,
                    constraints=Constraints(max_overshoot_pct=0.0))
    start = spec.pid_from(2.0, 5.0 / 3.0, 0.55 / 3.0)
    v0 = verify(PAPER, start, spec)
    res = _polish(PAPER, start, spec, v0.objective)
    assert res is not None
    ver = verify(PAPER, res.pid, spec)
    ref = verify(PAPER, spec.pid_from(2.6, 2.30926, 0.287816), spec)
    assert ver.feasible and ref.feasible
    assert ver.objective <= ref.objective * (1 + 1e-4), (res.message, ver.objective)
