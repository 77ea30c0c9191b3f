"""Tests of optune.analysis.metrics: step metrics vs analytic responses and ``control.step_info``,
integral criteria vs scipy quad, and the paper's performance table.

Most tests build a :class:`optune.Response` directly from an analytic (or python-control)
response, so the metrics are checked independently of optune's simulators.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

import optune
from optune.analysis.metrics import CRITERIA, Metrics, integral_criteria, integrals, step_metrics
from optune.analysis.simulation import Response, simulate, simulate_pade
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.plants import FOPTD

PAPER = FOPTD(1.0, 1.0, 0.3)


def _response(t, y, dy, *, r=1.0, d=0.0, y_final=1.0, scenario="setpoint", u=None) -> Response:
    return Response(t=t, y=y, dy=dy, u=np.zeros_like(t) if u is None else u, r=r, d=d,
                    y_final=y_final, scenario=scenario, model="analytic")


# --------------------------------------------------------------------------- analytic systems
ZETA, WN = 0.3, 2.0
WD = WN * math.sqrt(1 - ZETA**2)
SIG = ZETA * WN


def y2(t):
    return 1 - np.exp(-SIG * t) * (np.cos(WD * t) + ZETA / math.sqrt(1 - ZETA**2) * np.sin(WD * t))


def dy2(t):
    return WN / math.sqrt(1 - ZETA**2) * np.exp(-SIG * t) * np.sin(WD * t)


def _first_crossing(f, level, t_max, n=200001):
    t = np.linspace(0, t_max, n)
    v = f(t) - level
    i = int(np.nonzero(v >= 0)[0][0])
    return brentq(lambda x: f(x) - level, t[i - 1], t[i], xtol=1e-14)


def _last_exit(f, yf, band, t_max, n=400001):
    t = np.linspace(0, t_max, n)
    out = np.nonzero(np.abs(f(t) - yf) > band)[0]
    i = int(out[-1])
    g = lambda x: abs(f(x) - yf) - band  # noqa: E731
    return brentq(g, t[i], t[i + 1], xtol=1e-14)


def test_second_order_underdamped_vs_closed_forms() -> None:
    """Overshoot exp(-pi zeta/sqrt(1-zeta^2)), peak time pi/wd; rise and settling times by
    root finding on the analytic y (2 % band, 10-90 %)."""
    t = np.linspace(0.0, 20.0, 2001)  # dt = 0.01
    m = step_metrics(_response(t, y2(t), dy2(t)))
    os_ref = 100 * math.exp(-math.pi * ZETA / math.sqrt(1 - ZETA**2))
    assert m.overshoot_pct == pytest.approx(os_ref, abs=1e-6)
    assert m.peak == pytest.approx(1 + os_ref / 100, abs=1e-8)
    assert m.peak_time == pytest.approx(math.pi / WD, abs=1e-6)
    tr = _first_crossing(y2, 0.9, 5.0) - _first_crossing(y2, 0.1, 5.0)
    assert m.rise_time == pytest.approx(tr, abs=1e-6)
    assert m.settling_time == pytest.approx(_last_exit(y2, 1.0, 0.02, 20.0), abs=1e-6)
    assert m.ess == 0.0 and m.undershoot_pct == 0.0


@pytest.mark.parametrize("T", [0.5, 2.0])
def test_first_order_lag_closed_forms(T: float) -> None:
    """y = 1 - e^(-t/T): t_r = T ln 9, t_s = T ln 50, no overshoot."""
    t = np.linspace(0.0, 12 * T, 1201)
    m = step_metrics(_response(t, 1 - np.exp(-t / T), np.exp(-t / T) / T))
    assert m.rise_time == pytest.approx(T * math.log(9.0), rel=1e-7)
    assert m.settling_time == pytest.approx(T * math.log(50.0), rel=1e-7)
    assert m.overshoot_pct == 0.0 and m.undershoot_pct == 0.0
    assert m.peak == pytest.approx(1 - math.exp(-12), rel=1e-12)


def test_crossings_are_interpolated_not_snapped_to_the_grid() -> None:
    """On a coarse grid (dt = 0.1) optune's rise time stays within 1e-4 of the exact value,
    whereas a sample-based step_info is off by up to dt."""
    t = np.linspace(0.0, 20.0, 201)
    m = step_metrics(_response(t, y2(t), dy2(t)))
    tr = _first_crossing(y2, 0.9, 5.0) - _first_crossing(y2, 0.1, 5.0)
    assert abs(m.rise_time - tr) < 1e-4
    info = ct.step_info(y2(t), t, yfinal=1.0)
    assert abs(info["RiseTime"] - tr) > 1e-3  # the snapped value: why interpolation matters


def _step_info_compare(m: Metrics, info: dict, dt: float) -> None:
    """step_info snaps crossings to the first sample past them: |difference| <= dt."""
    assert abs(m.rise_time - info["RiseTime"]) <= dt
    assert 0.0 <= info["SettlingTime"] - m.settling_time <= dt + 1e-12
    assert abs(m.peak_time - info["PeakTime"]) <= dt
    # the sampled peak is below the true one by at most ~ dt^2/8 |y''|
    assert m.overshoot_pct == pytest.approx(info["Overshoot"], abs=1e-3)
    assert m.overshoot_pct >= info["Overshoot"] - 1e-12
    assert m.peak == pytest.approx(info["Peak"], abs=1e-5)


@pytest.mark.parametrize(
    "sys",
    [ct.tf([WN**2], [1, 2 * ZETA * WN, WN**2]), ct.tf([4.0], [1.0, 2.0, 4.0]),
     ct.tf([1.0, 3.0], [1.0, 2.5, 3.0]), ct.tf([2.0], [1.5, 1.0])],
    ids=["zeta0.3", "zeta0.5", "with-zero", "first-order-gain2"],
)
def test_agrees_with_control_step_info(sys) -> None:
    dt = 1e-3
    t = np.arange(0.0, 25.0 + dt / 2, dt)
    y = ct.step_response(sys, T=t).outputs
    s = ct.tf("s")
    dy = ct.step_response(ct.minreal(s * sys, verbose=False), T=t).outputs  # impulse response
    yf = float(ct.dcgain(sys))
    m = step_metrics(_response(t, y, dy, y_final=yf))
    _step_info_compare(m, ct.step_info(sys, T=t), dt)


@pytest.mark.parametrize("order", [1, 3])
@pytest.mark.parametrize("pid", [PID(1.67, 1.67), PID(3.5341, 6.5301, 0.4782, tf=0.01)],
                         ids=["PI", "PID"])
def test_pade_loop_metrics_agree_with_step_info(order: int, pid: PID, ct_loop) -> None:
    dt = 1e-3
    r = simulate_pade(PAPER, pid, order, 12.0, step=dt)
    m = step_metrics(r)
    info = ct.step_info(ct_loop(PAPER, pid, order).T, T=r.t)
    _step_info_compare(m, info, dt)
    assert m.undershoot_pct == pytest.approx(info["Undershoot"], abs=1e-6)


def test_undershoot_of_the_biproper_pade_loop() -> None:
    """Ideal-D Padé(1) loop: y(0+) = L(inf)/(1 + L(inf)), L(inf) = -kd k/tau (Padé -> -1):
    -0.473/(1 - 0.473) = -0.8975, i.e. 89.75 % undershoot."""
    r = simulate_pade(PAPER, PID(4.6, 11.194, 0.473), 1, 10.0)
    m = step_metrics(r)
    assert m.undershoot_pct == pytest.approx(100 * 0.473 / 0.527, rel=1e-9)
    assert math.isinf(m.max_u) and math.isinf(m.tv_u)  # impulse kd delta(t) in u


def test_negative_final_value_uses_its_magnitude() -> None:
    """A reverse-signed response (y -> -2) has the same rise/settling/overshoot as +y."""
    t = np.linspace(0.0, 20.0, 2001)
    mp = step_metrics(_response(t, 2 * y2(t), 2 * dy2(t), r=2.0, y_final=2.0))
    mn = step_metrics(_response(t, -2 * y2(t), -2 * dy2(t), r=-2.0, y_final=-2.0))
    for f in ("rise_time", "settling_time", "overshoot_pct", "peak", "peak_time"):
        assert getattr(mn, f) == pytest.approx(getattr(mp, f), rel=1e-12)


# --------------------------------------------------------------------------- integral criteria
def _first_order_criteria(T: float, H: float) -> dict[str, float]:
    """e = exp(-t/T) over [0, H] (closed forms; -> T/2, T, T^2, T^2/4 as H -> inf)."""
    a, b = math.exp(-H / T), math.exp(-2 * H / T)
    return {"ise": T / 2 * (1 - b), "iae": T * (1 - a),
            "itae": T**2 * (1 - (1 + H / T) * a), "itse": T**2 / 4 * (1 - (1 + 2 * H / T) * b)}


@pytest.mark.parametrize("T", [0.5, 1.0, 3.0])
def test_integral_criteria_of_a_first_order_error(T: float) -> None:
    H = 40 * T
    t = np.linspace(0.0, H, 4001)
    r = _response(t, 1 - np.exp(-t / T), np.exp(-t / T) / T)
    ic = integral_criteria(r)
    ref = _first_order_criteria(T, H)
    for k in CRITERIA:
        assert ic[k] == pytest.approx(ref[k], rel=1e-9)
    # infinite-horizon values: ISE = T/2, IAE = T, ITAE = T^2, ITSE = T^2/4
    inf = {"ise": T / 2, "iae": T, "itae": T**2, "itse": T**2 / 4}
    for k in CRITERIA:
        assert ic[k] == pytest.approx(inf[k], rel=1e-9)  # e^(-40) is negligible
        assert step_metrics(r).criterion(k) == pytest.approx(ic[k], rel=1e-15)


def test_integral_criteria_are_fourth_order_on_a_coarse_grid() -> None:
    """h = T/10: the Hermite-corrected trapezoid is within 1e-5 (a plain trapezoid would be
    ~3e-3 off for ISE)."""
    T, H = 1.0, 40.0
    t = np.linspace(0.0, H, 401)
    ic = integral_criteria(_response(t, 1 - np.exp(-t / T), np.exp(-t / T) / T))
    ref = _first_order_criteria(T, H)
    for k in CRITERIA:
        assert ic[k] == pytest.approx(ref[k], rel=1e-5)
    e2 = np.exp(-2 * t / T)
    plain = float(np.sum(0.5 * np.diff(t) * (e2[1:] + e2[:-1])))
    assert abs(plain - ref["ise"]) / ref["ise"] > 1e-3


def test_integral_criteria_of_an_oscillating_error_vs_quad() -> None:
    """e = 1 - y of the zeta = 0.3 second-order step changes sign: |e| is integrated piecewise
    between its analytic zeros tan(wd t) = -sqrt(1-zeta^2)/zeta."""
    H = 20.0
    phi = math.atan2(-math.sqrt(1 - ZETA**2), ZETA)
    zeros = [t0 for m in range(40) if 0 < (t0 := (phi + m * math.pi) / WD) < H]
    pieces = list(zip([0.0] + zeros, zeros + [H], strict=False))

    def e(x):
        return 1 - y2(x)

    ref = {
        "iae": sum(quad(lambda x: abs(e(x)), a, b, epsabs=1e-14)[0] for a, b in pieces),
        "itae": sum(quad(lambda x: x * abs(e(x)), a, b, epsabs=1e-14)[0] for a, b in pieces),
        "ise": sum(quad(lambda x: e(x) ** 2, a, b, epsabs=1e-14)[0] for a, b in pieces),
        "itse": sum(quad(lambda x: x * e(x) ** 2, a, b, epsabs=1e-14)[0] for a, b in pieces),
    }
    t = np.linspace(0.0, H, 2001)  # dt = 0.01
    ic = integral_criteria(_response(t, y2(t), dy2(t)))
    for k in CRITERIA:
        assert ic[k] == pytest.approx(ref[k], rel=1e-6)


def test_criterion_name_is_validated() -> None:
    t = np.linspace(0.0, 5.0, 51)
    m = step_metrics(_response(t, 1 - np.exp(-t), np.exp(-t)))
    with pytest.raises(ValueError, match=r"^criterion: must be one of ise, iae, itae, itse"):
        m.criterion("mse")
    assert set(m.as_dict()) >= {"rise_time", "settling_time", "overshoot_pct", "ise", "tv_u"}


# --------------------------------------------------------------------------- control effort
def test_max_u_and_tv_u_of_a_filtered_kick() -> None:
    """u(0+) = kp b + kd c/tf is the largest control action of the paper's filtered PID."""
    pid = PID(3.5341, 6.5301, 0.4782, tf=0.01)
    m = step_metrics(simulate(PAPER, pid, 10.0))
    assert m.max_u == pytest.approx(3.5341 + 0.4782 / 0.01, rel=1e-12)
    assert m.tv_u >= 2 * m.max_u - 1.0  # up to 51.35 and back down to ~1


