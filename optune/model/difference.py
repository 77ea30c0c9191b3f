"""The difference equations of a sampled PID: their coefficients and transfer functions.

The one place of the discretisation formulas (:mod:`optune.model.discrete` builds the
controller as deployed on them, :meth:`optune.model.controller.PID.to_control` the sampled
controller's C(z), the deployed NLP its graph). Pure functions of numbers (or CasADi
symbols, for :func:`difference_coefficients`); nothing here knows a PID object.

Discretisations (:data:`DISCRETISATIONS`): ``backward`` (the integral I_k+1 = I_k + bi e_k,
the derivative filter by backward differences) and ``tustin`` (both by the bilinear
transform, the integral the causal trapezoidal one).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["DISCRETISATIONS", "difference_coefficients", "difference_tf", "integral_numerator"]

#: The discretisations of the integral and the derivative filter.
DISCRETISATIONS: tuple[str, ...] = ("backward", "tustin")


def difference_coefficients(ki: Any, kd: Any, tf: Any, Ts: Any, discretisation: str, *,
                            derivative: bool) -> tuple[Any, Any, Any, Any]:
    """The difference equations' coefficients (bi, bt, ad, bd), for numbers or CasADi
    symbols alike.

    bi = ki Ts (the integral's increment per unit error); bt its share of the current error
    (tustin: bi/2, backward: 0); the derivative filter D_k = ad D_k-1 + bd (v_k - v_k-1):
    backward ad = tf/(tf + Ts), bd = kd/(tf + Ts); tustin ad = (2 tf - Ts)/(2 tf + Ts),
    bd = 2 kd/(2 tf + Ts); ad = bd = 0 without ``derivative``.
    """
    bi = ki * Ts
    if discretisation == "tustin":
        bt = 0.5 * bi
        ad, bd = (2.0 * tf - Ts) / (2.0 * tf + Ts), 2.0 * kd / (2.0 * tf + Ts)
    else:
        bt = 0.0
        ad, bd = tf / (tf + Ts), kd / (tf + Ts)
    if not derivative:
        ad = bd = 0.0
    return bi, bt, ad, bd


def integral_numerator(bi: float, bt: float, discretisation: str) -> np.ndarray:
    """I(q): the integral's numerator in q = z^-1 over (1 - q) (ascending powers of q)."""
    if discretisation == "tustin":
        return np.array([bt, bt])
    return np.array([0.0, bi])


def difference_tf(kp: float, ki: float, kd: float, coefficients: tuple[float, float, float,
                                                                        float],
                  discretisation: str, wp: float = 1.0, wd: float = 1.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) in descending powers of z of wp kp + I(z) + wd D(z), minimal: the
    setpoint path with the weights (wp, wd) = (b, c), the feedback path with (1, 1).

    ``coefficients`` are :func:`difference_coefficients`' (bi, bt, ad, bd); I(z) is left
    out for ki = 0, D(z) = bd (z - 1)/(z - ad) for kd = 0.
    """
    bi, bt, ad, bd = coefficients
    terms_n, terms_d = [np.array([wp * kp])], [np.array([1.0])]
    if ki != 0.0:
        i = integral_numerator(bi, bt, discretisation)
        terms_n.append(np.array([i[0], i[1]]))      # (i0 z + i1)/(z - 1)
        terms_d.append(np.array([1.0, -1.0]))
    if kd != 0.0:
        terms_n.append(wd * bd * np.array([1.0, -1.0]))   # bd (z - 1)/(z - ad)
        terms_d.append(np.array([1.0, -ad]))
    den = np.array([1.0])
    for d in terms_d:
        den = np.convolve(den, d)
    num = np.zeros(den.size)
    for j, n in enumerate(terms_n):
        rest = np.array([1.0])
        for jj, d in enumerate(terms_d):
            if jj != j:
                rest = np.convolve(rest, d)
        part = np.convolve(n, rest)
        num[num.size - part.size:] += part
    return num, den
