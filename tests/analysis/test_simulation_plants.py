"""The exact-delay simulator on every plant class beyond the FOPTD (issue 15).

Plants: two real lags (SOPTD), an underdamped SOPTD, an integrator (IPTD), an integrator
with a lag, a right-half-plane zero (num [-0.5, 1], den [2, 3, 1]) and a biproper
transfer function (deg num = deg den: a feedthrough D, the loop is neutral).

Oracles, all independent of the code under test:

* :func:`stacked_mos`, this file's own method of steps: the delay intervals are
  integrated *together* as one stacked ODE (interval i's states at time s + i theta, for
  s in [0, theta]), so the delayed input of interval i is interval i-1's controller
  output at the same s, computed from its states: no interpolation of a stored history.
  DOP853 at rtol 1e-11, the plant from ``scipy.signal.tf2ss`` of ``plant.rational()``;
* python-control loops with a Padé(10) delay (``control.pade``), for t well past theta,
  and the exact LTI loop for theta = 0;
* closed-form facts: final values (python-control's DC gains; u -> -d on an integrating
  plant), finite differences of the gains, the plant equation.
"""

from __future__ import annotations

import dataclasses
import math
import re
from functools import cache

import control as ct
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import tf2ss

from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import (
    check_work,
    simulate,
    simulate_pade,
    simulate_sensitivity,
    simulation_size,
    steady_input,
    steady_state,
)
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.plants import FOPTD, IPTD, SOPTD, RationalPlant, default_horizon

LAGS = SOPTD(1.0, (10.0, 2.0), delay=1.0)
UNDER = SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0)
INTEG = IPTD(0.2, 2.0)
INTEG_LAG = IPTD(0.2, 2.0, time_constant=3.0)
RHPZ = RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5)
BIPROPER = RationalPlant([0.5, 0.8, 1.0], [2.0, 3.0, 1.0], 0.5)   # D = 0.25

#: SIMC settings (Skogestad 2003, tau_c = theta): PI on the integrator, kc = 1/(k 2 theta),
#: tau_I = 8 theta; the lagged one's series PID has tau_D = the lag.
SIMC_IPTD = PID(1.0 / (0.2 * 4.0), 1.0 / (0.2 * 4.0) / 16.0)
SIMC_IPTD_LAG = PID.from_series(1.0 / (0.2 * 4.0), 16.0, 3.0, tf=0.3)
SIMC_LAGS = PID.from_series(5.0, 8.0, 2.0, tf=0.2)

# the cases: (plant, pid, scenario, horizon)
CASES = {
    "lags-PID": (LAGS, SIMC_LAGS, "setpoint", 30.0),
    "lags-PI-disturbance": (LAGS, PID(2.75, 0.25), "disturbance", 40.0),
    "under-PID": (UNDER, PID(0.8, 0.2, 1.5, tf=0.3), "setpoint", 30.0),
    "under-PID-disturbance": (UNDER, PID(0.8, 0.2, 1.5, tf=0.3), "disturbance", 30.0),
    "iptd-PI": (INTEG, SIMC_IPTD, "setpoint", 60.0),
    "iptd-PI-disturbance": (INTEG, SIMC_IPTD, "disturbance", 60.0),
    "iptd-P-disturbance": (INTEG, PID(0.5), "disturbance", 40.0),
    "iptd-lag-PID": (INTEG_LAG, SIMC_IPTD_LAG, "setpoint", 60.0),
    "iptd-lag-PI-disturbance": (INTEG_LAG, PID(0.714, 0.0255), "disturbance", 80.0),
    "rhpz-PI": (RHPZ, PID(0.5, 0.3), "setpoint", 16.0),
    "rhpz-PID-disturbance": (RHPZ, PID(0.5, 0.3, 0.1, tf=0.05), "disturbance", 16.0),
    "biproper-PID": (BIPROPER, PID(0.8, 0.5, 0.2, tf=0.2), "setpoint", 16.0),
    "biproper-PID-disturbance": (BIPROPER, PID(0.8, 0.5, 0.2, tf=0.2), "disturbance", 16.0),
    "biproper-PI-weights": (BIPROPER, PID(0.8, 0.5, b=0.5), "setpoint", 16.0),
}


