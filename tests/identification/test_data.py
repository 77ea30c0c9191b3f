"""Issue 24: the rows of a real step test read as samples (repeated time stamps), the
drift that trades off against a slow lag, intervals within a parameter's domain, the fit
in any time unit, and the verdicts that leave a model not identified. The TCLab case is
tests/step_data.py's :func:`tclab` (the heater's energy balance through a sensor lag,
independent of optune): its references are the energy balance's steady state and
linearised time constants."""

from __future__ import annotations

import numpy as np
import pytest
from step_data import (
    TCLAB,
    ar1_noise,
    foptd_steps,
    tclab,
    tclab_steady_state,
    tclab_time_constant,
    thermal_lab,
)

from optune import DataError, fit_foptd, fit_iptd, fit_soptd
from optune.identification import Labels, check_step_data, sampling_interval
from optune.identification.response import input_steps
from optune.identification.stepfit import gain_sign

LAB = Labels("Time", "Q1", "T1")
#: The TCLab's static gain (°C/%): the energy balance's steady state at 50 % over 50 %.
K_TCLAB = (tclab_steady_state(TCLAB["step"]) - TCLAB["ambient"]) / TCLAB["step"]


# ============================================================================ repeated stamps
def test_a_step_logged_as_two_rows_at_one_stamp() -> None:
    """TCLab: ``0.0, …, Q1 0`` then ``0.0, …, Q1 50``: one sample at t = 0, the input 0
    before it and 50 from it on, the two readings averaged, the change's time exact."""
    t, u, y = tclab()
    assert t[0] == t[1] == 0.0 and (u[0], u[1]) == (0.0, 50.0)
    data = check_step_data(t, u, y, LAB)
    assert data.rows == t.size and data.t.size == t.size - 1
    assert np.all(np.diff(data.t) > 0.0) and data.t[0] == 0.0
    assert data.u0 == 0.0 and data.u[0] == 50.0
    assert data.y[0] == pytest.approx(0.5 * (y[0] + y[1]))
    assert list(data.exact) == [0.0]
    assert len(data.notes) == 1
    assert "rows 1-2 at Time = 0; there 0 -> 50" in data.notes[0]
    assert "step at that instant" in data.notes[0] and "averaged" in data.notes[0]


def test_a_repeated_stamp_mid_record_is_an_exact_step() -> None:
    """Exact FOPTD data with the step at 20 s logged as two rows (the value before and
    after): the fit recovers the truth and the step's time is exact (no timing
    widening); the same data logged the usual way (the new value from the row at 20 s)
    give the same fit and a sample of timing uncertainty."""
    k, tau, theta, y0 = 1.5, 12.0, 3.3, 4.0
    t = np.arange(0.0, 200.0)
    y = foptd_steps(t, k, tau, theta, [(20.0, 2.0)], y0=y0)
    u = np.where(t >= 20.0, 2.0, 0.0)
    i = 20                                  # the row at t = 20, then its repeat
    tr, ur, yr = np.insert(t, i, t[i]), np.insert(u, i, 0.0), np.insert(y, i, y[i])
    fit = fit_foptd(tr, ur, yr)
    p = fit.plant
    assert (p.k, p.tau, p.theta, fit.y0) == pytest.approx((k, tau, theta, y0), rel=1e-6)
    assert fit.timing == 0.0
    assert fit.intervals["theta"] == fit.noise_intervals["theta"]
    assert any("rows 21-22 at t = 20" in n for n in fit.notes)
    usual = fit_foptd(t, u, y)
    assert usual.plant.theta == pytest.approx(theta, rel=1e-6)
    assert usual.timing == 1.0 and usual.notes == ()


def test_duplicate_rows_are_averaged() -> None:
    """A stamp repeated with one input value: two readings of one output, averaged."""
    t = np.arange(0.0, 30.0)
    u = np.where(t >= 5.0, 1.0, 0.0)
    y = np.where(t >= 5.0, 1.0, 0.0) * (t - 4.0)
    t2, u2, y2 = np.insert(t, 12, t[12]), np.insert(u, 12, u[12]), np.insert(y, 12, y[12] + 0.4)
    data = check_step_data(t2, u2, y2)
    assert data.t.size == t.size and list(data.exact) == []
    assert data.y[12] == pytest.approx(y[12] + 0.2)
    assert "duplicate readings" in data.notes[0] and "rows 13-14 at t = 12" in data.notes[0]


