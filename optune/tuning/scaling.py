"""Normalised units of the NLP: time in T_s, the plant gain folded into the controller;
the parameter vector of a plant and spec, the gain bounds.

For an FOPTD T_s = tau + theta and the gain is k. For any other plant T_s = theta + T_ar,
T_ar the mean residence time of the delay-free part G0 (a1/a0 - b1/b0 of den and num;
of G0 s for an integrating plant, whose T_s is theta plus its lags), and the gain folded
into the controller is k (stable) or k T_s (integrating: the velocity gain in units of
T_s). The normalised plant G0(s'/T_s)/gain then has the gain 1, as the FOPTD's has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model.controller import PID, Structure
from ..model.plants import FOPTD, Plant, time_scales
from ..spec import TuneSpec
from .nlp import (
    PARAMS,
    P,
    coarse_grid,
    constraint_values,
    fine_span,
    needs_growth,
    plant_param_values,
)

__all__ = ["criterion_scale", "Scaling", "graded_grid", "param_vector", "derivative_time_max",
    "normalised_bounds"]


def criterion_scale(spec: TuneSpec, Ts: float, k: float) -> tuple[float, float]:
    """Factors turning normalised criteria into plant units: (setpoint, disturbance)."""
    timew = 2 if spec.criterion in ("itae", "itse") else 1
    powk = 2 if spec.criterion in ("ise", "itse") else 1
    return Ts**timew, Ts**timew * abs(k) ** powk


@dataclass(frozen=True)
class Scaling:
    """The normalised units of one plant (see the module docstring).

    Attributes
    ----------
    Ts : float
        The time unit in s.
    sign : float
        The sign of the plant's gain.
    tau_n, theta_n : float
        (T_s - theta)/T_s and theta/T_s.
    gain : float
        The signed gain folded into the controller (kp' = gain kp).
    form : tuple
        The NLP's plant form (:attr:`optune.tuning.nlp.NLPKey.plant_form`; () for FOPTD).
    plant_params : tuple of float
        The normalised plant's NLP parameters (:func:`optune.tuning.nlp.plant_param_values`).
    lag : float
        The plant's lag in s: an FOPTD's tau, another plant's T_ar (as tau_n T_s).
    """

    Ts: float
    sign: float
    tau_n: float
    theta_n: float
    gain: float = 1.0
    form: tuple[Any, ...] = ()
    plant_params: tuple[float, ...] = ()
    lag: float = math.nan

    @classmethod
    def of(cls, plant: Plant) -> Scaling:
        if isinstance(plant, FOPTD):   # the FOPTD NLP's own form: T_s = tau + theta, no params
            Ts = plant.tau + plant.theta
            return cls(Ts=Ts, sign=math.copysign(1.0, plant.k), tau_n=plant.tau / Ts,
                       theta_n=plant.theta / Ts, gain=plant.k, lag=plant.tau)
        num, den = plant.rational()
        integ = plant.integrating
        rest = den[:-1] if integ else den          # G0 s for an integrating plant
        T_ar = _residence_time(num, rest)
        if not T_ar > 0.0:
            T_ar = time_scales(plant)[1] if not integ or rest.size > 1 else 0.0
        Ts = plant.theta + T_ar
        if not Ts > 0.0:
            Ts = 1.0
        gain = plant.k * (Ts if integ else 1.0)
        n = plant.order
        real = plant.realisation().scaled_time(Ts).scaled_gain(gain)
        # num(s'/Ts), den(s'/Ts), divided so that den's lowest non-zero coefficient and
        # num(0)/gain are 1
        nd, dd = len(num) - 1, len(den) - 1
        num_s = num / Ts ** np.arange(nd, -1, -1)
        den_s = den / Ts ** np.arange(dd, -1, -1)
        low = den_s[-2] if integ else den_s[-1]
        num_n, den_n = num_s / (low * gain), den_s / low
        form = (n, bool(integ), bool(real.D != 0.0))
        params = plant_param_values(form, real, num_n, den_n)
        tau_n = T_ar / Ts
        return cls(Ts=Ts, sign=math.copysign(1.0, plant.k), tau_n=tau_n,
                   theta_n=plant.theta / Ts, gain=gain, form=form,
                   plant_params=tuple(float(x) for x in params), lag=tau_n * Ts)

    def to_x(self, plant: Plant, pid: PID, st: Structure) -> np.ndarray:
        k = self.gain
        x = [k * pid.kp]
        if st.has_i:
            x.append(k * pid.ki * self.Ts)
        if st.has_d:
            x.append(k * pid.kd / self.Ts)
        return np.array(x, dtype=float)

    def from_x(self, plant: Plant, x: np.ndarray, spec: TuneSpec) -> PID:
        st = spec.structure
        k = self.gain
        kp = float(x[0]) / k
        ki = float(x[1]) / (k * self.Ts) if st.has_i else 0.0
        kd = float(x[-1]) * self.Ts / k if st.has_d else 0.0
        return spec.pid_from(kp, ki, kd)


def _residence_time(num: np.ndarray, den: np.ndarray) -> float:
    """The mean residence time a1/a0 - b1/b0 of num/den (descending, den(0) != 0)."""
    a1 = den[-2] if den.size > 1 else 0.0
    b1 = num[-2] if num.size > 1 else 0.0
    return float(a1 / den[-1] - b1 / num[-1])


def graded_grid(plant: Plant, spec: TuneSpec, sc: Scaling | None = None) -> bool:
    """True if the spec's horizon on ``plant`` needs the NLP's growing coarse steps."""
    sc = Scaling.of(plant) if sc is None else sc
    return needs_growth(spec.horizon_for(plant) / sc.Ts - fine_span(sc.theta_n))


def param_vector(plant: Plant, spec: TuneSpec, sc: Scaling, *, ov_margin: float = 0.0,
                  n_steps: int | None = None, graded: bool | None = None) -> np.ndarray:
    """The NLP's parameter vector for ``plant`` and ``spec`` (``graded``: the NLP key's
    flag, default :func:`graded_grid`; the two must agree)."""
    if graded is None:
        graded = graded_grid(plant, spec, sc)
    H = spec.horizon_for(plant)
    p = np.zeros(len(PARAMS))
    p[P["tau"]] = sc.tau_n
    p[P["theta"]] = sc.theta_n
    if not H > 1.25 * fine_span(sc.theta_n) * sc.Ts:
        raise ParameterError(
            f"horizon: must exceed 2.5 theta = {2.5 * plant.theta:g} {spec.time_unit}, got "
            f"{H:g}")
    p[P["h"]], p[P["g"]] = coarse_grid(H / sc.Ts - fine_span(sc.theta_n),
                                       n_steps or spec.n_steps, graded)
    if not p[P["h"]] > 0:
        raise ParameterError(f"horizon: too short for the grid, got {H:g} {spec.time_unit}")
    if spec.structure.has_d:
        if spec.tf is not None:
            p[P["tf"]] = spec.tf / sc.Ts
        else:
            assert spec.filter_n is not None  # TuneSpec: a PD/PID has tf or filter_n
            p[P["tf"]] = float(spec.filter_n)
    else:
        p[P["tf"]] = 1.0
    p[P["b"]] = spec.b
    p[P["c"]] = spec.c
    for name, value in constraint_values(spec.constraints, sc.Ts, sc.gain).items():
        p[P[name]] = value
    p[P["ov"]] -= ov_margin
    ws, wd = spec.weights if spec.scenario == "both" else (1.0, 1.0)
    s_r, s_d = criterion_scale(spec, sc.Ts, sc.gain)
    # the NLP sums w J' in normalised units; weight so that the sum is in plant units / s_r
    p[P["w_r"]] = ws
    p[P["w_d"]] = wd * s_d / s_r
    p[P["scale"]] = 1.0   # the objective scale; tune() sets it from the starts
    p[P["tdmax"]] = derivative_time_max(plant, sc) / sc.Ts
    fast = plant.time_scales()[0]
    p[P["tdmin"]] = 0.01 * min(plant.theta, fast) / sc.Ts if plant.theta > 0 else 1e-4
    if sc.form:
        p = np.concatenate([p, np.array(sc.plant_params)])
    return p


def derivative_time_max(plant: Plant, sc: Scaling | None = None) -> float:
    """Upper bound on the derivative time Td = kd/kp in seconds: max(2 theta, 0.1 tau).

    Rules put Td between theta/3 (SIMC) and about theta/2 (Z-N); the bound leaves room
    and stops a filter tf = kd/(N kp) from turning the D term into a slow lead-lag.
    For another plant tau is its T_ar (:class:`Scaling`), and the bound is at least
    twice the time constant a PID's derivative cancels in SIMC: the second-slowest lag
    of a stable plant, the slowest of an integrating one (tau_D = tau_2, Skogestad 2003).
    ``sc``: the plant's :class:`Scaling` if the caller has it.
    """
    sc = Scaling.of(plant) if sc is None else sc
    poles = plant.poles()
    lags = np.sort(1.0 / np.abs(poles[np.abs(poles) > 0.0]))[::-1]
    second = lags[0] if plant.integrating and lags.size else (
        lags[1] if lags.size > 1 else 0.0)
    return float(max(2.0 * plant.theta, 0.1 * sc.lag, 2.0 * second))   # an FOPTD: second = 0


def normalised_bounds(plant: Plant, spec: TuneSpec, sc: Scaling) -> tuple[np.ndarray, np.ndarray]:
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
                a, b = sorted((a * sc.gain * fac[n], b * sc.gain * fac[n]))
                lo_a[i], hi_a[i] = max(lo_a[i], a), min(hi_a[i], b) if b > 0 else b
    return lo_a, hi_a
