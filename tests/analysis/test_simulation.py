"""Tests of optune.analysis.simulation, the exact-delay reference simulator (and simulate_pade).

Oracles, all independent of the code under test:

* the method-of-steps reference of ``tests/oracles.py`` (LSODA on each delay interval,
  the neutral case from first principles);
* python-control loops with a high-order Padé delay (``control.pade``) and, for
  theta = 0, the exact LTI loop (``control.tf``/``control.feedback``);
* closed-form facts (final values, linearity, sign symmetry, the plant equation).
"""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from functools import cache

import control as ct
import numpy as np
import pytest
from oracles import mos_reference

from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import ACCURACY, Response, simulate, simulate_pade
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.plants import FOPTD

PAPER = FOPTD(1.0, 1.0, 0.3)


def _xfail(reason: str, raises: type[BaseException] = AssertionError):
    """A known library bug: the test must keep failing until it is fixed (strict)."""
    return pytest.mark.xfail(strict=True, raises=raises, reason=reason)
ZN = dict(kp=3.5341, ki=6.5301, kd=0.4782)  # paper Case 2 (exact-delay Z-N PID)


# the cases: (plant, pid, scenario, horizon)
CASES = {
    "paper-PID-tf0.01": (PAPER, PID(**ZN, tf=0.01), "setpoint", 10.0),
    "paper-PID-tf0.001": (PAPER, PID(**ZN, tf=0.001), "setpoint", 10.0),
    "paper-PID-tf0.05": (PAPER, PID(**ZN, tf=0.05), "setpoint", 10.0),
    "paper-SIMC-PI": (PAPER, PID(1.67, 1.67), "setpoint", 10.0),
    "paper-P": (PAPER, PID(2.9451), "setpoint", 15.0),
    "paper-PID-disturbance": (PAPER, PID(**ZN, tf=0.01), "disturbance", 10.0),
    "paper-PI-disturbance": (PAPER, PID(1.67, 1.67), "disturbance", 15.0),
    "paper-weights-b0.5-c0": (PAPER, PID(**ZN, tf=0.01, b=0.5, c=0.0), "setpoint", 10.0),
    "lag-0.05-PI": (FOPTD(1.0, 10.0, 0.5), PID(10.0, 2.5), "setpoint", 40.0),
    "lag-0.05-PID": (FOPTD(1.0, 10.0, 0.5), PID.from_series(10.0, 4.0, 0.5 / 3, tf=0.02),
                     "setpoint", 40.0),
    "balanced-PI": (FOPTD(1.0, 1.0, 1.0), PID(0.5, 0.5), "setpoint", 30.0),
    "delay-5-PID": (FOPTD(1.0, 1.0, 5.0), PID(0.3, 0.1, 0.1, tf=0.1), "setpoint", 120.0),
    "delay-5-PID-disturbance": (FOPTD(1.0, 1.0, 5.0), PID(0.3, 0.1, 0.1, tf=0.1),
                                "disturbance", 120.0),
    "delay-10-PI": (FOPTD(1.0, 1.0, 10.0), PID(0.2167, 0.05), "setpoint", 250.0),
    "reverse-acting": (FOPTD(-2.0, 3.0, 0.6), PID(-0.8, -0.3, -0.4, tf=0.05), "setpoint", 30.0),
}

FAST_FILTER_BUG = ("BUG: tf << default step: the graded nodes stop at the uniform step h "
                   "while the filter mode kd/tf e^(-t/tf) is not yet negligible (t = h ~ 10 tf), "
                   "so the Hermite interpolant of the delayed input is off; y errors ~1e-3, not "
                   "reduced (even increased) by halving the step")
TV_BUG = ("BUG/doubt: tv_u (total variation of the *samples* of u) converges only like h^2 "
          "when tf ~ step: halving the step changes it by 0.17-0.2 %, against ACCURACY")


def _default_step(plant: FOPTD, horizon: float) -> float:
    """The documented default: min(theta, tau)/30, at most max(horizon, theta)/400."""
    return min(min(plant.theta, plant.tau) / 30.0, max(horizon, plant.theta) / 400.0)


@cache
def _pair(name: str):
    plant, pid, scenario, horizon = CASES[name]
    h = _default_step(plant, horizon)
    r1 = simulate(plant, pid, horizon, scenario=scenario)
    r2 = simulate(plant, pid, horizon, scenario=scenario, step=h / 2)
    return r1, r2


