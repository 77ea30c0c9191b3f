"""fit_soptd against synthetic step tests with known parameters: the closed-form two-lag,
equal-lag and oscillatory step responses written here (Seborg et al., ch. 5), superposed
over the input's changes, nothing from optune.identification; scipy.signal for a
fourth-order process."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from scipy import signal
from step_data import ar1_noise, foptd_steps

from optune import DataError
from optune.identification import (
    Labels,
    SOPTDFit,
    fit_foptd,
    fit_model,
    fit_soptd,
    plant_response,
)
from optune.model.plants import SOPTD

Steps = Sequence[tuple[float, float]]


def two_lags(t: np.ndarray, k: float, tau1: float, tau2: float, theta: float, steps: Steps,
             y0: float = 0.0) -> np.ndarray:
    """y0 + k Σ Δu (1 - (τ1 e^(-h/τ1) - τ2 e^(-h/τ2))/(τ1 - τ2)), h = t - t_s - θ > 0."""
    y = np.full(t.shape, float(y0))
    for ts, du in steps:
        h = np.maximum(t - ts - theta, 0.0)
        y += k * du * np.where(t - ts - theta > 0.0, 1.0 - (
            tau1 * np.exp(-h / tau1) - tau2 * np.exp(-h / tau2)) / (tau1 - tau2), 0.0)
    return y


def equal_lags(t: np.ndarray, k: float, tau: float, theta: float, steps: Steps,
               y0: float = 0.0) -> np.ndarray:
    """y0 + k Σ Δu (1 - (1 + h/τ) e^(-h/τ)): k/(τs + 1)²."""
    y = np.full(t.shape, float(y0))
    for ts, du in steps:
        h = np.maximum(t - ts - theta, 0.0)
        y += k * du * (1.0 - (1.0 + h / tau) * np.exp(-h / tau))
    return y


def oscillatory(t: np.ndarray, k: float, tau0: float, zeta: float, theta: float,
                steps: Steps, y0: float = 0.0) -> np.ndarray:
    """y0 + k Σ Δu (1 - e^(-ζh/τ0) (cos ωh + ζ/√(1-ζ²) sin ωh)), ω = √(1-ζ²)/τ0."""
    w = np.sqrt(1.0 - zeta**2) / tau0
    y = np.full(t.shape, float(y0))
    for ts, du in steps:
        h = np.maximum(t - ts - theta, 0.0)
        y += k * du * (1.0 - np.exp(-zeta * h / tau0) * (
            np.cos(w * h) + zeta / np.sqrt(1.0 - zeta**2) * np.sin(w * h)))
    return y


def _held(t: np.ndarray, steps: Steps, base: float = 0.0) -> np.ndarray:
    return base + sum((np.where(t >= ts, du, 0.0) for ts, du in steps), np.zeros_like(t))


def test_exact_two_lags_recovered() -> None:
    t = np.arange(0.0, 400.0, 0.5)
    steps = [(20.0, 3.0)]
    fit = fit_soptd(t, _held(t, steps), two_lags(t, 2.5, 40.0, 9.0, 4.37, steps, y0=-1.5))
    assert isinstance(fit, SOPTDFit) and fit.model == "soptd"
    assert fit.parameters == ("k", "tau1", "tau2", "theta", "y0")
    p = fit.plant
    assert p.k == pytest.approx(2.5, rel=1e-6)
    assert p.time_constants == pytest.approx((40.0, 9.0), rel=1e-6)
    assert p.theta == pytest.approx(4.37, rel=1e-6)
    assert fit.y0 == pytest.approx(-1.5, abs=1e-6)
    assert fit.verdicts == () and fit.timing == 0.5
    assert "verdict: k, tau1, tau2 and theta identified" in fit.summary()


def test_several_steps_negative_gain_uneven_sampling() -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.3, 1.7, 500))
    steps = [(t[40], 10.0), (t[180], -20.0), (t[320], 10.0)]    # at samples: held after
    y = two_lags(t, -0.8, 30.0, 12.0, 6.6, steps, y0=80.0)
    fit = fit_soptd(t, _held(t, steps, 50.0), y)
    assert fit.u0 == 50.0
    assert fit.plant.k == pytest.approx(-0.8, rel=1e-6)
    assert fit.plant.time_constants == pytest.approx((30.0, 12.0), rel=1e-6)
    assert fit.plant.theta == pytest.approx(6.6, rel=1e-6)


def test_oscillatory_pair_recovered() -> None:
    """Damping 0.3: the fit moves to an oscillatory pair and reports natural period and
    damping."""
    t = np.arange(0.0, 200.0, 0.25)
    steps = [(10.0, 1.0)]
    fit = fit_soptd(t, _held(t, steps), oscillatory(t, 1.7, 8.0, 0.3, 2.2, steps, y0=3.0))
    assert fit.parameters == ("k", "natural_period", "damping", "theta", "y0")
    p = fit.plant
    assert p.underdamped and p.time_constants is None
    assert (p.k, p.natural_period, p.damping, p.theta) == pytest.approx((1.7, 8.0, 0.3, 2.2),
                                                                       rel=1e-6)


def test_equal_lags_are_an_interior_point() -> None:
    """k/(τs + 1)²: neither two distinct lags nor an oscillatory pair; the fitted
    denominator is (τ², 2τ) whichever form is reported."""
    t = np.arange(0.0, 300.0, 0.5)
    steps = [(10.0, 2.0)]
    fit = fit_soptd(t, _held(t, steps), equal_lags(t, 1.2, 15.0, 3.0, steps))
    den = fit.plant.rational()[1]
    assert den == pytest.approx([225.0, 30.0, 1.0], rel=1e-5)
    assert fit.plant.theta == pytest.approx(3.0, abs=1e-5)


def test_foptd_data_leave_tau2_unresolved() -> None:
    """The data of a FOPTD: tau2's interval reaches 0 and a verdict says the second lag
    is not told from delay; k and tau1 hold the FOPTD's k and τ."""
    t = np.arange(0.0, 300.0)
    y = foptd_steps(t, 2.0, 25.0, 6.3, [(10.0, 1.0)], y0=5.0)
    y = y + ar1_noise(t.size, 0.05, 0.0, np.random.default_rng(4))
    fit = fit_soptd(t, np.where(t >= 10.0, 1.0, 0.0), y, exact_timing=True)
    assert fit.parameters[:3] == ("k", "tau1", "tau2")
    assert fit.intervals["tau2"][0] <= 0.0
    assert any(v.startswith("tau2 is not resolved from zero") for v in fit.verdicts)
    for key, truth in (("k", 2.0), ("tau1", 25.0), ("theta", 6.3)):
        lo, hi = fit.intervals[key]
        assert lo <= truth <= hi, (key, lo, hi)