def test_sampling_interval_is_the_median_of_the_positive_steps() -> None:
    """A regular log: its step; repeated stamps (zero steps) and a gap do not move it,
    and make the log irregular. The oracle: the middle of the sorted positive steps."""
    regular = sampling_interval(np.arange(0.0, 50.0, 0.5))
    assert (regular.median, regular.steps, regular.repeated) == (0.5, 99, 0)
    assert regular.regular and regular.describe() == "0.5 s"
    # 50 steps of 0.5 s, one gap of 7 s, 52 steps of 0.8 s, 30 repeated stamps
    t = np.concatenate([np.arange(51) * 0.5, 32.0 + np.arange(53) * 0.8])
    t = np.sort(np.concatenate([t, t[5:95:3]]))
    d = np.diff(t)
    positive = np.sort(d[d > 0.0])
    assert np.median(d) != np.median(positive)         # the zero steps would move it
    s = sampling_interval(t)
    assert s.median == pytest.approx(positive[positive.size // 2], rel=1e-12)
    assert s.median == pytest.approx(0.8)
    assert (s.steps, s.repeated) == (103, 30)
    assert s.longest == pytest.approx(7.0) and s.shortest == pytest.approx(0.5)
    assert not s.regular
    assert s.describe() == ("0.8 s: the median of 103 time steps from 0.5 to 7 s, 30 "
                            "repeated stamps not counted")
    # a logger's clock jitter of 2 % is a regular log
    jitter = np.cumsum(np.r_[0.0, 0.1 * (1.0 + 0.02 * np.sin(np.arange(99)))])
    assert sampling_interval(jitter).regular
    with pytest.raises(DataError, match="fewer than two distinct time stamps"):
        sampling_interval([1.0, 1.0])


def test_time_going_back_is_refused() -> None:
    t = np.arange(0.0, 20.0)
    t[4] = 2.5
    with pytest.raises(DataError) as err:
        check_step_data(t, np.where(t >= 5.0, 1.0, 0.0), t, LAB)
    assert str(err.value) == "column 'Time': time must not decrease; row 5 is 2.5 after 3"
    with pytest.raises(DataError, match="column 't': 9 distinct time stamps \\(12 rows\\), "
                                        "at least 10 are needed"):
        tt = np.r_[np.arange(9.0), 8.0, 8.0, 8.0]
        check_step_data(tt, np.r_[np.zeros(4), np.ones(8)], tt)


# ============================================================================ TCLab, drift
def test_tclab_soptd_against_the_energy_balance() -> None:
    """The issue's file shape: the SOPTD (drift auto) is the heater and the sensor: k
    within 1 % of the energy balance's static gain, tau1 between its linearised time
    constants at the ambient and at the steady state, tau2 the sensor's lag, theta's
    interval from 0 (the truth; cut at the domain). The drift, which would trade off
    against k (k = -115, tau1 = 34 275 s in the issue), is left out with a note."""
    fit = fit_soptd(*tclab(), labels=LAB)
    assert fit.identified and fit.unidentified == ()
    assert "drift" not in fit.parameters
    assert any("trades off against k" in n and "1 sample before" in n for n in fit.notes)
    assert fit.plant.k == pytest.approx(K_TCLAB, rel=0.01)
    tau1, tau2 = fit.plant.time_constants
    hot = tclab_time_constant(tclab_steady_state(TCLAB["step"]))
    assert hot < tau1 < tclab_time_constant(TCLAB["ambient"])
    assert tau2 == pytest.approx(TCLAB["sensor_lag"], rel=0.25)
    lo, hi = fit.intervals["theta"]
    assert lo == 0.0 <= fit.plant.theta < hi


def test_tclab_soptd_with_a_forced_drift_is_not_identified() -> None:
    """The issue's degenerate fit, reproduced with the drift forced: a negative gain
    cancelled by a steep drift, a lag of hours on a 800 s record. Its verdicts leave it
    not identified: the gain's sign against the data's +28 °C, the lag beyond the
    record, k known to no better than ±100 %."""
    fit = fit_soptd(*tclab(), labels=LAB, drift=True)
    assert fit.plant.k < 0.0 and fit.drift > 0.05            # the issue's -115, +0.164
    assert not fit.identified
    reasons = " | ".join(fit.unidentified)
    assert "the gain's sign contradicts the data" in reasons
    assert "exceeds the" in reasons and "the record shows of the response" in reasons
    assert "not identified" in fit.summary() and "NOT IDENTIFIED" in fit.summary()


def test_tclab_foptd_drift_left_out() -> None:
    """FOPTD: the drift auto would choose moves k away from the static gain (by 4 %);
    left out, k is within 3 % of it (the FOPTD approximates a second-order, nonlinear
    process) and closer than with the drift."""
    auto = fit_foptd(*tclab(), labels=LAB)
    forced = fit_foptd(*tclab(), labels=LAB, drift=True)
    assert "drift" not in auto.parameters and "drift" in forced.parameters
    assert auto.plant.k == pytest.approx(K_TCLAB, rel=0.03)
    assert abs(auto.plant.k - K_TCLAB) < abs(forced.plant.k - K_TCLAB)
    assert auto.identified and auto.timing == 0.0


def test_thermal_lab_keeps_its_drift() -> None:
    """A drift the record can tell from the lag (6.6 τ after the step, a baseline) is
    still fitted: issue 13's thermal lab, unchanged."""
    fit = fit_foptd(*thermal_lab())
    assert fit.drift_chosen and fit.identified and fit.notes == ()


# ============================================================================ not identified
def test_a_lag_beyond_the_record_is_not_identified() -> None:
    """τ = 100 s seen for 57 s: less than 63 % of the rise; not identified."""
    t = np.arange(0.0, 60.0, 0.5)
    u = np.where(t >= 0.5, 1.0, 0.0)
    y = foptd_steps(t, 2.0, 100.0, 2.0, [(0.5, 1.0)])
    y = y + np.random.default_rng(5).normal(0.0, 0.005, t.size)
    fit = fit_foptd(t, u, y)
    assert fit.plant.tau > t[-1] - 2.5
    assert not fit.identified
    assert any(v.startswith("τ = ") and "exceeds the" in v for v in fit.unidentified)


def test_gain_sign_against_the_steady_change() -> None:
    """The data rise by 3 on a +1 step: a negative gain contradicts them, a positive one
    does not; a pulse's first hold shows its sign too (the later steps do not count); a
    change within the noise says nothing; an integrator: the slope's change."""
    t = np.arange(0.0, 100.0)
    u = np.where(t >= 10.0, 1.0, 0.0)
    y = foptd_steps(t, 3.0, 10.0, 2.0, [(10.0, 1.0)])
    steps = input_steps(t, u)
    verdict = gain_sign(-2.0, t, y, steps, 0.01)
    assert verdict is not None and "the output's change over the input's first hold is " in verdict
    assert "+2.999 (from 0 at rest to 2.999 at its end)" in verdict
    assert gain_sign(2.0, t, y, steps, 0.01) is None
    pulse = np.where((t >= 10.0) & (t < 40.0), 1.0, 0.0)
    yp = foptd_steps(t, 3.0, 10.0, 2.0, [(10.0, 1.0), (40.0, -1.0)])
    assert gain_sign(-2.0, t, yp, input_steps(t, pulse), 0.01) is not None
    assert gain_sign(2.0, t, yp, input_steps(t, pulse), 0.01) is None
    assert gain_sign(-2.0, t, y, steps, 1.5) is None          # 3 is within 3 × 1.5
    # integrating: a rising slope after a +1 step
    ramp = np.where(t > 12.0, 0.05 * (t - 12.0), 0.0)
    assert gain_sign(-0.05, t, ramp, steps, 0.01, integrating=True) is not None
    assert gain_sign(0.05, t, ramp, steps, 0.01, integrating=True) is None


def test_iptd_without_a_baseline_is_not_identified() -> None:
    """Logged from the step on, the pre-test slope and k are confounded (k ±>10 %): the
    verdict leaves the model not identified; a balanced start (drift=False) is."""
    t = np.arange(0.0, 200.0)
    y = 1.0 + 0.02 * np.maximum(t - 2.0, 0.0)
    y = y + ar1_noise(t.size, 0.02, 0.0, np.random.default_rng(3))
    u = np.ones_like(t)
    u[0] = 0.0
    fit = fit_iptd(t, u, y, lag=False)
    assert not fit.identified and any("k and the drift" in v for v in fit.unidentified)
    assert fit_iptd(t, u, y, lag=False, drift=False).identified


# ============================================================================ domains
def test_intervals_stay_in_the_domain_and_cover() -> None:
    """θ = 0.3 s on 1 s samples: the Wald interval reaches below 0; cut there (a note
    says so), never negative, and the coverage is the Wald interval's (the truth is in
    the domain): about 95 % over 20 seeds."""
    t = np.arange(0.0, 120.0)
    u = np.where(t >= 10.0, 1.0, 0.0)
    hits, cut = 0, 0
    for seed in range(20):
        y = foptd_steps(t, 2.0, 10.0, 0.3, [(10.0, 1.0)])
        y = y + np.random.default_rng(seed).normal(0.0, 0.05, t.size)
        fit = fit_foptd(t, u, y, exact_timing=True)
        for iv in (fit.intervals, fit.noise_intervals):
            assert all(iv[name][0] >= 0.0 for name in ("tau", "theta"))
        lo, hi = fit.intervals["theta"]
        hits += lo <= 0.3 <= hi
        cut += lo == 0.0 and any("intervals cut at 0" in n and "theta (from -" in n
                                 for n in fit.notes)
    assert hits >= 17 and cut >= 6


# ============================================================================ time units
@pytest.mark.parametrize("scale", [1e3, 1.0 / 60.0, 1.0 / 3600.0])
def test_the_fit_is_the_same_in_any_time_unit(scale: float) -> None:
    """The thermal lab with its time in ms, min or h: the same fit (converted to s),
    the ± and the intervals included. (In ms the ± of τ was 4e-6 s beside an interval
    2545 s wide: the covariance's pseudo-inverse cut the small-unit columns.)"""
    t, u, y = thermal_lab()
    ref = fit_foptd(t, u, y)
    fit = fit_foptd(t * scale, u, y)
    per = {"k": 1.0, "tau": scale, "theta": scale, "y0": 1.0, "drift": 1.0 / scale}
    assert fit.parameters == ref.parameters
    for name in ref.parameters:
        assert fit.value(name) / per[name] == pytest.approx(ref.value(name), rel=1e-6)
        assert fit.standard_errors[name] / abs(per[name]) == pytest.approx(
            ref.standard_errors[name], rel=1e-6)
        for ivs in ("intervals", "noise_intervals"):
            got = np.array(getattr(fit, ivs)[name]) / per[name]
            assert got == pytest.approx(np.array(getattr(ref, ivs)[name]), rel=1e-6)
