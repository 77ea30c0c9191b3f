"""Tests of optune.analysis.frequency: ultimate point, M_s, margins, Nyquist verdict, delay
margin, and the loops' frequency-response data of the figures.

Oracles: the paper's Case 2 numbers, Grimholt & Skogestad's M_s = 1.59, brute-force
evaluation of the exact L(jw) on dense grids (with their window's tail bounded here), and
python-control's ``stability_margins`` and closed-loop poles of high-order Padé loops.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from optune.analysis.frequency import (
    LoopFrequencyResponse,
    common_frequency_grid,
    frequency_grid,
    frequency_metrics,
    loop_frequency_responses,
    loop_response,
    nyquist_encirclements,
    refine_max,
    ultimate_point,
)
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.plants import BENCHMARK_PLANTS, FOPTD

PAPER = FOPTD(1.0, 1.0, 0.3)


def _L(plant: FOPTD, pid: PID, w):
    """L(jw) computed here from the formulas (not with optune)."""
    s = 1j * np.asarray(w, dtype=float)
    C = pid.kp + pid.ki / s + pid.kd * s / (pid.tf * s + 1.0)
    return C * plant.k * np.exp(-s * plant.theta) / (plant.tau * s + 1.0)


# --------------------------------------------------------------------------- ultimate point
def test_ultimate_point_of_the_paper_plant() -> None:
    """Paper Case 2: w_c = 5.8047 rad/s, GM = 15.4026 dB, k_u = 5.8902, T_u = 1.0824 s
    (tolerance: half a unit of the last printed digit; for GM one unit: the paper's value
    is 20 log10 of the *rounded* 5.8902 = 15.40260, the exact one is 15.40255)."""
    up = ultimate_point(PAPER)
    assert up.wc == pytest.approx(5.8047, abs=5e-5)
    assert up.ku == pytest.approx(5.8902, abs=5e-5)
    assert up.tu == pytest.approx(1.0824, abs=5e-5)
    assert up.gm_db == pytest.approx(15.4026, abs=1e-4)
    assert 20 * math.log10(5.8902) == pytest.approx(15.4026, abs=5e-5)
    # k_u = 10^(GM/20), T_u = 2 pi/w_c (paper eqs. (10), (12))
    assert up.ku == pytest.approx(10 ** (up.gm_db / 20), rel=1e-12)
    assert up.tu == pytest.approx(2 * math.pi / up.wc, rel=1e-12)


@pytest.mark.parametrize("name", sorted(BENCHMARK_PLANTS))
def test_ultimate_point_vs_brute_force(name: str, exact_ultimate_point) -> None:
    plant = BENCHMARK_PLANTS[name]
    wc, ku = exact_ultimate_point(plant)
    up = ultimate_point(plant)
    assert up.wc == pytest.approx(wc, rel=1e-10)
    assert up.ku == pytest.approx(ku, rel=1e-10)
    # at w_c the exact G is real and negative (for k > 0), with |G| = 1/k_u
    G = complex(plant.frequency_response(up.wc)) * math.copysign(1.0, plant.k)
    assert abs(G.imag) < 1e-10 and G.real < 0 and abs(G) == pytest.approx(1 / up.ku)


def test_ultimate_point_needs_a_delay() -> None:
    with pytest.raises(ParameterError, match=r"^theta: .*delay > 0"):
        ultimate_point(FOPTD(1.0, 1.0, 0.0))


def test_ultimate_gain_is_where_the_nyquist_verdict_flips() -> None:
    ku = ultimate_point(PAPER).ku
    assert frequency_metrics(PAPER, PID(0.999 * ku)).stable
    assert not frequency_metrics(PAPER, PID(1.001 * ku)).stable


# --------------------------------------------------------------------------- M_s
def test_ms_of_simc_tight_is_1_59() -> None:
    """Grimholt & Skogestad (2018): SIMC with tau_c = theta and tau <= 8 theta has M_s = 1.59.
    Then L = e^(-theta s)/(2 theta s) whatever the plant: brute-force the maximum too."""
    for plant in (PAPER, FOPTD(2.0, 2.0, 0.5), FOPTD(1.0, 8.0, 1.0)):
        kc = plant.tau / (plant.k * 2 * plant.theta)
        fm = frequency_metrics(plant, PID(kc, kc / plant.tau))
        assert fm.ms == pytest.approx(1.59, abs=0.005)
        x = np.linspace(0.01, 10.0, 2_000_001)  # x = w theta
        brute = np.max(np.abs(1.0 / (1.0 + np.exp(-1j * x) / (2j * x))))
        assert fm.ms == pytest.approx(brute, rel=1e-8)
        assert fm.stable


@pytest.mark.parametrize(
    "plant, pid",
    [(PAPER, PID(1.67, 1.67)), (PAPER, PID(3.5341, 6.5301, 0.4782, tf=0.01)),
     (PAPER, PID(3.5341, 6.5301, 0.4782)), (FOPTD(1.0, 10.0, 0.5), PID(10.0, 2.5)),
     (FOPTD(1.0, 1.0, 5.0), PID(0.3, 0.1, 0.1, tf=0.1)),
     (FOPTD(-2.0, 3.0, 0.6), PID(-0.8, -0.3, -0.4, tf=0.05))],
    ids=["SIMC", "ZN-tf", "ZN-ideal", "lag", "delay", "reverse"],
)
def test_ms_and_mt_vs_brute_force(plant: FOPTD, pid: PID) -> None:
    fm = frequency_metrics(plant, pid)
    w = np.logspace(-3, 3, 400_001) / max(plant.theta, 0.1)
    L = _L(plant, pid, w)
    S, T = np.abs(1 / (1 + L)), np.abs(L / (1 + L))
    assert fm.stable
    assert fm.ms == pytest.approx(S.max(), rel=1e-6)
    assert fm.mt == pytest.approx(T.max(), rel=1e-6)
    assert fm.w_ms == pytest.approx(w[np.argmax(S)], rel=1e-3)


# --------------------------------------------------------------------------- margins
MARGIN_CASES = [PID(1.67, 1.67), PID(2.9451), PID(2.6506, 2.6506 / 0.8984),
                PID(3.5341, 6.5301, 0.4782, tf=0.01), PID(0.555, 0.555), PID(1.33, 1.33)]


@pytest.mark.parametrize("pid", MARGIN_CASES,
                         ids=["SIMC", "ZN-P", "ZN-PI", "ZN-PID", "IMC", "SIMC-s"])
def test_margins_agree_with_python_control_on_a_pade10_loop(pid: PID, ct_loop) -> None:
    """Up to w ~ 8 rad/s the Padé(10) phase error at theta = 0.3 is < 1e-9: python-control's
    stability_margins on that loop is an oracle for the exact-delay margins."""
    fm = frequency_metrics(PAPER, pid)
    gm, pm, sm, wpc, wgc, _ = ct.stability_margins(ct_loop(PAPER, pid, 10).L)
    assert fm.gain_margin == pytest.approx(gm, rel=1e-6)
    assert fm.w_pc == pytest.approx(wpc, rel=1e-6)
    assert fm.phase_margin == pytest.approx(pm, abs=1e-5)
    assert fm.w_gc == pytest.approx(wgc, rel=1e-6)
    assert fm.ms == pytest.approx(1.0 / sm, rel=1e-6)
    assert fm.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-5)


def test_p_loop_gain_margin_is_ku_over_k() -> None:
    ku = ultimate_point(PAPER).ku
    fm = frequency_metrics(PAPER, PID(2.9451))  # Z-N P: 0.5 k_u
    assert fm.gain_margin == pytest.approx(ku / 2.9451, rel=1e-9)
    assert fm.w_pc == pytest.approx(ultimate_point(PAPER).wc, rel=1e-9)


def test_margins_of_a_loop_without_crossings() -> None:
    # |L| < 1 everywhere: no gain crossover, phase margin and delay margin infinite
    fm = frequency_metrics(PAPER, PID(0.5))
    assert math.isinf(fm.phase_margin) and math.isinf(fm.delay_margin) and math.isnan(fm.w_gc)
    assert fm.gain_margin == pytest.approx(ultimate_point(PAPER).ku / 0.5, rel=1e-9)


# --------------------------------------------------------------------------- Nyquist verdict
NYQUIST_CASES = [
    (PID(5.7), 0), (PID(6.1), 2), (PID(15.0), 2), (PID(30.0), 4), (PID(-0.9), 0),
    (PID(-1.1), 1),
    (PID(1.67, 1.67), 0), (PID(3.0, 8.0), 0), (PID(3.0, 12.0), 2), (PID(5.0, 1.0), 0),
    (PID(3.5341, 6.5301, 0.4782, tf=0.01), 0), (PID(4.6, 11.194, 0.473, tf=0.01), 0),
    (PID(5.5, 12.0, 0.3, tf=0.01), 2), (PID(8.0, 10.0, 0.8, tf=0.01), 2),
]


@pytest.mark.parametrize("pid, rhp", NYQUIST_CASES,
                         ids=[f"{p.kp}-{p.ki}-{p.kd}" for p, _ in NYQUIST_CASES])
def test_nyquist_verdict_vs_pade12_closed_loop_poles(pid: PID, rhp: int, ct_loop) -> None:
    """The number of RHP closed-loop poles of the Padé(12) loop (python-control), whose
    unstable poles lie at |s| theta < 10 where Padé(12) is accurate, equals the number of
    clockwise encirclements; ``rhp`` is that count, fixed here as a regression table."""
    poles = ct.poles(ct_loop(PAPER, pid, 12).T)
    n_rhp = int(np.sum(poles.real > 0))
    assert n_rhp == rhp
    assert np.all(np.abs(poles[poles.real > -1e-9]) * PAPER.theta < 10)
    fm = frequency_metrics(PAPER, pid)
    assert fm.encirclements == n_rhp
    assert fm.stable == (n_rhp == 0)
    if not fm.stable:
        assert math.isinf(fm.ms)


def test_neutral_loop_with_rho_at_least_one_is_rejected() -> None:
    with pytest.raises(ParameterError, match=r"^kd: .*neutral"):
        frequency_metrics(PAPER, PID(1.0, 0.5, 1.2))


def test_neutral_loop_with_small_rho_is_judged() -> None:
    """Ideal derivative, |rho| = 0.478 < 1: the paper's Case 2 Z-N PID is stable."""
    fm = frequency_metrics(PAPER, PID(3.5341, 6.5301, 0.4782))
    assert fm.stable and fm.encirclements == 0
    assert nyquist_encirclements(PAPER, PID(3.5341, 6.5301, 0.4782)) == 0


