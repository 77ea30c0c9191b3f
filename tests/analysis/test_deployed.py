"""The loop as deployed (issue 21): the exact hybrid simulation, the sampled loop's poles
and M_s, each against an independent implementation:

* a fine-step RK4 integration of the same loop, the delay a history buffer of the
  input, the controller's recursion written out from the issue's definitions (not the
  code under test), metrics from the fine grid;
* python-control's discrete-time step response and poles at the samples (linear case),
  the plant's pulse transfer function from the closed-form modified z-transform of a
  first-order lag (Franklin, Powell & Workman, sect. 4.3.4), or ``sample_system`` with
  ZOH for a whole number of delay samples; the controller from ``sample_system`` of
  C(s);
* python-control's ``stability_margins`` of the same discrete loop (its crossing
  polynomials in z) and dense-grid maxima of |S|, |T|, |KS| on the unit circle, for the
  sampled loop's frequency metrics;
* the continuous exact-delay simulator ``optune.simulate`` and the continuous
  ``frequency_metrics`` as Ts -> 0;
* the numbers measured in issue 21 (paper optimum, backward PID, fine-step simulation).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy.signal import tf2ss

import optune.analysis.deployed as deployed
from optune.analysis.deployed import (
    delay_split,
    sampled_frequency_metrics,
    sampled_loop,
    sampled_sensitivity,
    simulate_deployed,
    zoh_frequency_response,
)
from optune.analysis.frequency import frequency_metrics
from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.discrete import Implementation, tracking_time_rule
from optune.model.plants import FOPTD, IPTD, PAPER_PLANT, SOPTD, RationalPlant

ct = pytest.importorskip("control")

#: The paper's optimum (README, tests/golden/paper_result.json).
PAPER_PID = PID(2.598189089444988, 2.3082646235055857, 0.28701615042349626, 0.01)


# ----------------------------------------------------------------------------- oracle
def _plant_ode(plant):
    """(A, B, C, D) of x' = A x + B w, y = C x + D w written from the plant's parameters
    (the cascade of lags, the integrator; scipy's controllable form for num/den)."""
    if isinstance(plant, FOPTD):
        return (np.array([[-1.0 / plant.tau]]), np.array([plant.k / plant.tau]),
                np.array([1.0]), 0.0)
    if isinstance(plant, SOPTD):
        t1, t2 = plant.time_constants
        return (np.array([[-1.0 / t1, 0.0], [1.0 / t2, -1.0 / t2]]),
                np.array([plant.k / t1, 0.0]), np.array([0.0, 1.0]), 0.0)
    if isinstance(plant, IPTD):
        return np.array([[0.0]]), np.array([plant.k]), np.array([1.0]), 0.0
    A, B, C, D = tf2ss(np.array(plant.num), np.array(plant.den))
    return A, B[:, 0], C[0], float(D[0, 0])


def _rk4_map(A, B, h):
    """One classical RK4 step of x' = A x + B w with w constant over the step: the map
    x -> R x + S w (k1 = A x + B w, k2 = A (x + h/2 k1) + B w, ...), multiplied out."""
    hA = h * A
    eye = np.eye(A.shape[0])
    R = eye + hA + hA @ hA / 2 + hA @ hA @ hA / 6 + hA @ hA @ hA @ hA / 24
    S = h * (eye + hA / 2 + hA @ hA / 6 + hA @ hA @ hA / 24) @ B
    return R, S


def _fine_step(plant, pid, Ts, disc="backward", limits=(-math.inf, math.inf), aw="none",
               Tt=None, r=1.0, d=0.0, horizon=4.0, M=40):
    """The deployed loop by RK4 on a fine grid h = Ts/M (theta a multiple of h: the
    input is constant on every fine step), the controller written from the issue."""
    A, B, C, D = _plant_ode(plant)
    n = A.shape[0]
    h = Ts / M
    R, S = _rk4_map(A, B, h)
    J = round(plant.theta / h)
    assert abs(J * h - plant.theta) < 1e-12, "choose theta a multiple of Ts/M"
    N = round(horizon / h)
    kp, ki, kd, tf, b, cw = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
    lo, hi = limits
    v_fine = np.zeros(N + 1)
    y = np.zeros(N + 1)
    y_end = np.zeros(N + 1)
    x = np.zeros(n)
    Dp = vDp = 0.0
    integ = 0.0          # backward: I_k; tustin: the trapezoidal integral I^T_k itself
    e_prev = aw_prev = 0.0
    clamp_prev = False
    yk, uk = [], []
    u = 0.0
    for i in range(N + 1):
        w = v_fine[i - J] if i - J >= 0 else 0.0
        y[i] = C @ x + D * w
        if i == N:
            break
        if i % M == 0:
            ys = y[i]
            e = r - ys
            vD = cw * r - ys
            if disc == "backward":
                Dk = tf / (tf + Ts) * Dp + kd / (tf + Ts) * (vD - vDp)
            else:
                Dk = (2 * tf - Ts) / (2 * tf + Ts) * Dp + 2 * kd / (2 * tf + Ts) * (vD - vDp)
                # I^T_k = I^T_k-1 + ki Ts (e_k-1 + e_k)/2 + aw_k-1; a clamped step k-1
                # adds no ki Ts e_k-1, so its e_k-1 half is taken back out
                half_prev = -ki * Ts / 2 * e_prev if clamp_prev else ki * Ts / 2 * e_prev
                integ += ki * Ts / 2 * e + half_prev + aw_prev
            v = kp * (r * b - ys) + integ + Dk
            u = min(max(v, lo), hi)
            clamp = aw == "clamping" and u != v and ki * e * (v - u) > 0
            awk = Ts / Tt * (u - v) if aw == "back_calculation" else 0.0
            if disc == "backward":
                integ += (0.0 if clamp else ki * Ts * e) + awk
            e_prev, clamp_prev, aw_prev = e, clamp, awk
            Dp, vDp = Dk, vD
            yk.append(ys)
            uk.append(u)
        v_fine[i] = u + d
        x = R @ x + S * w
        y_end[i + 1] = C @ x + D * w     # the left limit at t_i+1 (w may jump there)
    t = np.arange(N + 1) * h
    # trapezoid on every fine step between its right-limit start and left-limit end
    e0, e1, t0, t1 = r - y[:-1], r - y_end[1:], t[:-1], t[1:]

    def trap(f0, f1):
        return float(np.sum(0.5 * h * (f0 + f1)))

    return {"t": t, "y": y, "y_k": np.array(yk), "u_k": np.array(uk),
            "overshoot": 100.0 * (max(y.max(), y_end.max()) - 1.0) if r else math.nan,
            "undershoot": max(0.0, -100.0 * min(y.min(), y_end.min())) if r else math.nan,
            "peak": float(max(np.max(np.abs(y)), np.max(np.abs(y_end)))),
            "iae": trap(abs(e0), abs(e1)), "ise": trap(e0**2, e1**2),
            "itae": trap(t0 * abs(e0), t1 * abs(e1)), "itse": trap(t0 * e0**2, t1 * e1**2)}


def _right_interp(x, t, y):
    """Linear interpolation of (t, y) taking the right limit where t lists a time twice."""
    i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.size - 2)
    h = t[i + 1] - t[i]
    s = np.where(h > 0, (x - t[i]) / np.where(h > 0, h, 1.0), 0.0)
    return y[i] + s * (y[i + 1] - y[i])