# --------------------------------------------------------------------------- (a) convergence
def _changed(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return not (math.isnan(a) and math.isnan(b))
    if math.isinf(a) or math.isinf(b):
        return a != b
    return abs(a - b) > 1e-3 * abs(b) and abs(a - b) > 1e-4


@pytest.mark.parametrize(
    "name",
    CASES,
)
def test_halving_the_step_changes_metrics_by_less_than_accuracy(name: str) -> None:
    """ACCURACY: halving the step changes each metric by < 0.1 % (1e-4 absolute near 0)."""
    assert "0.1 %" in ACCURACY
    m1, m2 = (step_metrics(r).as_dict() for r in _pair(name))
    bad = {k: (m1[k], m2[k]) for k in m1 if k != "tv_u" and _changed(m1[k], m2[k])}
    assert not bad


@pytest.mark.parametrize(
    "name",
    CASES,
)
def test_halving_the_step_changes_tv_u_by_less_than_accuracy(name: str) -> None:
    m1, m2 = (step_metrics(r) for r in _pair(name))
    assert not _changed(m1.tv_u, m2.tv_u)


# --------------------------------------------------------------------------- (b) second simulator
REF_CASES = ["paper-PID-tf0.01", "paper-PID-tf0.001", "paper-PID-tf0.05", "paper-SIMC-PI",
             "paper-P", "paper-PID-disturbance", "paper-weights-b0.5-c0", "lag-0.05-PI",
             "lag-0.05-PID", "delay-5-PID-disturbance", "delay-10-PI", "reverse-acting"]


@cache
def _reference(name: str, horizon: float):
    plant, pid, scenario, _ = CASES[name]
    times = np.linspace(0.0, horizon, 31)[1:] * 0.9973  # off the delay-interval joints
    return times, mos_reference(plant, pid, horizon, scenario=scenario)(times)


def _ref_horizon(name: str) -> float:
    plant = CASES[name][0]
    return 12 * plant.theta if plant.theta < 1 else 6 * plant.theta


@pytest.mark.parametrize(
    "name",
    REF_CASES,
)
def test_default_grid_matches_method_of_steps_reference(name: str, sample) -> None:
    """Default grid. Tolerance: 5e-4 where tf <= step (the fast filter mode is interpolated
    on the delayed input; 5e-4 is ACCURACY's 0.1 % of the peak ~1.5), 1e-5 otherwise."""
    plant, pid, scenario, _ = CASES[name]
    H = _ref_horizon(name)
    times, y_ref = _reference(name, H)
    r = simulate(plant, pid, H, scenario=scenario)
    fast = pid.kd != 0 and pid.tf <= 1.5 * _default_step(plant, H)
    assert np.max(np.abs(sample(r, times) - y_ref)) < (5e-4 if fast else 1e-5)


@pytest.mark.parametrize(
    "name",
    ["paper-PID-tf0.01", "paper-PID-tf0.001", "lag-0.05-PID", "reverse-acting"],
)
def test_quarter_step_converges_to_the_reference(name: str, sample) -> None:
    plant, pid, scenario, _ = CASES[name]
    H = _ref_horizon(name)
    times, y_ref = _reference(name, H)
    r = simulate(plant, pid, H, scenario=scenario, step=_default_step(plant, H) / 4)
    assert np.max(np.abs(sample(r, times) - y_ref)) < 2e-5


def test_filter_error_decreases_when_the_step_is_refined(sample) -> None:
    """tf = 0.01 = default step: the graded nodes resolve the filter mode, so the error is
    already ~1e-5 at the default step and keeps falling when the step is refined
    (observed 7e-6, 2.3e-6, 4.5e-7 against the LSODA reference)."""
    plant, pid, scenario, _ = CASES["paper-PID-tf0.01"]
    times, y_ref = _reference("paper-PID-tf0.01", 3.6)
    errs = [np.max(np.abs(sample(simulate(plant, pid, 3.6, step=h), times) - y_ref))
            for h in (0.01, 0.005, 0.0025)]
    assert errs[0] < 2e-5
    assert errs[1] < errs[0] and errs[2] < errs[1] / 2


# --------------------------------------------------------------------------- (c) Padé oracle
def _ct_setpoint_response(plant: FOPTD, pid: PID, order: int, t: np.ndarray, ct_loop):
    return ct.step_response(ct_loop(plant, pid, order).Ryw, T=t).outputs


def test_exact_response_is_the_limit_of_high_order_pade_loops(ct_loop) -> None:
    """PI with b = 0 (no proportional kick: u is continuous, the Padé step of the delay has
    no Gibbs ringing): python-control's Padé(n) loop -> optune's exact response, error
    decreasing with n and < 1e-3 at n = 10."""
    pid = PID(1.67, 1.67, b=0.0)
    t = np.linspace(0.0, 8.0, 801)
    r = simulate(PAPER, pid, 8.0, step=0.002)
    y = np.interp(t, r.t, r.y)
    errs = [np.max(np.abs(_ct_setpoint_response(PAPER, pid, n, t, ct_loop) - y))
            for n in (4, 6, 8, 10)]
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False))
    assert errs[-1] < 1e-3


@pytest.mark.parametrize("pid", [PID(1.67, 1.67), PID(**ZN, tf=0.05)], ids=["PI", "PID-tf0.05"])
def test_exact_response_matches_pade10_after_the_transient(pid: PID, ct_loop, sample) -> None:
    """With a setpoint kick the Padé step rings near t = theta; after t = 1 s (3 theta)
    the order-10 loop is within 1e-3 of the exact delay (observed 2e-4 and 1e-6)."""
    t = np.linspace(1.0, 8.0, 701)
    r = simulate(PAPER, pid, 8.0)
    y = _ct_setpoint_response(PAPER, pid, 10, np.linspace(0.0, 8.0, 8001), ct_loop)[1000::10]
    assert np.max(np.abs(sample(r, t) - y)) < 1e-3


# --------------------------------------------------------------------------- (d) theta = 0
THETA0 = [PID(2.0), PID(2.0, 3.0), PID(2.0, 3.0, 0.4), PID(2.0, 3.0, 0.4, tf=0.05),
          PID(2.0, 3.0, 0.4, tf=0.05, b=0.3, c=0.5), PID(-1.0, -0.5)]


@pytest.mark.parametrize("pid", THETA0, ids=["P", "PI", "PID-ideal", "PIDf", "weights", "neg"])
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_no_delay_matches_lti_closed_loop(pid: PID, scenario: str, ct_loop) -> None:
    plant = FOPTD(1.5, 2.0, 0.0) if pid.kp > 0 else FOPTD(-1.5, 2.0, 0.0)
    r = simulate(plant, pid, 8.0, scenario=scenario, step=0.01)
    loop = ct_loop(plant, pid, 1)  # theta = 0: no Padé factor
    sys_ = loop.Ryw if scenario == "setpoint" else loop.Gd
    y = ct.step_response(sys_, T=r.t).outputs
    assert r.model == "exact-delay"
    assert np.max(np.abs(r.y - y)) < 1e-9


SUBPROCESS_DEFAULT_STEP = textwrap.dedent("""
    import resource, sys
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
    from optune import FOPTD, PID, simulate, simulate_pade
    r = simulate(FOPTD(1.0, 1.0, 0.0), PID(1.0, 1.0))
    r2 = simulate_pade(FOPTD(1.0, 1.0, 0.0), PID(1.0, 1.0))
    print(r.t.size, r2.t.size)
""")


