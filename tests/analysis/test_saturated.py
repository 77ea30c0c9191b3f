"""The continuous PID with output limits and anti-windup (issue 21), each against an
independent computation:

* a fine fixed-step RK4 integration of the delay-differential system, the delay a
  history buffer of the controller output (at every step's start, midpoint and end; the
  midpoint state from the cubic Hermite interpolant of the states and their derivatives,
  the classical dense output of RK4 for delay equations), the right-hand side written
  out from the definitions (u = clip(v), the anti-windup law evaluated at every stage,
  sliding left to the fixed step to chatter through);
* ``optune.simulate`` with the limits out of reach;
* the sampled loop (``simulate_deployed`` with a sample time) as Ts -> 0;
* the numbers of issue 21's table (paper optimum, limits +-2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import tf2ss

from optune.analysis.deployed import simulate_deployed
from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.discrete import Implementation, tracking_time_rule
from optune.model.plants import FOPTD, IPTD, PAPER_PLANT, SOPTD, RationalPlant

#: The paper's optimum (README, tests/golden/paper_result.json).
PAPER_PID = PID(2.598189089444988, 2.3082646235055857, 0.28701615042349626, 0.01)


# ----------------------------------------------------------------------------- oracle
def _plant_ode(plant):
    """(A, B, C, D) written from the plant's parameters (scipy's form for num/den)."""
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


#: Sub-steps of an RK4 step in which the clamping switches.
SUB = 64


def _rk4(plant, pid, limits, aw, Tt, r, d, horizon, h):
    """The continuous limited loop by classical RK4 at the fixed step h (theta a
    multiple of h). State z = [x, I, F], I the integral term in units of u."""
    A, B, C, D = _plant_ode(plant)
    n = A.shape[0]
    kp, ki, kd, tf, b, cw = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
    kdt = kd / tf if kd else 0.0
    lo, hi = limits
    J = round(plant.theta / h)
    assert abs(J * h - plant.theta) < 1e-12 and J >= 1
    N = round(horizon / h)

    def ctrl(z, w):
        y = C @ z[:n] + D * w
        v = kp * (b * r - y) + z[n] + kdt * (cw * r - y - z[n + 1])
        return y, v, min(max(v, lo), hi)

    clamped = []

    def rhs(z, w):
        y, v, u = ctrl(z, w)
        e = r - y
        dz = np.empty(n + 2)
        dz[:n] = A @ z[:n] + B * w
        if aw == "back_calculation":
            dI = ki * e + (u - v) / Tt
        elif aw == "clamping" and u != v and ki * e * (v - u) > 0.0:
            dI = 0.0
            clamped.append(True)
        else:
            dI = ki * e
            clamped.append(False)
        dz[n] = dI
        dz[n + 1] = (cw * r - y - z[n + 1]) / tf if kd else 0.0
        return dz

    def rk4(z, hh, w0, wm, w1):
        k1 = rhs(z, w0)
        k2 = rhs(z + 0.5 * hh * k1, wm)
        k3 = rhs(z + 0.5 * hh * k2, wm)
        k4 = rhs(z + hh * k3, w1)
        return z + hh / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4), k1

    def w_at(s, w0, wm, w1):      # the quadratic through the step's three input values
        q = s / h
        return w0 * (2 * q - 1) * (q - 1) + wm * 4 * q * (1 - q) + w1 * q * (2 * q - 1)

    # the controller output at every step's start, midpoint and end (left limit)
    u_s, u_m, u_e = np.zeros(N), np.zeros(N), np.zeros(N)
    y_s, y_m, y_e = np.zeros(N), np.zeros(N), np.zeros(N)
    z = np.zeros(n + 2)
    for i in range(N):
        m = i - J
        if m >= 0:
            w0, wm, w1 = u_s[m] + d, u_m[m] + d, u_e[m] + d
        else:
            w0 = wm = w1 = 0.0
        clamped.clear()
        z1, k1 = rk4(z, h, w0, wm, w1)
        if len(set(clamped)) > 1:
            # the clamping switches inside the step (a discontinuous right-hand side,
            # where RK4 is only first order): the step again in SUB sub-steps
            z1, hs = z, h / SUB
            for q in range(SUB):
                s0 = q * hs
                z1, _ = rk4(z1, hs, w_at(s0, w0, wm, w1), w_at(s0 + 0.5 * hs, w0, wm, w1),
                            w_at(s0 + hs, w0, wm, w1))
        f1 = rhs(z1, w1)
        zm = 0.5 * (z + z1) + h / 8.0 * (k1 - f1)          # Hermite at the midpoint
        y_s[i], _, u_s[i] = ctrl(z, w0)
        y_m[i], _, u_m[i] = ctrl(zm, wm)
        y_e[i], _, u_e[i] = ctrl(z1, w1)
        z = z1
    t0 = np.arange(N) * h
    tm = t0 + 0.5 * h

    def simpson(f0, fm, f1):
        return float(np.sum(h / 6.0 * (f0 + 4.0 * fm + f1)))

    e0, em, e1 = r - y_s, r - y_m, r - y_e
    ys = np.concatenate([y_s, y_m, y_e])
    return {"iae": simpson(abs(e0), abs(em), abs(e1)),
            "ise": simpson(e0**2, em**2, e1**2),
            "itae": simpson(t0 * abs(e0), tm * abs(em), (t0 + h) * abs(e1)),
            "itse": simpson(t0 * e0**2, tm * em**2, (t0 + h) * e1**2),
            "max": float(ys.max()), "min": float(ys.min()),
            "t": np.concatenate([t0, tm]), "y": np.concatenate([y_s, y_m]),
            "u": np.concatenate([u_s, u_m])}


CASES = [
    # plant, pid, limits, scenario: every plant class, the kick, a reverse-acting loop,
    # a load step; sliding (clamping) on the SOPTD, the IPTD and the biproper plant
    (PAPER_PLANT, PAPER_PID, (-2.0, 2.0), "setpoint"),
    (FOPTD(-2.0, 3.0, 0.6), PID(-0.9, -0.3, -0.4, 0.08, b=0.7), (-0.8, 0.1), "setpoint"),
    (SOPTD(1.5, (2.0, 0.5), delay=0.25), PID(3.0, 1.5, 1.2, 0.1, c=0.0), (-0.9, 1.0),
     "disturbance"),
    (IPTD(0.5, 0.4), PID(1.5, 0.3), (-0.9, 0.9), "disturbance"),
    (RationalPlant([0.5, 1.0], [2.0, 1.0], delay=0.25), PID(0.8, 0.9, 0.0), (-1.1, 1.1),
     "setpoint"),
    (RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], delay=0.4), PID(1.2, 0.5, 0.3, 0.1),
     (-0.5, 2.0), "setpoint"),
]
IDS = ["paper", "reverse-acting", "soptd-load", "iptd-load", "biproper", "inverse-response"]
#: The cases run by default (the rest are slow: ~1 s of pure-Python RK4 each).
FAST = {("paper", "none"), ("paper", "clamping"), ("paper", "back_calculation"),
        ("soptd-load", "clamping"), ("biproper", "back_calculation")}


def _params():
    for case, cid in zip(CASES, IDS, strict=True):
        for aw in ("none", "clamping", "back_calculation"):
            marks = () if (cid, aw) in FAST else (pytest.mark.slow,)
            yield pytest.param(*case, aw, id=f"{cid}-{aw}", marks=marks)


@pytest.mark.parametrize(("plant", "pid", "limits", "scenario", "aw"), list(_params()))
def test_matches_a_fine_step_rk4_integration(plant, pid, limits, scenario, aw):
    horizon = 6.0
    size = 1.0 if scenario == "setpoint" else 0.8
    res = simulate_deployed(plant, pid, Implementation(output_limits=limits, anti_windup=aw),
                            horizon, scenario=scenario, size=size)
    assert res.saturated
    assert res.controller is None and res.t_k.size == 0
    Tt = tracking_time_rule(pid) if pid.ki else None
    r, d = (size, 0.0) if scenario == "setpoint" else (0.0, size)
    h = plant.theta / 200.0
    ref = _rk4(plant, pid, limits, aw, Tt, r, d, horizon, h)
    m = res.metrics
    for name in ("iae", "ise", "itae", "itse"):
        assert getattr(m, name) == pytest.approx(ref[name], rel=2e-5), name
    ymax, ymin = float(np.max(res.y)), float(np.min(res.y))
    assert ymax == pytest.approx(ref["max"], abs=2e-5)
    assert ymin == pytest.approx(ref["min"], abs=2e-5)
    if scenario == "setpoint":
        yf = abs(res.y_final)
        sg = math.copysign(1.0, res.y_final)
        ref_peak = ref["max"] if sg > 0 else -ref["min"]
        assert m.overshoot_pct == pytest.approx(max(0.0, 100.0 * (ref_peak - yf) / yf),
                                                abs=2e-3)
        # the exact peak is not below any node of the dense output
        assert m.overshoot_pct >= 100.0 * (np.max(sg * res.y) - yf) / yf - 1e-12
    # the dense output: y and u between the nodes too (Hermite on y, u piecewise linear
    # between nodes that resolve it)
    # (away from the multiples of theta, where a feedthrough makes y jump)
    resp = res.as_response()
    q = ref["t"] / plant.theta
    away = np.abs(q - np.round(q)) > 1e-9
    np.testing.assert_allclose(resp.y_at(ref["t"][away]), ref["y"][away], atol=5e-5)
    assert np.all((res.u >= limits[0]) & (res.u <= limits[1]))


# ----------------------------------------------------------------------------- issue 21
@pytest.mark.parametrize(("aw", "overshoot", "itae"), [
    ("none", 11.3, 0.592), ("back_calculation", 0.0, 0.614), ("clamping", 0.0, 0.458)])
def test_issue_21_table_continuous_limited_rows(aw, overshoot, itae):
    """'continuous, output limited to +-2 (2x the steady state)': no anti-windup 11.3 % /
    0.592; back-calculation with Tt = sqrt(Ti Td) 0.0 % / 0.614; clamping 0.0 % / 0.458."""
    m = simulate_deployed(PAPER_PLANT, PAPER_PID,
                          Implementation(output_limits=(-2, 2), anti_windup=aw),
                          10.0).metrics
    assert round(m.overshoot_pct, 1) == overshoot
    assert round(m.itae, 3) == itae


@pytest.mark.parametrize("aw", [pytest.param("none", marks=pytest.mark.slow),
                                pytest.param("clamping", marks=pytest.mark.slow),
                                "back_calculation"])
def test_the_grid_is_converged(aw):
    """Quartering the interpolation step changes the metrics by < 1e-6 relative (the
    only approximation: the delayed input's cubic Hermite interpolant)."""
    impl = Implementation(output_limits=(-2, 2), anti_windup=aw)
    a = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 10.0).metrics
    b = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 10.0, step=0.0025).metrics
    for name in ("iae", "ise", "itae", "itse"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-6), (aw, name)
    assert a.overshoot_pct == pytest.approx(b.overshoot_pct, abs=1e-6)