CASES = [
    # plant, pid, Ts, limits, scenario
    (FOPTD(1.0, 1.0, 0.33), PAPER_PID, 0.05, (-1.6, 1.6), "setpoint"),
    (FOPTD(-2.0, 3.0, 0.6), PID(-0.9, -0.3, -0.4, 0.08, b=0.7), 0.08, (-0.8, 0.1), "setpoint"),
    (SOPTD(1.5, (2.0, 0.5), delay=0.25), PID(3.0, 1.5, 1.2, 0.1, c=0.0), 0.1, (-0.9, 1.0),
     "disturbance"),
    (IPTD(0.5, 0.4), PID(1.5, 0.3), 0.1, (-0.9, 0.9), "disturbance"),
    (RationalPlant([0.5, 1.0], [2.0, 1.0], delay=0.25), PID(0.8, 0.9, 0.0), 0.1,
     (-1.1, 1.1), "setpoint"),
    (RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], delay=0.4), PID(1.2, 0.5, 0.3, 0.1), 0.1,
     (-0.5, 2.0), "setpoint"),
]
IDS = ["foptd-frac-delay", "reverse-acting", "soptd-load", "iptd-load", "biproper",
       "inverse-response"]


@pytest.mark.parametrize("aw", ["none", "clamping", "back_calculation"])
@pytest.mark.parametrize("disc", ["backward", "tustin"])
@pytest.mark.parametrize(("plant", "pid", "Ts", "limits", "scenario"), CASES, ids=IDS)
def test_hybrid_simulation_matches_a_fine_step_integration(plant, pid, Ts, limits, scenario,
                                                           disc, aw):
    size = 1.0 if scenario == "setpoint" else 0.8
    impl = Implementation(Ts, disc, output_limits=limits, anti_windup=aw)
    res = simulate_deployed(plant, pid, impl, 4.0, scenario=scenario, size=size)
    Tt = tracking_time_rule(pid) if pid.ki else None
    ref = _fine_step(plant, pid, Ts, disc, limits, aw, Tt,
                     r=size if scenario == "setpoint" else 0.0,
                     d=size if scenario == "disturbance" else 0.0)
    assert res.saturated, "the case must exercise the limits"
    np.testing.assert_allclose(res.y_k, ref["y_k"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.u_k, ref["u_k"], rtol=0, atol=1e-8)
    assert np.all((res.u >= limits[0]) & (res.u <= limits[1]))
    m = res.metrics
    if scenario == "setpoint":
        assert m.overshoot_pct == pytest.approx(max(ref["overshoot"], 0.0), abs=2e-4)
        assert m.undershoot_pct == pytest.approx(ref["undershoot"], abs=2e-4)
    assert m.peak == pytest.approx(ref["peak"], abs=2e-6)
    for name in ("iae", "ise", "itae", "itse"):
        assert getattr(m, name) == pytest.approx(ref[name], rel=2e-5), name
    # the dense output between samples agrees too
    # (away from the event times, where a feedthrough makes y jump)
    _, phi = delay_split(plant.theta, Ts)
    gap = np.minimum(np.abs((ref["t"] + 0.5 * Ts) % Ts - 0.5 * Ts),
                     np.abs((ref["t"] - phi + 0.5 * Ts) % Ts - 0.5 * Ts))
    away = gap > 1e-9
    np.testing.assert_allclose(_right_interp(ref["t"], res.t, res.y)[away], ref["y"][away],
                               atol=5e-4)


def test_the_two_anti_windup_modes_and_none_differ_where_the_output_saturates():
    runs = {aw: simulate_deployed(PAPER_PLANT, PAPER_PID,
                                  Implementation(0.05, output_limits=(-2, 2), anti_windup=aw),
                                  10.0)
            for aw in ("none", "clamping", "back_calculation")}
    itae = {k: r.metrics.itae for k, r in runs.items()}
    assert len({round(v, 6) for v in itae.values()}) == 3
    # linear run: nothing saturates, anti-windup is inert
    lin = [simulate_deployed(PAPER_PLANT, PAPER_PID,
                             Implementation(0.05, output_limits=(-50, 50), anti_windup=aw),
                             10.0).metrics.itae for aw in ("none", "clamping",
                                                           "back_calculation")]
    assert lin[0] == lin[1] == lin[2]


@pytest.mark.parametrize("aw", ["none", "clamping", "back_calculation"])
@pytest.mark.parametrize("disc", ["backward", "tustin"])
def test_a_reverse_acting_loop_is_the_mirror_of_the_direct_one(aw, disc):
    """G -> -G, C -> -C, limits (lo, hi) -> (-hi, -lo): the same y, u mirrored; so the
    clamping's 'further into the limit' is the direct loop's, whatever the sign of kp."""
    direct = simulate_deployed(FOPTD(2.0, 3.0, 0.6), PID(0.9, 0.3, 0.4, 0.08, b=0.7),
                               Implementation(0.08, disc, output_limits=(-0.1, 0.8),
                                              anti_windup=aw), 6.0)
    reverse = simulate_deployed(FOPTD(-2.0, 3.0, 0.6), PID(-0.9, -0.3, -0.4, 0.08, b=0.7),
                                Implementation(0.08, disc, output_limits=(-0.8, 0.1),
                                               anti_windup=aw), 6.0)
    assert direct.saturated
    np.testing.assert_allclose(reverse.y_k, direct.y_k, atol=1e-12)
    np.testing.assert_allclose(reverse.u_k, -direct.u_k, atol=1e-12)
    assert reverse.metrics.itae == pytest.approx(direct.metrics.itae, rel=1e-12)


@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_step_size_scales_with_the_limits(scenario):
    """The loop is positively homogeneous: a step s times larger with limits s times wider
    is the same response times s (and not without widening the limits)."""
    impl = Implementation(0.05, output_limits=(-1.5, 1.5), anti_windup="back_calculation")
    wide = Implementation(0.05, output_limits=(-3.0, 3.0), anti_windup="back_calculation")
    one = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 5.0, scenario=scenario)
    two = simulate_deployed(PAPER_PLANT, PAPER_PID, wide, 5.0, scenario=scenario, size=2.0)
    np.testing.assert_allclose(two.y, 2.0 * one.y, atol=1e-12)
    assert two.metrics.iae == pytest.approx(2.0 * one.metrics.iae, rel=1e-10)
    narrow = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 5.0, scenario=scenario, size=2.0)
    assert np.max(np.abs(narrow.y - two.y)) > 1e-3