def test_loop_response_is_c_times_g() -> None:
    pid = PID(2.0, 1.0, 0.3, tf=0.02)
    w = np.logspace(-2, 3, 100)
    assert np.allclose(loop_response(PAPER, pid, w), _L(PAPER, pid, w), rtol=1e-13)


# --------------------------------------------------------------------------- delay margin
DM_CASES = [(PAPER, PID(1.67, 1.67)), (PAPER, PID(3.5341, 6.5301, 0.4782, tf=0.01)),
            (PAPER, PID(2.9451)), (FOPTD(1.0, 10.0, 0.5), PID(10.0, 2.5)),
            (FOPTD(-2.0, 3.0, 0.6), PID(-0.8, -0.3, -0.4, tf=0.05))]


@pytest.mark.parametrize("plant, pid", DM_CASES, ids=["SIMC", "ZN-PID", "ZN-P", "lag", "reverse"])
def test_delay_margin_makes_the_loop_marginal(plant: FOPTD, pid: PID, ct_loop) -> None:
    fm = frequency_metrics(plant, pid)
    # independent: |L(j w_gc)| = 1 by bisection, PM from the angle, DM = PM / w_gc
    w = np.logspace(-3, 3, 200_001)
    mag = np.abs(_L(plant, pid, w)) - 1
    dms = []
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        wg = brentq(lambda x: abs(_L(plant, pid, x)) - 1, w[i], w[i + 1], xtol=1e-14)
        pm = (math.degrees(np.angle(_L(plant, pid, wg))) + 180.0 + 180.0) % 360.0 - 180.0
        dms.append(math.radians(pm) / wg)
    assert fm.delay_margin == pytest.approx(min(dms), rel=1e-7)
    # theta + DM: marginal (phase margin 0, the Nyquist curve through -1)
    marg = FOPTD(plant.k, plant.tau, plant.theta + fm.delay_margin)
    fm2 = frequency_metrics(marg, pid)
    assert abs(fm2.phase_margin) < 1e-5
    assert fm2.ms > 1e4 or not fm2.stable
    # 1 % less / more extra delay: stable / unstable (also by Padé(12) poles)
    for factor, ok in ((0.99, True), (1.01, False)):
        p = FOPTD(plant.k, plant.tau, plant.theta + factor * fm.delay_margin)
        assert frequency_metrics(p, pid).stable is ok
        assert bool(np.all(ct.poles(ct_loop(p, pid, 12).T).real < 0)) is ok


