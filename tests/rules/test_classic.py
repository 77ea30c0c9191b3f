"""Tests of optune.rules.classic: each rule against values computed here from the published
formula text (not by calling the code), the paper's printed settings, reverse action,
applicability, the derivative filter and error messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from optune.analysis.frequency import frequency_metrics
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.plants import FOPTD, PAPER_PLANT
from optune.rules.classic import (
    BASELINE_RULES,
    amigo,
    applicable,
    baseline,
    baselines_for,
    cohen_coon,
    imc_pi,
    itae_lopez,
    itae_rovira,
    simc_pi,
    simc_pid,
    simc_smooth,
    simc_tight,
    tyreus_luyben,
    zn_exact,
    zn_pade,
)
from optune.spec import BASELINE_NAMES

PAPER = PAPER_PLANT                      # k = 1, tau = 1, theta = 0.3 (r = 0.3)
OTHER = FOPTD(k=2.0, tau=3.0, theta=0.6)  # r = 0.2, inside every correlation's range
PLANTS = [PAPER, OTHER]
REL = 1e-9  # formula vs code: both are closed forms, only rounding differs


def gains(Kc: float, Ti: float = math.inf, Td: float = 0.0) -> tuple[float, float, float]:
    """Parallel gains (kp, ki, kd) of the ideal form, written out here independently."""
    return Kc, (0.0 if math.isinf(Ti) else Kc / Ti), Kc * Td


def check(pid: PID, expected: tuple[float, float, float], rel: float = REL) -> None:
    assert (pid.kp, pid.ki, pid.kd) == pytest.approx(expected, rel=rel, abs=1e-12)
    assert pid.tf == 0.0


# ------------------------------------------------------------------ independent ultimate points
def pade1_ultimate(p: FOPTD) -> tuple[float, float]:
    """Routh on theta tau s^2 + (2 tau + theta - k K theta) s + 2 (1 + k K) (k > 0)."""
    ku = (2 * p.tau + p.theta) / (p.k * p.theta)
    w = math.sqrt(2 * (1 + p.k * ku) / (p.theta * p.tau))
    return ku, 2 * math.pi / w


def exact_ultimate(p: FOPTD) -> tuple[float, float]:
    """w theta + atan(w tau) = pi, k_u = sqrt(1 + (w tau)^2)/|k|."""
    w = brentq(lambda x: x * p.theta + math.atan(x * p.tau) - math.pi, 1e-9, math.pi / p.theta,
               xtol=1e-15)
    return math.sqrt(1 + (w * p.tau) ** 2) / abs(p.k), 2 * math.pi / w


def pade2_ku(p: FOPTD) -> float:
    """Largest stabilising P gain of the Padé(2) loop by bisection on the closed-loop roots."""
    t = p.theta
    num = [t**2 / 12, -t / 2, 1.0]
    den = [t**2 / 12, t / 2, 1.0]

    def stable(K: float) -> bool:
        char = np.polyadd(np.polymul([p.tau, 1.0], den), p.k * K * np.array(num))
        return bool(np.all(np.roots(char).real < 0))

    lo, hi = 0.0, 1.0
    while stable(hi):
        hi *= 2
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


# ------------------------------------------------------------------ Z-N
@pytest.mark.parametrize("plant", PLANTS)
def test_zn_pade_table_from_routh(plant: FOPTD) -> None:
    ku, tu = pade1_ultimate(plant)
    check(zn_pade(plant, "p"), gains(0.5 * ku), rel=1e-7)
    check(zn_pade(plant, "pi"), gains(0.45 * ku, 0.83 * tu), rel=1e-7)
    check(zn_pade(plant, "pid"), gains(0.6 * ku, 0.5 * tu, 0.125 * tu), rel=1e-7)


def test_zn_pade_paper_table3_with_paper_tu() -> None:
    # Table 3 with k_u = 7.67 and the T_u = 0.8219 s the paper read off its plot.
    # The paper prints 2-3 decimals: compare after rounding to the printed digits.
    p = zn_pade(PAPER, "p", tu=0.8219)
    assert round(p.kp, 2) == 3.83
    pi = zn_pade(PAPER, "pi", tu=0.8219)
    assert round(pi.kp, 2) == 3.45
    assert pi.ideal()[1] == pytest.approx(0.83 * 0.8219)  # Table 2; the paper's 0.428 is not
    pid = zn_pade(PAPER, "pid", tu=0.8219)
    Kc, Ti, Td = pid.ideal()
    assert (round(Kc, 1), round(Ti, 3), round(Td, 3)) == (4.6, 0.411, 0.103)
    assert (round(pid.ki, 3), round(pid.kd, 3)) == (11.194, 0.473)


def test_zn_pade_own_tu_is_the_loop_oscillation() -> None:
    # 2 pi / 7.601 = 0.8266 s, not the 0.8219 s read off the paper's plot
    Kc, Ti, Td = zn_pade(PAPER, "pid").ideal()
    assert Ti / 0.5 == pytest.approx(2 * math.pi / math.sqrt((2 + 2 * 23 / 3) / 0.3), rel=1e-7)
    assert Ti / 0.5 == pytest.approx(0.8266, abs=5e-5)


@pytest.mark.parametrize("plant", PLANTS)
def test_zn_pade_order_2(plant: FOPTD) -> None:
    ku = pade2_ku(plant)
    assert zn_pade(plant, "p", order=2).kp == pytest.approx(0.5 * ku, rel=1e-6)


def test_zn_pade_tu_must_be_positive() -> None:
    with pytest.raises(ParameterError, match="tu: must be > 0"):
        zn_pade(PAPER, "pid", tu=0.0)


@pytest.mark.parametrize("plant", PLANTS)
def test_zn_exact_table(plant: FOPTD) -> None:
    ku, tu = exact_ultimate(plant)
    check(zn_exact(plant, "p"), gains(0.5 * ku), rel=1e-9)
    check(zn_exact(plant, "pi"), gains(0.45 * ku, 0.83 * tu), rel=1e-9)
    check(zn_exact(plant, "pid"), gains(0.6 * ku, 0.5 * tu, 0.125 * tu), rel=1e-9)


def test_zn_exact_paper_table4() -> None:
    # Table 4 prints 4 decimals -> half a unit, 5e-5 absolute. The text's Ki = 6.5301 is
    # the paper's 3.5341/0.5412 of *rounded* values; the unrounded ratio is 6.52988, so
    # Ki is checked for the paper's arithmetic and for ours within the rounding it caused
    # (|d(Kc/Ti)| <= 5e-5/0.5412 + 3.5341*5e-5/0.5412^2 = 7e-4).
    assert zn_exact(PAPER, "p").kp == pytest.approx(2.9451, abs=5e-5)
    Kc, Ti, _ = zn_exact(PAPER, "pi").ideal()
    assert (Kc, Ti) == pytest.approx((2.6506, 0.8984), abs=5e-5)
    pid = zn_exact(PAPER, "pid")
    Kc, Ti, Td = pid.ideal()
    assert (Kc, Ti, Td) == pytest.approx((3.5341, 0.5412, 0.1353), abs=5e-5)
    assert pid.kd == pytest.approx(0.4782, abs=5e-5)
    assert round(3.5341 / 0.5412, 4) == 6.5301
    assert pid.ki == pytest.approx(6.5301, abs=7e-4)


# ------------------------------------------------------------------ IMC / SIMC
@pytest.mark.parametrize("plant", PLANTS)
def test_imc_pi(plant: FOPTD) -> None:
    k, tau, theta = plant.k, plant.tau, plant.theta
    check(imc_pi(plant), gains(tau / (k * (1.5 * tau + theta)), tau))
    check(imc_pi(plant, tau_c=0.4), gains(tau / (k * (0.4 + theta)), tau))


def test_imc_paper_value() -> None:
    pid = imc_pi(PAPER)  # tau_c = 1.5: 1/1.8, which the paper prints (truncated) as 0.555
    assert pid.kp == pytest.approx(1 / 1.8) and pid.ki == pytest.approx(1 / 1.8)
    assert math.floor(pid.kp * 1000) / 1000 == 0.555


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("tau_c", [0.0, 0.2, 1.0, 5.0])
def test_simc_pi(plant: FOPTD, tau_c: float) -> None:
    k, tau, theta = plant.k, plant.tau, plant.theta
    check(simc_pi(plant, tau_c), gains(tau / (k * (tau_c + theta)), min(tau, 4 * (tau_c + theta))))


def test_simc_paper_values() -> None:
    assert (round(simc_tight(PAPER).kp, 2), round(simc_tight(PAPER).ki, 2)) == (1.67, 1.67)
    assert (round(simc_smooth(PAPER).kp, 2), round(simc_smooth(PAPER).ki, 2)) == (1.33, 1.33)


def test_simc_tight_smooth_other_plant() -> None:
    # OTHER: k = 2, tau = 3, theta = 0.6; tight tau_c = 0.6, smooth 0.9
    check(simc_tight(OTHER), gains(3 / (2 * 1.2), min(3, 4 * 1.2)))
    check(simc_smooth(OTHER), gains(3 / (2 * 1.5), min(3, 4 * 1.5)))


def test_simc_integral_time_clipped_for_lag_dominant() -> None:
    lag = FOPTD(k=1.0, tau=10.0, theta=0.5)   # tau > 8 theta: tauI = 4 (tau_c + theta) = 4
    assert simc_tight(lag).ideal()[1] == pytest.approx(4.0)


@pytest.mark.parametrize("plant", PLANTS + [FOPTD(k=1.0, tau=1.0, theta=5.0)])
def test_simc_pid_series_to_parallel(plant: FOPTD) -> None:
    k, tau, theta = plant.k, plant.tau, plant.theta
    tau1 = tau + theta / 3
    Kc_s, tauI, tauD = tau1 / (k * 2 * theta), min(tau1, 8 * theta), theta / 3
    f = 1 + tauD / tauI
    check(simc_pid(plant), gains(Kc_s * f, tauI * f, tauD / f))
    assert simc_pid(plant).series() == pytest.approx((Kc_s, tauI, tauD))


def test_simc_pid_paper_plant_numbers() -> None:
    # tau' = 1.1, Kc' = 1.1/0.6, tauI = 1.1, tauD = 0.1 -> kp 2, ki 5/3, kd 0.18333
    check(simc_pid(PAPER), (2.0, 5.0 / 3.0, 0.55 / 3.0))


# ------------------------------------------------------------------ AMIGO, Cohen-Coon, T-L
@pytest.mark.parametrize("plant", PLANTS)
def test_amigo(plant: FOPTD) -> None:
    K, T, L = plant.k, plant.tau, plant.theta
    Kc = 0.15 / K + (0.35 - L * T / (L + T) ** 2) * T / (K * L)
    Ti = 0.35 * L + 13 * L * T**2 / (T**2 + 12 * L * T + 7 * L**2)
    check(amigo(plant, "pi"), gains(Kc, Ti))
    Kc = (0.2 + 0.45 * T / L) / K
    Ti = L * (0.4 * L + 0.8 * T) / (L + 0.1 * T)
    Td = 0.5 * L * T / (0.3 * L + T)
    check(amigo(plant, "pid"), gains(Kc, Ti, Td))


def test_amigo_pid_paper_plant_hand_values() -> None:
    # Kc = 0.2 + 0.45/0.3 = 1.7; Ti = 0.3 (0.12 + 0.8)/(0.3 + 0.1) = 0.69; Td = 0.15/1.09
    check(amigo(PAPER, "pid"), gains(1.7, 0.69, 0.15 / 1.09))


def test_amigo_pi_paper_plant_hand_values() -> None:
    # Kc = 0.15 + (0.35 - 0.3/1.3^2)/0.3 = 0.72495; Ti = 0.105 + 3.9/5.23 = 0.85070
    check(amigo(PAPER, "pi"), gains(0.724950690335, 0.850697896750), rel=1e-10)


@pytest.mark.parametrize("plant", PLANTS)
def test_cohen_coon(plant: FOPTD) -> None:
    K, T, L = plant.k, plant.tau, plant.theta
    r = L / T
    check(cohen_coon(plant, "pi"),
          gains(T / (K * L) * (0.9 + r / 12), L * (30 + 3 * r) / (9 + 20 * r)))
    check(cohen_coon(plant, "pid"),
          gains(T / (K * L) * (4 / 3 + r / 4), L * (32 + 6 * r) / (13 + 8 * r),
                4 * L / (11 + 2 * r)))


@pytest.mark.parametrize("plant", PLANTS)
def test_tyreus_luyben(plant: FOPTD) -> None:
    ku, tu = exact_ultimate(plant)
    check(tyreus_luyben(plant, "pi"), gains(ku / 3.2, 2.2 * tu), rel=1e-9)
    check(tyreus_luyben(plant, "pid"), gains(ku / 2.2, 2.2 * tu, tu / 6.3), rel=1e-9)


# ------------------------------------------------------------------ ITAE
@pytest.mark.parametrize("plant", PLANTS)
def test_itae_rovira(plant: FOPTD) -> None:
    K, tau, r = plant.k, plant.tau, plant.theta / plant.tau
    check(itae_rovira(plant, "pi"), gains(0.586 * r**-0.916 / K, tau / (1.03 - 0.165 * r)))
    check(itae_rovira(plant, "pid"),
          gains(0.965 * r**-0.85 / K, tau / (0.796 - 0.1465 * r), 0.308 * r**0.929 * tau))


@pytest.mark.parametrize("plant", PLANTS)
def test_itae_lopez(plant: FOPTD) -> None:
    K, tau, r = plant.k, plant.tau, plant.theta / plant.tau
    check(itae_lopez(plant, "pi"), gains(0.859 * r**-0.977 / K, tau / (0.674 * r**-0.680)))
    check(itae_lopez(plant, "pid"),
          gains(1.357 * r**-0.947 / K, tau / (0.842 * r**-0.738), 0.381 * r**0.995 * tau))


def test_itae_rovira_fails_cleanly_far_outside_its_range() -> None:
    far = FOPTD(k=1.0, tau=1.0, theta=7.0)  # 1.03 - 0.165*7 < 0: Ti would be negative
    with pytest.raises(ParameterError, match="Ti"):
        itae_rovira(far, "pi")
    assert "itae-rovira" not in dict(baselines_for(far, "pi"))


# ------------------------------------------------------------------ reverse acting
@pytest.mark.parametrize("name, structure", [
    (n, s) for n in BASELINE_RULES for s in ("p", "pi", "pd", "pid") if applicable(n, s)])
def test_reverse_acting_flips_every_gain(name: str, structure: str) -> None:
    direct = FOPTD(k=2.0, tau=3.0, theta=0.6)
    reverse = FOPTD(k=-2.0, tau=3.0, theta=0.6)
    a = baseline(name, direct, structure)
    b = baseline(name, reverse, structure)
    assert (b.kp, b.ki, b.kd) == pytest.approx((-a.kp, -a.ki, -a.kd), rel=1e-12)
    assert b.kp < 0  # the sign of 1/k


def test_reverse_acting_loop_is_the_same_loop() -> None:
    reverse = FOPTD(k=-2.0, tau=3.0, theta=0.6)
    for name in ("zn-pade", "simc-tight", "amigo"):
        fm = frequency_metrics(reverse, baseline(name, reverse, "pid"))
        assert fm.stable, name


# ------------------------------------------------------------------ registry
def test_registry_names_match_the_config_names() -> None:
    assert tuple(BASELINE_RULES) == BASELINE_NAMES


SERVES = {
    "zn-pade": {"p", "pi", "pd", "pid"},
    "zn-exact": {"p", "pi", "pd", "pid"},
    "imc": {"pi", "pid"},
    "simc-tight": {"pi", "pid"},
    "simc-smooth": {"pi", "pid"},
    "simc-pid": {"pid"},
    "amigo": {"pi", "pid"},
    "cohen-coon": {"pi", "pid"},
    "tyreus-luyben": {"pi", "pid"},
    "itae-rovira": {"pi", "pid"},
    "itae-lopez": {"pi", "pid"},
}


@pytest.mark.parametrize("name", list(SERVES))
@pytest.mark.parametrize("structure", ["p", "pi", "pd", "pid"])
def test_applicable(name: str, structure: str) -> None:
    assert applicable(name, structure) == (structure in SERVES[name])


def test_p_structure_gets_only_zn_p_rows() -> None:
    got = baselines_for(PAPER, "p")
    assert [n for n, _ in got] == ["zn-pade", "zn-exact"]
    assert all(p.ki == 0 and p.kd == 0 for _, p in got)
    assert dict(got)["zn-exact"].kp == pytest.approx(2.9451, abs=5e-5)


def test_pd_structure_gets_the_p_rows() -> None:
    got = dict(baselines_for(PAPER, "pd"))
    assert set(got) == {"zn-pade", "zn-exact"}
    assert got["zn-pade"] == zn_pade(PAPER, "p")


def test_pi_rules_serve_pid_as_pi() -> None:
    pid = baseline("simc-tight", PAPER, "pid")
    assert pid.kd == 0.0 and pid == simc_tight(PAPER)


def test_table_rules_give_their_row_for_the_structure() -> None:
    assert baseline("amigo", PAPER, "pi") == amigo(PAPER, "pi")
    assert baseline("amigo", PAPER, "pid") == amigo(PAPER, "pid")


def test_baselines_for_default_is_every_applicable_rule_in_order() -> None:
    assert [n for n, _ in baselines_for(PAPER, "pid")] == list(BASELINE_RULES)
    assert [n for n, _ in baselines_for(PAPER, "pi")] == [
        n for n in BASELINE_RULES if n != "simc-pid"]


def test_baselines_for_keeps_order_and_skips_inapplicable_names() -> None:
    got = baselines_for(PAPER, "pi", ["simc-pid", "amigo", "zn-exact"])
    assert [n for n, _ in got] == ["amigo", "zn-exact"]


def test_no_delay_skips_rules_that_need_one() -> None:
    plant = FOPTD(k=1.0, tau=1.0, theta=0.0)
    got = baselines_for(plant, "pid")
    assert [n for n, _ in got] == ["imc"]  # every other rule needs theta > 0
    assert baselines_for(plant, "p") == []
    with pytest.raises(ParameterError, match="theta"):
        baseline("zn-exact", plant, "pid")


def test_structure_errors() -> None:
    with pytest.raises(ParameterError, match="serves pi, pid"):
        baseline("imc", PAPER, "p")
    with pytest.raises(ParameterError, match="has rows p, pi, pid"):
        zn_pade(PAPER, "pd")
    with pytest.raises(ParameterError, match="structure: must be one of"):
        baselines_for(PAPER, "pidd")


@pytest.mark.parametrize("bad", ["foo", "ZN-PADE", "simc"])
def test_unknown_name_lists_allowed(bad: str) -> None:
    allowed = r"must be one of zn-pade, zn-exact, imc.*itae-lopez, got"
    with pytest.raises(ParameterError, match=allowed):
        baseline(bad, PAPER, "pid")
    with pytest.raises(ParameterError, match=repr(bad)):
        baselines_for(PAPER, "pid", ["amigo", bad])
    with pytest.raises(ParameterError, match="must be one of"):
        applicable(bad, "pid")


# ------------------------------------------------------------------ derivative filter
def test_filter_tf_applies_only_to_rules_with_derivative() -> None:
    got = dict(baselines_for(PAPER, "pid", tf=0.01))
    for name, pid in got.items():
        assert pid.tf == (0.01 if pid.kd != 0.0 else 0.0), name
    assert got["zn-exact"].kd != 0 and got["imc"].kd == 0


def test_filter_n_gives_kd_over_n_kp() -> None:
    pid = baseline("zn-exact", PAPER, "pid", filter_n=10)
    assert pid.tf == pytest.approx(pid.kd / (10 * pid.kp))  # = Td/N = 0.1353/10
    assert pid.tf == pytest.approx(0.125 * exact_ultimate(PAPER)[1] / 10)
    rev = baseline("zn-exact", FOPTD(k=-1.0, tau=1.0, theta=0.3), "pid", filter_n=10)
    assert rev.tf == pytest.approx(pid.tf)  # tf stays positive for reverse action
    assert baseline("simc-tight", PAPER, "pid", filter_n=10).tf == 0.0


def test_no_filter_means_ideal_derivative() -> None:
    assert all(p.tf == 0.0 for _, p in baselines_for(OTHER, "pid"))


@pytest.mark.parametrize("kwargs, match", [
    (dict(tf=0.01, filter_n=10), "not both"),
    (dict(tf=-0.1), "tf: must be >= 0"),
    (dict(tf=math.nan), "tf: must be a finite number"),
    (dict(filter_n=0.0), "derivative_filter.n: must be > 0"),
])
def test_filter_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        baseline("zn-pade", PAPER, "pid", **kwargs)
    with pytest.raises(ParameterError, match=match):
        baselines_for(PAPER, "pid", **kwargs)


def test_tau_c_errors() -> None:
    with pytest.raises(ParameterError, match="tau_c: must be >= 0"):
        simc_pi(PAPER, -0.1)
    with pytest.raises(ParameterError, match="tau_c"):
        simc_tight(FOPTD(k=1.0, tau=1.0, theta=0.0))