# ----------------------------------------------------------------------------- linear
@pytest.mark.parametrize(("plant", "pid", "scenario", "aw"), [
    (PAPER_PLANT, PAPER_PID, "setpoint", "none"),
    (PAPER_PLANT, PAPER_PID, "setpoint", "clamping"),
    (PAPER_PLANT, PAPER_PID, "disturbance", "back_calculation"),
    (SOPTD(1.5, (2.0, 0.5), delay=0.25), PID(3.0, 1.5, 1.2, 0.1, c=0.0), "disturbance",
     "clamping"),
    (IPTD(0.5, 0.4), PID(1.5, 0.3), "disturbance", "back_calculation"),
    (RationalPlant([0.5, 1.0], [2.0, 1.0], delay=0.25), PID(0.8, 0.9, 0.1, 0.05),
     "setpoint", "none"),
])
def test_limits_out_of_reach_give_the_exact_simulator(plant, pid, scenario, aw):
    res = simulate_deployed(plant, pid, Implementation(output_limits=(-1e3, 1e3),
                                                       anti_windup=aw),
                            8.0, scenario=scenario)
    ref = simulate(plant, pid, 8.0, scenario=scenario)
    assert not res.saturated and res.switches == ((0.0, "linear"),)
    # the same nodes and the same interpolation of the delayed input: the same numbers
    common = np.intersect1d(ref.t, res.t)
    assert common.size > 0.8 * np.unique(ref.t).size
    np.testing.assert_allclose(np.interp(common, res.t, res.y),
                               np.interp(common, ref.t, ref.y), rtol=0, atol=1e-12)
    mr, m = step_metrics(ref, integrating=plant.integrating), res.metrics
    assert m.rise_time == pytest.approx(mr.rise_time, rel=1e-9, nan_ok=True)
    assert m.settling_time == pytest.approx(mr.settling_time, rel=1e-9, nan_ok=True)
    for name in ("iae", "ise", "itae", "itse", "peak"):
        assert getattr(m, name) == pytest.approx(getattr(mr, name), rel=2e-6), name
    # and without limits at all
    free = simulate_deployed(plant, pid, Implementation(), 8.0, scenario=scenario)
    np.testing.assert_array_equal(free.y, res.y)


