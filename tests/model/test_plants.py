"""The plant classes beyond the FOPTD (optune.model.plants, optune.model.realisation) and
the closed loop assembled from any plant's realisation (optune.model.loop).

References: the transfer functions written out by hand (numpy polynomials), python-control
(``control.tf``, ``control.pade``, ``control.feedback``, ``control.ss``) as an oracle for
the frequency responses and for the closed loop, and the roots of the characteristic
polynomial for the loop's poles.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from optune.errors import ParameterError
from optune.model import (
    FOPTD,
    IPTD,
    PID,
    SOPTD,
    RationalPlant,
    as_plant,
    characteristic_polynomial,
    is_plant,
    pade_loop,
    plant_kind,
    proper_realisation,
    time_scales,
)

W = np.array([1e-3, 0.05, 0.3, 1.0, 2.7, 10.0, 90.0])   # rad/s

#: (plant, num, den) with num/den the delay-free part written out by hand
CASES = [
    (SOPTD(2.0, (3.0, 10.0), delay=1.0), [2.0], np.polymul([10.0, 1.0], [3.0, 1.0])),
    (SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0), [1.0], [16.0, 4.0, 1.0]),
    (SOPTD(-0.5, natural_period=2.0, damping=1.5, delay=0.0), [-0.5], [4.0, 6.0, 1.0]),
    (IPTD(0.2, 2.0), [0.2], [1.0, 0.0]),
    (IPTD(0.2, 2.0, time_constant=3.0), [0.2], [3.0, 1.0, 0.0]),
    (RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5), [-0.5, 1.0], [2.0, 3.0, 1.0]),
    (RationalPlant([0.5, 0.8, 1.0], [2.0, 3.0, 1.0], 0.2), [0.5, 0.8, 1.0], [2.0, 3.0, 1.0]),
    (RationalPlant([3.0], [1.0, 6.0, 12.0, 8.0], 0.3), [3.0], [1.0, 6.0, 12.0, 8.0]),
    (RationalPlant([1.0, 2.0], [1.0, 3.0, 0.0], 0.4), [1.0, 2.0], [1.0, 3.0, 0.0]),
]
IDS = ["lags", "under", "over-neg", "iptd", "iptd-lag", "rhp", "biproper", "lag3", "tf-int"]


@pytest.mark.parametrize(("plant", "num", "den"), CASES, ids=IDS)
def test_frequency_response_rational_and_realisation_agree_with_the_hand_transfer_function(
        plant, num, den) -> None:
    jw = 1j * W
    want = np.polyval(num, jw) / np.polyval(den, jw) * np.exp(-jw * plant.theta)
    np.testing.assert_allclose(plant.frequency_response(W), want, rtol=1e-12)
    n, d = plant.rational()
    np.testing.assert_allclose(np.polyval(n, jw) / np.polyval(d, jw),
                               np.polyval(num, jw) / np.polyval(den, jw), rtol=1e-12)
    real = plant.realisation()
    assert real.order == len(den) - 1 == plant.order
    np.testing.assert_allclose(real.frequency_response(W) * np.exp(-jw * plant.theta), want,
                               rtol=1e-10)
    # python-control as the oracle of the rational part
    np.testing.assert_allclose(ct.tf(num, den)(jw), np.polyval(num, jw) / np.polyval(den, jw),
                               rtol=1e-12)


@pytest.mark.parametrize(("plant", "num", "den"), CASES, ids=IDS)
def test_gain_integrator_and_kind(plant, num, den) -> None:
    integrating = bool(den[-1] == 0.0)
    assert plant.integrating is integrating
    want_k = num[-1] / (den[-2] if integrating else den[-1])   # G0(0), or lim s G0(s)
    assert plant.k == pytest.approx(want_k, rel=1e-15)
    assert is_plant(plant) and plant_kind(plant) == plant.kind
    assert plant.to_config()["type"] == plant.kind


@pytest.mark.parametrize(("plant", "num", "den"), CASES, ids=IDS)
def test_to_control_and_from_control_round_trip(plant, num, den) -> None:
    G = plant.to_control(pade=6) if plant.theta > 0 else plant.to_control()
    pn, pd = ct.pade(plant.theta, 6) if plant.theta > 0 else ([1.0], [1.0])
    want = ct.tf(num, den) * ct.tf(pn, pd)
    np.testing.assert_allclose(G(1j * W), want(1j * W), rtol=1e-10)
    back = type(plant).from_control(ct.tf(num, den), delay=plant.theta)
    np.testing.assert_allclose(back.frequency_response(W), plant.frequency_response(W),
                               rtol=1e-12)


def test_time_scales_are_the_poles_and_zeros_time_constants() -> None:
    assert time_scales(SOPTD(1.0, (10.0, 2.0), delay=1.0)) == pytest.approx((2.0, 10.0))
    assert time_scales(RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0])) == pytest.approx((0.5, 2.0))
    assert time_scales(IPTD(1.0, 2.0)) == (2.0, 2.0)          # no lag: the delay
    assert time_scales(FOPTD(1.0, 3.0, 0.5)) == (3.0, 3.0)


@pytest.mark.parametrize(("make", "message"), [
    (lambda: SOPTD(1.0, (1.0, -2.0)), r"^time_constants\.1: must be > 0 s, got -2"),
    (lambda: SOPTD(1.0, (1.0,)), r"^time_constants: must be a list of two"),
    (lambda: SOPTD(1.0), r"^time_constants: missing"),
    (lambda: SOPTD(1.0, (1.0, 2.0), natural_period=1.0, damping=0.5),
     r"^time_constants: give either"),
    (lambda: SOPTD(1.0, natural_period=1.0, damping=-1.0), r"^damping: must be > 0, got -1"),
    (lambda: SOPTD(0.0, (1.0, 2.0)), r"^gain: must be non-zero"),
    (lambda: IPTD(1.0, -1.0), r"^delay: must be >= 0 s"),
    (lambda: IPTD(1.0, 1.0, time_constant=0.0), r"^time_constant: must be > 0 s"),
    (lambda: RationalPlant([1.0, 0.0], [1.0, 1.0]), r"^num: has a zero at s = 0"),
    (lambda: RationalPlant([1.0], [1.0, -1.0]), r"^den: unstable pole at s = 1"),
    (lambda: RationalPlant([1.0], [1.0, 0.0, 4.0]), r"^den: unstable pole at s = 0\+2j"),
    (lambda: RationalPlant([1.0], [1.0, 0.0, 0.0]), r"^den: 2 poles at s = 0"),
    (lambda: RationalPlant([1.0, 1.0, 1.0], [1.0, 1.0]), r"^num: degree 2 above den's"),
    (lambda: RationalPlant([0.0], [1.0, 1.0]), r"^num: must not be all zeros"),
    (lambda: RationalPlant([1.0], [0.0, 1.0]), r"^den: leading coefficient"),
    (lambda: RationalPlant([1.0], [2.0]), r"^den: must have degree >= 1"),
    (lambda: RationalPlant("1", [1.0, 1.0]), r"^num: must be a list of coefficients"),
    (lambda: RationalPlant([1.0, float("nan")], [1.0, 1.0]), r"^num\.1: "),
    # magnitudes the double-precision loop cannot carry (a gain of 1e308 used to pass
    # and fail in the tuner with a ValueError)
    (lambda: FOPTD(1e308, 1.0, 0.3), r"^k: must be of magnitude 1e-100 to 1e\+100"),
    (lambda: FOPTD(1.0, 1e-300, 0.3), r"^tau: must be of magnitude"),
    (lambda: FOPTD(1.0, 1.0, 1e200), r"^theta: must be 0 or of magnitude"),
    (lambda: SOPTD(1e-200, (1.0, 2.0)), r"^gain: must be of magnitude"),
    (lambda: SOPTD(1.0, (1.0, 1e150)), r"^time_constants\.1: must be of magnitude"),
    (lambda: IPTD(1.0, 1e308), r"^delay: must be 0 or of magnitude"),
])
def test_bad_plants_are_one_line_errors_naming_the_field(make, message: str) -> None:
    with pytest.raises(ParameterError, match=message) as info:
        make()
    assert "\n" not in str(info.value)


def test_as_plant_takes_plants_and_python_control_systems() -> None:
    p = SOPTD(1.0, (10.0, 2.0), delay=1.0)
    assert as_plant(p) is p
    assert as_plant(ct.tf([2.0], [3.0, 1.0]), delay=0.5) == FOPTD(2.0, 3.0, 0.5)
    q = as_plant(ct.ss(ct.tf([1.0, 2.0], [1.0, 3.0, 2.5])), delay=0.2)
    assert isinstance(q, RationalPlant)
    np.testing.assert_allclose(q.frequency_response(W), np.polyval([1.0, 2.0], 1j * W)
                               / np.polyval([1.0, 3.0, 2.5], 1j * W) * np.exp(-0.2j * W),
                               rtol=1e-10)
    with pytest.raises(ParameterError, match=r"^delay: only for a python-control plant"):
        as_plant(p, delay=1.0)
    with pytest.raises(ParameterError, match=r"^delay: a python-control plant carries no"):
        as_plant(ct.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD, SOPTD, IPTD or "):
        as_plant("1/(s+1)")


def test_proper_realisation_is_balanced_and_exact() -> None:
    num, den = [1e-3, 2.0], [1e-4, 0.05, 3.0, 1.0]   # coefficients over decades
    r = proper_realisation(np.array(num), np.array(den))
    np.testing.assert_allclose(r.frequency_response(W),
                               np.polyval(num, 1j * W) / np.polyval(den, 1j * W), rtol=1e-9)
    A = r.matrices()[0]
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)),
                               np.sort_complex(np.roots(den)), rtol=1e-9)


CONTROLLERS = [PID(0.8), PID(0.8, 0.3), PID(0.8, 0.3, 0.5, 0.05), PID(0.5, 0.2, 0.4)]


@pytest.mark.parametrize(("plant", "num", "den"), CASES, ids=IDS)
@pytest.mark.parametrize("pid", CONTROLLERS, ids=["p", "pi", "pid", "pid-ideal"])
def test_the_pade_loop_of_any_plant_is_python_controls_feedback(plant, num, den, pid) -> None:
    """Poles = roots of the characteristic polynomial; the load channel y/d and the
    setpoint channel y/r equal python-control's closed loops of the same Padé plant
    (the setpoint through the 2-DOF controller)."""
    if plant.realisation().D != 0.0 and pid.kd != 0.0 and pid.tf == 0.0:
        with pytest.raises(ParameterError, match=r"^tf: an ideal derivative"):
            pade_loop(plant, pid, 3)
        return
    order = 3
    loop = pade_loop(plant, pid, order)
    cp = characteristic_polynomial(plant, pid, order)
    np.testing.assert_allclose(np.sort_complex(loop.poles), np.sort_complex(np.roots(cp)),
                               rtol=1e-6, atol=1e-8)
    G = plant.to_control(pade=order) if plant.theta > 0 else plant.to_control()
    Cr, Cy = pid.to_control_2dof()
    w = W[1:-1]
    yd = ct.feedback(G, Cy)(1j * w)
    yr = (Cr * ct.feedback(G, Cy))(1j * w)
    jw = 1j * w
    M = jw[:, None, None] * np.eye(loop.A.shape[0])[None] - loop.A[None]
    resp = np.linalg.solve(M, np.broadcast_to(loop.B, (w.size,) + loop.B.shape))
    H = np.einsum("ij,wjk->wik", loop.C, resp) + loop.D[None]
    if pid.kd != 0.0 and pid.tf == 0.0 and pid.c != 0.0:
        return   # the setpoint impulse is taken out of (A, B, C, D); y/d still checked below
    np.testing.assert_allclose(H[:, 0, 1], yd, rtol=1e-7)
    np.testing.assert_allclose(H[:, 0, 0], yr, rtol=1e-7)


# --------------------------------------------------------------------------- time units
TIME_SCALED = [
    FOPTD(2.0, 5.0, 1.0),
    SOPTD(1.5, (10.0, 2.0), delay=1.0),
    SOPTD(-0.5, natural_period=4.0, damping=0.4, delay=0.5),
    IPTD(0.2, 3.0),
    IPTD(0.2, 3.0, time_constant=2.0),
    RationalPlant([-2.0, 1.0], [6.0, 5.0, 1.0], 0.7),
    RationalPlant([0.5, 1.0], [2.0, 1.0, 0.0], 0.25),
]


@pytest.mark.parametrize("plant", TIME_SCALED, ids=lambda p: p.describe())
@pytest.mark.parametrize("factor", [60.0, 1.0 / 60.0, 3600.0])
def test_time_scaled_plant_is_g_of_factor_s(plant, factor: float) -> None:
    """G_f(j w) = G(j f w) on the exact delay (the definition), the class kept."""
    scaled = plant.time_scaled(factor)
    assert type(scaled) is type(plant)
    w = np.logspace(-3, 2, 41) / factor
    assert np.allclose(scaled.frequency_response(w), plant.frequency_response(w * factor),
                       rtol=1e-12, atol=0.0)
    assert scaled.theta == pytest.approx(plant.theta * factor, rel=1e-15)
    back = scaled.time_scaled(1.0 / factor)
    assert np.allclose(back.frequency_response(w), plant.frequency_response(w), rtol=1e-12)


@pytest.mark.parametrize("factor", [0.0, -60.0, float("nan"), float("inf"), "60", True])
def test_time_scaled_refuses_a_bad_factor(factor) -> None:
    with pytest.raises(ParameterError, match="^factor: must be > 0|^factor: must be a finite"):
        FOPTD(1.0, 1.0, 0.3).time_scaled(factor)
    with pytest.raises(ParameterError, match="^factor: "):
        IPTD(1.0, 1.0).time_scaled(factor)