def test_unsettled_response_has_infinite_settling_time() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    y = 1 - np.cos(3 * t)  # never settles
    m = step_metrics(_response(t, y, 3 * np.sin(3 * t)))
    assert math.isinf(m.settling_time)


# --------------------------------------------------------------------------- disturbance
def test_disturbance_metrics() -> None:
    r = simulate(PAPER, PID(1.67, 1.67), 20.0, scenario="disturbance", step=0.002)
    m = step_metrics(r)
    assert math.isnan(m.rise_time) and math.isnan(m.overshoot_pct)
    assert m.peak == pytest.approx(np.max(np.abs(r.y)), abs=1e-6)
    i = int(np.nonzero(np.abs(r.y) > 0.02)[0][-1])  # k = 1, d = 1: band 0.02
    assert r.t[i] <= m.settling_time <= r.t[i + 1]


def test_disturbance_settling_band_is_two_percent_of_k_d() -> None:
    plant = FOPTD(2.0, 1.0, 0.3)
    r = simulate(plant, PID(0.8, 0.8), 30.0, scenario="disturbance", step=0.002)
    band = 0.02 * abs(plant.k * r.d)
    i = int(np.nonzero(np.abs(r.y) > band)[0][-1])
    assert r.t[i] <= step_metrics(r).settling_time <= r.t[i + 1]


