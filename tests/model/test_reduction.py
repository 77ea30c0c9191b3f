"""Tests of optune.model.reduction (Skogestad's half rule).

References are Skogestad, J. Process Control 13 (2003) 291-309, sec. 3: the half rule
(eqs. (8), (9)) and the LHP-zero rules T1-T3 (eq. (10)). The paper's worked examples are
used with the numbers written out here by hand from the rule text (the paper itself was
not available to the author of these tests; the examples' plants and results are as
recalled, and each expected value below is re-derived in its comment):

* E1  e^(-s)/((6s+1)(2s+1)):            FOPTD tau = 6 + 2/2 = 7, theta = 1 + 2/2 = 2;
* E2  1/((s+1)(0.2s+1)(0.04s+1)(0.008s+1)): FOPTD 1.1, 0.148; SOPTD 1, 0.22, 0.028;
* E4  (-0.3s+1)(0.08s+1)/((2s+1)(s+1)(0.4s+1)(0.2s+1)(0.05s+1)^3):
      FOPTD 2.5, 1.47; SOPTD 2, 1.2, 0.77 (also printed by a third-party SIMC script);
* E5  2(15s+1)/((20s+1)(s+1)(0.1s+1)^2): rule T2, k = 1.5; FOPTD 1.05, 0.15;
      SOPTD 1, 0.15, 0.05.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optune.errors import ParameterError
from optune.model import (
    FOPTD,
    IPTD,
    SOPTD,
    RationalPlant,
    Reduction,
    cancel_zero,
    half_rule,
    half_rule_reduction,
)

REL = 1e-9


def tf(zeros: list[float], lags: list[float], delay: float, k: float = 1.0) -> RationalPlant:
    """k prod (T s + 1) / prod (tau s + 1) e^(-delay s) from time constants (T < 0: an
    inverse response)."""
    num, den = np.array([k]), np.array([1.0])
    for T in zeros:
        num = np.polymul(num, [T, 1.0])
    for t in lags:
        den = np.polymul(den, [t, 1.0])
    return RationalPlant(list(num), list(den), delay)


def foptd(m: object) -> tuple[float, float, float]:
    assert isinstance(m, FOPTD)
    return m.k, m.tau, m.theta


def soptd(m: object) -> tuple[float, float, float, float]:
    assert isinstance(m, SOPTD) and m.time_constants is not None
    return m.k, *m.time_constants, m.theta


# ------------------------------------------------------------------ the paper's examples
def test_e1_two_lags() -> None:
    p = SOPTD(1.0, (6.0, 2.0), delay=1.0)
    assert foptd(half_rule(p)) == pytest.approx((1.0, 7.0, 2.0), rel=REL)
    assert half_rule(p, 2) is p                       # an SOPTD reduces to itself
    r = half_rule_reduction(p)
    assert "tau1 = 6 + 2/2 = 7 s" in r.description
    assert "theta = 1 + 2/2 = 2 s" in r.description
    # the same plant as a transfer function (its lags from the roots)
    q = tf([], [6.0, 2.0], 1.0)
    assert foptd(half_rule(q)) == pytest.approx((1.0, 7.0, 2.0), rel=1e-12)
    assert soptd(half_rule(q, 2)) == pytest.approx((1.0, 6.0, 2.0, 1.0), rel=1e-12)
    assert half_rule_reduction(q, 2).exact


def test_e2_four_lags() -> None:
    p = tf([], [1.0, 0.2, 0.04, 0.008], 0.0)
    # tau1 = 1 + 0.2/2; theta = 0.2/2 + 0.04 + 0.008
    assert foptd(half_rule(p)) == pytest.approx((1.0, 1.1, 0.148), rel=1e-10)
    # tau1 = 1, tau2 = 0.2 + 0.04/2, theta = 0.04/2 + 0.008
    assert soptd(half_rule(p, 2)) == pytest.approx((1.0, 1.0, 0.22, 0.028), rel=1e-10)


def test_e4_zeros_and_seven_lags() -> None:
    """(0.08 s + 1) meets the nearest larger lag 0.2: rule T3 (tau0 = 0.2 <= 5 theta) gives
    1/(0.12 s + 1); the inverse response 0.3 goes to theta. FOPTD: tau1 = 2 + 1/2,
    theta = 1/2 + 0.4 + 0.12 + 3 x 0.05 + 0.3 = 1.47. SOPTD: tau2 = 1 + 0.4/2,
    theta = 0.4/2 + 0.12 + 0.15 + 0.3 = 0.77."""
    p = tf([-0.3, 0.08], [2.0, 1.0, 0.4, 0.2, 0.05, 0.05, 0.05], 0.0)
    assert foptd(half_rule(p)) == pytest.approx((1.0, 2.5, 1.47), rel=1e-8)
    assert soptd(half_rule(p, 2)) == pytest.approx((1.0, 2.0, 1.2, 0.77), rel=1e-8)
    d = half_rule_reduction(p).description
    assert "rule T3" in d and "pole pair" not in d     # the triple root stays three lags


def test_e5_rule_t2() -> None:
    """T0 = 15 >= 5 theta with tau0 = 20: (15 s + 1)/(20 s + 1) ~ 15/20, k = 2 x 0.75."""
    p = tf([15.0], [20.0, 1.0, 0.1, 0.1], 0.0, k=2.0)
    # (the double root 0.1 comes out of numpy.roots to about sqrt(eps))
    assert foptd(half_rule(p)) == pytest.approx((1.5, 1.05, 0.15), rel=1e-7)
    assert soptd(half_rule(p, 2)) == pytest.approx((1.5, 1.0, 0.15, 0.05), rel=1e-7)
    assert "rule T2" in half_rule_reduction(p).description


# ------------------------------------------------------------------ eq. (10)
@pytest.mark.parametrize(("T0", "tau0", "theta", "rule", "factor", "lag"), [
    (4.0, 2.0, 1.0, "T1", 2.0, None),            # T0 >= tau0 >= theta: T0/tau0
    (4.0, 1.0, 2.0, "T1a", 2.0, None),           # T0 >= theta >= tau0: T0/theta
    (2.0, 1.0, 4.0, "T1b", 1.0, None),           # theta >= T0 >= tau0: 1
    (10.0, 20.0, 1.0, "T2", 0.5, None),          # tau0 >= T0 >= 5 theta: T0/tau0
    (1.0, 3.0, 1.0, "T3", 1.0, 2.0),             # tau0 <= 5 theta: 1/((tau0 - T0) s + 1)
    (1.0, 10.0, 0.5, "T3", 0.25, 1.5),           # tau~0 = 5 theta = 2.5: 0.25/(1.5 s + 1)
    (1.0, 3.0, math.inf, "T3", 1.0, 2.0),        # plain cancellation
])
def test_cancel_zero_rules(T0: float, tau0: float, theta: float, rule: str, factor: float,
                           lag: float | None) -> None:
    got = cancel_zero(T0, tau0, theta)
    assert got[0] == rule
    assert got[1] == pytest.approx(factor, rel=REL)
    assert (got[2] is None) == (lag is None)
    if lag is not None:
        assert got[2] == pytest.approx(lag, rel=REL)


def test_cancel_zero_is_continuous_at_the_case_boundaries() -> None:
    """At each boundary of eq. (10) the two neighbouring cases agree (a check that the
    cases were transcribed consistently)."""
    eps = 1e-9
    # T1 | T1a at tau0 = theta
    assert cancel_zero(4.0, 2.0, 2.0 - eps)[1] == pytest.approx(cancel_zero(4.0, 2.0, 2.0 + eps)[1])
    # T1a | T1b at T0 = theta
    assert cancel_zero(2.0, 1.0, 2.0 - eps)[1] == pytest.approx(cancel_zero(2.0, 1.0, 2.0 + eps)[1])
    # T2 | T3 at T0 = 5 theta
    a, b = cancel_zero(5.0, 20.0, 1.0 - eps), cancel_zero(5.0, 20.0, 1.0 + eps)
    assert a[0] == "T2" and b[0] == "T3" and b[2] == pytest.approx(0.0, abs=1e-7)
    assert a[1] == pytest.approx(b[1])


@pytest.mark.parametrize(("delay", "gain"), [(2.0, 1.5), (2.5, 1.2), (4.0, 1.0)])
def test_zero_without_larger_lag_iterates_on_theta(delay: float, gain: float) -> None:
    """(3 s + 1)/((2 s + 1)(s + 1)) e^(-delay s): no lag >= 3, so the zero meets 2; the
    model keeps the lag 1 and theta = delay, so the case is T1 (2 >= theta: 3/2), T1a
    (3 >= theta > 2: 3/theta) or T1b (theta > 3: 1)."""
    m = half_rule(tf([3.0], [2.0, 1.0], delay))
    assert foptd(m) == pytest.approx((gain, 1.0, delay), rel=1e-9)


def test_t3_with_the_five_theta_limit() -> None:
    """(s + 1)/((10 s + 1)(0.5 s + 1)) e^(-0.1 s): theta = 0.1 + 0.5/2 = 0.35, so
    tau~0 = min(10, 1.75) = 1.75: (s + 1)/(10 s + 1) ~ 0.175/(0.75 s + 1); then
    tau1 = 0.75 + 0.5/2 = 1."""
    m = half_rule(tf([1.0], [10.0, 0.5], 0.1))
    assert foptd(m) == pytest.approx((0.175, 1.0, 0.35), rel=1e-9)


# ------------------------------------------------------------------ other classes
def test_foptd_reduces_to_itself() -> None:
    p = FOPTD(2.0, 3.0, 0.5)
    for order in (1, 2):
        r = half_rule_reduction(p, order)
        assert r.model is p and r.exact and isinstance(r, Reduction)


def test_underdamped_pair() -> None:
    """A pair (tau0 = 4, zeta = 0.5) counts as two lags zeta tau0 = 2 (optune's choice):
    FOPTD tau = 2 + 2/2, theta = 1 + 2/2; order 2 keeps the SOPTD itself."""
    p = SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0)
    assert foptd(half_rule(p)) == pytest.approx((1.0, 3.0, 2.0), rel=REL)
    assert half_rule(p, 2) is p
    q = RationalPlant([1.0], [16.0, 4.0, 1.0], 1.0)
    m = half_rule(q, 2)
    assert isinstance(m, SOPTD) and m.natural_period == pytest.approx(4.0)
    assert m.damping == pytest.approx(0.5) and m.theta == 1.0


def test_dominant_pair_kept_for_order_two() -> None:
    """(4 s^2 + 2 s + 1)(0.5 s + 1): the pair (tau0 = 2 > 0.5) is kept, 0.5 goes to theta
    whole; order 1 counts the pair as two lags 1: tau = 1 + 1/2, theta = 1 + 1/2 + 0.5."""
    p = RationalPlant([1.0], list(np.polymul([4.0, 2.0, 1.0], [0.5, 1.0])), 1.0)
    m2 = half_rule(p, 2)
    assert isinstance(m2, SOPTD) and m2.time_constants is None
    assert (m2.natural_period, m2.damping, m2.theta) == pytest.approx((2.0, 0.5, 1.5))
    assert foptd(half_rule(p)) == pytest.approx((1.0, 1.5, 2.0), rel=1e-9)


def test_integrating() -> None:
    """The integrator is the largest lag: half of the largest real lag goes to theta."""
    p = IPTD(0.2, 2.0, time_constant=3.0)
    m = half_rule(p)
    assert isinstance(m, IPTD) and m.time_constant is None
    assert (m.k, m.theta) == pytest.approx((0.2, 3.5))     # theta = 2 + 3/2
    assert half_rule(p, 2) is p
    q = IPTD(0.2, 2.0)
    assert half_rule(q) is q and half_rule(q, 2) is q
    # e^(-s)/(s (2 s + 1)(0.5 s + 1)): order 1 theta = 1 + 2/2 + 0.5; order 2 tau = 2 +
    # 0.5/2, theta = 1 + 0.5/2
    den = np.polymul(np.polymul([2.0, 1.0], [0.5, 1.0]), [1.0, 0.0])
    r = RationalPlant([0.5], list(den), 1.0)
    m1, m2 = half_rule(r), half_rule(r, 2)
    assert isinstance(m1, IPTD) and m1.time_constant is None
    assert (m1.k, m1.theta) == pytest.approx((0.5, 2.5))
    assert isinstance(m2, IPTD)
    assert (m2.k, m2.time_constant, m2.theta) == pytest.approx((0.5, 2.25, 1.25))


def test_integrating_zero_never_meets_the_integrator() -> None:
    with pytest.raises(ParameterError, match="no lag left"):
        half_rule(RationalPlant([2.0, 1.0], [1.0, 0.0], 1.0))


def test_rhp_zero() -> None:
    """(-0.5 s + 1)/((2 s + 1)(s + 1)) e^(-0.5 s): theta = 0.5 + 1/2 + 0.5; order 2
    theta = 0.5 + 0.5."""
    p = RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5)
    assert foptd(half_rule(p)) == pytest.approx((1.0, 2.5, 1.5), rel=1e-12)
    assert soptd(half_rule(p, 2)) == pytest.approx((1.0, 2.0, 1.0, 1.0), rel=1e-12)
    assert "inverse response 0.5 s" in half_rule_reduction(p).description


def test_biproper() -> None:
    """(0.5 s + 1)/(2 s + 1) e^(-0.5 s): T3 (tau0 = 2 <= 5 theta = 2.5): 1/(1.5 s + 1)."""
    p = RationalPlant([0.5, 1.0], [2.0, 1.0], 0.5)
    assert foptd(half_rule(p)) == pytest.approx((1.0, 1.5, 0.5), rel=1e-12)
    with pytest.raises(ParameterError, match="no lag is left"):
        half_rule(RationalPlant([2.0, 1.0], [0.5, 1.0], 0.5))     # a lead: T1, no lag


@pytest.mark.parametrize("seed", range(5))
def test_first_order_keeps_the_sum_of_lags_and_delay(seed: int) -> None:
    """With lags only, eq. (8) moves time between tau and theta: tau1 + theta equals
    theta_0 + sum of the lags (the step response's mean residence time)."""
    rng = np.random.default_rng(seed)
    lags = list(rng.uniform(0.1, 5.0, size=int(rng.integers(2, 6))))
    p = tf([], lags, 0.3)
    m = half_rule(p)
    assert m.tau + m.theta == pytest.approx(0.3 + sum(lags), rel=1e-8)
    assert m.tau == pytest.approx(max(lags) + sorted(lags)[-2] / 2, rel=1e-8)


@pytest.mark.parametrize("order", [0, 3, 1.0, True, "1"])
def test_bad_order(order: object) -> None:
    with pytest.raises(ParameterError, match="order: must be 1 or 2"):
        half_rule(FOPTD(1.0, 1.0, 0.1), order)  # type: ignore[arg-type]


def test_not_a_plant() -> None:
    with pytest.raises(ParameterError, match="plant: must be"):
        half_rule("foptd")  # type: ignore[arg-type]


def test_the_description_names_the_problem_time_unit() -> None:
    """The half rule is time-scale invariant: a plant stated in minutes (units.time: min)
    reduces with the same numbers, and the description says min, never s for a time (the
    Laplace variable s of the factors stays)."""
    p = SOPTD(1.0, (6.0, 2.0), delay=1.0)
    d = half_rule_reduction(p, time_unit="min").description
    assert "tau1 = 6 + 2/2 = 7 min" in d and "theta = 1 + 2/2 = 2 min" in d
    assert " s;" not in d and not d.split(" -> ")[0].endswith(" s")
    # the notes of inverse response, pole pairs and the integrator's half lag too
    rhp = RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5)
    assert "inverse response 0.5 h to theta" in half_rule_reduction(rhp, time_unit="h").description
    pair = RationalPlant([1.0], [1.0, 0.4, 1.0, 0.0], 0.2)   # 1/(s (s^2 + 0.4 s + 1))
    d = half_rule_reduction(pair, time_unit="min").description
    assert "pole pair tau0 = 1 min, zeta = 0.2 as two lags zeta tau0 = 0.2 min" in d
    assert "0.2/2 min of the lag 0.2 min to theta" in d
    with pytest.raises(ParameterError, match=r"^time_unit: must be one of s, min, h, got 'd'$"):
        half_rule_reduction(p, time_unit="d")