# ----------------------------------------------------------------------------- Ts -> 0
@pytest.mark.parametrize("aw", ["none", "back_calculation"])
def test_the_sampled_loop_tends_to_the_continuous_one(aw):
    """The tustin loop's ITAE error halves with Ts (O(Ts)) and its Richardson
    extrapolation is the continuous value."""
    limits = (-2.0, 2.0)
    cont = simulate_deployed(PAPER_PLANT, PAPER_PID,
                             Implementation(output_limits=limits, anti_windup=aw),
                             10.0).metrics
    itae = [simulate_deployed(PAPER_PLANT, PAPER_PID,
                              Implementation(Ts, "tustin", output_limits=limits,
                                             anti_windup=aw), 10.0).metrics.itae
            for Ts in (0.002, 0.001)]
    errs = [abs(v - cont.itae) for v in itae]
    assert 1.7 < errs[0] / errs[1] < 2.4
    assert 2 * itae[1] - itae[0] == pytest.approx(cont.itae, rel=5e-5)


@pytest.mark.slow
def test_the_sampled_clamping_tends_to_the_continuous_one():
    """Clamping switches on the sample grid (its error O(Ts) with a jittering
    coefficient): within 2 Ts of the continuous ITAE at every Ts, and closer at the
    smallest."""
    impl = Implementation(output_limits=(-2, 2), anti_windup="clamping")
    cont = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 10.0).metrics.itae
    for disc in ("backward", "tustin"):
        errs = []
        for Ts in (0.001, 0.0005, 0.00025, 0.000125):
            m = simulate_deployed(PAPER_PLANT, PAPER_PID,
                                  Implementation(Ts, disc, output_limits=(-2, 2),
                                                 anti_windup="clamping"), 10.0).metrics
            errs.append(abs(m.itae - cont))
            assert errs[-1] < 2.0 * Ts
        assert errs[-1] < 0.25 * errs[0]