def test_fourth_order_process() -> None:
    """1/(s + 1)^4 (scipy.signal): the SOPTD fits it far better than the FOPTD and with no
    structural misfit; its mean residence time τ1 + τ2 + θ (2ζτ0 + θ) is the process's 4."""
    t = np.linspace(0.0, 30.0, 301)
    _, step = signal.step(signal.lti([1.0], np.poly([-1.0] * 4)), T=t)
    y = np.r_[np.zeros(10), step[:-10]]           # the step at t = 1 s
    u = np.where(t >= 1.0, 1.0, 0.0)
    fit, first = fit_soptd(t, u, y), fit_foptd(t, u, y)
    assert fit.rmse < first.rmse / 4.0
    assert fit.misfit < 0.02 and not any("misfit" in v for v in fit.verdicts)
    assert fit.plant.k == pytest.approx(1.0, rel=0.02)
    a1 = fit.plant.rational()[1][1]               # τ1 + τ2 = 2ζτ0
    assert a1 + fit.plant.theta == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize("shape", ["two", "equal", "oscillatory"])
def test_plant_response_matches_the_closed_form(shape: str) -> None:
    """Many changes over a long record (the running sums' blocks), a fractional delay."""
    t = np.arange(0.0, 3000.0, 0.5)
    u = np.sign(np.sin(t / 37.0))
    steps = [(t[i], u[i] - u[i - 1]) for i in np.flatnonzero(np.diff(u)) + 1]
    if shape == "two":
        plant, ref = SOPTD(1.3, (7.0, 0.7), delay=1.3), two_lags(t, 1.3, 7.0, 0.7, 1.3, steps)
    elif shape == "equal":
        plant, ref = SOPTD(1.3, (4.0, 4.0), delay=1.3), equal_lags(t, 1.3, 4.0, 1.3, steps)
    else:
        plant = SOPTD(1.3, natural_period=3.0, damping=0.2, delay=1.3)
        ref = oscillatory(t, 1.3, 3.0, 0.2, 1.3, steps)
    got = plant_response(plant, t, u, y0=0.0)
    assert np.max(np.abs(got - ref)) < 1e-8