def test_reverse_acting_plant_with_negated_gains_has_the_same_metrics() -> None:
    """k -> -k, C -> -C leaves L = C G unchanged: every figure must be identical."""
    pid = PID(0.8, 0.3, 0.4, tf=0.05)
    a = frequency_metrics(FOPTD(2.0, 3.0, 0.6), pid)
    b = frequency_metrics(FOPTD(-2.0, 3.0, 0.6), PID(-0.8, -0.3, -0.4, tf=0.05))
    for f in ("ms", "mt", "gain_margin", "phase_margin", "delay_margin", "w_gc", "w_pc"):
        assert getattr(b, f) == pytest.approx(getattr(a, f), rel=1e-9)
    assert a.stable and b.stable
    # a reverse-acting plant with *direct* gains is positive feedback: unstable
    assert not frequency_metrics(FOPTD(-2.0, 3.0, 0.6), pid).stable


# --------------------------------------------------------------------------- the grid's tail
# Issue #10 item 3: the grid used to stop where |L| < 0.5, which bounds |S| only by 2; on
# lag-dominant loops the M_s peak and the phase crossovers lay beyond it. The references
# below are dense evaluations of the formulas (_L above), with their own window checked by
# a bound written here: beyond w_hi, |L| <= (|kp| + |kd|/tf + |ki|/w_hi) |k|/(w_hi tau).

