"""Tests of optune.model.controller: validation, form conversions, structure, transfer function."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optune.errors import ParameterError
from optune.model.controller import PID, Structure

NAN, INF = float("nan"), float("inf")


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "params, field",
    [
        (dict(kp=NAN), "kp"),
        (dict(kp=INF), "kp"),
        (dict(kp=1.0, ki=NAN), "ki"),
        (dict(kp=1.0, ki=-INF), "ki"),
        (dict(kp=1.0, kd=NAN), "kd"),
        (dict(kp=1.0, kd=INF), "kd"),
        (dict(kp=1.0, kd=1.0, tf=-0.01), "tf"),
        (dict(kp=1.0, kd=1.0, tf=-1e-300), "tf"),
        (dict(kp=1.0, tf=NAN), "tf"),
        (dict(kp=1.0, tf=INF), "tf"),
        (dict(kp=1.0, b=NAN), "b"),
        (dict(kp=1.0, c=INF), "c"),
        (dict(kp="fast"), "kp"),
    ],
)
def test_invalid_pid_is_rejected_naming_the_field(params: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=rf"^{field}: "):
        PID(**params)


@pytest.mark.parametrize(
    "Kc, Ti, Td, field",
    [(1.0, 0.0, 0.1, "Ti"), (1.0, -1.0, 0.1, "Ti"), (1.0, NAN, 0.1, "Ti"), (1.0, -INF, 0.0, "Ti"),
     (1.0, 1.0, -0.1, "Td"), (1.0, 1.0, NAN, "Td"), (NAN, 1.0, 0.1, "kp")],
)
def test_from_ideal_rejects_bad_times(Kc, Ti, Td, field) -> None:
    with pytest.raises(ParameterError, match=rf"^{field}: "):
        PID.from_ideal(Kc, Ti, Td)


@pytest.mark.parametrize(
    "Kc, tauI, tauD, field",
    [(1.0, 0.0, 0.1, "tauI"), (1.0, -2.0, 0.1, "tauI"), (1.0, NAN, 0.1, "tauI"),
     (1.0, 1.0, -0.1, "tauD"), (1.0, 1.0, NAN, "tauD")],
)
def test_from_series_rejects_bad_times(Kc, tauI, tauD, field) -> None:
    with pytest.raises(ParameterError, match=rf"^{field}: "):
        PID.from_series(Kc, tauI, tauD)


def test_zero_tf_is_the_ideal_derivative_and_is_allowed() -> None:
    assert PID(1.0, 1.0, 0.5, tf=0.0).tf == 0.0


# --------------------------------------------------------------------------- ideal form
@pytest.mark.parametrize(
    "Kc, Ti, Td",
    [(2.0, 0.5, 0.125), (3.5341, 0.5412, 0.1353), (-1.5, 3.0, 0.4), (0.555, 1.0, 0.0),
     (1.67, INF, 0.0), (2.0, INF, 0.3)],
)
def test_ideal_round_trip_and_hand_formula(Kc, Ti, Td) -> None:
    pid = PID.from_ideal(Kc, Ti, Td, tf=0.01, b=0.7, c=0.0)
    # kp = Kc, ki = Kc/Ti, kd = Kc Td (literature.md)
    assert pid.kp == Kc
    assert pid.ki == pytest.approx(0.0 if math.isinf(Ti) else Kc / Ti, rel=1e-15)
    assert pid.kd == pytest.approx(Kc * Td, rel=1e-15)
    assert (pid.tf, pid.b, pid.c) == (0.01, 0.7, 0.0)
    Kc2, Ti2, Td2 = pid.ideal()
    assert Kc2 == pytest.approx(Kc, rel=1e-14)
    assert (math.isinf(Ti2) and math.isinf(Ti)) or Ti2 == pytest.approx(Ti, rel=1e-14)
    assert Td2 == pytest.approx(Td, rel=1e-14, abs=1e-300)


def test_paper_case2_table_converts_to_parallel_gains() -> None:
    """Paper Table 'Controller Settings for Case 2': Kp 3.5341, tau_i 0.5412, tau_d 0.1353
    -> Ki = 6.5301, Kd = 0.4782 (printed to 4 decimals)."""
    pid = PID.from_ideal(3.5341, 0.5412, 0.1353)
    assert pid.ki == pytest.approx(6.5301, abs=5e-4)
    assert pid.kd == pytest.approx(0.4782, abs=5e-5)


def test_paper_case1_table_converts_to_parallel_gains() -> None:
    """Case 1 Table: Kp 4.6, tau_i 0.411, tau_d 0.103 -> Ki = 11.194, Kd = 0.473
    (tau_i, tau_d printed to 3 decimals: Ki = 4.6/0.411 within 4.6*5e-4/0.411^2)."""
    pid = PID.from_ideal(4.6, 0.411, 0.103)
    assert pid.ki == pytest.approx(11.194, abs=4.6 * 5e-4 / 0.411**2)
    assert pid.kd == pytest.approx(0.473, abs=4.6 * 5e-4)


def test_ideal_form_needs_kp() -> None:
    with pytest.raises(ParameterError, match=r"^kp: .*kp != 0"):
        PID(0.0, 1.0, 0.1).ideal()


# --------------------------------------------------------------------------- series form
def _series_response(Kc: float, tauI: float, tauD: float, w: np.ndarray) -> np.ndarray:
    s = 1j * w
    integ = 1.0 if math.isinf(tauI) else 1.0 + 1.0 / (tauI * s)
    return Kc * integ * (1.0 + tauD * s)


@pytest.mark.parametrize(
    "Kc, tauI, tauD",
    [(1.67, 1.0, 0.1), (1.0, 1.0, 1.0), (2.0, 4.0, 0.5 / 3), (-0.8, 3.0, 0.2), (1.0, 10.0, 0.0),
     (1.5, INF, 0.3)],
)
def test_series_to_ideal_hand_formula_and_frequency_response(Kc, tauI, tauD) -> None:
    pid = PID.from_series(Kc, tauI, tauD)
    # literature.md: f = 1 + tauD/tauI, Kc' = Kc f, Ti' = tauI f, Td' = tauD / f
    f = 1.0 if math.isinf(tauI) else 1.0 + tauD / tauI
    Kc_i, Ti_i, Td_i = pid.ideal()
    assert Kc_i == pytest.approx(Kc * f, rel=1e-14)
    assert (math.isinf(Ti_i) and math.isinf(tauI)) or Ti_i == pytest.approx(tauI * f, rel=1e-14)
    assert Td_i == pytest.approx(tauD / f, rel=1e-14, abs=1e-300)
    # the same controller: C(jw) of the series product equals the parallel one
    w = np.logspace(-3, 3, 50)
    assert np.allclose(pid.frequency_response(w), _series_response(Kc, tauI, tauD, w),
                       rtol=1e-12, atol=0)


@pytest.mark.parametrize(
    "Kc, tauI, tauD",
    [(1.67, 1.0, 0.1), (2.0, 4.0, 0.5 / 3), (-0.8, 3.0, 0.2), (3.0, 0.7, 0.69), (1.0, 0.2, 0.5)],
)
def test_series_round_trip(Kc, tauI, tauD) -> None:
    pid = PID.from_series(Kc, tauI, tauD)
    Kc2, tauI2, tauD2 = pid.series()
    # the two zeros 1/tauI, 1/tauD are interchangeable (with another Kc); optune returns
    # tauI >= tauD, and the controller must be the same
    assert tauI2 >= tauD2
    assert {round(tauI2, 10), round(tauD2, 10)} == {round(tauI, 10), round(tauD, 10)}
    w = np.logspace(-2, 2, 30)
    assert np.allclose(_series_response(Kc2, tauI2, tauD2, w), pid.frequency_response(w),
                       rtol=1e-10)


def test_series_of_pi_and_pd_is_the_ideal_form() -> None:
    assert PID(2.0, 1.0).series() == (2.0, 2.0, 0.0)
    Kc, tauI, tauD = PID(2.0, 0.0, 0.5).series()
    assert (Kc, math.isinf(tauI), tauD) == (2.0, True, 0.25)


def test_series_needs_real_zeros() -> None:
    # Ti = 1, Td = 0.3 > Ti/4: complex zeros, no series form
    with pytest.raises(ParameterError, match=r"Ti >= 4 Td"):
        PID.from_ideal(1.0, 1.0, 0.3).series()
    # the boundary Ti = 4 Td is a double zero: tauI = tauD = Ti/2
    Kc, tauI, tauD = PID.from_ideal(1.0, 1.0, 0.25).series()
    assert (tauI, tauD) == pytest.approx((0.5, 0.5), rel=1e-12)
    assert Kc == pytest.approx(0.5, rel=1e-12)


# --------------------------------------------------------------------------- filter, structure
@pytest.mark.parametrize(
    "kp, kd, n, expected",
    [(2.0, 0.5, 10.0, 0.025), (3.5341, 0.4782, 100.0, 0.4782 / 353.41), (-2.0, -0.5, 10.0, 0.025),
     (1.0, 0.0, 8.0, 0.0), (0.0, 0.0, 8.0, 0.0)],
)
def test_tf_from_n(kp, kd, n, expected) -> None:
    assert PID.tf_from_n(kp, kd, n) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("n", [0.0, -5.0, NAN])
def test_tf_from_n_rejects_bad_n(n) -> None:
    with pytest.raises(ParameterError, match=r"^derivative_filter\.n: must be > 0"):
        PID.tf_from_n(1.0, 0.5, n)


def test_tf_from_n_needs_kp() -> None:
    with pytest.raises(ParameterError, match=r"needs kp != 0"):
        PID.tf_from_n(0.0, 0.5, 10.0)


@pytest.mark.parametrize(
    "gains, structure",
    [((1.0, 0.0, 0.0), Structure.P), ((1.0, 2.0, 0.0), Structure.PI),
     ((1.0, 0.0, 0.3), Structure.PD), ((1.0, 2.0, 0.3), Structure.PID),
     ((-1.0, -2.0, -0.3), Structure.PID), ((0.0, 2.0, 0.0), Structure.PI)],
)
def test_structure_detection(gains, structure) -> None:
    pid = PID(*gains)
    assert pid.structure is structure
    assert structure.has_i == (gains[1] != 0.0)
    assert structure.has_d == (gains[2] != 0.0)


@pytest.mark.parametrize("text, expected", [("pid", Structure.PID), ("PI", Structure.PI),
                                            (Structure.PD, Structure.PD), ("p", Structure.P)])
def test_structure_parse(text, expected) -> None:
    assert Structure.parse(text) is expected


def test_structure_parse_error_lists_the_choices() -> None:
    msg = r"^structure: must be one of p, pi, pd, pid, got 'pdi'"
    with pytest.raises(ParameterError, match=msg):
        Structure.parse("pdi")


def test_with_tf_and_as_dict() -> None:
    pid = PID(1.0, 2.0, 0.3, b=0.5)
    pid2 = pid.with_tf(0.02)
    assert pid2.tf == 0.02 and pid.tf == 0.0
    assert pid2.as_dict() == {"kp": 1.0, "ki": 2.0, "kd": 0.3, "tf": 0.02, "b": 0.5, "c": 1.0}
    with pytest.raises(ParameterError, match=r"^tf: "):
        pid.with_tf(-1.0)


# --------------------------------------------------------------------------- transfer function
@pytest.mark.parametrize(
    "pid",
    [PID(2.0), PID(2.0, 1.5), PID(2.0, 0.0, 0.4), PID(2.0, 0.0, 0.4, tf=0.05),
     PID(3.5341, 6.5301, 0.4782), PID(3.5341, 6.5301, 0.4782, tf=0.01),
     PID(-1.0, -0.5, -0.2, tf=0.1, b=0.3, c=0.0)],
    ids=["P", "PI", "PD", "PDf", "PID", "PIDf", "reverse"],
)
def test_feedback_tf_matches_frequency_response_and_the_formula(pid: PID) -> None:
    num, den = pid.feedback_tf()
    w = np.logspace(-3, 4, 80)
    s = 1j * w
    from_tf = np.polyval(num, s) / np.polyval(den, s)
    formula = pid.kp + pid.ki / s + pid.kd * s / (pid.tf * s + 1.0)
    assert np.allclose(pid.frequency_response(w), formula, rtol=1e-13, atol=0)
    assert np.allclose(from_tf, formula, rtol=1e-12, atol=0)
    # setpoint weights do not enter the feedback path
    assert np.allclose(PID(pid.kp, pid.ki, pid.kd, pid.tf).frequency_response(w),
                       pid.frequency_response(w), rtol=0, atol=0)


def test_feedback_tf_degrees() -> None:
    """Proper with a filter; the ideal PID numerator has degree 2 over s."""
    num, den = PID(1.0, 2.0, 0.3).feedback_tf()
    # (the ideal-derivative denominator comes back as tf s^2 + s with tf = 0: [0, 1, 0])
    assert np.allclose(num, [0.3, 1.0, 2.0])
    assert np.allclose(np.trim_zeros(den, "f"), [1.0, 0.0])
    num, den = PID(1.0, 2.0, 0.3, tf=0.1).feedback_tf()
    assert np.allclose(num, [0.1 + 0.3, 1.0 + 0.2, 2.0]) and np.allclose(den, [0.1, 1.0, 0.0])


@pytest.mark.parametrize("params, field", [
    (dict(kp=1.0, b=5.0), "b"), (dict(kp=1.0, b=-0.1), "b"), (dict(kp=1.0, c=1.5), "c"),
])
def test_setpoint_weights_outside_0_1_are_refused(params: dict, field: str) -> None:
    """The YAML refuses b, c outside [0, 1]; so does the Python API."""
    with pytest.raises(ParameterError, match=rf"^{field}: .*\[0, 1\]"):
        PID(**params)


@pytest.mark.parametrize("kp, kd", [(NAN, 0.1), (1.0, NAN), (INF, 0.1)])
def test_tf_from_n_refuses_non_finite_gains(kp: float, kd: float) -> None:
    with pytest.raises(ParameterError, match=r"^k[pd]: must be a finite number"):
        PID.tf_from_n(kp, kd, 10.0)


@pytest.mark.parametrize("pid", [PID(2.0, 0.5, 0.3, tf=0.05, b=0.5, c=0.0), PID(1.0, 2.0),
                                 PID(3.0, 1.0, 0.4)])
@pytest.mark.parametrize("factor", [60.0, 1.0 / 3600.0])
def test_time_scaled_pid_is_c_of_factor_s(pid: PID, factor: float) -> None:
    """C_f(j w) = C(j f w): the controller in a time unit factor times shorter."""
    scaled = pid.time_scaled(factor)
    w = np.logspace(-2, 2, 21) / factor
    assert np.allclose(scaled.frequency_response(w), pid.frequency_response(w * factor),
                       rtol=1e-12)
    assert (scaled.kp, scaled.b, scaled.c) == (pid.kp, pid.b, pid.c)
    with pytest.raises(ParameterError, match="^factor: must be > 0"):
        pid.time_scaled(0.0)