def test_no_delay_with_default_step_works() -> None:
    # run in a child with a 3 GiB address-space cap, so that the bug cannot exhaust memory
    out = subprocess.run([sys.executable, "-c", SUBPROCESS_DEFAULT_STEP], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-300:]
    n1, n2 = map(int, out.stdout.split())
    assert n1 < 10**6 and n2 < 10**6


# --------------------------------------------------------------------------- (e) neutral case
def _jumps(r: Response, theta: float, horizon: float) -> np.ndarray:
    """y(j theta+) - y(j theta-) for j = 1.. from the left/right samples at each joint."""
    out = []
    for j in range(1, int(round(horizon / theta))):
        tj = j * theta
        idx = np.nonzero(np.abs(r.t - tj) < 1e-9)[0]
        assert idx.size == 2, (tj, r.t[idx])
        out.append(r.y[idx[1]] - r.y[idx[0]])
    return np.array(out)


def test_neutral_case_jumps_match_the_papers_case2() -> None:
    """Ideal derivative, c = 1, paper Case 2 gains: y jumps at t = 0.3 by k kd/tau = 0.4782,
    then by rho = -kd k/tau = -0.4782 times the previous jump at 0.6, 0.9, ..."""
    r = simulate(PAPER, PID(**ZN), 3.0)
    jumps = _jumps(r, 0.3, 3.0)
    rho = -0.4782
    expected = 0.4782 * rho ** np.arange(jumps.size)
    assert np.allclose(jumps, expected, rtol=1e-9, atol=1e-12)
    assert r.impulses[0] == (0.0, pytest.approx(0.4782))
    w = [wt for _, wt in r.impulses]
    assert np.allclose(np.array(w[1:6]) / np.array(w[:5]), rho, rtol=1e-12)
    assert [tt for tt, _ in r.impulses[:4]] == pytest.approx([0.0, 0.3, 0.6, 0.9])


def test_neutral_case_between_jumps_matches_reference(sample) -> None:
    plant, pid = PAPER, PID(**ZN)
    times = np.linspace(0.0, 3.6, 31)[1:] * 0.9973
    y_ref = mos_reference(plant, pid, 3.6)(times)
    r = simulate(plant, pid, 3.6)
    assert np.max(np.abs(sample(r, times) - y_ref)) < 1e-6


@pytest.mark.parametrize("scenario, c", [("setpoint", 0.0), ("disturbance", 1.0)])
def test_neutral_case_without_impulse_has_continuous_y(scenario: str, c: float, sample) -> None:
    """Derivative on the measurement (c = 0) or a load step: no impulse, y continuous."""
    pid = PID(**ZN, c=c, b=0.5)
    r = simulate(PAPER, pid, 3.0, scenario=scenario)
    assert r.impulses == ()
    assert np.max(np.abs(_jumps(r, 0.3, 3.0))) < 1e-12
    times = np.linspace(0.0, 3.0, 31)[1:] * 0.9973
    y_ref = mos_reference(PAPER, pid, 3.0, scenario=scenario)(times)
    assert np.max(np.abs(sample(r, times) - y_ref)) < 1e-6


@pytest.mark.parametrize("tf", [0.05, 0.01])
def test_derivative_filter_makes_y_continuous(tf: float) -> None:
    r = simulate(PAPER, PID(**ZN, tf=tf), 3.0)
    assert r.impulses == ()
    assert np.max(np.abs(_jumps(r, 0.3, 3.0))) < 1e-12
    assert np.all(np.isfinite(r.u)) and np.max(np.abs(r.u)) <= 3.5341 + 0.4782 / tf + 1e-9


def test_neutral_loop_with_rho_above_one_has_growing_jumps() -> None:
    """|rho| = kd k/tau = 1.2 >= 1: the jumps grow geometrically (unstable for any gains)."""
    r = simulate(PAPER, PID(1.0, 0.5, 1.2), 3.0)
    jumps = _jumps(r, 0.3, 3.0)
    assert np.allclose(jumps[1:] / jumps[:-1], -1.2, rtol=1e-9)
    assert abs(jumps[-1]) > abs(jumps[0]) * 1.2 ** 8 * 0.99


@pytest.mark.parametrize("theta", [0.3, 0.7, 1.0 / 3.0])
def test_time_grid_is_non_decreasing_with_exact_duplicates(theta: float) -> None:
    r = simulate(FOPTD(1.0, 1.0, theta), PID(1.0, 1.0), 30 * theta)
    dt = np.diff(r.t)
    assert np.all(dt >= 0.0)
    assert np.all((dt == 0.0) | (dt > 1e-9))


# --------------------------------------------------------------------------- (f) steady state
def test_integral_action_gives_unit_steady_state() -> None:
    r = simulate(PAPER, PID(1.67, 1.67), 30.0)
    assert r.y_final == 1.0
    assert r.y[-1] == pytest.approx(1.0, abs=1e-6)
    assert step_metrics(r).ess == 0.0


@pytest.mark.parametrize("kp, b", [(2.9451, 1.0), (1.0, 1.0), (2.0, 0.5), (-0.4, 1.0)])
def test_p_only_final_value(kp: float, b: float) -> None:
    """y_final = k kp b/(1 + k kp) for a unit setpoint step."""
    plant = FOPTD(1.5, 1.0, 0.3)
    expected = 1.5 * kp * b / (1 + 1.5 * kp)
    r = simulate(plant, PID(kp, b=b), 60.0)
    assert r.y_final == pytest.approx(expected, rel=1e-14)
    assert r.y[-1] == pytest.approx(expected, abs=1e-6)
    assert step_metrics(r).ess == pytest.approx(1.0 - expected, rel=1e-12)