#: itae-rovira PI (Rovira et al. 1969, setpoint ITAE) for k 1, tau 1, theta 0.002817, as
#: the rule gives it (kp = 0.586/k (theta/tau)^-0.916, Ti = tau/(1.03 - 0.165 theta/tau)).
LAG = FOPTD(1.0, 1.0, 0.002817)
ROVIRA_PI = PID(127.0260706773541, 130.77781044489353)


def _dense(plant: FOPTD, pid: PID, lo: float, hi: float, n: int):
    """max |S|, max |T| and the gain margin on np.geomspace(lo, hi, n), each crossover of
    the negative real axis refined by brentq on Im L; with the window's own tail bound."""
    w = np.geomspace(lo, hi, n)
    L = _L(plant, pid, w)
    a = np.abs(1.0 + L)
    ms, mt = float(np.max(1.0 / a)), float(np.max(np.abs(L) / a))
    im = L.imag
    idx = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0)
                     & (L.real[1:] < 0))[0]
    gm = wpc = math.inf
    if idx.size:
        i = idx[np.argmax(np.abs(L[idx]))]
        wpc = brentq(lambda x: _L(plant, pid, x).imag, w[i], w[i + 1], xtol=1e-14)
        gm = 1.0 / abs(_L(plant, pid, wpc))
    cinf = abs(pid.kp) + (abs(pid.kd) / pid.tf if pid.kd else 0.0)
    bound = (cinf + abs(pid.ki) / hi) * abs(plant.k) / (hi * plant.tau)
    return ms, mt, gm, wpc, bound


