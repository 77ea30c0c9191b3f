"""Tests of the python-control interop (optune.model.interop and the methods using it):
PID.to_control / to_control_2dof, FOPTD.to_control / from_control, the FOPTD keyword
names, the message when python-control is missing.

The references are python-control's own objects (``control.tf``, ``control.pade``,
frequency responses evaluated by python-control) and the formulas written out here.
"""

from __future__ import annotations

import builtins
import math

import control as ct
import numpy as np
import pytest

from optune.errors import OptionalDependencyError, OptuneError, ParameterError
from optune.model.controller import PID, Structure
from optune.model.interop import import_control, is_control_system
from optune.model.pade import pade_tf
from optune.model.plants import FOPTD, PAPER_PLANT, as_foptd

W = np.array([1e-3, 0.07, 0.5, 1.0, 3.3, 10.0, 120.0])   # rad/s

CONTROLLERS = [
    PID(2.0),                                        # P
    PID(1.5, 0.8),                                   # PI
    PID(1.2, 0.0, 0.4, 0.02),                        # PD, filtered
    PID(1.2, 0.0, 0.4),                              # PD, ideal derivative
    PID(2.59819, 2.2, 0.5, 0.01, b=0.6, c=0.0),      # PID near the paper's optimum
    PID(-0.7, -0.3, -0.1, 0.05, b=0.3, c=0.5),       # reverse acting
    PID(3.0, 1.0, 0.7),                              # PID, ideal derivative
]


def _ct_response(sys: ct.TransferFunction, w: np.ndarray) -> np.ndarray:
    """sys(jw) evaluated by python-control."""
    return np.asarray(sys(1j * w), dtype=complex).ravel()


# --------------------------------------------------------------------------- PID
@pytest.mark.parametrize("pid", CONTROLLERS, ids=lambda p: p.structure.value)
def test_to_control_matches_the_pid_frequency_response(pid: PID) -> None:
    C = pid.to_control()
    assert isinstance(C, ct.TransferFunction) and C.issiso() and C.isctime()
    np.testing.assert_allclose(_ct_response(C, W), pid.frequency_response(W), rtol=1e-12)
    # against the law written out term by term
    s = 1j * W
    np.testing.assert_allclose(_ct_response(C, W),
                               pid.kp + pid.ki / s + pid.kd * s / (pid.tf * s + 1),
                               rtol=1e-12)


@pytest.mark.parametrize("pid, poles", [
    (PID(2.0), 0), (PID(1.5, 0.8), 1), (PID(1.2, 0.0, 0.4, 0.02), 1),
    (PID(1.0, 0.5, 0.3, 0.01), 2), (PID(1.0, 0.5, 0.3), 1)])
def test_to_control_has_the_structures_degree(pid: PID, poles: int) -> None:
    C = pid.to_control()
    assert len(C.poles()) == poles
    if pid.structure.has_i:
        assert abs(C(1e-9j)) > 1e6
    else:
        assert C.dcgain() == pytest.approx(pid.kp, rel=1e-14)


def test_to_control_of_the_paper_optimum_structure() -> None:
    pid = PID(2.59819, 2.2, 0.5, 0.01)
    assert pid.structure is Structure.PID
    C = pid.to_control()
    num, den = C.num[0][0], C.den[0][0]
    np.testing.assert_allclose(num, [2.59819 * 0.01 + 0.5, 2.59819 + 2.2 * 0.01, 2.2])
    np.testing.assert_allclose(den, [0.01, 1.0, 0.0])


