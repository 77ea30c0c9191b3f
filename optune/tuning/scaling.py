"""Normalised units of the NLP: time in T_s = tau + theta, the plant gain folded into the
controller; the parameter vector of a plant and spec, the gain bounds."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..model.controller import PID, Structure
from ..model.plant import FOPTD
from ..spec import TuneSpec
from .nlp import PARAMS, P, coarse_grid, fine_span, needs_growth

__all__ = ["criterion_scale", "Scaling", "graded_grid", "param_vector", "derivative_time_max",
    "normalised_bounds"]


def criterion_scale(spec: TuneSpec, Ts: float, k: float) -> tuple[float, float]:
    """Factors turning normalised criteria into plant units: (setpoint, disturbance)."""
    timew = 2 if spec.criterion in ("itae", "itse") else 1
    powk = 2 if spec.criterion in ("ise", "itse") else 1
    return Ts**timew, Ts**timew * abs(k) ** powk


@dataclass(frozen=True)
class Scaling:
    Ts: float
    sign: float
    tau_n: float
    theta_n: float

    @classmethod
    def of(cls, plant: FOPTD) -> Scaling:
        Ts = plant.tau + plant.theta
        return cls(Ts=Ts, sign=math.copysign(1.0, plant.k), tau_n=plant.tau / Ts,
                   theta_n=plant.theta / Ts)

    def to_x(self, plant: FOPTD, pid: PID, st: Structure) -> np.ndarray:
        k = plant.k
        x = [k * pid.kp]
        if st.has_i:
            x.append(k * pid.ki * self.Ts)
        if st.has_d:
            x.append(k * pid.kd / self.Ts)
        return np.array(x, dtype=float)

    def from_x(self, plant: FOPTD, x: np.ndarray, spec: TuneSpec) -> PID:
        st = spec.structure
        k = plant.k
        kp = float(x[0]) / k
        ki = float(x[1]) / (k * self.Ts) if st.has_i else 0.0
        kd = float(x[-1]) * self.Ts / k if st.has_d else 0.0
        return spec.pid_from(kp, ki, kd)


def graded_grid(plant: FOPTD, spec: TuneSpec, sc: Scaling | None = None) -> bool:
    """True if the spec's horizon on ``plant`` needs the NLP's growing coarse steps."""
    sc = Scaling.of(plant) if sc is None else sc
    return needs_growth(spec.horizon_for(plant) / sc.Ts - fine_span(sc.theta_n))


def param_vector(plant: FOPTD, spec: TuneSpec, sc: Scaling, *, ov_margin: float = 0.0,
                  n_steps: int | None = None, graded: bool | None = None) -> np.ndarray:
    """The NLP's parameter vector for ``plant`` and ``spec`` (``graded``: the NLP key's
    flag, default :func:`graded_grid`; the two must agree)."""
    if graded is None:
        graded = graded_grid(plant, spec, sc)
    c = spec.constraints
    H = spec.horizon_for(plant)
    p = np.zeros(len(PARAMS))
    p[P["tau"]] = sc.tau_n
    p[P["theta"]] = sc.theta_n
    if not H > 1.25 * fine_span(sc.theta_n) * sc.Ts:
        raise ParameterError(
            f"horizon: must exceed 2.5 theta = {2.5 * plant.theta:g} s, got {H:g}")
    p[P["h"]], p[P["g"]] = coarse_grid(H / sc.Ts - fine_span(sc.theta_n),
                                       n_steps or spec.n_steps, graded)
    if not p[P["h"]] > 0:
        raise ParameterError(f"horizon: too short for the grid, got {H:g} s")
    if spec.structure.has_d:
        p[P["tf"]] = spec.tf / sc.Ts if spec.tf is not None else float(spec.filter_n)
    else:
        p[P["tf"]] = 1.0
    p[P["b"]] = spec.b
    p[P["c"]] = spec.c
    ov = (c.max_overshoot_pct or 0.0) / 100.0 - ov_margin
    p[P["ov"]] = ov
    p[P["ms"]] = c.max_sensitivity if c.max_sensitivity is not None else 1.0
    um = c.max_control if c.max_control is not None else 1.0
    p[P["umax_r"]] = um * abs(plant.k)
    p[P["umax_d"]] = um
    p[P["ts"]] = c.max_settling_time / sc.Ts if c.max_settling_time is not None else 1e9
    p[P["tr"]] = c.max_rise_time / sc.Ts if c.max_rise_time is not None else 1e9
    ws, wd = spec.weights if spec.scenario == "both" else (1.0, 1.0)
    s_r, s_d = criterion_scale(spec, sc.Ts, plant.k)
    # the NLP sums w J' in normalised units; weight so that the sum is in plant units / s_r
    p[P["w_r"]] = ws
    p[P["w_d"]] = wd * s_d / s_r
    p[P["scale"]] = 1.0   # the objective scale; tune() sets it from the starts
    p[P["tdmax"]] = derivative_time_max(plant) / sc.Ts
    p[P["tdmin"]] = 0.01 * min(plant.theta, plant.tau) / sc.Ts if plant.theta > 0 else 1e-4
    return p


def derivative_time_max(plant: FOPTD) -> float:
    """Upper bound on the derivative time Td = kd/kp in seconds: max(2 theta, 0.1 tau).

    Rules put Td between theta/3 (SIMC) and about theta/2 (Z-N); the bound leaves room
    and stops a filter tf = kd/(N kp) from turning the D term into a slow lead-lag.
    """
    return max(2.0 * plant.theta, 0.1 * plant.tau)


def normalised_bounds(plant: FOPTD, spec: TuneSpec, sc: Scaling) -> tuple[np.ndarray, np.ndarray]:
    st = spec.structure
    r = sc.theta_n
    kp_max = 20.0 * max(1.0, sc.tau_n / max(r, 1e-9))
    lo = [1e-6]
    hi = [kp_max]
    if st.has_i:
        lo.append(0.0)
        hi.append(20.0 * kp_max / max(min(sc.tau_n, 4 * r + 1e-9), 1e-3))
    if st.has_d:
        lo.append(0.0)
        hi.append(kp_max * max(r, 0.05))
    lo_a, hi_a = np.array(lo), np.array(hi)
    if spec.gain_bounds:
        fac = {"kp": 1.0, "ki": sc.Ts, "kd": 1.0 / sc.Ts}
        for i, n in enumerate(spec.gain_names):
            if n in spec.gain_bounds:
                a, b = spec.gain_bounds[n]
                a, b = sorted((a * plant.k * fac[n], b * plant.k * fac[n]))
                lo_a[i], hi_a[i] = max(lo_a[i], a), min(hi_a[i], b) if b > 0 else b
    return lo_a, hi_a