# --------------------------------------------------------------------------- paper table
def test_simc_tight_on_the_exact_delay_matches_paper_table() -> None:
    """Paper Table 'Performance characteristics' (SIMC-PI, tau_c = theta, Kp = Ki = 1.67):
    t_s 1.82, t_r 0.57, OV 4.12 %, peak 1.04. Tolerance: half a unit of the printed digit."""
    m = step_metrics(simulate(PAPER, PID(1.67, 1.67), 10.0))
    assert m.settling_time == pytest.approx(1.82, abs=0.005)
    assert m.rise_time == pytest.approx(0.57, abs=0.005)
    assert m.overshoot_pct == pytest.approx(4.12, abs=0.005)
    assert m.peak == pytest.approx(1.04, abs=0.005)
    assert m.ess == 0.0


def test_simc_smooth_on_the_exact_delay_matches_paper_table() -> None:
    """SIMC-PI tau_c = 1.5 theta, Kp = Ki = 1.33: t_s 1.64, t_r 0.85, OV 0.07 %, peak 1.00.
    t_s, t_r, peak within half a unit; OV within one unit (0.01): optune gives 0.062."""
    m = step_metrics(simulate(PAPER, PID(1.33, 1.33), 10.0))
    assert m.settling_time == pytest.approx(1.64, abs=0.005)
    assert m.rise_time == pytest.approx(0.85, abs=0.005)
    assert m.overshoot_pct == pytest.approx(0.07, abs=0.01)
    assert m.peak == pytest.approx(1.00, abs=0.005)