# --------------------------------------------------------------------------- the oracle
def stacked_mos(plant, pid: PID, horizon: float, times: np.ndarray, *,
                scenario: str = "setpoint", rtol: float = 1e-11, atol: float = 1e-13
                ) -> np.ndarray:
    """y(times) by the method of steps with every delay interval integrated at once.

    Z_i(s) = z(s + i theta), z = [x, I, F], s in [0, theta]. On interval i the plant's
    input is w_i(s) = u_{i-1}(s) + d (0 on interval 0), and u_{i-1}(s) is the PID's
    output from Z_{i-1}(s) and w_{i-1}(s): the stacked system for Z_0..Z_j is an ODE in
    s with known initial values Z_i(0) = Z_{i-1}(theta) (from the pass before), so pass
    j integrates j + 1 intervals from s = 0. An ideal derivative (tf = 0, strictly
    proper plant only) puts an impulse a_0 = kd c r in u at t = 0; arriving at i theta it
    makes x jump by B a_(i-1), and its derivative gives the next impulse a_i =
    -kd C B a_(i-1).
    """
    num, den = plant.rational()
    A, B, C, D = tf2ss(num, den)
    B, C, D = B[:, 0], C[0], float(D[0, 0])
    n = A.shape[0]
    th = plant.theta
    kp, ki, kd, tf, b, c = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
    r0 = 1.0 if scenario == "setpoint" else 0.0
    d0 = 1.0 if scenario == "disturbance" else 0.0
    filt = kd != 0.0 and tf > 0.0
    ideal = kd != 0.0 and tf == 0.0
    assert not (ideal and D != 0.0)
    nz = n + 2
    N = math.ceil(horizon / th - 1e-12)
    imps = [kd * c * r0 if ideal else 0.0]
    for _ in range(N):
        imps.append(-kd * float(C @ B) * imps[-1])

    def outputs(Z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """w, y, u of every stacked interval (Z: (m, nz))."""
        m = Z.shape[0]
        w, y, u = np.zeros(m), np.zeros(m), np.zeros(m)
        for i in range(m):
            w[i] = 0.0 if i == 0 else u[i - 1] + d0
            x = Z[i, :n]
            y[i] = C @ x + D * w[i]
            u[i] = kp * (b * r0 - y[i]) + ki * Z[i, n]
            if filt:
                u[i] += kd / tf * (c * r0 - y[i] - Z[i, n + 1])
            elif ideal:
                u[i] -= kd * (C @ (A @ x + B * w[i]))
        return w, y, u

    def rhs(s: float, flat: np.ndarray) -> np.ndarray:
        Z = flat.reshape(-1, nz)
        w, y, _ = outputs(Z)
        dZ = np.empty_like(Z)
        dZ[:, :n] = Z[:, :n] @ A.T + np.outer(w, B)
        dZ[:, n] = r0 - y
        dZ[:, n + 1] = (c * r0 - y - Z[:, n + 1]) / tf if filt else 0.0
        return dZ.ravel()

    starts = [np.zeros(nz)]
    sol = None
    for j in range(N):
        Z0 = np.array(starts)
        Z0[1:, :n] += np.outer(imps[:j], B)        # the impulse arriving at i theta
        sol = solve_ivp(rhs, (0.0, th), Z0.ravel(), method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True)
        assert sol.success
        starts = [np.zeros(nz)] + list(sol.y[:, -1].reshape(-1, nz))
    assert sol is not None
    out = np.empty(times.size)
    for q, t in enumerate(times):
        i = min(int(t // th), N - 1)
        _, y, _ = outputs(sol.sol(t - i * th).reshape(-1, nz))
        out[q] = y[i]
    return out


def _ct_loop(plant, pid: PID, order: int, scenario: str):
    """r -> y (any setpoint weights) or d -> y, delay by Padé(order), python-control only."""
    num, den = plant.rational()
    G = ct.tf(list(num), list(den))
    if plant.theta > 0:
        G = G * ct.tf(*ct.pade(plant.theta, order))
    s = ct.tf("s")
    C = ct.tf([pid.kp], [1.0])
    Cr = ct.tf([pid.kp * pid.b], [1.0])
    if pid.ki:
        C, Cr = C + pid.ki / s, Cr + pid.ki / s
    if pid.kd:
        C = C + pid.kd * s / (pid.tf * s + 1.0)
        Cr = Cr + pid.kd * pid.c * s / (pid.tf * s + 1.0)
    Gd = ct.feedback(G, C)
    return Gd if scenario == "disturbance" else Gd * Cr


# --------------------------------------------------------------------------- (1) step halving
def _changed(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return not (math.isnan(a) and math.isnan(b))
    if math.isinf(a) or math.isinf(b):
        return a != b
    return abs(a - b) > 1e-3 * abs(b) and abs(a - b) > 1e-4


def _default_step(plant, horizon: float) -> float:
    """The documented default: min(theta, T)/30 with T the fastest time scale."""
    from optune.model.plants import time_scales

    return min(min(plant.theta, time_scales(plant)[0]) / 30.0,
               max(horizon, plant.theta) / 400.0)


@cache
def _pair(name: str):
    plant, pid, scenario, horizon = CASES[name]
    h = _default_step(plant, horizon)
    return (simulate(plant, pid, horizon, scenario=scenario),
            simulate(plant, pid, horizon, scenario=scenario, step=h / 2))


@pytest.mark.parametrize("name", CASES)
def test_halving_the_step_changes_metrics_by_less_than_accuracy(name: str) -> None:
    m1, m2 = (step_metrics(r).as_dict() for r in _pair(name))
    bad = {k: (m1[k], m2[k]) for k in m1 if _changed(m1[k], m2[k])}
    assert not bad
    assert _pair(name)[1].t.size > 1.5 * _pair(name)[0].t.size    # the step was halved


# --------------------------------------------------------------------------- (2) second solver
@cache
def _reference(name: str):
    plant, pid, scenario, horizon = CASES[name]
    H = min(horizon, 12.0 * plant.theta)
    times = np.linspace(0.0, H, 41)[1:] * 0.9973   # off the delay-interval joints
    return times, stacked_mos(plant, pid, H, times, scenario=scenario)


@pytest.mark.parametrize("name", CASES)
def test_default_grid_matches_the_stacked_method_of_steps(name: str) -> None:
    """The default grid agrees with the independent solver to 1e-5 of the response's
    scale (observed 3e-12 .. 2e-7)."""
    plant, pid, scenario, _ = CASES[name]
    times, y_ref = _reference(name)
    r = simulate(plant, pid, times[-1] / 0.9973, scenario=scenario)
    scale = max(1.0, float(np.max(np.abs(y_ref))))
    assert np.max(np.abs(r.y_at(times) - y_ref)) < 1e-5 * scale


def test_the_oracle_reproduces_the_papers_foptd_loop() -> None:
    """The stacked solver itself, on the paper's plant and Z-N PID with a filter, against
    python-control's Padé(12) loop well past the delay."""
    plant, pid = FOPTD(1.0, 1.0, 0.3), PID(3.5341, 6.5301, 0.4782, tf=0.05)
    t = np.linspace(1.0, 3.6, 27)
    y = stacked_mos(plant, pid, 3.6, t)
    tt = np.linspace(0.0, 3.6, 3601)
    yc = ct.step_response(_ct_loop(plant, pid, 12, "setpoint"), T=tt).outputs
    assert np.max(np.abs(y - np.interp(t, tt, yc))) < 1e-4


# --------------------------------------------------------------------------- (3) Padé oracle
#: the biproper loop is neutral (its jumps recur every theta and a Padé step rings at
#: each of them): compared between the joints only, with a looser bound
PADE_CASES = [n for n in CASES if not n.startswith("biproper")]


@pytest.mark.parametrize("name", PADE_CASES)
def test_exact_response_matches_pade10_well_past_the_delay(name: str) -> None:
    """python-control's Padé(10) loop for t >= 4 theta: within 1e-4 (observed < 3e-7)."""
    plant, pid, scenario, horizon = CASES[name]
    r = simulate(plant, pid, horizon, scenario=scenario)
    t = np.linspace(0.0, horizon, 8001)
    y = ct.forced_response(_ct_loop(plant, pid, 10, scenario), T=t,
                           U=np.ones_like(t)).outputs
    late = t >= 4.0 * plant.theta
    assert np.max(np.abs(r.y_at(t[late]) - y[late])) < 1e-4


@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_biproper_response_is_near_pade10_between_the_joints(scenario: str) -> None:
    """The neutral loop's jumps recur every theta and a Padé loop rings at each of them
    (the error does not fall monotonically with the order: 2e-3 .. 7e-4 at orders 6-12,
    against 1e-7 for the stacked solver); between the joints Padé(10) is within 3e-3."""
    plant, pid = BIPROPER, PID(0.8, 0.5, 0.2, tf=0.2)
    r = simulate(plant, pid, 10.0, scenario=scenario)
    t = np.linspace(0.0, 10.0, 10001)
    mid = (t >= 2.0) & (np.abs(t / plant.theta - np.round(t / plant.theta)) > 0.3)
    y = ct.forced_response(_ct_loop(plant, pid, 10, scenario), T=t, U=np.ones_like(t)).outputs
    assert np.max(np.abs(r.y_at(t[mid]) - y[mid])) < 3e-3


@pytest.mark.parametrize("plant", [BIPROPER, RHPZ, UNDER, INTEG_LAG], ids=lambda p: p.kind)
@pytest.mark.parametrize("order", [2, 6])
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_simulate_pade_is_python_controls_pade_loop(plant, order: int, scenario: str) -> None:
    """The Padé *model* of any plant (a biproper one's loop has a y feedthrough row)."""
    pid = PID(0.8, 0.3, 0.2, tf=0.2, b=0.6, c=0.3)
    r = simulate_pade(plant, pid, order, 12.0, scenario=scenario)
    y = ct.forced_response(_ct_loop(plant, pid, order, scenario), T=r.t,
                           U=np.ones_like(r.t)).outputs
    assert r.model == f"pade-{order}"
    assert np.max(np.abs(r.y[1:] - y[1:])) < 1e-8


# --------------------------------------------------------------------------- neutral cases
def _jump_sizes(r, theta: float, horizon: float) -> np.ndarray:
    out = []
    for j in range(1, int(round(horizon / theta))):
        idx = np.nonzero(np.isclose(r.t, j * theta, rtol=0, atol=1e-12))[0]
        out.append(r.y[idx[-1]] - r.y[idx[0]] if idx.size >= 2 else 0.0)
    return np.array(out)


def test_biproper_jumps_recur_with_ratio_minus_kp_plus_kd_over_tf_times_d() -> None:
    """A feedthrough D makes u(t) = ... + rho u(t - theta), rho = -(kp + kd/tf) D: the
    setpoint kick kp b + kd c/tf of u at t = 0 reaches y at theta as a jump of D times
    it, and the jumps recur every theta, scaled by rho (first principles)."""
    plant, pid = BIPROPER, PID(0.8, 0.5, 0.2, tf=0.2)
    D = 0.5 / 2.0
    rho = -(pid.kp + pid.kd / pid.tf) * D
    r = simulate(plant, pid, 3.0)
    jumps = _jump_sizes(r, plant.theta, 3.0)
    kick = pid.kp * pid.b + pid.kd * pid.c / pid.tf
    expected = D * kick * rho ** np.arange(jumps.size)
    np.testing.assert_allclose(jumps, expected, rtol=1e-9, atol=1e-12)


def test_ideal_derivative_on_a_relative_degree_two_plant_has_no_recurrent_jumps() -> None:
    """C B = 0 (two lags): the kick kd c delta(t) makes x jump at theta but not y, so rho =
    0 and y stays continuous; it matches the stacked solver."""
    plant, pid = LAGS, PID(5.0, 0.6, 8.0)
    r = simulate(plant, pid, 8.0)
    assert r.impulses == ((0.0, 8.0),)
    assert np.max(np.abs(_jump_sizes(r, 1.0, 8.0))) < 1e-12
    t = np.linspace(0.1, 8.0, 30) * 0.9973
    assert np.max(np.abs(r.y_at(t) - stacked_mos(plant, pid, 8.0, t))) < 1e-5


def test_ideal_derivative_on_an_integrator_jumps_by_k_kd_c() -> None:
    """IPTD k/s: C B = k, the kick kd c makes y jump by k kd c at theta, then by rho =
    -kd k times the previous jump every theta (the FOPTD's k kd c/tau with tau -> 1)."""
    plant, pid = INTEG, PID(0.8, 0.05, 0.5)
    r = simulate(plant, pid, 12.0)
    jumps = _jump_sizes(r, plant.theta, 12.0)
    expected = plant.k * pid.kd * (-pid.kd * plant.k) ** np.arange(jumps.size)
    np.testing.assert_allclose(jumps, expected, rtol=1e-9)
    t = np.linspace(0.1, 12.0, 30) * 0.9973
    assert np.max(np.abs(r.y_at(t) - stacked_mos(plant, pid, 12.0, t))) < 1e-5


def test_an_ideal_derivative_on_a_biproper_plant_is_refused_in_one_line() -> None:
    for func in (simulate, simulate_pade):
        with pytest.raises(ParameterError, match=r"^tf: an ideal derivative") as exc:
            func(BIPROPER, PID(1.0, 0.5, 0.2), horizon=5.0)
        assert "\n" not in str(exc.value)


# --------------------------------------------------------------------------- (4) steady states
STEADY = [(LAGS, PID(2.0)), (LAGS, PID(2.75, 0.25)), (UNDER, PID(0.5, 0.0, 0.5, tf=0.2)),
          (RHPZ, PID(0.8)), (BIPROPER, PID(0.8, 0.0, 0.2, tf=0.2, b=0.6)),
          (BIPROPER, PID(0.8, 0.5)), (INTEG, SIMC_IPTD), (INTEG, PID(0.5, b=0.7)),
          (INTEG_LAG, PID(0.3, 0.0, 0.6, tf=0.3)), (INTEG_LAG, SIMC_IPTD_LAG)]


@pytest.mark.parametrize("plant, pid", STEADY, ids=[f"{p.kind}-{i}" for i, (p, _) in
                                                    enumerate(STEADY)])
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_steady_state_is_the_dc_gain_and_the_long_simulation_reaches_it(plant, pid,
                                                                        scenario) -> None:
    yf = steady_state(plant, pid, scenario)
    # python-control's closed loop at s -> 0 (the Padé factor is 1 there)
    ref = float(np.real(_ct_loop(plant, pid, 2, scenario)(1e-10j)))
    assert yf == pytest.approx(ref, rel=1e-6, abs=1e-8)
    r = simulate(plant, pid, 6.0 * default_horizon(plant), scenario=scenario)
    assert r.y_final == yf
    assert r.y[-1] == pytest.approx(yf, abs=1e-6)
    assert r.u[-1] == pytest.approx(steady_input(plant, pid, scenario), abs=1e-6)


def test_p_control_of_an_integrator_ends_at_b_r_and_d_over_kp() -> None:
    """u -> -d (the integrator stops only for w = u + d = 0) and u = kp (b r - y): y = b r
    after a setpoint step, y = d/kp after a load step, whatever the velocity gain k."""
    for k in (0.2, -0.2, 5.0):
        pid = PID(0.5 if k > 0 else -0.5, b=0.7)
        plant = IPTD(k, 2.0) if k != 5.0 else IPTD(k, 0.1, time_constant=0.5)
        if k == 5.0:
            pid = PID(0.3, b=0.7)
        assert steady_state(plant, pid, "setpoint", 2.0) == pytest.approx(1.4)
        assert steady_state(plant, pid, "disturbance", 2.0) == pytest.approx(2.0 / pid.kp)
        assert steady_input(plant, pid, "disturbance", 2.0) == -2.0
        assert steady_input(plant, pid, "setpoint", 2.0) == 0.0
    assert math.isnan(steady_state(INTEG, PID(0.0, 0.0, 0.5, tf=0.1), "setpoint"))
    assert steady_state(INTEG, SIMC_IPTD, "disturbance") == 0.0


def test_response_k_is_the_plant_gain() -> None:
    """Response.k is plant.k: G0(0) for a stable plant, the velocity gain for an IPTD."""
    assert simulate(LAGS, PID(1.0, 0.1), 5.0).k == 1.0
    assert simulate(INTEG, SIMC_IPTD, 5.0).k == 0.2
    assert simulate(RHPZ, PID(0.5, 0.3), 5.0).k == 1.0


# --------------------------------------------------------------------------- (5) sensitivities
@pytest.mark.parametrize("plant, pid, scenario", [
    (UNDER, PID(0.8, 0.2, 1.5, tf=0.3), "setpoint"),
    (BIPROPER, PID(0.8, 0.5, 0.2, tf=0.2, b=0.7, c=0.4), "setpoint"),
    (INTEG_LAG, PID(0.6, 0.02, 1.0, tf=0.3), "disturbance"),
    (INTEG, PID(0.5), "disturbance"),
], ids=["underdamped", "biproper", "iptd-lag", "iptd-P"])
def test_sensitivities_match_central_differences(plant, pid: PID, scenario: str) -> None:
    """d/d(kp, ki, kd) of y, dy/dt, u and y_final against central differences of the
    simulation itself on the same grid (step fixed: the grid does not move with the gains);
    the biproper plant's D enters the derivative of the direct path u -> y -> u."""
    gains = ("kp", "ki", "kd") if pid.kd else ("kp",)
    H, step = 12.0, 0.02
    r, S = simulate_sensitivity(plant, pid, gains, H, scenario=scenario, step=step)
    base = simulate(plant, pid, H, scenario=scenario, step=step)
    np.testing.assert_array_equal(r.t, base.t)
    np.testing.assert_allclose(r.y, base.y, rtol=0, atol=1e-12)
    for i, g in enumerate(gains):
        eps = 1e-6 * max(1.0, abs(getattr(pid, g)))
        hi, lo = (simulate(plant, dataclasses.replace(pid, **{g: getattr(pid, g) + sign * eps}),
                           H, scenario=scenario, step=step) for sign in (1.0, -1.0))
        for got, a, b in ((S.dy[:, i], hi.y, lo.y), (S.ddy[:, i], hi.dy, lo.dy),
                          (S.du[:, i], hi.u, lo.u)):
            fd = (a - b) / (2 * eps)
            assert np.max(np.abs(got - fd)) < 1e-6 * max(1.0, float(np.max(np.abs(fd))))
        fd_final = (hi.y_final - lo.y_final) / (2 * eps)
        assert S.dy_final[i] == pytest.approx(fd_final, rel=1e-6, abs=1e-9)


# --------------------------------------------------------------------------- theta = 0, grids
NO_DELAY = [SOPTD(1.0, (10.0, 2.0)), SOPTD(1.0, natural_period=4.0, damping=0.5),
            IPTD(0.2), RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0]),
            RationalPlant([0.5, 0.8, 1.0], [2.0, 3.0, 1.0])]


@pytest.mark.parametrize("plant", NO_DELAY, ids=lambda p: p.kind + str(p.order))
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_no_delay_matches_the_lti_closed_loop(plant, scenario: str) -> None:
    pid = PID(0.8, 0.4, 0.3, tf=0.1, b=0.6, c=0.2)
    r = simulate(plant, pid, 20.0, scenario=scenario, step=0.01)
    y = ct.forced_response(_ct_loop(plant, pid, 1, scenario), T=r.t,
                           U=np.ones_like(r.t)).outputs
    assert r.model == "exact-delay"
    # python-control's forced_response holds the input between samples; the step is a
    # constant input, so y agrees to rounding (but y(0) of a biproper loop is D's jump)
    assert np.max(np.abs(r.y[1:] - y[1:])) < 1e-8


def test_default_grid_resolves_the_fastest_time_scale() -> None:
    """min(theta, T)/30 with T the fastest time constant of poles and zeros (the RHP zero's
    0.5 s here); a pure integrator has none and uses theta."""
    for plant, T in ((RHPZ, 0.5), (LAGS, 2.0), (INTEG, 2.0), (UNDER, 4.0)):
        r = simulate(plant, PID(0.3, 0.05), 6.0 * plant.theta)
        steps = np.diff(r.t)
        assert np.max(steps) <= min(plant.theta, T) / 30.0 * (1 + 1e-9)


def test_a_coarse_user_step_still_resolves_a_fast_lag_by_graded_nodes() -> None:
    """Lags (20, 0.01) s and theta = 2 s: a user step of 0.5 s is far above the fast lag,
    whose transient after each interval start is resolved by the graded nodes (from
    T/4 to 300 T, T the fastest time scale): within 1e-7 of the stacked solver (observed
    3e-9; 3e-5 with the graded nodes of the step alone)."""
    plant, pid = SOPTD(1.0, (20.0, 0.01), delay=2.0), PID(4.0, 0.2)
    t = np.linspace(0.5, 24.0, 40) * 0.9973
    ref = stacked_mos(plant, pid, 24.0, t)
    r = simulate(plant, pid, 24.0, step=0.5)
    assert np.max(np.abs(r.y_at(t) - ref)) < 1e-7


@pytest.mark.parametrize("plant", [LAGS, UNDER, INTEG, INTEG_LAG, RHPZ, BIPROPER],
                         ids=lambda p: p.describe())
def test_predicted_samples_match_the_actual_simulation(plant) -> None:
    pid = PID(0.5, 0.05, 0.3, tf=0.1)
    H = default_horizon(plant)
    r = simulate(plant, pid)
    pred = simulation_size(plant, pid)
    n = r.t.size
    assert r.t[-1] == pytest.approx(H)
    assert n <= pred.samples + 1 <= 1.1 * n + 2
    assert simulation_size(plant, None).samples >= pred.samples
    assert check_work(plant, None, n_gains=3).samples <= 2e4


def test_work_limit_names_the_time_scale_of_a_non_foptd() -> None:
    plant = SOPTD(1.0, (1.0, 1e-6), delay=1.0)    # theta/T = 1e6 at the default step
    with pytest.raises(ParameterError, match=r"^plant: theta/T = 1e\+06 \(T = 1e-06 s, its "
                                             r"fastest time scale\) at the default step"):
        simulate(plant, PID(1.0, 0.5))


# --------------------------------------------------------------------------- horizons
def test_default_horizon_of_the_foptd_is_unchanged() -> None:
    for k, tau, theta in ((1.0, 1.0, 0.3), (1.0, 10.0, 0.5), (1.0, 1.0, 5.0), (2.0, 3.0, 0.0)):
        assert default_horizon(FOPTD(k, tau, theta)) == max(8 * theta + 4 * tau, 10 * theta,
                                                            1e-6)


def test_default_horizons_of_the_other_classes() -> None:
    """8 theta + 4 T_sum (T_sum the sum of the poles' decay time constants, 2 tau0/zeta for
    an underdamped pair) for stable plants; 40 (theta + T_sum/2) for integrating ones; an
    RHP zero z adds 1/z to theta."""
    assert default_horizon(LAGS) == pytest.approx(8 * 1.0 + 4 * 12.0)
    assert default_horizon(UNDER) == pytest.approx(8 * 1.0 + 4 * 2 * 4.0 / 0.5)
    assert default_horizon(RHPZ) == pytest.approx(8 * (0.5 + 1 / 2.0) + 4 * 3.0)
    assert default_horizon(INTEG) == pytest.approx(40 * 2.0)
    assert default_horizon(INTEG_LAG) == pytest.approx(40 * (2.0 + 1.5))
    assert default_horizon(IPTD(1.0)) == 40.0
    assert default_horizon(SOPTD(1.0, (1.0, 1.0), delay=5.0)) == pytest.approx(50.0)


@pytest.mark.parametrize("plant, pid", [(INTEG, SIMC_IPTD), (INTEG_LAG, PID(0.714, 0.0255)),
                                        (INTEG_LAG, SIMC_IPTD_LAG), (LAGS, PID(2.75, 0.25)),
                                        (UNDER, PID(0.8, 0.2, 1.5, tf=0.3))],
                         ids=["iptd-simc", "iptd-lag-pi", "iptd-lag-pid", "lags-pi", "under"])
def test_simc_loops_settle_within_the_default_horizon(plant, pid: PID) -> None:
    """Setpoint and load responses of SIMC-like loops stay within 2 % (of the setpoint, of
    the peak deviation after a load step) before 0.95 of the default horizon."""
    H = default_horizon(plant)
    for scenario in ("setpoint", "disturbance"):
        r = simulate(plant, pid, scenario=scenario)
        assert r.t[-1] == pytest.approx(H)
        ref = 1.0 if scenario == "setpoint" else float(np.max(np.abs(r.y)))
        late = r.t >= 0.95 * H
        assert np.max(np.abs(r.y[late] - r.y_final)) < 0.02 * ref


# --------------------------------------------------------------------------- long delay intervals
#: Issue 24 item 18: a lag of 0.1 s beside a delay of 5 s (theta/T = 50 at the default
#: step T/30: ~1530 nodes per delay interval, refused before); the PI and PID the tuner
#: finds for the issue's IAE setpoint config.
FAST_LAG = SOPTD(1.0, (10.0, 0.1), delay=5.0)
LONG_CASES = {
    "fast-lag-PI": (FAST_LAG, PID(1.30139, 0.109939), "setpoint"),
    "fast-lag-PI-disturbance": (FAST_LAG, PID(1.30139, 0.109939), "disturbance"),
    "fast-lag-PID": (FAST_LAG, PID(1.73141, 0.144060, 3.18350, tf=0.1839), "setpoint"),
    "fast-lag-ideal-PD": (FAST_LAG, PID(1.0, 0.0, 0.5), "setpoint"),
}


def _sim():
    import importlib

    return importlib.import_module("optune.analysis.simulation")


@pytest.mark.parametrize("name", LONG_CASES)
def test_a_fast_lag_beside_a_long_delay_matches_the_stacked_method_of_steps(name: str
                                                                            ) -> None:
    """Issue 24 item 18: theta/T = 50 is simulated (in blocks: more nodes per interval
    than the dense operators take) and agrees with the independent solver to 1e-5 of
    the response's scale (observed <= 6e-10), as the dense grid does on the other
    plants."""
    plant, pid, scenario = LONG_CASES[name]
    assert simulation_size(plant, pid, 40.0).interval_nodes > _sim().DENSE_INTERVAL_NODES
    times = np.linspace(0.0, 40.0, 41)[1:] * 0.9973
    y_ref = stacked_mos(plant, pid, 40.0, times, scenario=scenario)
    r = simulate(plant, pid, 40.0, scenario=scenario)
    scale = max(1.0, float(np.max(np.abs(y_ref))))
    assert np.max(np.abs(r.y_at(times) - y_ref)) < 1e-5 * scale


@pytest.mark.parametrize("name", ["fast-lag-PI", "fast-lag-PID"])
def test_halving_the_step_of_a_long_delay_interval_changes_metrics_by_less_than_accuracy(
        name: str) -> None:
    plant, pid, scenario = LONG_CASES[name]
    H = default_horizon(plant)
    r1 = simulate(plant, pid, H, scenario=scenario)
    r2 = simulate(plant, pid, H, scenario=scenario, step=_default_step(plant, H) / 2)
    m1, m2 = step_metrics(r1).as_dict(), step_metrics(r2).as_dict()
    assert not {k: (m1[k], m2[k]) for k in m1 if _changed(m1[k], m2[k])}
    assert r2.t.size > 1.5 * r1.t.size


def _blocked(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every delay interval marched in blocks, with a cache of its own."""
    from collections import OrderedDict

    sim = _sim()
    monkeypatch.setattr(sim, "dense_interval", lambda n1, nz: False)
    monkeypatch.setattr(sim, "_LOOP_CACHE", OrderedDict())


@pytest.mark.parametrize("name", CASES)
def test_the_blocked_march_is_the_dense_one_to_rounding(name: str,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The blocks keep the nodes, the one-step maps and the Hermite data of the dense
    interval operators: on every plant class (a feedthrough, an integrator, an ideal
    derivative's jumps) the two marches differ only by rounding (observed <= 3e-14 of
    the scale), the node times not at all, and so do the gain sensitivities."""
    plant, pid, scenario, horizon = CASES[name]
    gains = ("kp", "ki") + (("kd",) if pid.kd and pid.tf > 0 else ())
    dense = simulate(plant, pid, horizon, scenario=scenario)
    sens = pid.tf > 0 or pid.kd == 0
    if sens:
        _, ds = simulate_sensitivity(plant, pid, gains, horizon, scenario=scenario)
    _blocked(monkeypatch)
    blocked = simulate(plant, pid, horizon, scenario=scenario)
    np.testing.assert_array_equal(blocked.t, dense.t)
    assert blocked.impulses == pytest.approx(dense.impulses, rel=1e-12)
    for a, b in ((blocked.y, dense.y), (blocked.dy, dense.dy), (blocked.u, dense.u)):
        assert np.max(np.abs(a - b)) < 1e-12 * max(1.0, float(np.max(np.abs(b))))
    if sens:
        _, bs = simulate_sensitivity(plant, pid, gains, horizon, scenario=scenario)
        for a, b in ((bs.dy, ds.dy), (bs.ddy, ds.ddy), (bs.du, ds.du)):
            assert np.max(np.abs(a - b)) < 1e-12 * max(1.0, float(np.max(np.abs(b))))


def test_a_long_delay_interval_keeps_few_distinct_blocks() -> None:
    """theta/T = 1000 (~30 000 nodes per delay interval): the graded start gives a few
    distinct blocks, every uniform one shares one set of operators, so the operators
    stay O(1) in the interval's length (the dense ones would be ~2.8e11 bytes)."""
    from optune.analysis.budget import _BLOCK_PARTS_MAX
    from optune.analysis.grid import default_step

    sim = _sim()
    plant = SOPTD(1.0, (2.0, 0.01), delay=10.0)
    L = sim._delay_loop(plant, plant.theta, 0.05, 1.0, True,
                        default_step(plant, 100.0, None))
    assert L.sig.size > 29_000 and len(L.parts) <= _BLOCK_PARTS_MAX
    assert L.nbytes < 10e6


@pytest.mark.parametrize("plant, horizon, n_gains", [
    (FOPTD(1.0, 1.0, 300.0), 300.0, 0), (FOPTD(1.0, 1.0, 300.0), 300.0, 3),
    (FOPTD(1.0, 1.0, 50.0), 2000.0, 2),
    (RationalPlant([1.0], np.poly([-1.0, -0.5, -0.3, -0.2, -0.1]).tolist(), 50.0), 600.0, 3),
], ids=["one-interval", "one-interval-3-gains", "40-intervals", "fifth-order"])
def test_the_blocked_march_stays_within_its_predicted_memory(plant, horizon: float,
                                                             n_gains: int) -> None:
    """Peak memory allocated by the blocked march (tracemalloc: numpy's buffers included)
    is below :func:`simulation_size`'s nbytes, the response included."""
    import tracemalloc

    sim = _sim()
    pid = PID(0.1, 0.0005, 0.1, tf=0.5)
    pred = simulation_size(plant, pid, horizon, n_gains=n_gains)
    assert pred.interval_nodes > sim.DENSE_INTERVAL_NODES
    sim._LOOP_CACHE.clear()
    tracemalloc.start()
    try:
        if n_gains:
            simulate_sensitivity(plant, pid, ("kp", "ki", "kd")[:n_gains], horizon)
        else:
            simulate(plant, pid, horizon)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < pred.nbytes


def test_a_fifth_order_plant_no_longer_needs_a_gigabyte_at_1000_nodes() -> None:
    """The dense operators of a plant with nz = 7 states cost ~950 bytes per node^2
    (~0.95 GB at 1000 nodes per interval, the old limit); such an interval is now
    marched in blocks: the dense operators are used only as long as they cost no more
    than an FOPTD's at 1000 nodes (0.31 GB)."""
    sim = _sim()
    plant = RationalPlant([1.0], np.poly([-1.0, -0.5, -0.3, -0.2, -0.1]).tolist(), 31.0)
    size = simulation_size(plant, PID(0.1, 0.01), 310.0, n_gains=3)
    assert 900 < size.interval_nodes <= sim.DENSE_INTERVAL_NODES
    assert size.nbytes < 0.1e9
    fo = simulation_size(FOPTD(1.0, 1.0, 31.0), PID(0.1, 0.01), 310.0, n_gains=3)
    assert 900 < fo.interval_nodes and fo.nbytes < 0.6e9     # still dense, as before


# --------------------------------------------------------------------------- sizing by the spec
#: Issue 24 items 17 and 20: a PI needs no filter step on the Padé model's grid, yet the
#: work check sized it for a filter tf -> 0 (T/3000) and refused the automatic horizon
#: of time scales 100x apart, and a 400 s horizon on theta/tau = 15.
WIDE = SOPTD(1.0, (100.0, 1.0), delay=1.0)
DELAY_15 = FOPTD(1.0, 1.0, 15.0)


def _issue_spec(structure: str, **kw):
    from optune.model.controller import Structure
    from optune.spec import Constraints, TuneSpec

    cons = kw.pop("constraints", {})
    return TuneSpec(structure=Structure(structure), criterion="iae", scenario="setpoint",
                    constraints=Constraints(**cons), **kw)


@pytest.mark.parametrize("plant, structure, kw", [
    (WIDE, "pi", {}),                                                        # item 17
    (WIDE, "pid", {}),                                                       # N = 10
    (WIDE, "pid", dict(tf=0.01)),
    (DELAY_15, "pi", dict(horizon=400.0, constraints=dict(max_sensitivity=1.6))),  # item 20
    (FAST_LAG, "pi", {}),                                                    # item 18
    (FAST_LAG, "pid", {}),
], ids=["17-pi", "17-pid-n", "17-pid-tf", "20-pi-400s", "18-pi", "18-pid-n"])
def test_the_issues_specs_pass_the_work_check(plant, structure: str, kw: dict) -> None:
    from optune.analysis.verification import check_spec_work

    spec = _issue_spec(structure, **kw)
    check_spec_work(plant, spec)       # raised "horizon: ... needs 1.2e+06 samples" before


def test_a_genuinely_too_long_horizon_is_still_refused_naming_the_horizon() -> None:
    from optune.analysis.verification import check_spec_work

    spec = _issue_spec("pi", horizon=1e6, constraints=dict(max_sensitivity=1.6))
    with pytest.raises(ParameterError, match=r"^horizon: 1e\+06 s at a step of 0\.0333 s "
                                             r"needs .* above the limit of 1,000,000; use a "
                                             r"horizon <= [0-9.e+]+ s") as exc:
        check_spec_work(DELAY_15, spec)
    assert "\n" not in str(exc.value)


def test_a_tiny_delay_is_refused_with_the_delay_that_fits() -> None:
    """theta far below the plant's time scales (a fit's 0.001 s beside tau = 145 s: 1e6
    delay intervals): the refusal names the shortest delay that fits, and that delay
    passes (issue 24: a fitted config must lead somewhere)."""
    from optune.analysis.verification import check_spec_work

    spec = _issue_spec("pi")
    with pytest.raises(ParameterError, match=r"^horizon: .* or a delay >= ([0-9.]+) s; a "
                                             r"delay of 0\.001 s against the plant's 145 s "
                                             r"may be negligible") as exc:
        check_spec_work(FOPTD(0.57, 145.0, 0.001), spec)
    theta_min = float(re.search(r"a delay >= ([0-9.]+) s", str(exc.value)).group(1))
    check_spec_work(FOPTD(0.57, 145.0, 1.01 * theta_min), spec)
    check_spec_work(FOPTD(0.57, 145.0, 0.0), spec)


def test_tf_min_bounds_the_padé_grid_of_the_pids_it_names() -> None:
    """pid=None with tf_min: inf is a PI's grid, a number the grid of that filter, None
    (any filter) at least as fine as both; tf_min must be a number >= 0."""
    H = default_horizon(WIDE)
    pi = simulation_size(WIDE, PID(35.6, 0.36), H, pade_order=2).samples
    assert simulation_size(WIDE, None, H, pade_order=2, tf_min=math.inf).samples == pi
    assert pi == math.ceil(H / (1.0 / 30.0)) + 1          # min(T, theta)/30
    tf = simulation_size(WIDE, PID(35.6, 0.36, 60.0, tf=0.01), H, pade_order=2).samples
    assert simulation_size(WIDE, None, H, pade_order=2, tf_min=0.01).samples == tf
    assert simulation_size(WIDE, None, H, pade_order=2).samples >= max(pi, tf)
    with pytest.raises(ParameterError, match=r"^tf_min: must be a number >= 0"):
        check_work(WIDE, None, H, tf_min=-1.0)


@pytest.mark.parametrize("plant, pid, horizon", [
    (WIDE, PID(35.5594, 0.355591), 412.0),
    (DELAY_15, PID(0.212569, 0.0395620), 400.0),
], ids=["17", "20"])
@pytest.mark.parametrize("order", [2, 6])
def test_the_issues_padé_loops_are_python_controls(plant, pid: PID, horizon: float,
                                                   order: int) -> None:
    """The Padé model of the PI the tuner finds for each config, over the config's
    horizon: the grid of a PI (min(T, theta)/30) and python-control's loop agree."""
    r = simulate_pade(plant, pid, order, horizon)
    assert r.t[-1] == pytest.approx(horizon) and r.t.size < 20_000
    y = ct.forced_response(_ct_loop(plant, pid, order, "setpoint"), T=r.t,
                           U=np.ones_like(r.t)).outputs
    assert np.max(np.abs(r.y[1:] - y[1:])) < 1e-8


def test_the_exact_response_of_issue_20_matches_the_method_of_steps() -> None:
    """theta/tau = 15 over 400 s (27 delay intervals): the PI the tuner finds, against
    tests/oracles.py's LSODA method of steps (an FOPTD oracle)."""
    from oracles import mos_reference

    pid = PID(0.212569, 0.0395620)
    r = simulate(DELAY_15, pid, 400.0)
    t = np.linspace(1.0, 399.0, 57) * 0.9973
    y = mos_reference(DELAY_15, pid, 400.0)(t)
    assert np.max(np.abs(r.y_at(t) - y)) < 1e-5


def _step_response_at(sys_ss, times: np.ndarray) -> np.ndarray:
    """y(t) = C (int_0^t e^(A s) ds) B + D of a unit step, by the matrix exponential of
    [[A, B], [0, 0]] t (Van Loan), from python-control's state space."""
    import scipy.linalg as sla

    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys_ss.A, sys_ss.B, sys_ss.C,
                                                       sys_ss.D))
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B[:, 0]
    return np.array([float(C[0] @ sla.expm(M * t)[:n, n] + D[0, 0]) for t in times])


def test_a_fast_filter_on_a_long_horizon_stops_refining_at_the_sample_limit() -> None:
    """tf = kd/(N kp) goes to 0 with kd: a filter of 1e-4 s on the 412 s horizon of
    issue 17's plant used to need T/3000 = 3.3e-4 s (1.2e6 samples, refused). The Padé
    grid now stops at MAX_SAMPLES samples; the response there is still the exact
    discretisation of the loop (independent closed form at 60 grid times)."""
    sim = _sim()
    pid = PID(51.9, 0.513, 64.06, tf=1e-4)
    r = simulate_pade(WIDE, pid, 2, 412.0)
    assert r.t.size <= sim.MAX_SAMPLES
    assert r.t[1] - r.t[0] > 1.0 / 3000.0
    idx = np.unique(np.geomspace(1, r.t.size - 1, 60).astype(int))
    y = _step_response_at(ct.ss(_ct_loop(WIDE, pid, 2, "setpoint")), r.t[idx])
    assert np.max(np.abs(r.y[idx] - y)) < 1e-7 * max(1.0, float(np.max(np.abs(y))))


def test_a_grid_that_fits_keeps_its_step() -> None:
    """Below the sample limit the Padé grid is the one it has always been: a filter of
    1e-6 s on the paper plant resolved at T/3000 (300 s: 900 001 samples)."""
    r = simulate_pade(FOPTD(1.0, 1.0, 0.3), PID(3.5341, 6.5301, 0.4782, tf=1e-6), 2, 300.0)
    assert r.t.size == math.ceil(300.0 * 3000.0) + 1
