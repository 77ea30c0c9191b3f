"""The FOPTD, SOPTD and IPTD responses to a measured, piecewise-constant input, exact at
the samples.

The input is held between samples (zero-order hold: u(t) = u_i on [t_i, t_(i+1)), any
spacing) and the delay is continuous. The response is the superposition of the step
responses of the input's changes Δu_i at t_i, each delayed to s_i = t_i + θ::

    y(t) = y0 + k Σ_{s_i < t} Δu_i (1 - e^(-(t - s_i)/τ))

evaluated at the sample times from two running sums over the changes (their sum, and
G_n = Σ_{i <= n} Δu_i e^(-(s_n - s_i)/τ)); no time step, no rounding of θ to the grid.
The same sums give the exact derivatives with respect to τ and θ. Cost O(N + M) for N
samples and M changes.

The second-order lag 1/((τ1 s + 1)(τ2 s + 1)) is the partial-fraction sum of two such
lags, x = (τ1 x_τ1 - τ2 x_τ2)/(τ1 - τ2) (:func:`second_order_response`); an oscillatory
pair (damping ζ < 1) is the same sum over a complex-conjugate τ1, τ2. It is parametrised
by the sum of the time constants S = τ1 + τ2 (= 2ζτ0) and ρ = ((τ1 - τ2)/S)² = 1 - 1/ζ²,
in which the response is smooth everywhere: ρ in (0, 1) two real lags, ρ -> 1 the second
lag vanishes (a FOPTD of τ = S), ρ = 0 equal lags (ζ = 1), ρ < 0 an oscillatory pair.
The integrator 1/s (with an optional lag, 1/(s (τs + 1))) integrates the held input: a
ramp Σ Δu_i (t - s_i) from each delayed change (minus τ x_τ with the lag;
:func:`integrator_response`).

References
----------
.. [1] Seborg, Edgar, Mellichamp, Doyle, *Process Dynamics and Control*, 3rd ed.,
   Wiley, 2010, ch. 5 (second-order and integrating step responses), ch. 6
   (first-order-plus-dead-time step responses, superposition).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..model.plants import FOPTD, IPTD, SOPTD

__all__ = ["EQUAL_LAGS", "InputSteps", "input_steps", "lag_response", "foptd_response",
           "second_order_response", "second_order_shape", "integrator_response",
           "plant_response"]

#: Largest exponent (in time constants) of one block of the running sums: e^300 is
#: far from overflow, and the sums' rounding stays relative to their largest term.
_BLOCK = 300.0


@dataclass(frozen=True)
class InputSteps:
    """The changes of a piecewise-constant input.

    Parameters
    ----------
    times : ndarray
        The sample times t_i (s) at which the input changes, increasing.
    changes : ndarray
        The changes Δu_i = u_i - u_(i-1) there (input units), non-zero.
    u0 : float
        The input before the first sample (the initial steady state), input units.
    """

    times: np.ndarray
    changes: np.ndarray
    u0: float


def input_steps(t: np.ndarray, u: np.ndarray, u0: float | None = None) -> InputSteps:
    """The changes of the held input ``u`` sampled at ``t``.

    Parameters
    ----------
    t, u : array_like
        Sample times (s, increasing) and the input held from each sample to the next.
    u0 : float, optional
        The input before ``t[0]`` (default ``u[0]``: the data start in steady state).

    Returns
    -------
    InputSteps
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    base = float(u[0]) if u0 is None else float(u0)
    du = np.diff(u, prepend=base)
    nz = du != 0.0
    return InputSteps(times=t[nz], changes=du[nz], u0=base)