def test_timing_widens_theta_and_fit_model_dispatches() -> None:
    t = np.arange(0.0, 300.0)
    steps = [(10.0, 1.0)]
    y = two_lags(t, 1.0, 20.0, 5.0, 3.0, steps) + np.random.default_rng(1).normal(
        0.0, 0.01, t.size)
    fit = fit_model("soptd", t, _held(t, steps), y)
    assert isinstance(fit, SOPTDFit) and fit.timing == 1.0
    assert fit.intervals["theta"][1] == pytest.approx(fit.noise_intervals["theta"][1] + 1.0)


def test_too_few_rows() -> None:
    t = np.arange(0.0, 15.0)
    with pytest.raises(DataError, match="column 'time': 15 rows, at least 20 are needed "
                                        "for a SOPTD"):
        fit_soptd(t, np.where(t >= 3, 1.0, 0.0), t, labels=Labels("time", "Q", "T"))


def _coverage(phi: float, sigma: float, seeds: range, **options: object) -> np.ndarray:
    """Fraction of seeds whose intervals hold k, tau1, tau2, theta (k = 2, τ1 = 25 s,
    τ2 = 8 s, θ = 4.3 s, a unit step at 10 s, 300 samples of AR(1) noise)."""
    t = np.arange(0.0, 300.0)
    truth = {"k": 2.0, "tau1": 25.0, "tau2": 8.0, "theta": 4.3}
    steps = [(10.0, 1.0)]
    clean = two_lags(t, truth["k"], truth["tau1"], truth["tau2"], truth["theta"], steps, 5.0)
    u = _held(t, steps)
    hits = np.zeros(4)
    for s in seeds:
        y = clean + ar1_noise(t.size, sigma, phi, np.random.default_rng(s))
        fit = fit_soptd(t, u, y, exact_timing=True, **options)  # type: ignore[arg-type]
        for j, (key, v) in enumerate(truth.items()):
            lo, hi = fit.intervals.get(key, (np.nan, np.nan))   # an oscillatory report: a miss
            hits[j] += lo <= v <= hi
    return hits / len(seeds)


@pytest.mark.slow     # 13 s of CPU; the 200-seed version below covers it in the slow run
def test_95_percent_intervals_cover_the_truth() -> None:
    """White noise, 40 seeds (the drift not fitted, for speed): about 95 %."""
    cover = _coverage(0.0, 0.05, range(40), drift=False)
    assert np.all(cover >= 0.85), cover


@pytest.mark.slow
@pytest.mark.parametrize("phi, sigma", [(0.0, 0.05), (0.8, 0.02)])
def test_95_percent_intervals_cover_the_truth_over_200_seeds(phi: float, sigma: float) -> None:
    cover = _coverage(phi, sigma, range(1000, 1200))
    assert np.all(cover >= 0.90) and np.all(cover <= 0.99), cover
    assert 0.93 <= float(np.mean(cover)) <= 0.97, cover