# ----------------------------------------------------------------------------- structure
@pytest.mark.parametrize("aw", ["none", "clamping", "back_calculation"])
def test_a_reverse_acting_loop_is_the_mirror_of_the_direct_one(aw):
    direct = simulate_deployed(FOPTD(2.0, 3.0, 0.6), PID(0.9, 0.3, 0.4, 0.08, b=0.7),
                               Implementation(output_limits=(-0.1, 0.8), anti_windup=aw),
                               6.0)
    reverse = simulate_deployed(FOPTD(-2.0, 3.0, 0.6), PID(-0.9, -0.3, -0.4, 0.08, b=0.7),
                                Implementation(output_limits=(-0.8, 0.1), anti_windup=aw),
                                6.0)
    assert direct.saturated
    np.testing.assert_allclose(reverse.y, direct.y, atol=1e-12)
    np.testing.assert_allclose(reverse.u, -direct.u, atol=1e-12)
    assert [t for t, _ in reverse.switches] == pytest.approx([t for t, _ in direct.switches],
                                                             abs=1e-12)
    assert reverse.metrics.itae == pytest.approx(direct.metrics.itae, rel=1e-12)


def test_step_size_scales_with_the_limits():
    impl = Implementation(output_limits=(-1.5, 1.5), anti_windup="back_calculation")
    wide = Implementation(output_limits=(-3.0, 3.0), anti_windup="back_calculation")
    one = simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 5.0, scenario="disturbance")
    two = simulate_deployed(PAPER_PLANT, PAPER_PID, wide, 5.0, scenario="disturbance",
                            size=2.0)
    np.testing.assert_allclose(two.y, 2.0 * one.y, atol=1e-12)
    assert two.metrics.iae == pytest.approx(2.0 * one.metrics.iae, rel=1e-10)


