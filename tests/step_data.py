"""Synthetic step tests with known parameters, built independently of optune.

The responses are the closed-form FOPTD step responses, superposed over the input's
changes (nothing from :mod:`optune.identification`); the noise is white or AR(1); a
sensor can be quantised. :func:`thermal_lab` is the realistic case of issue 13 (the
generator of ``examples/thermal_lab.csv``, via ``scripts/thermal_lab.py``);
:func:`tclab` the TCLab-shaped case of issue 24 (a heater's nonlinear energy balance
through a sensor lag, integrated by RK4 here; the step logged as two rows at t = 0;
``examples/tclab_step.csv`` is :func:`tclab_csv`), with its closed-form references
:func:`tclab_steady_state` and :func:`tclab_time_constant`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["foptd_steps", "ar1_noise", "quantise", "thermal_lab", "THERMAL_LAB", "TCLAB",
           "tclab", "tclab_csv", "tclab_steady_state", "tclab_time_constant"]


def foptd_steps(t: np.ndarray, k: float, tau: float, theta: float,
                steps: Sequence[tuple[float, float]], y0: float = 0.0) -> np.ndarray:
    """y0 + k Σ Δu (1 - e^(-(t - t_s - θ)/τ)) over ``steps`` = [(t_s, Δu), ...], with
    each step at its own time t_s (not necessarily a sample time)."""
    t = np.asarray(t, dtype=float)
    y = np.full(t.shape, float(y0))
    for ts, du in steps:
        h = t - ts - theta
        y += k * du * np.where(h > 0.0, -np.expm1(-np.maximum(h, 0.0) / tau), 0.0)
    return y


def ar1_noise(n: int, sigma: float, phi: float, rng: np.random.Generator) -> np.ndarray:
    """Stationary AR(1) noise of standard deviation ``sigma`` (phi = 0: white)."""
    e = rng.normal(0.0, sigma * np.sqrt(1.0 - phi**2), n)
    x = np.empty(n)
    x[0] = rng.normal(0.0, sigma)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


def quantise(y: np.ndarray, q: float) -> np.ndarray:
    """A sensor with resolution ``q``."""
    return np.round(np.asarray(y) / q) * q


#: The thermal lab's truth: k (unit/%), tau (s), theta (s), the step (%), its time (s),
#: the ambient temperature and its drift over the run (units).
THERMAL_LAB = {"k": 1.2, "tau": 90.0, "theta": 8.0, "step": 40.0, "t_step": 10.6,
               "ambient": 23.0, "drift": 0.4}


def thermal_lab(seed: int = 13) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A synthetic thermal lab: a heater stepped 0 -> 40 % between two 1 s samples
    (at 10.6 s; the first samples are logged before it), 600 s after the step, the
    temperature with a slow ambient drift (+0.4 over the run), AR(1) noise (σ 0.12,
    φ 0.9) and a 0.3-unit quantised sensor.

    Returns
    -------
    (t, u, y)
        Time (s), heater (%), as logged: u[i] is the heater from t[i] on.
    """
    p = THERMAL_LAB
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 611.0, 1.0)
    u = np.where(t >= np.ceil(p["t_step"]), p["step"], 0.0)   # logged at the next sample
    y = foptd_steps(t, p["k"], p["tau"], p["theta"], [(p["t_step"], p["step"])],
                    y0=p["ambient"])
    y = y + p["drift"] * t / t[-1] + ar1_noise(t.size, 0.12, 0.9, rng)
    return t, u, quantise(y, 0.3)


#: The TCLab's truth (issue 24): the heater's energy balance (Hedengren's TCLab model:
#: mass m (kg), heat capacity cp (J/(kg K)), area (m²), convection U (W/(m² K)),
#: emissivity, heater power per % alpha (W/%)), the sensor's lag (s), the ambient (°C),
#: the heater step (%) at t = 0, the sampling (s), the record (s), the sensor's noise
#: (°C) and resolution (°C: a 10-bit ADC over 3.3 V of a 10 mV/°C sensor).
TCLAB = {"m": 0.004, "cp": 500.0, "area": 1.2e-3, "U": 5.0, "emissivity": 0.9,
         "alpha": 0.0075, "sensor_lag": 20.0, "ambient": 20.9, "step": 50.0, "dt": 1.0,
         "span": 800.0, "noise": 0.08, "resolution": 3.3 / 1024 * 100.0}