# ----------------------------------------------------------------------------- python-control
def _foptd_pulse(k, tau, Ts, m, phi):
    """Modified z-transform of k e^(-(m Ts + phi) s)/(tau s + 1) with ZOH."""
    a = math.exp(-Ts / tau)
    g0 = k * (1.0 - math.exp(-(Ts - phi) / tau))
    g1 = k * (math.exp(-(Ts - phi) / tau) - a)
    den = np.polymul([1.0, -a], np.r_[1.0, np.zeros(m + 1)])
    return ct.tf([g0, g1], den, Ts)


def _pulse(plant, Ts):
    m, phi = delay_split(plant.theta, Ts)
    if isinstance(plant, FOPTD):
        return _foptd_pulse(plant.k, plant.tau, Ts, m, phi)
    if isinstance(plant, SOPTD):       # partial fractions: two first-order lags
        t1, t2 = plant.time_constants
        return (_foptd_pulse(plant.k * t1 / (t1 - t2), t1, Ts, m, phi)
                + _foptd_pulse(-plant.k * t2 / (t1 - t2), t2, Ts, m, phi))
    if isinstance(plant, IPTD) and plant.time_constant is None and phi > 0.0:
        # x_k+1 = x_k + k (phi v_k-m-1 + (Ts - phi) v_k-m): the integrator over the two
        # parts of the interval
        return ct.tf([plant.k * (Ts - phi), plant.k * phi],
                     np.polymul([1.0, -1.0], np.r_[1.0, np.zeros(m + 1)]), Ts)
    num, den = (np.asarray(a, dtype=float) for a in plant.rational())
    if den.size == 2 and num.size == 2:   # biproper first order: D + k/(tau s + 1)
        D = num[0] / den[0]
        lag = _foptd_pulse((num[1] - D * den[1]) / den[1], den[0] / den[1], Ts, m, phi)
        # y_k reads w(t_k) = v_k-m-1 (phi > 0) or v_k-m: the feedthrough delayed as much
        lead = m + 1 if phi > 0.0 else m
        return lag + ct.tf([D], np.r_[1.0, np.zeros(lead)], Ts)
    assert phi == 0.0
    G = ct.sample_system(ct.tf(list(plant.rational()[0]), list(plant.rational()[1])), Ts,
                         method="zoh")
    return G * ct.tf([1.0], np.r_[1.0, np.zeros(m)], Ts)


