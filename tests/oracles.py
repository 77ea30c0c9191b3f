"""Independent simulators for the tests (no import of the code under test beyond the
value types :class:`~optune.model.plants.FOPTD` and :class:`~optune.model.controller.PID`).

* :func:`mos_reference`: the method of steps; on each delay interval the delay-free ODE is
  integrated by scipy's LSODA (rtol 1e-10) with the delayed input taken from the dense
  output of the previous interval; the neutral case (ideal derivative) is handled from
  first principles (the impulse kd c r0 delta(t) in u makes y jump by k kd c/tau at theta,
  whose derivative is an impulse -kd k/tau times as large in u, ...);
* :func:`mos_overshoot`: its setpoint overshoot, in percent of the final value, from a
  dense sampling.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from optune.model.controller import PID
from optune.model.plants import FOPTD


def mos_reference(plant: FOPTD, pid: PID, horizon: float, *, scenario: str = "setpoint",
                  size: float = 1.0, rtol: float = 1e-10, atol: float = 1e-12):
    """Method of steps with LSODA; returns a function t -> y(t) (right limits at jumps)."""
    k, tau, th = plant.k, plant.tau, plant.theta
    kp, ki, kd, tf, b, c = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
    r0 = size if scenario == "setpoint" else 0.0
    d0 = size if scenario == "disturbance" else 0.0
    filt = kd != 0.0 and tf > 0.0
    neutral = kd != 0.0 and tf == 0.0
    n = math.ceil(horizon / th - 1e-12)
    segs: list = []

    def make_w(j: int):
        if j == 0:
            return lambda t: 0.0  # v(t - theta) = 0 for t < theta
        prev_sol, prev_w = segs[j - 1]

        def w(t: float) -> float:
            s = t - th
            x, integ, filt_state = prev_sol(s)
            u = kp * (b * r0 - x) + ki * integ
            if filt:
                u += kd / tf * (c * r0 - x - filt_state)
            elif neutral:  # -kd dy/dt, dy/dt = (-x + k v(s - theta))/tau
                u -= kd * (-x + k * prev_w(s)) / tau
            return u + d0
        return w

    z = np.zeros(3)
    imp = kd * c * r0 if neutral else 0.0  # impulse weight in u at (j-1) theta
    for j in range(n):
        if j >= 1 and neutral:
            z = z.copy()
            z[0] += k * imp / tau
            imp = -kd * k / tau * imp
        w = make_w(j)

        def f(t, z, w=w):
            x, _, filt_state = z
            dF = (c * r0 - x - filt_state) / tf if filt else 0.0
            return [(-x + k * w(t)) / tau, r0 - x, dF]

        sol = solve_ivp(f, (j * th, (j + 1) * th), z, method="LSODA", rtol=rtol, atol=atol,
                        dense_output=True)
        assert sol.success
        segs.append((sol.sol, w))
        z = sol.y[:, -1]

    def y(t):
        out = []
        for ti in np.atleast_1d(t):
            j = min(int(math.floor(ti / th)), n - 1)
            out.append(segs[j][0](ti)[0])
        return np.array(out)

    return y


def mos_overshoot(plant: FOPTD, pid: PID, horizon: float, *, points: int = 4001) -> float:
    """Setpoint overshoot (percent of the final value y = 1 of an integrating loop) of
    :func:`mos_reference` on ``points`` equally spaced times over ``horizon``."""
    t = np.linspace(0.0, horizon, points)
    y = mos_reference(plant, pid, horizon)(t)
    return max(0.0, 100.0 * (float(np.max(y)) - 1.0))
