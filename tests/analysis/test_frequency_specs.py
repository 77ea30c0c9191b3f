"""The five frequency specifications' measures (issue 20): phase, gain and delay margin,
M_t and ||KS||_inf of :func:`optune.analysis.frequency_metrics` on the exact delay,
against python-control's ``stability_margins`` on a high-order Padé loop and against a
brute-force dense grid of the exact-delay loop computed here.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from conftest import build_ct_loop
from scipy.optimize import brentq

from optune.analysis.frequency import frequency_metrics
from optune.model.controller import PID
from optune.model.plants import FOPTD, SOPTD

#: (plant, controller): balanced, lag-dominant, delay-dominant loops; PI and filtered PID.
LOOPS = [
    (FOPTD(1.0, 1.0, 0.3), PID(kp=2.0, ki=2.5, kd=0.1, tf=0.01)),
    (FOPTD(1.0, 1.0, 0.3), PID(kp=1.5, ki=1.5)),
    (FOPTD(2.0, 10.0, 0.5), PID(kp=4.0, ki=1.5, kd=1.0, tf=0.1)),
    (FOPTD(1.0, 1.0, 2.0), PID(kp=0.32, ki=0.25)),
    (FOPTD(-0.5, 3.0, 1.0), PID(kp=-1.8, ki=-0.7, kd=-0.6, tf=0.05)),
]
#: Padé order of the python-control oracle (its phase error at the crossovers: < 1e-9).
PADE = 12


def _dense(plant, pid: PID, decades_above: float = 5.0, n: int = 2_000_001):
    """w, L, C on a dense log grid of the exact-delay loop (numpy, written here)."""
    w = np.logspace(-4.0, math.log10(10.0 ** decades_above / max(plant.theta, 1e-3)), n)
    s = 1j * w
    C = pid.kp + pid.ki / s + (pid.kd * s / (pid.tf * s + 1.0) if pid.kd else 0.0)
    if isinstance(plant, FOPTD):
        G = plant.k * np.exp(-s * plant.theta) / (plant.tau * s + 1.0)
    else:
        G = plant.frequency_response(w)
    return w, C * G, C


def _crossings(w: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Indices i where f changes sign between w[i] and w[i + 1]."""
    return np.nonzero(np.sign(f[:-1]) != np.sign(f[1:]))[0]


def _brute(plant, pid: PID) -> dict[str, float]:
    """PM (smallest over the gain crossovers), GM (smallest 1/|L| over the phase
    crossovers with Re L < 0), DM (min PM/w_gc), M_t and ||KS||inf by brute force."""
    w, L, C = _dense(plant, pid)
    s = 1j * w
    pms, dms = [], []
    for i in _crossings(w, np.abs(L) - 1.0):
        # linear interpolation of the crossing on the dense grid
        a = (np.abs(L[i]) - 1.0) / (np.abs(L[i]) - np.abs(L[i + 1]))
        wc = w[i] + a * (w[i + 1] - w[i])
        Lc = L[i] + a * (L[i + 1] - L[i])
        pm = math.degrees(math.atan2(-Lc.imag, -Lc.real))
        pms.append(pm)
        dms.append(math.radians(pm) / wc if pm > 0 else 0.0)
    gms = []
    for i in _crossings(w, L.imag):
        if L.real[i] < 0 and L.real[i + 1] < 0:
            a = L.imag[i] / (L.imag[i] - L.imag[i + 1])
            gms.append(1.0 / abs(L[i] + a * (L[i + 1] - L[i])))
    del s
    return {"phase_margin": min(pms), "delay_margin": min(dms),
            "gain_margin": min(gms) if gms else math.inf,
            "mt": float(np.max(np.abs(L / (1.0 + L)))),
            "ks": float(np.max(np.abs(C / (1.0 + L))))}


@pytest.mark.parametrize("plant, pid", LOOPS)
def test_margins_match_python_control_on_a_high_order_pade_loop(plant: FOPTD, pid: PID
                                                                ) -> None:
    """GM, PM and their crossover frequencies against ``control.stability_margins`` of
    the Padé(12) loop built with python-control only."""
    fm = frequency_metrics(plant, pid)
    L = build_ct_loop(plant, pid, PADE).L
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(L)
    assert fm.phase_margin == pytest.approx(pm, rel=1e-6)
    assert fm.w_gc == pytest.approx(wgc, rel=1e-6)
    assert fm.gain_margin == pytest.approx(gm, rel=1e-6)
    assert fm.w_pc == pytest.approx(wpc, rel=1e-6)
    # the delay margin is PM/w_gc (python-control's own margins), and the loop with
    # that much more delay is on the edge of stability
    assert fm.delay_margin == pytest.approx(math.radians(pm) / wgc, rel=1e-6)
    slower = FOPTD(plant.k, plant.tau, plant.theta + 0.999 * fm.delay_margin)
    slowest = FOPTD(plant.k, plant.tau, plant.theta + 1.001 * fm.delay_margin)
    assert frequency_metrics(slower, pid).stable and not frequency_metrics(slowest, pid).stable


