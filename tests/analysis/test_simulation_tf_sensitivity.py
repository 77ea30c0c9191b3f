"""The exact sensitivity of the exact-delay response to the filter time tf (issue 22).

tf moves the loop's matrix itself (the filter pole -1/tf), so its derivative is the forward
sensitivity of an augmented system (:func:`optune.analysis.simulation.simulate_sensitivity`
with ``"tf"`` or ``filter_n``). The oracle is independent of that code: a central finite
difference of :func:`~optune.analysis.simulation.simulate` itself, on a grid that does not
move with tf (a uniform step below tf: the graded nodes are then placed by the step, not by
tf; the test checks the two grids are the same), with tf = kd/(N kp) recomputed from the
perturbed gains for ``filter_n``.
"""

from __future__ import annotations

import numpy as np
import pytest

from optune.analysis.simulation import simulate, simulate_sensitivity
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.plants import FOPTD, IPTD, SOPTD, RationalPlant

PLANTS = {
    "foptd": FOPTD(1.0, 1.0, 0.3),
    "soptd": SOPTD(1.0, (10.0, 2.0), delay=1.0),
    "underdamped": SOPTD(1.0, natural_period=4.0, damping=0.5, delay=1.0),
    "iptd": IPTD(0.5, 0.4),
    "rhp-zero": RationalPlant([-0.5, 1.0], [2.0, 3.0, 1.0], 0.5),
    "biproper": RationalPlant([0.5, 0.8, 1.0], [2.0, 3.0, 1.0], 0.5),   # D = 0.25
}
HORIZON = 8.0
STEP = 0.005          # below every tf here: the nodes do not move with tf


def _fd(plant, make, x: float, h: float, scenario: str):
    """Central difference of (y, dy, u) of simulate(make(x)) at x."""
    a = simulate(plant, make(x + h), HORIZON, scenario=scenario, step=STEP)
    b = simulate(plant, make(x - h), HORIZON, scenario=scenario, step=STEP)
    assert np.array_equal(a.t, b.t)
    return a.t, [(p - q) / (2.0 * h) for p, q in ((a.y, b.y), (a.dy, b.dy), (a.u, b.u))]


def _close(exact: np.ndarray, fd: np.ndarray) -> None:
    """Within the central difference's own error (rounding ~ eps |y| / h ~ 1e-9)."""
    scale = float(np.max(np.abs(fd)))
    assert np.max(np.abs(exact - fd)) <= 1e-6 * scale + 2e-8


@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
@pytest.mark.parametrize("name", list(PLANTS))
def test_the_tf_column_is_the_derivative_in_tf(name: str, scenario: str) -> None:
    plant = PLANTS[name]
    pid = PID(0.8, 0.5, 0.2, tf=0.05, b=0.8, c=0.4)
    r, S = simulate_sensitivity(plant, pid, ("kp", "tf"), HORIZON, scenario=scenario,
                                step=STEP)
    t, fd = _fd(plant, pid.with_tf, pid.tf, 1e-5 * pid.tf, scenario)
    assert np.array_equal(r.t, t)
    assert S.gains == ("kp", "tf") and S.dy_final[1] == 0.0
    for exact, ref in zip((S.dy[:, 1], S.ddy[:, 1], S.du[:, 1]), fd, strict=True):
        assert np.max(np.abs(exact)) > 1e-4       # tf moves the response
        _close(exact, ref)
    # the gain column is the one simulate_sensitivity gives without tf
    _, S0 = simulate_sensitivity(plant, pid, ("kp",), HORIZON, scenario=scenario, step=STEP)
    _close(S.dy[:, 0], S0.dy[:, 0])


@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
@pytest.mark.parametrize("name", list(PLANTS))
def test_filter_n_gives_total_derivatives_along_tf_kd_over_n_kp(name: str,
                                                               scenario: str) -> None:
    plant, N = PLANTS[name], 10.0
    g0 = {"kp": 0.8, "ki": 0.5, "kd": 0.4}

    def pid_of(**g: float) -> PID:
        return PID(g["kp"], g["ki"], g["kd"], tf=g["kd"] / (N * g["kp"]))

    pid = pid_of(**g0)
    assert pid.tf == pytest.approx(0.05)
    r, S = simulate_sensitivity(plant, pid, ("kp", "ki", "kd"), HORIZON, scenario=scenario,
                                step=STEP, filter_n=N)
    for i, g in enumerate(("kp", "ki", "kd")):
        def make(x: float, g: str = g) -> PID:
            return pid_of(**{**g0, g: x})

        t, fd = _fd(plant, make, g0[g], 1e-6, scenario)
        assert np.array_equal(r.t, t)
        for exact, ref in zip((S.dy[:, i], S.ddy[:, i], S.du[:, i]), fd, strict=True):
            _close(exact, ref)
    # at fixed tf the kd column differs: the chain rule's term is not negligible here
    _, Sf = simulate_sensitivity(plant, pid, ("kd",), HORIZON, scenario=scenario, step=STEP)
    assert np.max(np.abs(Sf.dy[:, 0] - S.dy[:, 2])) > 1e-3 * np.max(np.abs(S.dy[:, 2]))


def test_a_tf_sensitivity_needs_a_filtered_derivative_and_a_matching_n() -> None:
    plant = PLANTS["foptd"]
    with pytest.raises(ParameterError, match="tf"):
        simulate_sensitivity(plant, PID(1.0, 0.5, 0.0, tf=0.05), ("tf",), HORIZON)
    with pytest.raises(ParameterError, match="filter_n"):
        simulate_sensitivity(plant, PID(1.0, 0.5, 0.2, tf=0.05), ("kp",), HORIZON,
                             filter_n=10.0)    # kd/(N kp) = 0.02, not 0.05
    with pytest.raises(ParameterError, match="gains"):
        simulate_sensitivity(plant, PID(1.0, 0.5, 0.2, tf=0.05), ("tf", "tf"), HORIZON)