def test_imc_row_matches_with_matlab_stepinfo_semantics() -> None:
    """The IMC row (t_s 5.99, t_r 3.22, peak 0.999) is reproduced by the exact-delay response
    over 10 s when the final value is the *last sample* (MATLAB stepinfo(y, t) semantics),
    not the DC gain optune uses."""
    r = simulate(PAPER, PID(0.555, 0.555), 10.0, step=0.001)
    info = ct.step_info(r.y, r.t, yfinal=r.y[-1])
    assert info["SettlingTime"] == pytest.approx(5.99, abs=0.005 + 0.001)
    assert info["RiseTime"] == pytest.approx(3.22, abs=0.005 + 0.001)
    assert step_metrics(r).peak == pytest.approx(0.999, abs=5e-4)
    assert step_metrics(r).overshoot_pct == 0.0


def test_zn_pade_row_matches_the_filtered_pade_loop() -> None:
    """Z-N/Padé row (Kp 4.6, Ki 11.194, Kd 0.473): t_s 1.83, t_r 0.14, peak 1.44 and
    (Table 'two cases') OV 44.1 % match the 1/1 Padé loop with Simulink's default derivative
    filter N = 100 (tf = 0.01)."""
    m = step_metrics(simulate_pade(PAPER, PID(4.6, 11.194, 0.473, tf=0.01), 1, 10.0))
    assert m.settling_time == pytest.approx(1.83, abs=0.005)
    assert m.rise_time == pytest.approx(0.14, abs=0.005)
    assert m.peak == pytest.approx(1.44, abs=0.005)
    assert m.overshoot_pct == pytest.approx(44.1, abs=0.05)