def test_disturbance_is_rejected_with_integral_action() -> None:
    r = simulate(PAPER, PID(1.67, 1.67), 30.0, scenario="disturbance")
    assert r.y_final == 0.0 and r.r == 0.0 and r.d == 1.0
    assert abs(r.y[-1]) < 1e-6
    assert np.max(r.y) > 0.3  # the load is felt before it is rejected
    assert np.all(r.y[r.t <= 0.3] == 0.0)  # ... but only after the delay


def test_p_only_disturbance_offset() -> None:
    plant, kp = FOPTD(2.0, 1.0, 0.3), 1.2
    r = simulate(plant, PID(kp), 60.0, scenario="disturbance", size=0.5)
    expected = 2.0 * 0.5 / (1 + 2.0 * kp)
    assert r.y_final == pytest.approx(expected, rel=1e-14)
    assert r.y[-1] == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("scenario, sign", [("setpoint", 1.0), ("disturbance", -1.0)])
def test_reverse_acting_plant_with_negated_gains(scenario: str, sign: float) -> None:
    """k -> -k with C -> -C leaves C G unchanged: same y for a setpoint step, and -y for a
    load step (y_d = G/(1 + C G))."""
    direct = simulate(FOPTD(2.0, 3.0, 0.6), PID(0.8, 0.3, 0.4, tf=0.05, b=0.7), 20.0,
                      scenario=scenario)
    rev = simulate(FOPTD(-2.0, 3.0, 0.6), PID(-0.8, -0.3, -0.4, tf=0.05, b=0.7), 20.0,
                   scenario=scenario)
    assert np.array_equal(direct.t, rev.t)
    assert np.allclose(rev.y, sign * direct.y, rtol=0, atol=1e-12)
    assert np.allclose(rev.u, -sign * direct.u, rtol=0, atol=1e-10)


@pytest.mark.parametrize("size", [2.0, -0.5])
def test_response_is_linear_in_the_step_size(size: float) -> None:
    pid = PID(**ZN, tf=0.01)
    r1 = simulate(PAPER, pid, 5.0)
    r2 = simulate(PAPER, pid, 5.0, size=size)
    assert np.allclose(r2.y, size * r1.y, atol=1e-12) and r2.r == size
    assert r2.y_final == pytest.approx(size)


# --------------------------------------------------------------------------- internal consistency
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_plant_equation_holds_on_the_grid(scenario: str) -> None:
    """tau dy/dt + y = k (u + d)(t - theta); the node pattern repeats every interval, so
    t - theta is a grid time of the previous interval."""
    plant, pid = FOPTD(2.0, 1.5, 0.4), PID(0.6, 0.5, 0.1, tf=0.05)
    r = simulate(plant, pid, 4.0, scenario=scenario)
    d = 1.0 if scenario == "disturbance" else 0.0
    # right limits at the start of each interval: the first of a (near-)duplicate pair
    # belongs to the previous interval, so take intervals as blocks between joints
    lhs = plant.tau * r.dy + r.y
    checked = 0
    for i in range(r.t.size):
        ti = r.t[i]
        if ti <= plant.theta + 1e-9 or ti >= 4.0 - 1e-9:
            continue
        j = np.nonzero(np.abs(r.t - (ti - plant.theta)) < 1e-9)[0]
        if j.size != 1:
            continue  # a joint: left and right limits differ
        assert lhs[i] == pytest.approx(plant.k * (r.u[j[0]] + d), abs=1e-9)
        checked += 1
    assert checked > 300


def test_pi_control_law_holds() -> None:
    """u = kp (b r - y) + ki int (r - y): integrate e by the trapezoid rule on the fine grid."""
    pid = PID(1.67, 1.67, b=0.6)
    r = simulate(PAPER, pid, 6.0, step=0.001)
    e = r.r - r.y
    integ = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(r.t) * (e[1:] + e[:-1]))])
    u = pid.kp * (pid.b * r.r - r.y) + pid.ki * integ
    assert np.max(np.abs(u - r.u)) < 1e-6


def test_dy_is_the_derivative_of_y(sample) -> None:
    r = simulate(PAPER, PID(1.67, 1.67), 6.0)
    ts = np.linspace(0.4, 5.9, 50)
    h = 1e-5
    num = (sample(r, ts + h) - sample(r, ts - h)) / (2 * h)
    ref = np.interp(ts, r.t, r.dy)
    assert np.allclose(num, ref, atol=2e-3)


def test_response_shape_and_labels() -> None:
    r = simulate(PAPER, PID(1.0, 1.0), 2.05)
    assert r.t[0] == 0.0 and r.t[-1] == pytest.approx(2.05, abs=1e-12)
    assert r.t.size == r.y.size == r.dy.size == r.u.size
    assert r.y[0] == 0.0 and r.model == "exact-delay" and r.scenario == "setpoint"
    assert np.allclose(r.e, 1.0 - r.y)
    p = simulate_pade(PAPER, PID(1.0, 1.0), 4, 2.0)
    assert p.model == "pade-4" and p.t[-1] == pytest.approx(2.0)


def test_horizon_shorter_than_the_delay_gives_zero_output() -> None:
    r = simulate(PAPER, PID(1.0, 1.0), 0.1)
    assert r.t[-1] == pytest.approx(0.1) and np.all(r.y == 0.0)
    assert np.allclose(r.u, 1.0 + r.t, atol=1e-12)  # kp + ki t while y = 0