def test_switches_are_where_v_meets_the_limit():
    """Each switch into or out of the linear mode is at v = L: the dense u is at the
    limit on both sides of a switch out of saturation, and u leaves it smoothly (u
    continuous: no jump without a feedthrough)."""
    res = simulate_deployed(PAPER_PLANT, PAPER_PID,
                            Implementation(output_limits=(-2, 2),
                                           anti_windup="back_calculation"), 10.0)
    assert [m for _, m in res.switches] == ["saturated_high", "linear", "saturated_high",
                                            "linear"]
    for t_s, _ in res.switches[1:]:
        i = np.nonzero(res.t == t_s)[0]
        assert i.size >= 1
        np.testing.assert_allclose(res.u[i], 2.0, atol=1e-9)
    assert np.max(np.abs(np.diff(res.u))) < 0.1


# ----------------------------------------------------------------------------- bad input
def test_what_the_continuous_limited_loop_refuses():
    impl = Implementation(output_limits=(-2, 2))
    with pytest.raises(ParameterError, match="^plant: "):
        simulate_deployed(RationalPlant([1.0], [1.0, 1.0]), PAPER_PID, impl, 5.0)
    with pytest.raises(ParameterError, match="^derivative_filter: "):
        simulate_deployed(PAPER_PLANT, PID(1.0, 1.0, 0.2, 0.0), impl, 5.0)
    with pytest.raises(ParameterError, match="^step: "):
        simulate_deployed(PAPER_PLANT, PAPER_PID, impl, 5.0, step=0.0)
    with pytest.raises(ParameterError, match="^step: "):
        simulate_deployed(PAPER_PLANT, PAPER_PID, Implementation(0.05), 5.0, step=0.01)
    with pytest.raises(ParameterError, match="^horizon: "):
        simulate_deployed(PAPER_PLANT, PAPER_PID, impl, -1.0)


def test_an_unstable_loop_grows_without_limits_and_cycles_with_them():
    """Three times the paper's kp: the linear loop is unstable (as optune.simulate
    says); with limits +-2 the output stays bounded and switches periodically (a limit
    cycle)."""
    pid = PID(3 * PAPER_PID.kp, PAPER_PID.ki, PAPER_PID.kd, PAPER_PID.tf)
    free = simulate_deployed(PAPER_PLANT, pid, Implementation(), 20.0)
    ref = simulate(PAPER_PLANT, pid, 20.0)
    assert np.max(np.abs(free.y[free.t > 15.0])) > 1e3
    common = np.intersect1d(ref.t, free.t)
    np.testing.assert_allclose(np.interp(common, free.t, free.y),
                               np.interp(common, ref.t, ref.y), rtol=1e-9, atol=1e-12)
    lim = simulate_deployed(PAPER_PLANT, pid, Implementation(output_limits=(-2, 2)), 20.0)
    assert np.max(np.abs(lim.y)) < 2.0 and len(lim.switches) > 20
    gaps = np.diff([t for t, m in lim.switches if m == "saturated_high"][-4:])
    np.testing.assert_allclose(gaps, gaps[0], rtol=1e-3)