# --------------------------------------------------------------------------- unbounded responses
def _no_warnings(func, *args, **kwargs):
    """Call ``func`` with every warning an error (numpy RuntimeWarnings included)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return func(*args, **kwargs)


@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
@pytest.mark.parametrize("model", ["exact", "pade"])
def test_unstable_loop_metrics_raise_no_warning(model: str, scenario: str) -> None:
    """kp = 20 on the paper plant (unstable): 10 s gives |e| ~ 1e13, 150 s |e| ~ 1e200
    (e^2 overflows), 1000 s leaves the float range (NaN samples). Metrics without any
    warning; inf exactly where a value overflows (module docstring)."""
    pid = PID(20.0, 5.0)

    def run(h: float):
        r = (simulate(PAPER, pid, h, scenario=scenario) if model == "exact"
             else simulate_pade(PAPER, pid, 2, h, scenario=scenario))
        return r, _no_warnings(step_metrics, r)

    r10, m10 = run(10.0)
    assert 1e6 < m10.peak < 1e30 and math.isinf(m10.settling_time)
    assert all(math.isfinite(m10.criterion(c)) for c in CRITERIA)

    r150, m150 = run(150.0)
    assert np.all(np.isfinite(r150.y)) and np.max(np.abs(r150.y)) > 1e160
    assert math.isinf(m150.ise) and math.isinf(m150.itse)        # e^2 > 1e308
    assert math.isfinite(m150.iae) and math.isfinite(m150.itae)   # |e| still fits
    assert m150.iae > 1e150 and math.isfinite(m150.peak)

    r1k, m1k = run(1000.0)
    first = int(np.argmax(~np.isfinite(r1k.y)))
    assert first > 0
    assert all(math.isinf(m1k.criterion(c)) for c in CRITERIA)
    assert math.isinf(m1k.peak) and math.isinf(m1k.settling_time)
    assert m1k.peak_time == r1k.t[first]
    assert math.isinf(m1k.max_u) and math.isinf(m1k.tv_u)
    if scenario == "setpoint":
        # the samples before the overflow are those of the shorter simulation
        assert m1k.rise_time == pytest.approx(m10.rise_time, rel=1e-12)
        assert m1k.overshoot_pct > 1e300
    else:
        assert math.isnan(m1k.rise_time) and math.isnan(m1k.overshoot_pct)


def test_integrals_of_a_huge_error_overflow_to_inf_only_where_they_must() -> None:
    """e = 1e200 e^t on [0, 2]: ISE and ITSE exceed the float range (inf); IAE and ITAE
    are 1e200 (e^2 - 1) and 1e200 (e^2 + 1)."""
    t = np.linspace(0.0, 2.0, 20001)
    e = 1e200 * np.exp(t)
    out = _no_warnings(integrals, t, e, e)
    assert math.isinf(out["ise"]) and math.isinf(out["itse"])
    assert out["iae"] == pytest.approx(1e200 * (math.e**2 - 1), rel=1e-9)
    assert out["itae"] == pytest.approx(1e200 * (math.e**2 + 1), rel=1e-9)


@pytest.mark.parametrize("bad", [math.inf, -math.inf, math.nan])
def test_integrals_of_non_finite_samples_are_inf(bad: float) -> None:
    t = np.linspace(0.0, 1.0, 11)
    e = np.exp(-t)
    e[7:] = bad
    out = _no_warnings(integrals, t, e, -e)
    assert all(math.isinf(v) and v > 0 for v in out.values())


def test_response_with_a_nan_tail_is_unbounded_with_finite_early_metrics() -> None:
    """y = 1 - e^-t until t = 6, then NaN (as the simulators mark an overflow): the rise
    time is that of the finite part (ln 9), peak and settling time inf."""
    t = np.linspace(0.0, 10.0, 10001)
    y, dy = 1 - np.exp(-t), np.exp(-t)
    y[t > 6.0] = np.nan
    dy[t > 6.0] = np.nan
    m = _no_warnings(step_metrics, _response(t, y, dy))
    assert m.rise_time == pytest.approx(math.log(9.0), abs=1e-9)
    assert m.overshoot_pct == 0.0 and m.undershoot_pct == 0.0
    assert math.isinf(m.peak) and math.isinf(m.settling_time)
    assert m.peak_time == pytest.approx(t[t > 6.0][0])
    assert all(math.isinf(m.criterion(c)) for c in CRITERIA)
    assert m.max_u == 0.0 and m.tv_u == 0.0     # u is finite (zeros)


def test_all_nan_response_has_well_defined_metrics() -> None:
    t = np.linspace(0.0, 1.0, 11)
    nan = np.full_like(t, np.nan)
    m = _no_warnings(step_metrics, _response(t, nan, nan, u=nan))
    assert math.isnan(m.rise_time) and math.isinf(m.peak) and m.peak_time == 0.0
    assert math.isinf(m.settling_time) and math.isinf(m.ise) and math.isinf(m.max_u)


def test_non_finite_u_gives_infinite_control_effort() -> None:
    t = np.linspace(0.0, 5.0, 501)
    u = np.ones_like(t)
    u[-3:] = np.nan
    m = _no_warnings(step_metrics, _response(t, 1 - np.exp(-t), np.exp(-t), u=u))
    assert math.isinf(m.max_u) and math.isinf(m.tv_u)
    assert math.isfinite(m.ise) and m.rise_time == pytest.approx(math.log(9.0), abs=1e-3)


# --------------------------------------------------------------------------- as_step_info
STEP_INFO_KEYS = ["RiseTime", "SettlingTime", "SettlingMin", "SettlingMax", "Overshoot",
                  "Undershoot", "Peak", "PeakTime", "SteadyStateValue"]


def _ct_setpoint_loop(plant: FOPTD, pid: PID) -> ct.TransferFunction:
    """r -> y of the delay-free loop, assembled with python-control only: G C_r/(1 + G C_y)."""
    G = ct.tf([plant.k], [plant.tau, 1.0])
    s = ct.tf("s")
    C_r = pid.b * pid.kp + pid.ki / s + pid.c * pid.kd * s / (pid.tf * s + 1)
    C_y = pid.kp + pid.ki / s + pid.kd * s / (pid.tf * s + 1)
    return ct.minreal(G * C_r / (1 + G * C_y), verbose=False)


@pytest.mark.parametrize("plant, pid, size", [
    (FOPTD(1.0, 1.0, 0.0), PID(2.0, 3.0, 0.2, 0.05), 1.0),                 # overshoot
    (FOPTD(-2.0, 1.0, 0.0), PID(-1.0, -1.5, 0.0, 0.0, b=0.5), 1.0),        # reverse acting
    (FOPTD(1.0, 2.0, 0.0), PID(1.0, 0.3), 1.0),                            # never settles
    (FOPTD(1.5, 2.0, 0.0), PID(4.0, 6.0, 0.5, 0.02, c=0.0), -2.0),         # negative step
])
def test_as_step_info_matches_python_controls_step_info(plant: FOPTD, pid: PID,
                                                        size: float) -> None:
    """Both simulate the delay-free loop; step_info's values snap to its samples (0.1 ms
    here), optune's are interpolated: they agree within a few sampling steps."""
    H, dt = 10.0, 1e-4
    resp = simulate(plant, pid, H, size=size, step=1e-3)
    info = optune.step_info(resp)     # issue 24 (14): the response once
    assert info == step_metrics(resp).as_step_info(resp)   # the old form still works
    t = np.linspace(0.0, H, int(round(H / dt)) + 1)
    ref = ct.step_info(size * _ct_setpoint_loop(plant, pid), t)
    assert list(info) == list(ref) == STEP_INFO_KEYS
    for key in STEP_INFO_KEYS:
        if math.isnan(ref[key]):
            assert math.isnan(info[key]), key
        elif key in ("RiseTime", "SettlingTime", "PeakTime"):
            assert info[key] == pytest.approx(ref[key], abs=3 * dt), key
        else:   # values: a sample's value within one step's change of y
            assert info[key] == pytest.approx(ref[key], rel=1e-6, abs=1e-3 * abs(size)), key