def _controller(pid, Ts, disc):
    """(C_r, C_y) from python-control's discretisations of the continuous paths."""
    def path(wp, wd):
        if disc == "tustin":
            kdr = wd * pid.kd
            num = [pid.kp * wp * pid.tf + kdr, pid.kp * wp + pid.ki * pid.tf, pid.ki]
            return ct.sample_system(ct.tf(num, [pid.tf, 1.0, 0.0]), Ts, method="tustin")
        G = ct.tf([wp * pid.kp], [1.0], Ts)
        if pid.ki != 0.0:
            G = G + ct.sample_system(ct.tf([pid.ki], [1.0, 0.0]), Ts, method="euler")
        if pid.kd == 0.0:       # no derivative term (its tf would be 0/1)
            return G
        return G + ct.sample_system(ct.tf([wd * pid.kd, 0.0], [pid.tf, 1.0]), Ts,
                                    method="backward_diff")
    return path(pid.b, pid.c), path(1.0, 1.0)


LINEAR = [
    (FOPTD(1.0, 1.0, 0.33), PID(1.8, 1.4, 0.2, 0.04), 0.05),          # m = 6, phi = 0.03
    (FOPTD(1.0, 1.0, 0.3), PID(2.598, 2.308, 0.287, 0.1, b=0.5), 0.1),  # phi = 0 (0.3 = 3 x 0.1)
    (FOPTD(-2.0, 3.0, 0.6), PID(-0.9, -0.3, -0.4, 0.08, c=0.3), 0.07),
    (SOPTD(1.5, (2.0, 0.5), delay=0.27), PID(2.0, 0.8, 0.9, 0.1), 0.1),
    (RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], delay=0.4), PID(0.9, 0.5, 0.3, 0.1), 0.1),
    (RationalPlant([0.5, 1.0], [2.0, 1.0], delay=0.25), PID(0.8, 0.9, 0.1, 0.05), 0.1),
]


@pytest.mark.parametrize("disc", ["backward", "tustin"])
@pytest.mark.parametrize(("plant", "pid", "Ts"), LINEAR)
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_samples_match_python_control_discrete_step(plant, pid, Ts, disc, scenario):
    Pd = _pulse(plant, Ts)
    Cr, Cy = _controller(pid, Ts, disc)
    K = 120
    tk = np.arange(K) * Ts
    one = ct.tf([1.0], [1.0], Ts)
    if scenario == "setpoint":
        Ty, Tu = ct.feedback(Pd, Cy) * Cr, ct.feedback(one, Cy * Pd) * Cr
    else:   # the load at the plant input: v = u + d
        Ty, Tu = ct.feedback(Pd, Cy), -ct.feedback(Cy * Pd, one)
    y_ref = ct.step_response(Ty, T=tk).outputs.ravel()
    u_ref = ct.step_response(Tu, T=tk).outputs.ravel()
    res = simulate_deployed(plant, pid, Implementation(Ts, disc), K * Ts, scenario=scenario)
    np.testing.assert_allclose(res.y_k, y_ref, rtol=0, atol=1e-8)
    np.testing.assert_allclose(res.u_k, u_ref, rtol=0, atol=1e-8)


@pytest.mark.parametrize("disc", ["backward", "tustin"])
@pytest.mark.parametrize(("plant", "pid", "Ts"), LINEAR)
def test_sampled_loop_poles_match_python_control(plant, pid, Ts, disc):
    Pd = _pulse(plant, Ts)
    _, Cy = _controller(pid, Ts, disc)
    ref = np.sort_complex(ct.feedback(Cy * Pd, 1).poles())
    loop = sampled_loop(plant, pid, Implementation(Ts, disc))
    got = loop.poles
    # poles at z = 0 are pure delays, which a non-minimal pulse transfer function (the
    # closed form with phi = 0 keeps a z/z) adds: the others match one to one
    got, ref = got[np.abs(got) > 1e-9], ref[np.abs(ref) > 1e-9]
    assert got.size == ref.size
    for p in ref:
        assert np.min(np.abs(got - p)) < 1e-7 * max(1.0, abs(p))
    assert loop.stable == bool(np.max(np.abs(ref)) < 1.0)


def test_unstable_sampled_loop_is_found_and_grows():
    pid = replace(PAPER_PID, kp=3 * PAPER_PID.kp)
    loop = sampled_loop(PAPER_PLANT, pid, Implementation(0.05))
    Pd = _pulse(PAPER_PLANT, 0.05)
    _, Cy = _controller(pid, 0.05, "backward")
    ref = np.max(np.abs(ct.feedback(Cy * Pd, 1).poles()))
    assert not loop.stable and loop.spectral_radius == pytest.approx(ref, rel=1e-8)
    res = simulate_deployed(PAPER_PLANT, pid, Implementation(0.05), 30.0)
    assert np.max(np.abs(res.y_k[-40:])) > 10.0