def test_lag_dominant_rovira_pi_ms_is_the_peak_beyond_half_loop_gain() -> None:
    """The issue's case: reported M_s 1.301 "meets M_s <= 1.32", true M_s 1.380."""
    ms, mt, _, _, bound = _dense(LAG, ROVIRA_PI, 1e-3, 1e7, 2_000_000)
    assert 1.0 / (1.0 - bound) < ms  # nothing beyond the dense window can beat its peak
    assert ms == pytest.approx(1.3803, abs=1e-4)
    fm = frequency_metrics(LAG, ROVIRA_PI)
    assert fm.stable
    assert fm.ms == pytest.approx(ms, rel=1e-6) and fm.ms >= ms * (1 - 1e-9)
    assert fm.mt == pytest.approx(mt, rel=1e-6)
    # the peak lies where |L| < 0.5, past the old grid's end
    assert abs(_L(LAG, ROVIRA_PI, fm.w_ms)) < 0.5
    assert fm.w_ms == pytest.approx(371.49, rel=1e-3)


def test_lag_dominant_rovira_pi_fails_the_ms_limit_in_the_verdict() -> None:
    from optune.io.config import Constraints
    from optune.tuning.pipeline import TuneSpec, verify

    spec = TuneSpec(structure="pi", criterion="itae", horizon=10.0,
                    constraints=Constraints(max_overshoot_pct=None, max_sensitivity=1.32))
    ver = verify(LAG, ROVIRA_PI, spec)
    assert not ver.feasible
    assert any(v.startswith("max_sensitivity: M_s = 1.38") for v in ver.violations)


def test_gain_margin_at_a_phase_crossover_beyond_half_loop_gain(ct_loop) -> None:
    """The old grid reported GM = inf: the only crossovers are past |L| = 0.5."""
    _, _, gm, wpc, bound = _dense(LAG, ROVIRA_PI, 1e-3, 1e7, 2_000_000)
    assert 1.0 / bound > gm  # crossovers beyond the window have a larger GM
    assert 1.0 / gm < 0.5
    fm = frequency_metrics(LAG, ROVIRA_PI)
    assert fm.gain_margin == pytest.approx(gm, rel=1e-9)
    assert fm.w_pc == pytest.approx(wpc, rel=1e-9)
    assert fm.gain_margin_db == pytest.approx(12.848, abs=1e-3)
    # python-control on the Padé(10) loop (w theta = 1.57 at the crossover: Padé exact)
    gm_ct, _, _, wpc_ct, _, _ = ct.stability_margins(ct_loop(LAG, ROVIRA_PI, 10).L)
    assert fm.gain_margin == pytest.approx(gm_ct, rel=1e-6)
    assert fm.w_pc == pytest.approx(wpc_ct, rel=1e-6)


@st.composite
def _lag_dominant_loops(draw):
    tau = 10.0 ** draw(st.floats(-1.0, 2.0))
    theta = tau * 10.0 ** draw(st.floats(-3.0, -1.0))
    k = draw(st.sampled_from([1.0, -1.0])) * 10.0 ** draw(st.floats(-1.0, 1.0))
    # SIMC-like gains (tau_c from 0.5 theta to 3 theta), spread: stabilising
    tc = theta * 10.0 ** draw(st.floats(-0.3, 0.5))
    kc = tau / (abs(k) * (tc + theta))
    ti = min(tau, 4.0 * (tc + theta)) * 10.0 ** draw(st.floats(-0.2, 0.2))
    sgn = math.copysign(1.0, k)
    if draw(st.booleans()):
        return FOPTD(k, tau, theta), PID(sgn * kc, sgn * kc / ti)
    td = theta / 3.0 * 10.0 ** draw(st.floats(-0.3, 0.3))
    n = 10.0 ** draw(st.floats(0.5, 1.3))
    return FOPTD(k, tau, theta), PID(sgn * kc, sgn * kc / ti, sgn * kc * td, tf=td / n)