#: Stefan-Boltzmann's constant (W/(m² K⁴)).
STEFAN_BOLTZMANN = 5.67e-8


def _tclab_rate(p: dict[str, float], heater: float, temperature: float) -> float:
    """dT/dt of the heater (K/s): convection, radiation, the heater's power. Scalar
    Python arithmetic (T⁴ as products): bit-identical on every platform."""
    tk, ak = temperature + 273.15, p["ambient"] + 273.15
    radiation = p["emissivity"] * STEFAN_BOLTZMANN * p["area"] * (ak * ak * ak * ak
                                                                 - tk * tk * tk * tk)
    return (p["U"] * p["area"] * (p["ambient"] - temperature) + radiation
            + p["alpha"] * heater) / (p["m"] * p["cp"])


def tclab_steady_state(heater: float, p: dict[str, float] = TCLAB) -> float:
    """The heater's steady temperature (°C) at ``heater`` %: the energy balance's root
    (bisection; the rate falls monotonically with the temperature)."""
    lo, hi = p["ambient"] - 1.0, p["ambient"] + 200.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _tclab_rate(p, heater, mid) > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def tclab_time_constant(temperature: float, p: dict[str, float] = TCLAB) -> float:
    """The heater's linearised time constant (s) at ``temperature`` (°C):
    m cp / (U A + 4 ε σ A T³)."""
    tk = temperature + 273.15
    return p["m"] * p["cp"] / (p["U"] * p["area"] + 4.0 * p["emissivity"] * STEFAN_BOLTZMANN
                               * p["area"] * tk**3)


def tclab(seed: int = 24, p: dict[str, float] = TCLAB
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A TCLab step test as the lab logs it: the heater switched 0 -> 50 % at t = 0,
    logged as two rows at that stamp (the value before and after), then 1 s samples
    for 800 s; no baseline before the step. The temperature: the heater's nonlinear
    energy balance (convection and radiation) seen through a 20 s sensor lag (RK4 at
    0.05 s), white noise (σ 0.08 °C), a 0.32 °C resolution.

    Returns
    -------
    (t, u, T1)
        Time (s; 0 twice), heater (%), sensor (°C), as logged.
    """
    rng = np.random.default_rng(seed)
    n = int(p["span"] / p["dt"]) + 1
    sub = 20                                   # RK4 steps per sample
    h = p["dt"] / sub
    heat, sensor = p["ambient"], p["ambient"]
    out = np.empty(n)

    def rate(x: tuple[float, float]) -> tuple[float, float]:
        return _tclab_rate(p, p["step"], x[0]), (x[0] - x[1]) / p["sensor_lag"]

    for i in range(n):
        out[i] = sensor
        for _ in range(sub):
            x = (heat, sensor)
            k1 = rate(x)
            k2 = rate((x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]))
            k3 = rate((x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]))
            k4 = rate((x[0] + h * k3[0], x[1] + h * k3[1]))
            heat += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            sensor += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    t = np.r_[0.0, np.arange(n) * p["dt"]]
    u = np.r_[0.0, np.full(n, p["step"])]
    y = np.r_[p["ambient"], out] + rng.normal(0.0, p["noise"], n + 1)
    return t, u, quantise(y, p["resolution"])


def tclab_csv(seed: int = 24) -> str:
    """``examples/tclab_step.csv``: :func:`tclab` in the lab's columns ``Time, T1, T2, Q1``
    (T2 the unheated sensor: the ambient, its noise and resolution)."""
    t, u, y = tclab(seed)
    p = TCLAB
    rng = np.random.default_rng(seed + 1)
    t2 = quantise(p["ambient"] + rng.normal(0.0, p["noise"], t.size), p["resolution"])
    rows = ["Time,T1,T2,Q1"] + [f"{a:.1f},{b:.2f},{c:.2f},{d:g}"
                                for a, b, c, d in zip(t, y, t2, u, strict=True)]
    return "\n".join(rows) + "\n"