def test_as_step_info_keeps_step_infos_nan_where_optune_says_inf() -> None:
    resp = simulate(FOPTD(1.0, 2.0, 0.0), PID(1.0, 0.3), 10.0)
    m = step_metrics(resp)
    assert m.settling_time == math.inf
    assert math.isnan(m.as_step_info(resp)["SettlingTime"])


def test_as_step_info_peak_is_the_largest_magnitude_against_the_final_sign() -> None:
    """An undershoot deeper than the peak: step_info's Peak is max |y|."""
    t = np.linspace(0.0, 10.0, 2001)
    y = 1 - np.exp(-t) - 12 * t * np.exp(-2 * t)   # dips to about -1.6 first
    dy = np.gradient(y, t)
    resp = _response(t, y, dy)
    info = step_metrics(resp).as_step_info(resp)
    ref = ct.step_info(y, t, final_output=1.0)
    assert info["Peak"] == pytest.approx(ref["Peak"], rel=1e-5) and info["Peak"] > 1.5
    assert step_metrics(resp).peak < 1.0   # optune's own peak: in the direction of y_f
    assert info["PeakTime"] == pytest.approx(ref["PeakTime"], abs=0.01)
    assert info["Undershoot"] == pytest.approx(ref["Undershoot"], rel=1e-4)


def test_step_info_is_exported_where_step_metrics_is() -> None:
    from optune.analysis import step_info

    assert step_info is optune.step_info and "step_info" in optune.__all__
    resp = simulate(FOPTD(1.0, 1.0, 0.0), PID(2.0, 3.0), 10.0)
    assert list(step_info(resp)) == STEP_INFO_KEYS


@pytest.mark.parametrize("change, message", [
    (dict(scenario="disturbance"), r"^response: as_step_info needs a setpoint response"),
    (dict(y_final=0.0), r"^response: as_step_info needs a finite non-zero final value"),
])
def test_as_step_info_refuses_what_step_info_cannot_normalise(change: dict,
                                                              message: str) -> None:
    from dataclasses import replace

    resp = simulate(PAPER, PID(1.0, 1.0), 5.0)
    m = step_metrics(resp)
    with pytest.raises(ParameterError, match=message):
        m.as_step_info(replace(resp, **change))