@settings(max_examples=30, derandomize=True, deadline=None, database=None)
@given(_lag_dominant_loops())
def test_ms_and_gm_of_lag_dominant_loops_vs_dense_evaluation(loop) -> None:
    plant, pid = loop
    hi = 1e4 / plant.theta
    ms, mt, gm, _, bound = _dense(plant, pid, 1e-3 / plant.tau, hi, 600_000)
    assert 1.0 / (1.0 - bound) < ms and 1.0 / bound > gm  # the window holds the figures
    fm = frequency_metrics(plant, pid)
    assert fm.stable
    assert fm.ms >= 1.0 - 1e-12
    assert fm.ms >= ms * (1 - 1e-9)  # never below a sample of |S|
    assert fm.ms == pytest.approx(ms, rel=1e-3)
    assert fm.mt == pytest.approx(mt, rel=1e-3)
    assert fm.gain_margin == pytest.approx(gm, rel=1e-6)


@pytest.mark.parametrize("pid", [PID(2.0, 1.0), PID(2.0, 1.0, 0.3, tf=0.01), PID(0.5)],
                         ids=["PI", "PID-tf", "P"])
def test_ms_of_a_delay_free_loop_is_not_below_one(pid: PID) -> None:
    """No delay, |L| -> 0: |S| -> 1 from below, so sup |S| = 1 (the old grid said 0.89)."""
    plant = FOPTD(1.0, 1.0, 0.0)
    w = np.geomspace(1e-4, 1e9, 1_000_000)
    S = np.abs(1.0 / (1.0 + _L(plant, pid, w)))
    assert S.max() <= 1.0 and S[-1] > 1.0 - 1e-7  # the sup is the limit at w -> inf
    fm = frequency_metrics(plant, pid)
    assert fm.ms >= 1.0 - 1e-12
    assert fm.ms == pytest.approx(1.0, abs=1e-12)


def test_ms_of_a_delay_free_ideal_derivative_loop_is_its_limit_below_one() -> None:
    """No delay, ideal derivative: L -> rho = kd k/tau = 0.5, |S| -> 1/(1 + rho) = 2/3 is the
    sup (the one loop whose M_s is rightly below 1)."""
    plant, pid = FOPTD(1.0, 1.0, 0.0), PID(2.0, 1.0, 0.5)
    S = np.abs(1.0 / (1.0 + _L(plant, pid, np.geomspace(1e-4, 1e9, 1_000_000))))
    assert S.max() == pytest.approx(2.0 / 3.0, rel=1e-6)
    assert frequency_metrics(plant, pid).ms == pytest.approx(2.0 / 3.0, rel=1e-9)


def test_ideal_derivative_tail_sets_ms_and_gm() -> None:
    """theta > 0, ideal derivative, rho = kd k/tau = 0.45: L -> rho e^(-j w theta) turns
    through -rho on every period, so sup |S| >= 1/(1 - rho) and inf GM <= 1/rho; here the
    tail sets both (dense evaluation: the main loop stays below them)."""
    plant, pid = FOPTD(1.0, 1.0, 2.0), PID(0.2, 0.05, 0.45)
    w = np.concatenate([np.geomspace(1e-4, 1.0, 100_000), np.arange(1.0, 3000.0, 0.01)])
    L = _L(plant, pid, w)
    S = np.abs(1.0 / (1.0 + L))
    assert S.max() < 1.0 / 0.55 and S.max() == pytest.approx(1.0 / 0.55, rel=1e-5)
    im = L.imag
    cross = np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] < 0))[0]
    lc = np.abs(L[cross])
    assert lc.max() < 0.45 and lc.max() == pytest.approx(0.45, rel=1e-5)  # GM -> 1/rho
    fm = frequency_metrics(plant, pid)
    assert fm.stable
    assert fm.ms == pytest.approx(1.0 / 0.55, rel=1e-12)
    assert fm.gain_margin == pytest.approx(1.0 / 0.45, rel=1e-12)
    assert fm.mt == pytest.approx(max(np.max(np.abs(L) * S), 0.45 / 0.55), rel=1e-5)