@pytest.mark.parametrize("disc", ["backward", "tustin"])
@pytest.mark.parametrize(("plant", "pid", "Ts"), LINEAR)
def test_ms_matches_python_control_on_the_unit_circle(plant, pid, Ts, disc):
    Pd = _pulse(plant, Ts)
    _, Cy = _controller(pid, Ts, disc)
    S = ct.feedback(ct.tf([1.0], [1.0], Ts), Cy * Pd)
    w = np.linspace(1e-4, math.pi / Ts, 40001)
    ref = np.max(np.abs(S(np.exp(1j * w * Ts))))
    got = sampled_sensitivity(plant, pid, Implementation(Ts, disc))
    assert got.ms == pytest.approx(ref, rel=1e-6)
    assert got.ms >= ref * (1 - 1e-12)            # the refined peak is not below the grid's
    # and the plant's pulse response on the circle is the closed form's
    wz = np.linspace(0.1, math.pi / Ts, 7)
    np.testing.assert_allclose(zoh_frequency_response(plant, Ts, wz),
                               Pd(np.exp(1j * wz * Ts)).ravel(), rtol=1e-9)


# ----------------------------------------------------------------------------- Ts -> 0
@pytest.mark.parametrize(("pid", "scenario"), [
    (PID(1.0, 0.8), "setpoint"),
    (PID(2.0, 1.6, 0.3, 0.1, b=0.7), "setpoint"),
    (PID(2.0, 1.6, 0.3, 0.1), "disturbance"),     # the load at the plant input, same sign
])
def test_small_sample_time_tends_to_the_continuous_loop(pid, scenario):
    h = 6.0
    cont = step_metrics(simulate(PAPER_PLANT, pid, h, scenario=scenario))
    errs = []
    itaes = []
    for Ts in (0.004, 0.002, 0.001):
        m = simulate_deployed(PAPER_PLANT, pid, Implementation(Ts, "tustin"), h,
                              scenario=scenario).metrics
        itaes.append(m.itae)
        errs.append(abs(m.itae - cont.itae))
    assert errs[0] > errs[1] > errs[2]
    assert 1.6 < errs[0] / errs[1] < 2.5 and 1.6 < errs[1] / errs[2] < 2.5   # O(Ts)
    richardson = 2 * itaes[2] - itaes[1]
    assert richardson == pytest.approx(cont.itae, rel=2e-4)


# ----------------------------------------------------------------------------- issue 21
@pytest.mark.parametrize(("Ts", "c", "overshoot", "itae"), [
    (0.01, 1.0, 1.5, 0.113),
    (0.05, 1.0, 8.6, 0.147),
    (0.1, 1.0, 18.5, 0.215),
    (0.01, 0.0, 4.7, 0.285),
])
def test_issue_21_table_sampled_rows(Ts, c, overshoot, itae):
    m = simulate_deployed(PAPER_PLANT, replace(PAPER_PID, c=c), Implementation(Ts),
                          10.0).metrics
    assert round(m.overshoot_pct, 1) == overshoot
    assert round(m.itae, 3) == itae


@pytest.mark.slow
@pytest.mark.parametrize(("aw", "overshoot", "itae"), [
    ("none", 11.3, 0.592), ("back_calculation", 0.0, 0.614), ("clamping", 0.0, 0.458)])
def test_issue_21_table_limited_rows_as_ts_tends_to_0(aw, overshoot, itae):
    """The issue's "continuous, limited to +-2" rows: the sampled loop at Ts = 0.5 ms is
    within the Ts effect (O(Ts)) of them."""
    m = simulate_deployed(PAPER_PLANT, PAPER_PID,
                          Implementation(0.0005, output_limits=(-2, 2), anti_windup=aw),
                          10.0).metrics
    assert m.overshoot_pct == pytest.approx(overshoot, abs=0.06)
    assert m.itae == pytest.approx(itae, abs=0.0015)


def test_the_overshoot_peaks_between_samples():
    # a first-order plant is monotone between events: its peak is at a change of the
    # delayed input t_k + phi (theta = 6 Ts + 0.03 s), not at a sample
    res = simulate_deployed(FOPTD(1.0, 1.0, 0.33), PAPER_PID, Implementation(0.05), 10.0)
    m = res.metrics
    assert m.overshoot_pct > 100.0 * (np.max(res.y_k) - 1.0) + 1e-3
    assert (m.peak_time - 0.03) / 0.05 == pytest.approx(round((m.peak_time - 0.03) / 0.05),
                                                        abs=1e-9)
    # a second-order plant peaks inside an interval, where the exact dy/dt = 0
    plant = SOPTD(1.0, (1.0, 0.2), delay=0.3)
    res = simulate_deployed(plant, PID(2.0, 1.5, 0.3, 0.02), Implementation(0.1), 10.0)
    m = res.metrics
    assert m.overshoot_pct > 100.0 * (np.max(res.y_k) - 1.0) + 1e-4
    i = np.searchsorted(res.t, m.peak_time)
    assert res.t[i - 1] < m.peak_time < res.t[i] and res.dy[i - 1] > 0 > res.dy[i]
    # and no node of the dense output is above it
    assert np.max(res.y) <= 1.0 + m.overshoot_pct / 100.0 + 1e-15