# --------------------------------------------------------------------------- (g) bad inputs
@pytest.mark.parametrize("func", [simulate, simulate_pade], ids=["exact", "pade"])
@pytest.mark.parametrize(
    "kwargs, field",
    [(dict(horizon=0.0), "horizon"), (dict(horizon=-1.0), "horizon"),
     (dict(horizon=float("nan")), "horizon"), (dict(horizon=float("inf")), "horizon"),
     (dict(horizon="10"), "horizon"), (dict(horizon=True), "horizon"),
     (dict(horizon=[10.0]), "horizon"), (dict(horizon=1j), "horizon"),
     (dict(horizon=5.0, scenario="ramp"), "scenario"),
     (dict(horizon=5.0, scenario="Setpoint"), "scenario"),
     (dict(horizon=5.0, size=float("nan")), "size"), (dict(horizon=5.0, size=math.inf), "size"),
     (dict(horizon=5.0, size=0.0), "size"), (dict(horizon=5.0, size="1"), "size"),
     (dict(horizon=5.0, size=True), "size")],
)
def test_bad_inputs_raise_naming_the_field(func, kwargs: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=rf"^{field}: ") as exc:
        func(PAPER, PID(1.0, 1.0), **kwargs)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "kwargs, field",
    [(dict(horizon="10"), "horizon"), (dict(horizon=float("nan")), "horizon"),
     (dict(horizon=5.0, size=float("nan")), "size"), (dict(horizon=5.0, size=0), "size"),
     (dict(horizon=5.0, step="0.01"), "step"), (dict(horizon=5.0, step=math.inf), "step")],
)
def test_sensitivity_rejects_bad_inputs_naming_the_field(kwargs: dict, field: str) -> None:
    from optune.analysis.simulation import simulate_sensitivity

    with pytest.raises(ParameterError, match=rf"^{field}: "):
        simulate_sensitivity(PAPER, PID(1.0, 1.0), ("kp", "ki"), **kwargs)


def test_numpy_scalars_are_real_numbers() -> None:
    r = simulate(PAPER, PID(1.0, 1.0), np.float64(5.0), size=np.int64(2), step=np.float32(0.01))
    assert r.t[-1] == pytest.approx(5.0) and r.r == 2.0


@pytest.mark.parametrize("step", [0.0, -0.01, float("nan"), math.inf, "0.01", True])
def test_bad_step_is_rejected(step: float) -> None:
    with pytest.raises(ParameterError, match=r"^step: must be > 0"):
        simulate(PAPER, PID(1.0, 1.0), 5.0, step=step)


@pytest.mark.parametrize("func", [simulate, simulate_pade], ids=["exact", "pade"])
def test_wrong_types_are_rejected(func) -> None:
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD"):
        func((1.0, 1.0, 0.3), PID(1.0), horizon=5.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"^pid: must be a PID"):
        func(PAPER, {"kp": 1.0}, horizon=5.0)  # type: ignore[arg-type]


@pytest.mark.parametrize("func", [simulate, simulate_pade], ids=["exact", "pade"])
def test_wrong_plant_type_with_default_horizon(func) -> None:
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD"):
        func((1.0, 1.0, 0.3), PID(1.0))  # type: ignore[arg-type]


def _stepwise(A: np.ndarray, B: np.ndarray, t: np.ndarray) -> np.ndarray:
    """z_(i+1) = e^(Ah) z_i + int_0^h e^(As) ds B, one step at a time (this file's own
    recursion, on the simulator's own exponential: the test is about the recursion)."""
    from optune.analysis.simulation import _expm_schur

    nz = A.shape[0]
    h = t[1] - t[0]
    M = np.zeros((nz + 1, nz + 1))
    M[:nz, :nz], M[:nz, nz] = A * h, B * h
    E = _expm_schur(M)
    Z = np.zeros((t.size, nz))
    for i in range(1, t.size):
        Z[i] = E[:nz, :nz] @ Z[i - 1] + E[:nz, nz]
    return Z


@pytest.mark.parametrize("order", [1, 2, 6, 12])
@pytest.mark.parametrize("pid", [PID(kp=2.6, ki=2.31, kd=0.288, tf=0.01), PID(kp=0.5, ki=0.5),
                                 PID(kp=4.6, ki=11.2, kd=0.47, tf=0.01)])
@pytest.mark.parametrize("plant", [FOPTD(1.0, 1.0, 0.3), FOPTD(2.0, 10.0, 0.5),
                                   FOPTD(1.0, 1.0, 5.0)])
def test_blocked_lti_recursion_matches_the_step_by_step_one(order, pid, plant) -> None:
    """The Padé-loop simulator's blocked recursion (used where the powers of e^(Ah) do
    not grow) gives the step-by-step recursion's states; unstable loops included."""
    from optune.analysis.simulation import _lti_response
    from optune.model.loop import pade_loop

    loop = pade_loop(plant, pid, order)
    t = np.linspace(0.0, 10.0 * (plant.tau + plant.theta), 1001)
    B = loop.B[:, 0]
    Z, dZ = _lti_response(loop.A, B, loop.C, loop.D, t)
    ref = _stepwise(loop.A, B, t)
    scale = max(float(np.max(np.abs(ref))), 1e-300)
    assert np.max(np.abs(Z - ref)) <= 1e-12 * scale
    np.testing.assert_allclose(dZ, ref @ loop.A.T + B, rtol=0, atol=1e-9 * max(
        float(np.max(np.abs(dZ))), 1e-300))


def test_paper_pade_loop_takes_the_blocked_path_and_agrees(monkeypatch) -> None:
    """For the tuned paper loop the powers of e^(Ah) stay below the growth bound (so the
    blocked recursion is the one used), and forcing the step-by-step path changes the
    response by rounding only."""
    import importlib

    from scipy.linalg import expm

    sim = importlib.import_module("optune.analysis.simulation")
    plant, pid = FOPTD(1.0, 1.0, 0.3), PID(kp=2.6, ki=2.31, kd=0.288, tf=0.01)
    fast = simulate_pade(plant, pid, 2, 10.0)
    from optune.model.loop import pade_loop

    A = pade_loop(plant, pid, 2).A
    Phi = expm(A * (fast.t[1] - fast.t[0]))
    growth = max(np.linalg.norm(np.linalg.matrix_power(Phi, j))   # Frobenius
                 for j in range(sim.LTI_BLOCK + 1))
    assert growth <= sim.LTI_GROWTH_MAX
    monkeypatch.setattr(sim, "LTI_GROWTH_MAX", 0.0)
    slow = simulate_pade(plant, pid, 2, 10.0)
    np.testing.assert_allclose(fast.y, slow.y, rtol=0, atol=1e-13)
    np.testing.assert_allclose(fast.u, slow.u, rtol=0, atol=1e-10 * np.max(np.abs(slow.u)))