@pytest.mark.parametrize("plant, pid", LOOPS)
def test_peaks_match_python_control_on_a_high_order_pade_loop(plant: FOPTD, pid: PID) -> None:
    """M_t = ||T||inf and ||KS||inf against the Padé(12) loop's own frequency response
    (python-control), sampled densely. The Padé factor is exact in magnitude and its
    phase error is negligible for w theta well below the order; a filtered PID's |KS|
    peaks far above (w theta ~ 100: on each turn of the delay L passes the negative real
    axis, |KS| = |C|/(1 - |L|)), where the Padé loop has stopped turning: there its peak
    is only a lower bound."""
    fm = frequency_metrics(plant, pid)
    loop = build_ct_loop(plant, pid, PADE)
    KS = ct.feedback(loop.C, loop.G)          # C/(1 + C G)
    w = np.logspace(-3, math.log10(5e3 / plant.theta), 400_001)
    mt = float(np.max(np.abs(loop.T(1j * w))))
    ks = float(np.max(np.abs(KS(1j * w))))
    assert fm.mt == pytest.approx(mt, rel=2e-5)
    if fm.w_ks * plant.theta < 2 * PADE:
        assert fm.ks == pytest.approx(ks, rel=2e-5)
    else:
        assert pid.kd != 0.0 and ks <= fm.ks


@pytest.mark.parametrize("plant, pid", LOOPS)
def test_the_measures_against_a_brute_force_grid(plant: FOPTD, pid: PID) -> None:
    fm = frequency_metrics(plant, pid)
    ref = _brute(plant, pid)
    assert fm.phase_margin == pytest.approx(ref["phase_margin"], rel=1e-5, abs=1e-6)
    assert fm.delay_margin == pytest.approx(ref["delay_margin"], rel=1e-5)
    assert fm.gain_margin == pytest.approx(ref["gain_margin"], rel=1e-5)
    assert fm.mt == pytest.approx(ref["mt"], rel=1e-5)
    # ||KS||: the grid's samples never exceed the supremum; the tail bound keeps the
    # figure within TAIL_TOL (+ the grid's own resolution) above them
    assert ref["ks"] <= fm.ks * (1 + 1e-9)
    assert fm.ks == pytest.approx(ref["ks"], rel=2e-4)


def test_the_smallest_margin_counts_where_there_are_several_crossovers() -> None:
    """A lightly damped SOPTD under a P controller: |L| (0.5 at low frequencies) rises
    above 1 at the resonance and falls back: two gain crossovers. The reported phase
    margin and delay margin are the smallest over them, as a brute-force search of each
    finds."""
    plant = SOPTD(1.0, natural_period=1.0, damping=0.05, delay=0.1)
    pid = PID(kp=0.5)
    fm = frequency_metrics(plant, pid)
    w, L, _ = _dense(plant, pid)
    idx = _crossings(w, np.abs(L) - 1.0)
    assert idx.size >= 2
    Lw = lambda x: pid.kp * plant.frequency_response(np.array([x]))[0]  # noqa: E731
    pms = []
    for i in idx:
        wc = brentq(lambda x: abs(Lw(x)) - 1.0, w[i], w[i + 1], xtol=1e-14)
        pm = math.degrees(math.atan2(-Lw(wc).imag, -Lw(wc).real))
        pms.append((pm, wc))
    pm, wc = min(pms)
    assert fm.phase_margin == pytest.approx(pm, abs=1e-6)
    assert fm.w_gc == pytest.approx(wc, rel=1e-8)
    dm, w_dm = min((math.radians(p) / x, x) for p, x in pms if p > 0)
    assert fm.delay_margin == pytest.approx(dm, rel=1e-6)
    assert fm.w_dm == pytest.approx(w_dm, rel=1e-8)
    assert fm.gain_margin == pytest.approx(_brute(plant, pid)["gain_margin"], rel=1e-5)


def test_control_sensitivity_limits() -> None:
    """||KS||inf of a filtered PID is at least its high-frequency gain kp + kd/tf (|S| -> 1
    as w -> inf); an ideal derivative's is infinite; an unstable loop's is inf."""
    plant = FOPTD(1.0, 1.0, 0.3)
    pid = PID(kp=1.0, ki=0.5, kd=0.2, tf=0.02)
    fm = frequency_metrics(plant, pid)
    assert fm.ks >= (pid.kp + pid.kd / pid.tf) * (1 - 1e-12)
    assert math.isinf(frequency_metrics(plant, PID(kp=1.0, ki=0.5, kd=0.2)).ks)
    bad = frequency_metrics(plant, PID(kp=8.0, ki=8.0))
    assert not bad.stable and math.isinf(bad.ks)