@pytest.mark.parametrize("pid", CONTROLLERS, ids=lambda p: p.structure.value)
def test_to_control_2dof_is_the_setpoint_weighted_law(pid: PID) -> None:
    C_r, C_y = pid.to_control_2dof()
    s = 1j * W
    want_r = pid.b * pid.kp + pid.ki / s + pid.c * pid.kd * s / (pid.tf * s + 1)
    np.testing.assert_allclose(_ct_response(C_r, W), want_r, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(_ct_response(C_y, W), pid.frequency_response(W), rtol=1e-12)


def test_to_control_2dof_without_weights_is_twice_c() -> None:
    pid = PID(1.3, 0.9, 0.2, 0.03)
    C_r, C_y = pid.to_control_2dof()
    C = pid.to_control()
    for sys in (C_r, C_y):
        np.testing.assert_allclose(_ct_response(sys, W), _ct_response(C, W), rtol=1e-14)


def test_2dof_loop_of_python_control_tracks_the_setpoint_like_optunes_simulator() -> None:
    """G C_r/(1 + G C_y) simulated by python-control against optune's exact simulator on a
    delay-free plant (b = 0.5, c = 0 change the response, not its final value)."""
    from optune.analysis.simulation import simulate

    plant, pid = FOPTD(1.5, 2.0, 0.0), PID(2.0, 1.2, 0.3, 0.05, b=0.5, c=0.0)
    C_r, C_y = pid.to_control_2dof()
    G = plant.to_control()
    T = ct.minreal(G * C_r / (1 + G * C_y), verbose=False)
    t = np.linspace(0.0, 8.0, 801)
    y_ct = ct.step_response(T, t).outputs
    resp = simulate(plant, pid, 8.0, step=0.005)
    np.testing.assert_allclose(resp.y_at(t), y_ct, atol=2e-6)


# --------------------------------------------------------------------------- FOPTD
@pytest.mark.parametrize("n", [1, 2, 3, 5, 8])
@pytest.mark.parametrize("plant", [PAPER_PLANT, FOPTD(-2.0, 3.0, 0.6), FOPTD(0.5, 10.0, 4.0)])
def test_foptd_to_control_is_the_lag_times_optunes_pade(plant: FOPTD, n: int) -> None:
    G = plant.to_control(pade=n)
    assert isinstance(G, ct.TransferFunction) and len(G.poles()) == n + 1
    num, den = pade_tf(plant.theta, n)
    s = 1j * W
    want = plant.k / (plant.tau * s + 1) * np.polyval(num, s) / np.polyval(den, s)
    np.testing.assert_allclose(_ct_response(G, W), want, rtol=1e-9)
    assert G.dcgain() == pytest.approx(plant.k, rel=1e-12)


@pytest.mark.parametrize("n", [1, 2, 4, 6])
def test_foptd_to_control_is_within_the_pade_error_of_the_delay(n: int) -> None:
    """|G_n(jw) - G(jw)| <= |k/(j w tau + 1)| times the Padé remainder, x = w theta <= 1:
    |e^(-x) - R_n(x)| ~ (n!)^2 / ((2n)! (2n+1)!) x^(2n+1) (Baker & Graves-Morris)."""
    plant = FOPTD(1.7, 2.0, 0.5)
    w = np.linspace(0.01, 1.0 / plant.theta, 40)
    G = plant.to_control(pade=n)
    err = np.abs(_ct_response(G, w) - np.asarray(plant.frequency_response(w)))
    lag = np.abs(plant.k / (1j * w * plant.tau + 1))
    c = math.factorial(n) ** 2 / (math.factorial(2 * n) * math.factorial(2 * n + 1))
    assert np.all(err <= 1.5 * c * lag * (w * plant.theta) ** (2 * n + 1) + 1e-15)


def test_foptd_to_control_without_delay_is_the_lag() -> None:
    plant = FOPTD(0.5, 10.0, 0.0)
    for pade in (None, 0, 3):
        G = plant.to_control(pade=pade)
        np.testing.assert_allclose(_ct_response(G, W), plant.frequency_response(W), rtol=1e-14)


@pytest.mark.parametrize("pade", [None, 0])
def test_foptd_to_control_refuses_to_drop_the_delay(pade) -> None:
    with pytest.raises(ParameterError, match=r"^pade: the delay theta = 0.3 s needs a Padé"):
        PAPER_PLANT.to_control(pade=pade)


@pytest.mark.parametrize("pade", [13, -1, 2.0, True, "2"])
def test_foptd_to_control_refuses_a_bad_order(pade) -> None:
    with pytest.raises(ParameterError, match=r"^pade: must be an integer 1\.\.12"):
        PAPER_PLANT.to_control(pade=pade)


@pytest.mark.parametrize("plant", [PAPER_PLANT, FOPTD(-2.0, 3.0, 0.6), FOPTD(1e-3, 1e3, 0.0)])
def test_from_control_round_trip(plant: FOPTD) -> None:
    G = plant.to_control(pade=4) if plant.theta == 0 else FOPTD(plant.k, plant.tau,
                                                               0.0).to_control()
    back = FOPTD.from_control(G, delay=plant.theta)
    assert back.k == pytest.approx(plant.k, rel=1e-14)
    assert back.tau == pytest.approx(plant.tau, rel=1e-14)
    assert back.theta == plant.theta


def test_from_control_reads_any_first_order_scaling_and_state_space() -> None:
    p = FOPTD.from_control(ct.tf([6.0], [4.0, 2.0]), delay=0.25)   # 3/(2 s + 1)
    assert (p.k, p.tau, p.theta) == (3.0, 2.0, 0.25)
    q = FOPTD.from_control(ct.ss([[-0.5]], [[1.0]], [[1.5]], [[0.0]]), delay=0.0)
    assert q.k == pytest.approx(3.0) and q.tau == pytest.approx(2.0)


@pytest.mark.parametrize("G, message", [
    (ct.tf([1.0], [1.0, 3.0, 1.0]), r"^G: must be first order k/\(tau s \+ 1\), got a "
                                    r"denominator of degree 2$"),
    (ct.tf([2.0], [1.0]), r"^G: must be first order .* degree 0$"),
    (ct.tf([1.0, 1.0], [2.0, 1.0]), r"^G: must have no zero .* numerator of degree 1$"),
    (ct.tf([1.0], [1.0, 0.0]), r"^G: has an integrator \(a pole at s = 0\)"),
    (ct.tf([1.0], [1.0, -0.5]), r"^G: has an unstable pole at s = 0.5;"),
    (ct.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [2.0, 1.0]]]), r"^G: must be SISO, got 1 outputs "
                                                          r"x 2 inputs$"),
    (ct.tf([0.1], [1.0, -0.9], 0.1), r"^G: must be continuous time, got dt = 0.1$"),
    (ct.tf([0.0], [1.0, 1.0]), r"^G: must have a finite non-zero gain"),
    ("1/(s+1)", r"^G: must be a control.TransferFunction .*got str$"),
])
def test_from_control_refuses_what_is_not_a_first_order_lag(G, message: str) -> None:
    with pytest.raises(ParameterError, match=message) as err:
        FOPTD.from_control(G, delay=0.3)
    assert "\n" not in str(err.value)


