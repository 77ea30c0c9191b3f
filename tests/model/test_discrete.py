"""The deployed controller's implementation and its discrete algorithm (issue 21).

References are outside the code under test: python-control's discretisations of the
continuous C(s) (``sample_system``: 'tustin' for the bilinear controller, 'euler' for
the integral and 'backward_diff' for the filtered derivative of the backward form), the
issue's recursions written out below, and Åström & Hägglund's tracking-time rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.discrete import DiscretePID, Implementation, discretise, tracking_time_rule

ct = pytest.importorskip("control")

#: The paper's optimum (README, tests/golden/paper_result.json).
PAPER_PID = PID(2.598189089444988, 2.3082646235055857, 0.28701615042349626, 0.01)


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(("kwargs", "field"), [
    ({"sample_time": 0.0}, "sample_time"),
    ({"sample_time": -0.1}, "sample_time"),
    ({"sample_time": math.inf}, "sample_time"),
    ({"sample_time": math.nan}, "sample_time"),
    ({"sample_time": "0.1"}, "sample_time"),
    ({"sample_time": True}, "sample_time"),
    ({"sample_time": 0.1, "discretisation": "zoh"}, "discretisation"),
    ({"output_limits": (2.0, -2.0)}, "output_limits"),
    ({"output_limits": (1.0, 1.0)}, "output_limits"),
    ({"output_limits": (0.5, 2.0)}, "output_limits"),
    ({"output_limits": (-2.0, -0.5)}, "output_limits"),
    ({"output_limits": (-2.0,)}, "output_limits"),
    ({"output_limits": (-2.0, 1.0, 3.0)}, "output_limits"),
    ({"output_limits": ("a", 1.0)}, "output_limits"),
    ({"output_limits": (math.nan, 1.0)}, "output_limits"),
    ({"output_limits": 2.0}, "output_limits"),
    ({"anti_windup": "conditional"}, "anti_windup"),
    ({"tracking_time": 0.0}, "tracking_time"),
    ({"tracking_time": -1.0}, "tracking_time"),
    ({"tracking_time": math.inf}, "tracking_time"),
    ({"tracking_time": "tune"}, "tracking_time"),
])
def test_bad_implementation_is_refused_naming_the_field(kwargs, field):
    with pytest.raises(ParameterError, match=rf"^{field}: "):
        Implementation(**kwargs)


def test_accepted_values_are_normalised():
    impl = Implementation(sample_time=1, discretisation="Tustin", output_limits=[0, 5],
                          anti_windup="CLAMPING", tracking_time=2)
    assert impl.sample_time == 1.0 and isinstance(impl.sample_time, float)
    assert impl.discretisation == "tustin" and impl.anti_windup == "clamping"
    assert impl.output_limits == (0.0, 5.0)
    assert impl.tracking_time == 2.0
    one_sided = Implementation(0.1, output_limits=(-math.inf, 3.0))
    assert one_sided.output_limits == (-math.inf, 3.0)
    assert not Implementation().sampled and Implementation(0.1).sampled


def test_anti_windup_without_limits_is_allowed_but_flagged():
    impl = Implementation(0.1, anti_windup="back_calculation")
    assert any(n.startswith("anti_windup:") for n in impl.notes)
    assert Implementation(0.1, output_limits=(-1, 1), anti_windup="clamping").notes == ()
    assert any(n.startswith("tracking_time:")
               for n in Implementation(0.1, tracking_time=1.0).notes)


def test_a_continuous_implementation_has_no_discrete_algorithm():
    with pytest.raises(ParameterError, match="^sample_time: "):
        discretise(PAPER_PID, Implementation(output_limits=(-2, 2)))


# ----------------------------------------------------------------------------- rule
def test_tracking_time_rule_is_sqrt_ti_td_and_ti_for_a_pi():
    Kc, Ti, Td = 2.598189089444988, 1.1256027853076442, 0.11046776833506264  # golden file
    assert tracking_time_rule(PAPER_PID) == pytest.approx(math.sqrt(Ti * Td), rel=1e-12)
    pi = PID.from_ideal(Kc, Ti)
    assert tracking_time_rule(pi) == pytest.approx(Ti, rel=1e-12)
    reverse = PID(-1.0, -0.5, -0.2, 0.01)            # reverse acting: Ti = 2, Td = 0.2
    assert tracking_time_rule(reverse) == pytest.approx(math.sqrt(2.0 * 0.2), rel=1e-12)
    with pytest.raises(ParameterError, match="^tracking_time: "):
        tracking_time_rule(PID(1.0, 0.0, 0.1))


def test_back_calculation_coefficient_is_ts_over_tt():
    c = discretise(PAPER_PID, Implementation(0.05, output_limits=(-2, 2),
                                             anti_windup="back_calculation"))
    assert c.Tt == pytest.approx(tracking_time_rule(PAPER_PID))
    assert c.ao == pytest.approx(0.05 / c.Tt)
    c2 = discretise(PAPER_PID, Implementation(0.05, output_limits=(-2, 2),
                                              anti_windup="back_calculation", tracking_time=0.5))
    assert c2.Tt == 0.5 and c2.ao == pytest.approx(0.1)
    assert discretise(PAPER_PID, Implementation(0.05, output_limits=(-2, 2))).ao == 0.0


# ----------------------------------------------------------------------------- coefficients
def test_backward_coefficients_are_the_issues():
    Ts = 0.05
    kp, ki, kd, tf = PAPER_PID.kp, PAPER_PID.ki, PAPER_PID.kd, PAPER_PID.tf
    c = discretise(PAPER_PID, Implementation(Ts))
    assert c.ad == pytest.approx(tf / (tf + Ts)) and c.bd == pytest.approx(kd / (tf + Ts))
    assert c.bi == pytest.approx(ki * Ts) and c.bt == 0.0
    pf = c.position_form()
    assert pf["kp"] == kp and pf["lo"] is None and pf["hi"] is None


def test_tustin_coefficients_are_the_issues():
    Ts = 0.05
    kd, tf = PAPER_PID.kd, PAPER_PID.tf
    c = discretise(PAPER_PID, Implementation(Ts, "tustin"))
    assert c.ad == pytest.approx((2 * tf - Ts) / (2 * tf + Ts))
    assert c.bd == pytest.approx(2 * kd / (2 * tf + Ts))
    assert c.bt == pytest.approx(0.5 * PAPER_PID.ki * Ts)
    assert any("negative" in n for n in c.notes)      # 2 tf < Ts: the filter pole < 0
    assert any(n.startswith("tf:") and "below the sample time" in n for n in c.notes)


def _tf_close(G, H, Ts, rtol=1e-10):
    """Two discrete transfer functions agree on the unit circle and off it."""
    z = np.concatenate([np.exp(1j * np.linspace(0.01, math.pi, 50)), [2.0, -0.5 + 0.3j]])
    g = np.array([G(zz) for zz in z]).ravel()
    h = np.array([H(zz) for zz in z]).ravel()
    np.testing.assert_allclose(g, h, rtol=rtol)
    assert G.dt == Ts


@pytest.mark.parametrize("pid", [
    PAPER_PID,
    PID(1.2, 0.4),                       # PI
    PID(1.5, 0.0, 0.3, 0.05),            # PD
    PID(-2.0, -0.7, -0.4, 0.1),          # reverse acting
    PID(0.8, 0.5, 0.2, 0.0),             # ideal derivative
])
@pytest.mark.parametrize("Ts", [0.02, 0.1])
def test_tustin_is_the_bilinear_transform_of_c(pid, Ts):
    if pid.tf == 0.0 and pid.kd != 0.0:
        pytest.skip("C(s) improper: no bilinear transform in python-control")
    ref = ct.sample_system(pid.to_control(), Ts, method="tustin")
    _tf_close(discretise(pid, Implementation(Ts, "tustin")).to_control(), ref, Ts)


@pytest.mark.parametrize("pid", [PAPER_PID, PID(1.2, 0.4), PID(1.5, 0.0, 0.3, 0.05),
                                 PID(-2.0, -0.7, -0.4, 0.1), PID(0.8, 0.5, 0.2, 0.0)])
@pytest.mark.parametrize("Ts", [0.02, 0.1])
def test_backward_is_euler_integral_and_backward_difference_derivative(pid, Ts):
    ref = ct.tf([pid.kp], [1], Ts)
    if pid.ki:
        ref = ref + ct.sample_system(ct.tf([pid.ki], [1, 0]), Ts, method="euler")
    if pid.kd:
        if pid.tf > 0:
            ref = ref + ct.sample_system(ct.tf([pid.kd, 0], [pid.tf, 1]), Ts,
                                         method="backward_diff")
        else:                             # kd (1 - z^-1)/Ts
            ref = ref + ct.tf([pid.kd / Ts, -pid.kd / Ts], [1, 0], Ts)
    _tf_close(discretise(pid, Implementation(Ts)).to_control(), ref, Ts)


@pytest.mark.parametrize("disc", ["backward", "tustin"])
def test_setpoint_path_weights_p_and_d(disc):
    pid = PID(2.0, 1.0, 0.3, 0.05, b=0.4, c=0.0)
    Ts = 0.05
    c = discretise(pid, Implementation(Ts, disc))
    Cr, Cy = c.to_control_2dof()
    # C_r = C_y - (1 - b) kp - (1 - c) D(z): the P and D parts weighted
    D = ct.tf([c.bd, -c.bd], [1, -c.ad], Ts)
    ref = Cy - ct.tf([(1 - pid.b) * pid.kp], [1], Ts) - (1 - pid.c) * D
    _tf_close(Cr, ref, Ts)


def _position_run(pid: PID, c: DiscretePID, r: np.ndarray, y: np.ndarray, disc: str
                  ) -> np.ndarray:
    """The issue's position form, written out (no saturation); the tustin integral in its
    trapezoidal form I_k = I_k-1 + ki Ts (e_k + e_k-1)/2."""
    Ts = c.Ts
    kp, ki, kd, tf, b, cw = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
    u = np.zeros(r.size)
    Dp = vDp = Ip = ep = 0.0
    integ = 0.0
    for k in range(r.size):
        e = r[k] - y[k]
        vD = cw * r[k] - y[k]
        if disc == "backward":
            Dk = tf / (tf + Ts) * Dp + kd / (tf + Ts) * (vD - vDp)
            u[k] = kp * (b * r[k] - y[k]) + integ + Dk
            integ += ki * Ts * e
        else:
            Dk = (2 * tf - Ts) / (2 * tf + Ts) * Dp + 2 * kd / (2 * tf + Ts) * (vD - vDp)
            Ik = Ip + ki * Ts * (e + ep) / 2
            u[k] = kp * (b * r[k] - y[k]) + Ik + Dk
            Ip, ep = Ik, e
        Dp, vDp = Dk, vD
    return u


@pytest.mark.parametrize("disc", ["backward", "tustin"])
def test_velocity_form_increment_reproduces_the_position_form(disc):
    pid = PID(2.0, 1.3, 0.3, 0.04, b=0.6, c=0.2)
    Ts = 0.05
    c = discretise(pid, Implementation(Ts, disc))
    rng = np.random.default_rng(1)
    r = 1.0 + 0.1 * rng.standard_normal(60)
    y = rng.standard_normal(60)
    u = _position_run(pid, c, r, y, disc)
    vf = c.velocity_form()
    a, nr, ny = vf["a"], vf["nr"], vf["ny"]
    rp = np.concatenate([[0.0, 0.0], r])
    yp = np.concatenate([[0.0, 0.0], y])
    du_prev = 0.0
    up = 0.0
    for k in range(r.size):
        du = a * du_prev + sum(nr[i] * rp[k + 2 - i] - ny[i] * yp[k + 2 - i] for i in range(3))
        assert up + du == pytest.approx(u[k], abs=1e-10)
        up, du_prev = up + du, du


def test_velocity_form_of_an_unfiltered_pid_is_the_textbook_q0_q1_q2():
    # u_k - u_k-1 = q0 e_k + q1 e_k-1 + q2 e_k-2, q0 = kp + kd/Ts, q1 = -kp + ki Ts - 2 kd/Ts,
    # q2 = kd/Ts (Åström & Wittenmark: forward-Euler integral, backward derivative)
    kp, ki, kd, Ts = 1.7, 0.9, 0.25, 0.1
    vf = discretise(PID(kp, ki, kd, 0.0), Implementation(Ts)).velocity_form()
    assert vf["a"] == 0.0
    np.testing.assert_allclose(vf["ny"], [kp + kd / Ts, -kp + ki * Ts - 2 * kd / Ts, kd / Ts])
    np.testing.assert_allclose(vf["nr"], vf["ny"])


def test_as_dict_is_plain_values():
    import json

    c = discretise(PAPER_PID, Implementation(0.05, output_limits=(-2, 2),
                                             anti_windup="back_calculation"))
    d = json.loads(json.dumps(c.as_dict()))
    assert d["implementation"]["output_limits"] == [-2, 2]
    assert d["position_form"]["ao"] == pytest.approx(0.05 / c.Tt)
    assert len(d["velocity_form"]["ny"]) == 3


@pytest.mark.parametrize("disc", ["backward", "tustin"])
def test_frequency_response_is_python_controls_on_the_unit_circle(disc):
    c = discretise(PAPER_PID, Implementation(0.05, disc))
    w = np.linspace(0.1, math.pi / 0.05, 9)
    ref = c.to_control()(np.exp(1j * w * 0.05)).ravel()
    np.testing.assert_allclose(c.frequency_response(w), ref, rtol=1e-12)
    # and it tends to the continuous C(jw) as w Ts -> 0
    assert c.frequency_response(0.01) == pytest.approx(PAPER_PID.frequency_response(0.01),
                                                       rel=1e-3)


def test_pid_to_control_of_a_sampled_controller_is_the_textbook_discretisation():
    """PID.to_control(Ts): backward = kp + ki/s by forward Euler (I_k+1 = I_k + ki Ts e_k)
    + kd s/(tf s + 1) by backward differences; tustin = the bilinear transform of C(s);
    python-control's c2d as the oracle, compared on the unit circle."""
    ct = pytest.importorskip("control")

    pid = PID(2.598, 2.308, 0.287, 0.01)
    Ts = 0.05
    w = np.linspace(0.1, 0.99 * np.pi / Ts, 50)
    ref_b = (ct.tf([pid.kp], [1.0]) + ct.c2d(ct.tf([pid.ki], [1.0, 0.0]), Ts, "euler")
             + ct.c2d(ct.tf([pid.kd, 0.0], [pid.tf, 1.0]), Ts, "backward_diff"))
    ref_t = ct.c2d(pid.to_control(), Ts, "tustin")
    for disc, ref in (("backward", ref_b), ("tustin", ref_t)):
        got = pid.to_control(Ts, disc)
        assert got.dt == Ts
        np.testing.assert_allclose(got(np.exp(1j * w * Ts)), ref(np.exp(1j * w * Ts)),
                                   rtol=1e-9)
    with pytest.raises(ParameterError, match="^sample_time:"):
        pid.to_control(0.0)