def _running_sums(s: np.ndarray, du: np.ndarray, tau: float | complex
                  ) -> tuple[np.ndarray, np.ndarray]:
    """G_n = Σ_{i<=n} Δu_i e^(-(s_n - s_i)/τ) and F_n = Σ_{i<=n} Δu_i (s_n - s_i)
    e^(-(s_n - s_i)/τ), in blocks of at most :data:`_BLOCK` time constants (decay times
    1/Re(1/τ) for a complex τ)."""
    m = s.size
    # a complex τ (one of an oscillatory pair): complex sums, blocks of _BLOCK decay times
    oscillatory = np.iscomplexobj(tau)
    G = np.empty(m, dtype=complex) if oscillatory else np.empty(m)
    F = np.empty(m, dtype=complex) if oscillatory else np.empty(m)
    block = _BLOCK / (1.0 / tau).real if oscillatory else _BLOCK * tau
    start = 0
    g_prev = f_prev = 0.0
    s_prev = s[0] if m else 0.0
    while start < m:
        s0 = s[start]
        stop = int(np.searchsorted(s, s0 + block, side="right"))
        stop = max(stop, start + 1)
        ds = s[start:stop] - s0
        w = np.exp(ds / tau)
        c1 = np.cumsum(du[start:stop] * w)
        c2 = np.cumsum(du[start:stop] * w * ds)
        decay = np.exp(-ds / tau)
        # the earlier blocks' sums carried to s_n: G_prev e^(-h/τ), F_prev + h G_prev ...
        h = s[start:stop] - s_prev
        carry = np.exp(-h / tau)
        G[start:stop] = g_prev * carry + c1 * decay
        F[start:stop] = (f_prev + h * g_prev) * carry + (ds * c1 - c2) * decay
        g_prev, f_prev, s_prev = G[stop - 1], F[stop - 1], s[stop - 1]
        start = stop
    return G, F