def test_from_control_refuses_a_bad_delay() -> None:
    with pytest.raises(ParameterError, match=r"^delay: must be >= 0 s, got -0.1$"):
        FOPTD.from_control(ct.tf([1.0], [1.0, 1.0]), delay=-0.1)


def test_as_foptd_coerces_python_control_plants_only_with_a_delay() -> None:
    G = ct.tf([1.0], [1.0, 1.0])
    assert as_foptd(G, delay=0.3) == PAPER_PLANT
    assert as_foptd(PAPER_PLANT) is PAPER_PLANT
    with pytest.raises(ParameterError, match=r"^delay: a python-control plant carries no"):
        as_foptd(G)
    with pytest.raises(ParameterError, match=r"^delay: only for a python-control plant"):
        as_foptd(PAPER_PLANT, delay=0.3)
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD .*got tuple$"):
        as_foptd((1.0, 1.0, 0.3), delay=0.3)
    assert is_control_system(G) and is_control_system(ct.ss(G))
    assert not is_control_system(PAPER_PLANT) and not is_control_system(np.array([1.0]))


# --------------------------------------------------------------------------- keywords
def test_foptd_keywords_match_the_yaml_names() -> None:
    p = FOPTD(gain=1.0, time_constant=1.0, delay=0.3)
    assert p == PAPER_PLANT == FOPTD(1.0, 1.0, 0.3) == FOPTD(k=1.0, tau=1.0, theta=0.3)
    assert (p.gain, p.time_constant, p.delay) == (1.0, 1.0, 0.3)
    assert FOPTD(2.0, time_constant=3.0, theta=0.5) == FOPTD(2.0, 3.0, 0.5)
    assert repr(p) == "FOPTD(k=1.0, tau=1.0, theta=0.3)"
    with pytest.raises(AttributeError):
        p.delay = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("kwargs, name", [
    (dict(k=1.0, gain=1.0, tau=1.0, theta=0.3), "gain"),
    (dict(k=1.0, tau=1.0, time_constant=1.0, theta=0.3), "time_constant"),
    (dict(k=1.0, tau=1.0, theta=0.3, delay=0.3), "delay"),
])
def test_foptd_refuses_one_parameter_by_both_names(kwargs: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=rf"^{name}: given twice, as \w+= and {name}="):
        FOPTD(**kwargs)