# ----------------------------------------------------------------------------- accuracy
def test_dense_nodes_do_not_change_the_metrics(monkeypatch):
    impl = Implementation(0.07, "backward", output_limits=(-2, 2), anti_windup="clamping")
    plant = SOPTD(1.0, (1.0, 0.2), delay=0.31)
    base = simulate_deployed(plant, PAPER_PID, impl, 8.0).metrics
    deployed._propagators_of.cache_clear()
    monkeypatch.setattr(deployed, "MIN_NODES", 24)
    fine = simulate_deployed(plant, PAPER_PID, impl, 8.0).metrics
    deployed._propagators_of.cache_clear()
    for name in ("iae", "ise", "itae", "itse", "overshoot_pct", "peak"):
        assert getattr(fine, name) == pytest.approx(getattr(base, name), rel=1e-10, abs=1e-12)


def test_dense_output_is_continuous_and_hits_the_samples():
    res = simulate_deployed(PAPER_PLANT, PAPER_PID, Implementation(0.05), 3.0)
    idx = np.searchsorted(res.t, res.t_k)
    np.testing.assert_allclose(res.y[idx], res.y_k, atol=1e-14)
    assert np.all(np.diff(res.t) >= 0.0) and res.t[-1] == pytest.approx(3.0)
    twice = np.nonzero(np.diff(res.t) == 0.0)[0]
    assert twice.size == res.t_k.size - 1           # every sample after 0 is an event
    np.testing.assert_allclose(res.y[twice + 1], res.y[twice], atol=1e-14)   # D = 0
    late = twice[res.t[twice] >= 0.3 - 1e-12]       # the delayed input moves from theta on
    assert np.all(res.dy[late + 1] != res.dy[late])   # and dy jumps with it
    # u is the staircase: constant between samples, u_k right of t_k
    right = np.searchsorted(res.t, res.t_k, side="right") - 1
    np.testing.assert_array_equal(res.u[right], res.u_k)
    np.testing.assert_array_equal(res.u[idx[1:]], res.u_k[:-1])      # left limits


def test_horizon_not_a_multiple_of_ts_is_cut_exactly():
    full = simulate_deployed(PAPER_PLANT, PAPER_PID, Implementation(0.05), 3.0)
    cut = simulate_deployed(PAPER_PLANT, PAPER_PID, Implementation(0.05), 2.9731)
    assert cut.t[-1] == pytest.approx(2.9731, abs=1e-12)
    np.testing.assert_allclose(np.interp(2.9731, full.t, full.y), cut.y[-1], atol=1e-6)
    assert cut.metrics.itae < full.metrics.itae


def test_the_propagators_are_computed_once_per_plant_and_sample_time():
    """Repeated runs reuse the matrix exponentials (the time of a run is measured by
    scripts/bench_simulate.py, not here)."""
    from optune.analysis import deployed as dep

    impl = Implementation(0.05)
    first = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 10.0)
    before = dep._propagators_of.cache_info()
    for _ in range(3):
        again = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 10.0)
    after = dep._propagators_of.cache_info()
    assert after.misses == before.misses and after.hits >= before.hits + 3
    np.testing.assert_array_equal(again.y, first.y)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(("kwargs", "field"), [
    ({"horizon": 0.0}, "horizon"), ({"horizon": math.inf}, "horizon"),
    ({"scenario": "both"}, "scenario"), ({"size": 0.0}, "size"), ({"size": math.nan}, "size"),
])
def test_bad_arguments_are_refused(kwargs, field):
    args = {"horizon": 5.0, **kwargs}
    with pytest.raises(ParameterError, match=rf"^{field}: "):
        simulate_deployed(PAPER_PLANT, PAPER_PID, Implementation(0.05), **args)


def test_continuous_implementation_and_algebraic_loop_are_refused():
    # (simulate_deployed runs a continuous controller: tests/analysis/test_saturated.py)
    with pytest.raises(ParameterError, match="^implementation: "):
        sampled_loop(PAPER_PLANT, PAPER_PID, Implementation())
    with pytest.raises(ParameterError, match="^implementation: "):
        sampled_sensitivity(PAPER_PLANT, PAPER_PID, Implementation(output_limits=(-2, 2)))
    with pytest.raises(ParameterError, match="^plant: "):
        simulate_deployed(RationalPlant([0.5, 1.0], [2.0, 1.0]), PAPER_PID,
                          Implementation(0.1), 5.0)
    with pytest.raises(ParameterError, match="^plant: "):
        simulate_deployed("foptd", PAPER_PID, Implementation(0.1), 5.0)


def test_delay_split_snaps_float_multiples():
    assert delay_split(0.3, 0.1) == (3, 0.0)
    assert delay_split(0.33, 0.05)[0] == 6
    assert delay_split(0.33, 0.05)[1] == pytest.approx(0.03, abs=1e-15)
    assert delay_split(0.0, 0.1) == (0, 0.0)


# ----------------------------------------------------------------------------- frequency
FREQ = LINEAR + [
    (IPTD(0.5, 0.4), PID(1.5, 0.3), 0.1),                      # PI on IPTD: m = 4, phi = 0
    (IPTD(0.5, 0.43), PID(1.2, 0.1, 0.4, 0.1), 0.1),            # phi = 0.03
]
FREQ_IDS = ["foptd-frac", "foptd-whole", "reverse", "soptd-frac", "inverse-whole",
            "biproper-frac", "iptd-pi-whole", "iptd-pid-frac"]