def lag_response(t: np.ndarray, steps: InputSteps, tau: float | complex, theta: float, *,
                 derivatives: bool = False
                 ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit-gain lag's response x(t) = Σ_{s_i < t} Δu_i (1 - e^(-(t - s_i)/τ)).

    Parameters
    ----------
    t : array_like
        Times (s) at which to evaluate, any order.
    steps : InputSteps
        The input's changes (:func:`input_steps`).
    tau : float or complex
        Time constant τ (s), > 0; or complex with Re(1/τ) > 0 (one of an oscillatory
        pair: x is then complex).
    theta : float
        Delay θ (s), continuous.
    derivatives : bool
        Also return dx/dτ and dx/dθ.

    Returns
    -------
    ndarray or (ndarray, ndarray, ndarray)
        x at ``t`` (input units), and with ``derivatives`` dx/dτ, dx/dθ (per second).
    """
    t = np.asarray(t, dtype=float)
    s = steps.times + theta
    if s.size == 0:
        zero = np.zeros_like(t)
        return (zero, zero.copy(), zero.copy()) if derivatives else zero
    G, F = _running_sums(s, steps.changes, tau)
    total = np.concatenate(([0.0], np.cumsum(steps.changes)))
    n = np.searchsorted(s, t, side="left")  # changes strictly before t
    after = n > 0
    idx = np.maximum(n - 1, 0)
    h = np.where(after, t - s[idx], 0.0)
    e = np.where(after, np.exp(-h / tau), 0.0)
    g = np.where(after, G[idx], 0.0)
    x = total[n] - e * g
    if not derivatives:
        return x
    f = np.where(after, F[idx], 0.0)
    # d/dτ of -Δu e^(-(t-s)/τ) is -Δu (t-s)/τ² e^(-(t-s)/τ); d/dθ = -(1/τ) Δu e^(...)
    dtau = -e * (h * g + f) / tau**2
    dtheta = -e * g / tau
    return x, dtau, dtheta


def foptd_response(plant: FOPTD, t: np.ndarray, u: np.ndarray, *, y0: float = 0.0,
                   u0: float | None = None) -> np.ndarray:
    """The output y0 + k x of ``plant`` on the held input ``u``, at the sample times.

    Parameters
    ----------
    plant : FOPTD
        k e^(-θs)/(τs + 1).
    t, u : array_like
        Sample times (s, increasing; any spacing) and the input held from each sample to
        the next (zero-order hold).
    y0 : float
        The output's initial steady state (output units).
    u0 : float, optional
        The input's initial steady state (default ``u[0]``).

    Returns
    -------
    ndarray
        The output at ``t``, exact (no discretisation error).
    """
    t = np.asarray(t, dtype=float)
    x = lag_response(t, input_steps(t, u, u0), plant.tau, plant.theta)
    return y0 + plant.k * np.asarray(x)


#: |ρ| below which the response takes ρ = ±_MERGED (equal lags, ζ = 1, are the limit
#: of the partial fractions; x is analytic in ρ): an error O(_MERGED) relative, against
#: the partial fractions' cancellation eps/√_MERGED.
_MERGED = 1e-10
#: ... below which its derivatives take ρ = ±EQUAL_LAGS (the cancellation of dx/dρ grows
#: as eps/ρ^(3/2)): errors about 1e-6 relative; the two lags' coordinates (τ1, τ2) are
#: singular there, and a fit reports a natural period and damping instead.
EQUAL_LAGS = 1e-6


def second_order_shape(total: float, rho: float) -> tuple[complex | float, complex | float]:
    """The two time constants (τ1, τ2) = S (1 ± √ρ)/2 of S = τ1 + τ2 and ρ = ((τ1 - τ2)/S)²;
    complex conjugates for ρ < 0 (an oscillatory pair), τ1 >= τ2 otherwise."""
    r = 1j * np.sqrt(-rho) if rho < 0.0 else np.sqrt(rho)
    return 0.5 * total * (1.0 + r), 0.5 * total * (1.0 - r)


def second_order_response(t: np.ndarray, steps: InputSteps, total: float, rho: float,
                          theta: float, *, derivatives: bool = False
                          ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
    """The unit-gain second-order lag's response x(t) = Σ_{s_i < t} Δu_i (1 - (τ1
    e^(-(t - s_i)/τ1) - τ2 e^(-(t - s_i)/τ2))/(τ1 - τ2)).

    Parameters
    ----------
    t : array_like
        Times (s) at which to evaluate.
    steps : InputSteps
        The input's changes.
    total : float
        S = τ1 + τ2 (s), > 0 (= 2ζτ0 for an oscillatory pair).
    rho : float
        ρ = ((τ1 - τ2)/S)² = 1 - 1/ζ², < 1 (negative: an oscillatory pair).
    theta : float
        Delay θ (s), continuous.
    derivatives : bool
        Also return dx/dS, dx/dρ, dx/dθ.

    Returns
    -------
    ndarray or (ndarray, ndarray, ndarray, ndarray)
        x at ``t`` (input units), and with ``derivatives`` dx/dS, dx/dρ, dx/dθ.
    """
    merged = EQUAL_LAGS if derivatives else _MERGED
    if abs(rho) < merged:
        rho = -merged if rho < 0.0 else merged
    tau1, tau2 = second_order_shape(total, rho)
    oscillatory = rho < 0.0
    if not derivatives:
        x1 = np.asarray(lag_response(t, steps, tau1, theta))
        x2 = np.conj(x1) if oscillatory else np.asarray(lag_response(t, steps, tau2, theta))
        return ((tau1 * x1 - tau2 * x2) / (tau1 - tau2)).real
    x1, dt1, dh1 = lag_response(t, steps, tau1, theta, derivatives=True)
    if oscillatory:
        x2, dt2, dh2 = np.conj(x1), np.conj(dt1), np.conj(dh1)
    else:
        x2, dt2, dh2 = lag_response(t, steps, tau2, theta, derivatives=True)
    diff = tau1 - tau2
    x = ((tau1 * x1 - tau2 * x2) / diff).real
    d1 = (x1 + tau1 * dt1 - x) / diff          # dx/dτ1
    d2 = (x - x2 - tau2 * dt2) / diff          # dx/dτ2
    r = (tau1 - tau2) / total                  # √ρ (j √-ρ)
    dtotal = (0.5 * (d1 * (1.0 + r) + d2 * (1.0 - r))).real   # dτ1,2/dS = (1 ± √ρ)/2
    drho = ((d1 - d2) * total / (4.0 * r)).real                # dτ1,2/dρ = ±S/(4√ρ)
    dtheta = ((tau1 * dh1 - tau2 * dh2) / diff).real
    return x, dtotal, drho, dtheta


def integrator_response(t: np.ndarray, steps: InputSteps, theta: float,
                        tau: float | None = None, *, derivatives: bool = False
                        ) -> np.ndarray | tuple[np.ndarray, ...]:
    """The unit-gain integrator's response x(t) = Σ_{s_i < t} Δu_i (t - s_i) (input units
    × s), with a lag 1/(s (τs + 1)): minus τ Σ Δu_i (1 - e^(-(t - s_i)/τ)).

    Parameters
    ----------
    t : array_like
        Times (s) at which to evaluate.
    steps : InputSteps
        The input's changes.
    theta : float
        Delay θ (s), continuous.
    tau : float, optional
        The lag τ (s), > 0.
    derivatives : bool
        Also return dx/dθ (without the lag) or dx/dτ, dx/dθ (with it).

    Returns
    -------
    ndarray or tuple of ndarray
        x at ``t``, and with ``derivatives`` the derivatives.
    """
    t = np.asarray(t, dtype=float)
    s = steps.times + theta
    if s.size == 0:
        zero = np.zeros_like(t)
        if not derivatives:
            return zero
        return (zero, zero.copy()) if tau is None else (zero, zero.copy(), zero.copy())
    total = np.concatenate(([0.0], np.cumsum(steps.changes)))
    moment = np.concatenate(([0.0], np.cumsum(steps.changes * s)))
    n = np.searchsorted(s, t, side="left")  # changes strictly before t
    x = t * total[n] - moment[n]            # Σ Δu_i (t - s_i)
    if tau is None:
        return (x, -total[n]) if derivatives else x
    if not derivatives:
        return x - tau * np.asarray(lag_response(t, steps, tau, theta))
    lag, dtau, dtheta = lag_response(t, steps, tau, theta, derivatives=True)
    return x - tau * lag, -lag - tau * dtau, -total[n] - tau * dtheta


def plant_response(plant: FOPTD | SOPTD | IPTD, t: np.ndarray, u: np.ndarray, *,
                   y0: float = 0.0, u0: float | None = None) -> np.ndarray:
    """The output y0 + k x of a FOPTD, SOPTD or IPTD on the held input ``u``, at the
    sample times (for an IPTD, k is the velocity gain and the output ramps).

    Parameters
    ----------
    plant : FOPTD, SOPTD or IPTD
    t, u : array_like
        Sample times (s, increasing) and the input held from each sample to the next.
    y0 : float
        The output's initial value (output units).
    u0 : float, optional
        The input before ``t[0]`` (default ``u[0]``).

    Returns
    -------
    ndarray
        The output at ``t``, exact.

    Raises
    ------
    ParameterError
        Another plant class.
    """
    t = np.asarray(t, dtype=float)
    steps = input_steps(t, u, u0)
    if isinstance(plant, FOPTD):   # each class its closed-form step response
        x = np.asarray(lag_response(t, steps, plant.tau, plant.theta))
    elif isinstance(plant, SOPTD):
        if plant.time_constants is not None:
            t1, t2 = plant.time_constants
            total, rho = t1 + t2, ((t1 - t2) / (t1 + t2)) ** 2
        else:
            t0, z = plant.natural_period, plant.damping
            assert t0 is not None and z is not None
            total, rho = 2.0 * z * t0, 1.0 - 1.0 / z**2
        x = np.asarray(second_order_response(t, steps, total, rho, plant.theta))
    elif isinstance(plant, IPTD):
        x = np.asarray(integrator_response(t, steps, plant.theta, plant.time_constant))
    else:
        raise ParameterError(f"plant: must be a FOPTD, SOPTD or IPTD, got "
                             f"{type(plant).__name__}")
    return y0 + plant.k * x
