"""fit_foptd against synthetic step tests with known parameters (tests/step_data.py:
closed-form responses, independent of optune.identification)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from step_data import THERMAL_LAB, ar1_noise, foptd_steps, quantise, thermal_lab

from optune import DataError, FOPTDFit, fit_foptd
from optune.identification import PARAMETERS, Labels, foptd_response
from optune.model.plants import FOPTD


def _exact(fit: FOPTDFit, k: float, tau: float, theta: float, y0: float,
           tol: float = 1e-6) -> None:
    p = fit.plant
    assert p.k == pytest.approx(k, rel=tol)
    assert p.tau == pytest.approx(tau, rel=tol)
    assert p.theta == pytest.approx(theta, rel=tol, abs=tol)
    assert fit.y0 == pytest.approx(y0, rel=tol, abs=tol)


def test_exact_data_recovered() -> None:
    t = np.arange(0.0, 300.0, 0.5)
    u = np.where(t >= 20.0, 3.0, 0.0)
    y = foptd_steps(t, 2.5, 30.0, 4.37, [(20.0, 3.0)], y0=-1.5)
    fit = fit_foptd(t, u, y)
    _exact(fit, 2.5, 30.0, 4.37, -1.5)
    assert fit.u0 == 0.0 and fit.r2 == pytest.approx(1.0)
    assert fit.verdicts == ()
    assert fit.parameters == PARAMETERS and fit.drift == 0.0     # no drift in the data
    assert fit.timing == 0.5        # the step was logged at a sample: known to 0.5 s


def test_offset_several_steps_doublet_and_negative_gain() -> None:
    t = np.arange(0.0, 400.0, 1.0)
    changes = [(50.0, 10.0), (120.0, -20.0), (190.0, 10.0), (260.0, 5.0)]
    u = 50.0 + sum(np.where(t >= ts, du, 0.0) for ts, du in changes)
    y = foptd_steps(t, -0.8, 15.0, 6.6, changes, y0=80.0)
    fit = fit_foptd(t, u, y)
    _exact(fit, -0.8, 15.0, 6.6, 80.0)
    assert fit.u0 == 50.0


def test_uneven_sampling_and_fractional_delay() -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.2, 1.8, 400))
    ts = t[37]                          # the input changes at a sample (held after it)
    u = np.where(t >= ts, 1.0, 0.0)
    y = foptd_steps(t, 1.7, 40.0, 2.345, [(ts, 1.0)], y0=3.0)
    _exact(fit_foptd(t, u, y), 1.7, 40.0, 2.345, 3.0)


def test_delay_shorter_than_a_sample_and_zero_delay() -> None:
    t = np.arange(0.0, 100.0, 1.0)
    u = np.where(t >= 10.0, 1.0, 0.0)
    for theta in (0.0, 0.4):
        y = foptd_steps(t, 1.0, 8.0, theta, [(10.0, 1.0)])
        _exact(fit_foptd(t, u, y), 1.0, 8.0, theta, 0.0)


def test_response_matches_the_closed_form_over_long_data() -> None:
    """Many time constants long (the running sums' blocks) with many input changes."""
    t = np.arange(0.0, 4000.0, 0.5)
    u = np.sign(np.sin(t / 37.0))
    changes = [(t[0], u[0])] + [(t[i], u[i] - u[i - 1]) for i in np.flatnonzero(np.diff(u)) + 1]
    ref = foptd_steps(t, 1.3, 0.7, 1.3, changes[1:], y0=0.0)
    got = foptd_response(FOPTD(1.3, 0.7, 1.3), t, u, y0=0.0)
    assert np.max(np.abs(got - ref)) < 1e-10


def test_higher_order_process_against_the_half_rule() -> None:
    """1/(s+1)^4: Skogestad's half rule gives k = 1, tau = 1.5, theta = 2.5; the fit
    keeps k and tau + theta (about 4) and reports the structural misfit."""
    t = np.linspace(0.0, 30.0, 301)
    _, step = signal.step(signal.lti([1.0], np.poly([-1.0] * 4)), T=t)
    y = np.r_[np.zeros(10), step[:-10]]           # the step at t = 1 s
    u = np.where(t >= 1.0, 1.0, 0.0)
    fit = fit_foptd(t, u, y)
    p = fit.plant
    assert p.k == pytest.approx(1.0, rel=0.03)
    assert p.tau + p.theta == pytest.approx(1.5 + 2.5, rel=0.10)
    assert abs(p.theta - 2.5) < 1.0 and abs(p.tau - 1.5) < 1.0
    half = foptd_steps(t, 1.0, 1.5, 2.5, [(1.0, 1.0)])
    assert fit.rmse < np.sqrt(np.mean((y - half) ** 2))   # least squares beats the rule
    assert any("structural misfit" in v for v in fit.verdicts)
    assert fit.misfit > 0.02 and fit.residual_lag1 > 0.9


def test_quantised_sensor() -> None:
    t = np.arange(0.0, 500.0, 1.0)
    u = np.where(t >= 30.0, 10.0, 0.0)
    rng = np.random.default_rng(5)
    y = quantise(foptd_steps(t, 1.5, 60.0, 5.0, [(30.0, 10.0)], y0=20.0)
                 + rng.normal(0.0, 0.1, t.size), 0.3)
    fit = fit_foptd(t, u, y)
    assert fit.plant.k == pytest.approx(1.5, rel=0.02)
    assert fit.plant.tau == pytest.approx(60.0, rel=0.05)
    assert abs(fit.plant.theta - 5.0) < 1.5
    for key, v in (("k", 1.5), ("tau", 60.0), ("theta", 5.0)):
        lo, hi = fit.intervals[key]
        assert lo <= v <= hi


def test_thermal_lab() -> None:
    """Quantisation 0.3, drift, AR(1) noise, the step between two samples, samples
    before the step: within 3 % in k, 10 % in tau, 3 s in theta; every interval holds
    the truth (the drift fitted, the step's timing known to a sample)."""
    t, u, y = thermal_lab()
    fit = fit_foptd(t, u, y)
    truth = THERMAL_LAB
    assert fit.plant.k == pytest.approx(truth["k"], rel=0.03)
    assert fit.plant.tau == pytest.approx(truth["tau"], rel=0.10)
    assert abs(fit.plant.theta - truth["theta"]) < 3.0
    assert fit.noise.order >= 1 and fit.widening > 1.5   # coloured: wider intervals
    assert "k, tau and theta identified" in fit.summary()
    assert "drift" in fit.parameters and fit.timing == 1.0
    for key in ("k", "tau", "theta"):
        lo, hi = fit.intervals[key]
        assert lo <= truth[key] <= hi, (key, lo, hi)
    lo, hi = fit.intervals["drift"]
    assert lo <= truth["drift"] / (t[-1] - t[0]) <= hi
    # without the drift and with the logged timing taken as exact, k and theta are off
    # by more than their noise intervals
    naive = fit_foptd(t, u, y, drift=False, exact_timing=True)
    assert not all(naive.intervals[key][0] <= truth[key] <= naive.intervals[key][1]
                   for key in ("k", "theta"))


def test_never_settled_reports_k_and_tau_correlated() -> None:
    t = np.arange(0.0, 60.0, 0.5)
    u = np.where(t >= 5.0, 1.0, 0.0)
    rng = np.random.default_rng(2)
    y = foptd_steps(t, 2.0, 50.0, 3.0, [(5.0, 1.0)]) + rng.normal(0.0, 0.01, t.size)
    fit = fit_foptd(t, u, y)
    assert fit.settled < 3.0
    assert any(v.startswith("never settled") and "k and τ are correlated" in v
               for v in fit.verdicts)
    assert abs(fit.correlation[0, 1]) > 0.9


def _coverage(phi: float, seeds: range, n: int = 200, *, jitter: bool = False
              ) -> np.ndarray:
    """Fraction of seeds whose intervals hold k, tau, theta. The input is logged as
    changing at t = 10 s; it changes there (``exact_timing``), or with ``jitter``
    anywhere in (9, 10] s, as a sampled log has it (the default intervals)."""
    t = np.arange(0.0, float(n), 1.0)
    truth = {"k": 2.0, "tau": 25.0, "theta": 6.3}
    u = np.where(t >= 10.0, 1.0, 0.0)
    hits = np.zeros(3)
    for s in seeds:
        rng = np.random.default_rng(s)
        t_step = 10.0 - rng.uniform(0.0, 1.0) if jitter else 10.0
        clean = foptd_steps(t, truth["k"], truth["tau"], truth["theta"], [(t_step, 1.0)],
                            y0=5.0)
        fit = fit_foptd(t, u, clean + ar1_noise(n, 0.05, phi, rng), exact_timing=not jitter)
        for j, (key, v) in enumerate(truth.items()):
            lo, hi = fit.intervals[key]
            hits[j] += lo <= v <= hi
    return hits / len(seeds)


# 80 seeds (12-16 s of CPU each) in the slow run only: the 400-seed version below covers
# white and AR(1) noise (0, 0.5, 0.9); test_data's interval checks stay in the default run
@pytest.mark.slow
@pytest.mark.parametrize("phi", [0.0, 0.8])
def test_95_percent_intervals_cover_the_truth(phi: float) -> None:
    """White and AR(1) noise, 80 seeds: about 95 % of the intervals hold the truth."""
    cover = _coverage(phi, range(80))
    assert np.all(cover >= 0.85) and np.all(cover <= 0.99), cover


@pytest.mark.slow   # 60 seeds, 9 s of CPU
def test_intervals_allow_for_an_input_logged_a_sample_late() -> None:
    """The step happens anywhere within the sample before it is logged: theta's
    interval reaches a sample higher and still covers the truth."""
    cover = _coverage(0.0, range(2000, 2060), jitter=True)
    assert np.all(cover >= 0.85), cover


@pytest.mark.slow
@pytest.mark.parametrize("phi", [0.0, 0.5, 0.9])
def test_95_percent_intervals_cover_the_truth_over_400_seeds(phi: float) -> None:
    cover = _coverage(phi, range(1000, 1400), n=300)
    assert np.all(cover >= 0.88) and np.all(cover <= 0.99), cover


@pytest.mark.parametrize("case, match", [
    ("few", "10 rows, at least|rows, at least 10"),
    ("time", "column 'time': time must not decrease; row 6 is 3.5 after 4"),
    ("nan", "row 4 is nan"),
    ("no step", "no step in the input: nothing to identify"),
    ("flat", "the output never moves"),
    ("noise", "does not move beyond its noise"),
])
def test_bad_data(case: str, match: str) -> None:
    t = np.arange(0.0, 100.0, 1.0)
    u = np.where(t >= 10.0, 1.0, 0.0)
    y = foptd_steps(t, 1.0, 10.0, 2.0, [(10.0, 1.0)])
    if case == "few":
        t, u, y = t[:7], u[:7], y[:7]
        match = "7 rows, at least 10"
    elif case == "time":
        t = t.copy()
        t[5] = t[4] - 0.5           # a repeated stamp is one instant; going back is refused
    elif case == "nan":
        y = y.copy()
        y[3] = np.nan
    elif case == "no step":
        u = np.ones_like(t)
    elif case == "flat":
        y = np.full_like(t, 3.0)
    else:
        y = 0.001 * y + np.random.default_rng(0).normal(0.0, 1.0, t.size)
    with pytest.raises(DataError, match=match):
        fit_foptd(t, u, y, labels=Labels("time", "Q", "T"))


def test_labels_name_the_columns() -> None:
    t = np.arange(0.0, 20.0)
    with pytest.raises(DataError, match="column 'Q1': no step"):
        fit_foptd(t, np.zeros_like(t), t, labels=Labels("time", "Q1", "T1"))