def _oracle_margins(L, Ts):
    """(gm, w_pc, pm, w_gc, dm, w_dm) of the discrete loop L from python-control's
    ``stability_margins`` (all crossings; its z-polynomial method).

    Its crossing polynomials have roots at or next to z = 1 where L has poles (the
    integrators: w = 0, and a cluster around it for a double pole), which are not
    crossings: only the roots where L(e^(j w Ts)), evaluated by python-control, is real
    (phase) or of modulus 1 (gain) to 1e-5 are kept. Its filter keeps 0 <= w Ts < pi, so
    the Nyquist point z = -1, where L is real, is added: L(-1) < 0 is a phase crossover."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")    # 'badly conditioned' on the inverse response
        gms, pms, _, wpcs, wgcs, _ = ct.stability_margins(L, returnall=True, method="poly")

    def at(w):
        return complex(np.ravel(L(np.exp(1j * w * Ts)))[0])

    pc = [(g, w) for g, w in zip(np.atleast_1d(gms), np.atleast_1d(wpcs), strict=True)
          if w > 0.0 and abs(at(w).imag) <= 1e-5 * abs(at(w))]
    nyq = complex(np.ravel(L(-1.0))[0]).real
    if nyq < 0.0:
        pc.append((1.0 / abs(nyq), math.pi / Ts))
    gc = [(p, w) for p, w in zip(np.atleast_1d(pms), np.atleast_1d(wgcs), strict=True)
          if w > 0.0 and abs(abs(at(w)) - 1.0) <= 1e-5]
    gm, w_pc = min(pc) if pc else (math.inf, math.nan)
    pm, w_gc = min(gc) if gc else (math.inf, math.nan)
    dm, w_dm = min(((math.radians(p) / w if p > 0 else 0.0), w) for p, w in gc)
    return gm, w_pc, pm, w_gc, dm, w_dm


@pytest.mark.parametrize("disc", ["backward", "tustin"])
@pytest.mark.parametrize(("plant", "pid", "Ts"), FREQ, ids=FREQ_IDS)
def test_frequency_metrics_match_python_control(plant, pid, Ts, disc):
    """Margins against python-control's stability_margins of C_y(z) P_d(z) (P_d by
    ``sample_system`` with ZOH times z^-m, or the modified z-transform's closed form for a
    fractional delay), and M_s, M_t, ||KS|| against a dense grid's maxima: 1e-6 relative."""
    Pd = _pulse(plant, Ts)
    _, Cy = _controller(pid, Ts, disc)
    L = Cy * Pd
    impl = Implementation(Ts, disc)
    fm = sampled_frequency_metrics(plant, pid, impl)
    poles = ct.feedback(L, 1).poles()
    assert fm.stable and np.max(np.abs(poles)) < 1.0 and fm.encirclements == 0
    gm, w_pc, pm, w_gc, dm, w_dm = _oracle_margins(L, Ts)
    assert math.isfinite(gm) and math.isfinite(pm)
    assert fm.gain_margin == pytest.approx(gm, rel=1e-6)
    assert fm.w_pc == pytest.approx(w_pc, rel=1e-6)
    assert fm.phase_margin == pytest.approx(pm, rel=1e-6)
    assert fm.w_gc == pytest.approx(w_gc, rel=1e-6)
    assert fm.delay_margin == pytest.approx(dm, rel=1e-6)
    assert fm.w_dm == pytest.approx(w_dm, rel=1e-6)
    w = np.linspace(1e-4, math.pi / Ts, 200001)
    z = np.exp(1j * w * Ts)
    Lz, Cz = np.ravel(L(z)), np.ravel(Cy(z))
    S, T, KS = (np.max(np.abs(a)) for a in (1 / (1 + Lz), Lz / (1 + Lz), Cz / (1 + Lz)))
    for got, ref in ((fm.ms, S), (fm.mt, T), (fm.ks, KS)):
        assert got == pytest.approx(ref, rel=1e-6)
        assert got >= ref * (1 - 1e-12)        # refined: not below the dense grid
    assert 0.0 < fm.w_ms <= math.pi / Ts and 0.0 < fm.w_ks <= math.pi / Ts
    # the same M_s as sampled_sensitivity, to the last bit
    assert fm.ms == sampled_sensitivity(plant, pid, impl).ms


def test_the_nyquist_frequency_is_a_phase_crossover():
    """On the biproper plant L(-1) < 0: the curve touches the negative real axis at
    w = pi/Ts; the gain 1/|L(-1)| times the controller puts a closed-loop pole at z = -1
    (python-control's poles)."""
    plant, pid, Ts = LINEAR[5]
    fm = sampled_frequency_metrics(plant, pid, Implementation(Ts))
    assert fm.w_pc == pytest.approx(math.pi / Ts, rel=1e-15)
    _, Cy = _controller(pid, Ts, "backward")
    poles = ct.feedback(fm.gain_margin * Cy * _pulse(plant, Ts), 1).poles()
    assert np.min(np.abs(poles + 1.0)) < 1e-7