# --------------------------------------------------------------------------- (h) work limits
def _sim_module():
    import importlib

    return importlib.import_module("optune.analysis.simulation")


def _one_line_error(func, *args, **kwargs) -> str:
    with pytest.raises(ParameterError) as exc:
        func(*args, **kwargs)
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("which", ["simulate", "sensitivity", "pade"])
def test_tiny_step_is_refused_before_allocating(which: str) -> None:
    """Issue #10: step = 1e-7 on the paper plant tried to allocate 589 TiB. It is refused up
    front (an allocation that size would be a MemoryError, not a ParameterError), naming
    the step, the limit and a step that fits."""
    sim = _sim_module()
    pid = PID(**ZN, tf=0.01)
    if which == "simulate":
        msg = _one_line_error(simulate, PAPER, pid, 10.0, step=1e-7)
    elif which == "sensitivity":
        msg = _one_line_error(sim.simulate_sensitivity, PAPER, pid, ("kp", "ki", "kd"), 10.0,
                              step=1e-7)
    else:
        msg = _one_line_error(simulate_pade, PAPER, pid, 2, 10.0, step=1e-7)
    assert msg.startswith("step: 1e-07 s ") and f"above the limit of {sim.MAX_SAMPLES:,}" in msg
    suggested = float(msg.split("use a step >= ")[1].split(" s")[0])
    # the suggested step is within the limits (checked by the simulator's own node builder)
    order = 2 if which == "pade" else None
    size = sim.check_work(PAPER, pid, 10.0, step=suggested, n_gains=3 if order is None else 0,
                          pade_order=order)
    assert size.samples <= sim.MAX_SAMPLES


@pytest.mark.parametrize("horizon", [1e4, 1e6])
def test_huge_horizon_is_refused_naming_horizon_and_a_horizon_that_works(horizon) -> None:
    sim = _sim_module()
    pid = PID(**ZN, tf=0.01)
    msg = _one_line_error(simulate, PAPER, pid, horizon)
    assert msg.startswith(f"horizon: {horizon:g} s at a step of 0.01 s needs ")
    assert f"above the limit of {sim.MAX_SAMPLES:,}" in msg
    h_max = float(msg.split("use a horizon <= ")[1].split(" s")[0])
    r = simulate(PAPER, pid, h_max)              # the suggestion is honest
    assert len(r.t) <= sim.MAX_SAMPLES + 1 and np.all(np.isfinite(r.y))
    with pytest.raises(ParameterError, match=r"^horizon: .* above the limit"):
        sim.simulate_sensitivity(PAPER, pid, ("kp", "ki", "kd"), horizon)
    with pytest.raises(ParameterError, match=r"^horizon: .* above the limit"):
        simulate_pade(PAPER, pid, 2, horizon)
    with pytest.raises(ParameterError, match=r"^horizon: .* above the limit"):
        simulate(FOPTD(1.0, 1.0, 0.0), pid, horizon * 10)


def test_delay_dominant_plant_at_the_default_step() -> None:
    """theta/tau = 20 (~640 nodes per delay interval, dense operators) and theta/tau = 50
    (~1530, marched in blocks; refused before issue 24) work; one delay interval above
    MAX_SAMPLES nodes (theta/tau = 5e4) is refused naming the plant, and the step the
    message suggests works."""
    sim = _sim_module()
    r = simulate(FOPTD(1.0, 1.0, 20.0), PID(0.2, 0.05), 60.0)
    assert np.all(np.isfinite(r.y))
    r = simulate(FOPTD(1.0, 1.0, 50.0), PID(0.2, 0.005), 300.0)
    assert np.all(np.isfinite(r.y))
    assert sim.simulation_size(FOPTD(1.0, 1.0, 50.0), None, 300.0).interval_nodes \
        > sim.DENSE_INTERVAL_NODES
    msg = _one_line_error(simulate, FOPTD(1.0, 1.0, 5e4), PID(0.1, 0.05))
    assert msg.startswith("plant: theta/tau = 5e+04 ") and "nodes per delay interval" in msg
    assert f"above the limit of {sim.MAX_SAMPLES:,} samples" in msg
    step = float(msg.split("calling the simulator, a step >= ")[1].split(" s")[0])
    assert sim.check_work(FOPTD(1.0, 1.0, 5e4), None, step=step,
                          n_gains=3).samples <= sim.MAX_SAMPLES