def test_capped_grid_is_conservative(monkeypatch) -> None:
    """With the linear grid capped short of the tail bound's target, M_s is raised and GM
    lowered by the bound, never the other way."""
    import optune.analysis.frequency as fr

    ms, _, gm, _, _ = _dense(LAG, ROVIRA_PI, 1e-3, 1e7, 2_000_000)
    monkeypatch.setattr(fr, "MAX_LINEAR_POINTS", 3)  # the grid ends at ~200 rad/s
    assert frequency_grid(LAG, ROVIRA_PI)[-1] < 250.0
    fm = frequency_metrics(LAG, ROVIRA_PI)
    assert fm.ms > ms and fm.gain_margin < gm
    # here |L| < 1 is still proven beyond ~200 rad/s: the Nyquist verdict stands
    assert fm.stable


@pytest.mark.parametrize("plant, pid", [
    (FOPTD(1.0, 1.0, 0.0028), ROVIRA_PI),
    (FOPTD(1.0, 1.0, 0.0028), PID(180.0, 90.0, 0.12, tf=0.012)),
    (FOPTD(1.0, 1.0, 20.0), PID(0.3, 0.1, 0.5, tf=0.5)),
    (FOPTD(1.0, 1000.0, 1.0), PID(500.0, 0.5, 200.0, tf=2.0)),
    (PAPER, PID(2.6, 2.30926, 0.287816, tf=0.01)),
], ids=["lag-PI", "lag-PID", "delay-dominant", "slow", "paper"])
def test_grid_size_stays_small(plant: FOPTD, pid: PID) -> None:
    assert frequency_grid(plant, pid).size < 8000


@pytest.mark.parametrize("kp, rhp", [(50.0, 0), (150.0, 0), (170.0, 2), (400.0, 2)])
def test_nyquist_verdict_of_lag_dominant_p_loops_vs_pade12_poles(kp: float, rhp: int,
                                                                  ct_loop) -> None:
    """theta/tau = 0.01: the ultimate gain is ~158, its crossover at w theta ~ 1.6; the
    count closes the tail with the bound (|L| < 1 beyond the grid)."""
    plant = FOPTD(1.0, 1.0, 0.01)
    poles = ct.poles(ct_loop(plant, PID(kp), 12).T)
    assert int(np.sum(poles.real > 0)) == rhp
    assert np.all(np.abs(poles[poles.real > -1e-9]) * plant.theta < 10)
    fm = frequency_metrics(plant, PID(kp))
    assert fm.encirclements == rhp and fm.stable == (rhp == 0)
    assert nyquist_encirclements(plant, PID(kp)) == rhp


# --------------------------------------------------------------------------- figure data
_FIG_LOOPS = (("pid", PID(kp=2.0, ki=2.5, kd=0.3, tf=0.02)), ("pi", PID(kp=0.6, ki=0.6)),
              ("ideal-d", PID(kp=1.0, ki=1.0, kd=0.2)))


@pytest.mark.parametrize("plant", [PAPER, FOPTD(-2.0, 5.0, 1.0), FOPTD(1.0, 1.0, 0.0)],
                         ids=["paper", "negative-gain", "no-delay"])