def test_unstable_sampled_loop_frequency_metrics():
    pid = replace(PAPER_PID, kp=3 * PAPER_PID.kp)
    fm = sampled_frequency_metrics(PAPER_PLANT, pid, Implementation(0.05))
    _, Cy = _controller(pid, 0.05, "backward")
    poles = ct.feedback(Cy * _pulse(PAPER_PLANT, 0.05), 1).poles()
    assert not fm.stable
    assert fm.encirclements == int(np.sum(np.abs(poles) >= 1.0)) > 0
    assert fm.ms == math.inf and fm.ks == math.inf
    assert fm.gain_margin < 1.0 and fm.phase_margin < 0.0 and fm.delay_margin == 0.0


def _longer(plant, extra):
    """The plant with its delay longer by ``extra`` s."""
    if isinstance(plant, FOPTD):
        return FOPTD(plant.k, plant.tau, plant.theta + extra)
    if isinstance(plant, SOPTD):
        return SOPTD(plant.k, plant.time_constants, delay=plant.theta + extra)
    return IPTD(plant.k, plant.theta + extra)


@pytest.mark.parametrize(("plant", "pid", "Ts"), [
    (PAPER_PLANT, PAPER_PID, 0.05),
    (SOPTD(1.5, (2.0, 0.5), delay=0.27), PID(2.0, 0.8, 0.9, 0.1), 0.1),
    (IPTD(0.5, 0.4), PID(1.5, 0.3), 0.1),
])
def test_delay_margin_in_whole_samples(plant, pid, Ts):
    """n extra delay samples multiply P_d by z^-n = e^(-j w n Ts) on the circle: with n Ts
    below the delay margin the longer loop is stable, one more sample past it is not
    (the poles of sampled_loop, checked against python-control above)."""
    impl = Implementation(Ts)
    dm = sampled_frequency_metrics(plant, pid, impl).delay_margin
    n = math.floor(dm / Ts)
    assert n >= 1
    assert sampled_loop(_longer(plant, n * Ts), pid, impl).stable
    assert not sampled_loop(_longer(plant, (n + 1) * Ts), pid, impl).stable


FIGURES = ("ms", "mt", "gain_margin", "phase_margin", "delay_margin", "ks", "w_ms", "w_gc",
           "w_pc", "w_ks")


@pytest.mark.parametrize(("plant", "pid"), [
    (PAPER_PLANT, PID(2.0, 1.6, 0.3, 0.1)),
    (IPTD(0.5, 0.4), PID(1.5, 0.3)),
], ids=["foptd-pid", "iptd-pi"])
def test_small_sample_time_tends_to_the_continuous_frequency_metrics(plant, pid):
    """Tustin, Ts = theta/75, theta/150, theta/300 (IPTD: theta/100 .. theta/400): the
    ZOH costs about w Ts/2 of phase, so every figure is off by O(Ts): the errors halve
    with Ts (ratios 1.6 to 2.5) and are below 2e-3 relative at the smallest Ts (measured
    0.4e-3 to 1.6e-3)."""
    cont = frequency_metrics(plant, pid)
    errs = []
    for Ts in (0.004, 0.002, 0.001):
        fm = sampled_frequency_metrics(plant, pid, Implementation(Ts, "tustin"))
        assert fm.stable
        errs.append({k: abs(getattr(fm, k) / getattr(cont, k) - 1.0) for k in FIGURES})
    for k in FIGURES:
        assert errs[2][k] < 2e-3, k
    for k in ("ms", "gain_margin", "phase_margin", "delay_margin", "w_ms", "w_pc"):
        assert 1.6 < errs[0][k] / errs[1][k] < 2.5 and 1.6 < errs[1][k] / errs[2][k] < 2.5, k


@pytest.mark.parametrize(("pid", "points"), [
    (PID(0.05, 0.02), 50),       # integral action: |L| -> inf as w -> 0
    (PID(1.5, 0.0), 20),         # a P controller: |L(z = 1)| = 1.5
])
def test_a_gain_crossover_below_the_grid_is_found(pid, points):
    """A coarse grid (first point w Ts = pi/points, 1.3 and 3.1 rad/s here) above the gain
    crossover: it is found below the grid (python-control's crossing, 1e-6)."""
    plant, Ts = FOPTD(1.0, 1.0, 0.3), 0.05
    fm = sampled_frequency_metrics(plant, pid, Implementation(Ts), points=points)
    assert fm.w_gc < math.pi / points / Ts
    L = _controller(pid, Ts, "backward")[1] * _pulse(plant, Ts)
    _, _, pm, w_gc, dm, _ = _oracle_margins(L, Ts)
    assert fm.w_gc == pytest.approx(w_gc, rel=1e-6)
    assert fm.phase_margin == pytest.approx(pm, rel=1e-6)
    assert fm.delay_margin == pytest.approx(dm, rel=1e-6)


@pytest.mark.parametrize("points", [2, 2.5, True, "400"])
def test_frequency_metrics_bad_points(points):
    with pytest.raises(ParameterError, match="^points: "):
        sampled_frequency_metrics(PAPER_PLANT, PAPER_PID, Implementation(0.05), points=points)
    with pytest.raises(ParameterError, match="^points: "):
        sampled_sensitivity(PAPER_PLANT, PAPER_PID, Implementation(0.05), points=points)


def test_frequency_metrics_refuse_a_continuous_implementation():
    with pytest.raises(ParameterError, match="^implementation: "):
        sampled_frequency_metrics(PAPER_PLANT, PAPER_PID, Implementation())