@pytest.mark.parametrize("name", list(CASES) + ["paper-ideal-PID"])
def test_the_blocked_march_of_an_foptd_is_the_dense_one_to_rounding(
        name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 24: a delay interval longer than the dense operators take is marched in
    blocks with the same nodes and one-step maps. Forced onto every FOPTD case (and the
    ideal derivative's recurrent jumps and impulses), the blocked march gives the dense
    one's response to rounding (observed <= 2e-14 of the scale) at the same times."""
    from collections import OrderedDict

    sim = _sim_module()
    plant, pid, scenario, horizon = CASES.get(name, (PAPER, PID(**ZN), "setpoint", 10.0))
    dense = simulate(plant, pid, horizon, scenario=scenario)
    monkeypatch.setattr(sim, "dense_interval", lambda n1, nz: False)
    monkeypatch.setattr(sim, "_LOOP_CACHE", OrderedDict())
    blocked = simulate(plant, pid, horizon, scenario=scenario)
    np.testing.assert_array_equal(blocked.t, dense.t)
    assert len(blocked.impulses) == len(dense.impulses)
    for (ta, wa), (tb, wb) in zip(blocked.impulses, dense.impulses, strict=True):
        assert ta == tb and wa == pytest.approx(wb, rel=1e-12)
    for a, b in ((blocked.y, dense.y), (blocked.dy, dense.dy), (blocked.u, dense.u)):
        assert np.max(np.abs(a - b)) < 1e-12 * max(1.0, float(np.max(np.abs(b))))


def test_a_delay_of_50_tau_matches_the_method_of_steps() -> None:
    """Issue 24 item 18 on an FOPTD: theta/tau = 50 (refused before: 1533 nodes per
    delay interval) against tests/oracles.py's LSODA method of steps."""
    plant, pid = FOPTD(1.0, 1.0, 50.0), PID(0.193222, 0.0123428)
    r = simulate(plant, pid, 500.0)
    t = np.linspace(1.0, 499.0, 61) * 0.9973
    y = mos_reference(plant, pid, 500.0)(t)
    assert np.max(np.abs(r.y_at(t) - y)) < 1e-5


def test_a_300_s_horizon_works() -> None:
    from optune.analysis.simulation import simulate_sensitivity

    pid = PID(**ZN, tf=0.01)
    r = simulate(PAPER, pid, 300.0)
    assert r.t[-1] == pytest.approx(300.0) and abs(r.y[-1] - 1.0) < 1e-9
    m = step_metrics(r)
    assert math.isfinite(m.itae) and m.settling_time < 10.0
    rs, sens = simulate_sensitivity(PAPER, pid, ("kp", "ki", "kd"), 300.0)
    np.testing.assert_allclose(rs.y, r.y, rtol=0, atol=1e-12)
    assert sens.dy.shape == (r.t.size, 3) and np.all(np.isfinite(sens.dy))


def test_tf_1e9_still_works() -> None:
    """A derivative filter far below the step is simulated (no refusal, no warning): the
    graded nodes add a few dozen nodes per interval, far below the limit."""
    import warnings

    sim = _sim_module()
    pid = PID(kp=2.6, ki=2.31, kd=0.288, tf=1e-9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = simulate(PAPER, pid, 10.0)
    assert np.all(np.isfinite(r.y)) and r.t[-1] == pytest.approx(10.0)
    size = sim.check_work(PAPER, pid, 10.0, n_gains=3)
    assert size.interval_nodes < sim.DENSE_INTERVAL_NODES / 10
    assert len(r.t) <= size.samples + 1


@pytest.mark.parametrize("gains", [dict(kp=2.6, ki=2.31, kd=0.288), ZN,
                                   dict(kp=1.0, ki=0.5, kd=0.8)], ids=["tuned", "zn", "rho0.8"])
@pytest.mark.parametrize("tf, tol", [(1e-7, 1e-4), (1e-9, 3e-3)])
def test_tiny_filter_is_close_to_the_ideal_derivative(gains: dict, tf: float, tol: float) -> None:
    """tf << step: the kick returns every delay interval, each time filtered once more, so
    the fast transient at an interval start spreads over many tf (|rho| = 0.29..0.8 here).
    The graded nodes cover it (they stopped at 30 tf before: errors of 0.04 at tf = 1e-7
    and ~400 at tf = 1e-9 on the tuned PID). Between the joints the response is then the
    ideal-derivative (neutral) one up to O(tf) and rounding (~kd eps / tf^2 in du/dt)."""
    times = np.array([0.45, 0.75, 1.05, 1.35, 2.05, 3.05, 5.05, 9.05, 14.05, 19.05])
    ideal = simulate(PAPER, PID(**gains), 20.0).y_at(times)
    fast = simulate(PAPER, PID(**gains, tf=tf), 20.0).y_at(times)
    assert np.max(np.abs(fast - ideal)) < tol


@_xfail("rounding: du/dt is formed from the state derivatives, which cancel to ~kd eps/tf^2 "
        "(~3e5 at tf = 1e-12); far below any physical filter, but not refused")
def test_a_filter_of_1e_12_s_is_close_to_the_ideal_derivative() -> None:
    gains = dict(kp=2.6, ki=2.31, kd=0.288)
    times = np.array([0.45, 1.05, 2.05, 5.05, 9.05])
    ideal = simulate(PAPER, PID(**gains), 10.0).y_at(times)
    fast = simulate(PAPER, PID(**gains, tf=1e-12), 10.0).y_at(times)
    assert np.max(np.abs(fast - ideal)) < 1e-2


def test_horizon_shorter_than_a_tenth_of_the_delay_is_cheap() -> None:
    """y = 0 before theta: a tiny horizon no longer refines every delay interval to
    horizon/400 (1e-9 s would be 1e8 nodes per interval)."""
    sim = _sim_module()
    for h in (1e-9, 1e-3):
        r = simulate(PAPER, PID(1.0, 1.0), h)
        assert r.t[-1] == pytest.approx(h) and np.all(r.y == 0.0)
        assert sim.simulation_size(PAPER, PID(1.0, 1.0), h).interval_nodes < 500


PREDICTION_CASES = {
    "paper-PID": (PAPER, PID(**ZN, tf=0.01), 10.0, None, 0),
    "paper-PID-sens": (PAPER, PID(**ZN, tf=0.01), 10.0, None, 3),
    "paper-PI-step": (PAPER, PID(1.67, 1.67), 10.0, 0.003, 0),
    "paper-tf1e-9": (PAPER, PID(**ZN, tf=1e-9), 10.0, None, 0),
    "delay-5": (FOPTD(1.0, 1.0, 5.0), PID(0.3, 0.1, 0.1, tf=0.1), 120.0, None, 2),
    "delay-20": (FOPTD(1.0, 1.0, 20.0), PID(0.2, 0.05), 100.0, None, 0),
    "lag": (FOPTD(1.0, 10.0, 0.5), PID(10.0, 2.5), 40.0, None, 0),
    "no-delay": (FOPTD(1.0, 1.0, 0.0), PID(1.0, 1.0), 10.0, None, 0),
    "no-delay-fast": (FOPTD(1.0, 1.0, 0.0), PID(20.0, 1.0, 1.0, tf=0.001), 30.0, None, 0),
}


@pytest.mark.parametrize("name", list(PREDICTION_CASES))
def test_predicted_samples_match_the_actual_simulation(name: str) -> None:
    """simulation_size against len(resp.t) of the simulation itself (the response keeps
    the computed nodes up to the horizon, plus an end node)."""
    sim = _sim_module()
    plant, pid, horizon, step, ng = PREDICTION_CASES[name]
    if ng:
        r, _ = sim.simulate_sensitivity(plant, pid, ("kp", "ki", "kd")[:ng], horizon, step=step)
    else:
        r = simulate(plant, pid, horizon, step=step)
    pred = sim.simulation_size(plant, pid, horizon, step=step, n_gains=ng)
    n = r.t.size
    assert n <= pred.samples + 1 <= 1.1 * n + 2
    assert pred.nbytes >= 8 * 4 * n                 # at least t, y, dy and u
    bound = sim.simulation_size(plant, None, horizon, step=step, n_gains=ng)
    assert bound.samples >= pred.samples            # pid=None bounds every PID
    assert bound.samples <= 1.6 * pred.samples or plant.theta == 0.0


@pytest.mark.parametrize("order", [1, 6, 12])
def test_predicted_samples_of_the_pade_grid(order: int) -> None:
    sim = _sim_module()
    pid = PID(**ZN, tf=0.01)
    r = simulate_pade(PAPER, pid, order, 30.0)
    pred = sim.simulation_size(PAPER, pid, 30.0, pade_order=order)
    assert pred.samples == r.t.size and pred.interval_nodes == 0
    assert sim.simulation_size(PAPER, None, 30.0, pade_order=order).samples >= r.t.size


def test_simulation_size_validates_its_arguments() -> None:
    sim = _sim_module()
    for kwargs, field in [(dict(horizon="10"), "horizon"), (dict(step=-1.0), "step"),
                          (dict(n_gains=4), "n_gains"), (dict(n_gains=True), "n_gains"),
                          (dict(pade_order=13), "pade_order")]:
        with pytest.raises(ParameterError, match=rf"^{field}: "):
            sim.simulation_size(PAPER, PID(1.0, 1.0), **kwargs)
    with pytest.raises(ParameterError, match=r"^pid: must be a PID or None"):
        sim.check_work(PAPER, (1.0, 1.0))
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD"):
        sim.check_work((1.0, 1.0, 0.3), None)


def test_shipped_configs_are_far_below_the_limits() -> None:
    """Every non-study config's default grids, with three sensitivity columns and with the
    highest Padé order, use a small fraction of the limits."""
    import glob
    import os

    from optune.io.config import load_config
    from optune.model.plants import default_horizon

    sim = _sim_module()
    root = os.path.join(os.path.dirname(__file__), os.pardir, os.pardir, "configs")
    paths = sorted(glob.glob(os.path.join(root, "*.yaml")))
    assert paths
    checked = 0
    for path in paths:
        cfg = load_config(path)
        if cfg.study is not None or cfg.plant.kind != "foptd":   # the sizes are FOPTD's
            continue
        plant = cfg.plant
        # an explicit horizon, or a generous stand-in for the automatic one
        horizon = cfg.objective.horizon or max(default_horizon(plant),
                                               10.0 * (plant.theta + plant.tau))
        exact = sim.check_work(plant, None, horizon, n_gains=3)
        pade = sim.check_work(plant, None, horizon, pade_order=12)
        assert exact.samples <= sim.MAX_SAMPLES / 20, path
        assert exact.interval_nodes <= sim.DENSE_INTERVAL_NODES / 4, path
        assert pade.samples <= sim.MAX_SAMPLES / 4, path
        checked += 1
    assert checked >= 5


# --------------------------------------------------------------------------- (i) unstable loops
@pytest.mark.parametrize("which", ["exact", "pade", "no-delay", "sensitivity"])
def test_an_unstable_loop_overflows_silently_into_nan(which: str) -> None:
    """kp = 20 on the paper plant is unstable; over 1000 s the response leaves the float
    range. No numpy warning; NaN from the first non-finite sample on; the samples
    before it are those of a shorter (finite) simulation on the same grid."""
    import warnings

    sim = _sim_module()
    # no delay: positive feedback (kp < 0 on k > 0) makes a real pole at +4
    pid = PID(-5.0, -1.0) if which == "no-delay" else PID(20.0, 5.0)
    plant = FOPTD(1.0, 1.0, 0.0) if which == "no-delay" else PAPER
    step = 2.0**-7          # binary: the uniform grids of both horizons coincide

    def run(h: float) -> Response:
        if which == "pade":
            return simulate_pade(plant, pid, 2, h, step=step)
        if which == "sensitivity":
            return sim.simulate_sensitivity(plant, pid, ("kp", "ki"), h, step=step)[0]
        return simulate(plant, pid, h, step=step)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = run(1000.0)
    bad = ~np.isfinite(r.y)
    assert bad.any() and np.all(np.isnan(r.y[bad]))
    first = int(np.argmax(bad))
    assert np.all(bad[first:]) and np.all(np.isnan(r.dy[first:])) and np.all(np.isnan(r.u[first:]))
    assert np.all(np.isfinite(r.y[:first]))
    short = run(math.floor(0.5 * float(r.t[first - 1]) / step) * step)
    n = short.t.size - 1
    np.testing.assert_array_equal(r.t[:n], short.t[:n])
    np.testing.assert_allclose(r.y[:n], short.y[:n], rtol=1e-12, atol=0)