def test_foptd_refuses_positional_and_keyword_for_one_parameter() -> None:
    with pytest.raises(ParameterError, match=r"^gain: given twice"):
        FOPTD(1.0, 1.0, 0.3, gain=2.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(gain=0.0, time_constant=1.0, delay=0.3), r"^gain: must be non-zero"),
    (dict(gain=1.0, time_constant=-1.0, delay=0.3), r"^time_constant: must be > 0 s"),
    (dict(gain=1.0, time_constant=1.0, delay=-0.3), r"^delay: must be >= 0 s"),
    (dict(gain=1.0, time_constant=float("nan"), delay=0.3), r"^time_constant: must be a "
                                                            r"finite number"),
    (dict(gain=1.0, delay=0.3), r"^tau: missing \(give tau= or time_constant=\)"),
])
def test_foptd_keyword_errors_name_the_keyword_given(kwargs: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        FOPTD(**kwargs)


def test_foptd_replace_and_pickle_keep_working() -> None:
    import pickle
    from dataclasses import replace

    p = replace(PAPER_PLANT, theta=0.6)
    assert p == FOPTD(1.0, 1.0, 0.6)
    assert pickle.loads(pickle.dumps(p)) == p


# --------------------------------------------------------------------------- missing
@pytest.fixture
def no_control(monkeypatch: pytest.MonkeyPatch) -> None:
    """python-control cannot be imported (as in an install without the extra)."""
    real = builtins.__import__

    def fake(name, *args, **kwargs):
        if name == "control" or name.startswith("control."):
            raise ModuleNotFoundError("No module named 'control'", name="control")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake)


@pytest.mark.parametrize("call, feature", [
    (lambda: PID(1.0, 0.5).to_control(), "PID.to_control"),
    (lambda: PID(1.0, 0.5).to_control_2dof(), "PID.to_control_2dof"),
    (lambda: PAPER_PLANT.to_control(pade=2), "FOPTD.to_control"),
    (lambda: FOPTD.from_control(object(), delay=0.3), "FOPTD.from_control"),
    (lambda: import_control("x"), "x"),
])
def test_missing_python_control_says_what_to_install(no_control, call, feature: str) -> None:
    with pytest.raises(OptionalDependencyError) as err:
        call()
    assert str(err.value) == (f"python-control is needed for {feature}: "
                              "pip install optune[control]")
    assert isinstance(err.value, ImportError) and isinstance(err.value, OptuneError)
    assert err.value.name == "control"


def test_optune_works_without_python_control(no_control) -> None:
    """The plant, the controller and their frequency responses need no python-control."""
    p, c = FOPTD(gain=1.0, time_constant=1.0, delay=0.3), PID(1.0, 0.5)
    assert np.isfinite(c.frequency_response(W)).all()
    assert np.isfinite(np.asarray(p.frequency_response(W))).all()
    assert as_foptd(p) is p