def test_loop_frequency_responses_against_the_formulas(plant: FOPTD) -> None:
    """L, S and T of every controller on one grid, against L evaluated here from the
    formulas and S = 1/(1 + L), T = L/(1 + L)."""
    data = loop_frequency_responses(plant, _FIG_LOOPS)
    assert [d.label for d in data] == [name for name, _ in _FIG_LOOPS]
    w = data[0].w
    assert w.ndim == 1 and w.size > 1000 and np.all(w > 0) and np.all(np.diff(w) > 0)
    for d, (_, pid) in zip(data, _FIG_LOOPS, strict=True):
        assert isinstance(d, LoopFrequencyResponse)
        assert d.plant == plant and d.pid == pid
        assert np.array_equal(d.w, w)  # one common grid
        L = _L(plant, pid, w)
        np.testing.assert_allclose(d.L, L, rtol=1e-12, atol=0)
        np.testing.assert_allclose(d.S, 1.0 / (1.0 + L), rtol=1e-10, atol=0)
        np.testing.assert_allclose(d.T, L / (1.0 + L), rtol=1e-10, atol=0)
        np.testing.assert_allclose(d.S + d.T, 1.0, rtol=0, atol=1e-12)
        for a in (d.w, d.L, d.S, d.T):
            assert not a.flags.writeable


def test_common_grid_covers_every_controllers_grid_and_resolves_the_delay() -> None:
    pids = [pid for _, pid in _FIG_LOOPS]
    w = common_frequency_grid(PAPER, pids)
    grids = [frequency_grid(PAPER, pid) for pid in pids]
    assert w[0] == pytest.approx(min(g[0] for g in grids), rel=1e-12)
    # ... and past twice each one's ||KS|| peak frequency (its panel of sensitivity.png)
    peaks = [frequency_metrics(PAPER, pid).w_ks for pid in pids]
    assert w[-1] == pytest.approx(max([g[-1] for g in grids]
                                      + [2.0 * p for p in peaks if math.isfinite(p)]), rel=1e-12)
    # the delay turns the phase by at most pi/16 between neighbouring points
    assert np.max(np.diff(w)) * PAPER.theta <= math.pi / 16 * (1 + 1e-9)
    # the peak of |S| is sampled to within a small fraction of the exact M_s
    for (_, pid), d in zip(_FIG_LOOPS, loop_frequency_responses(PAPER, _FIG_LOOPS),
                           strict=True):
        ms = frequency_metrics(PAPER, pid).ms
        assert np.max(np.abs(d.S)) == pytest.approx(ms, rel=1e-3)
        assert np.max(np.abs(d.S)) <= ms * (1 + 1e-9)
        ks = frequency_metrics(PAPER, pid).ks       # inf for the ideal derivative
        assert np.max(np.abs(d.KS)) <= ks * (1 + 1e-9)
        if math.isfinite(ks):
            assert np.max(np.abs(d.KS)) == pytest.approx(ks, rel=1e-3)


def test_loop_frequency_responses_on_a_given_grid_and_of_no_controller() -> None:
    w = np.array([0.1, 1.0, 10.0])
    (d,) = loop_frequency_responses(PAPER, [("p", PID(kp=1.0))], w=w)
    np.testing.assert_allclose(d.L, _L(PAPER, PID(kp=1.0), w), rtol=1e-12)
    assert loop_frequency_responses(PAPER, []) == ()
    assert common_frequency_grid(PAPER, []).size == 0


def test_loop_frequency_responses_refuse_a_neutral_ideal_derivative() -> None:
    with pytest.raises(ParameterError, match=r"^kd: "):
        loop_frequency_responses(PAPER, [("neutral", PID(kp=1.0, ki=1.0, kd=2.0))])


def test_refine_max_finds_the_peak_between_samples() -> None:
    w = np.linspace(0.0, 2.0, 5)  # samples 0, 0.5, 1, 1.5, 2; the peak at 0.8
    fun = lambda x: -((x - 0.8) ** 2)  # noqa: E731
    m, wm = refine_max(fun, w, 2)
    assert wm == pytest.approx(0.8, abs=1e-8) and m == pytest.approx(0.0, abs=1e-12)
    # never below the sample it starts from
    m, wm = refine_max(lambda x: 1.0, w, 4)
    assert (m, wm) == (1.0, 2.0)
