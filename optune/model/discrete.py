"""The PID as it runs in a PLC or DCS: sampled, saturating, with anti-windup (issue 21).

:class:`Implementation` says *how* a :class:`~optune.model.controller.PID` is run:
sample time Ts, discretisation, actuator range, anti-windup and tracking time.
:func:`discretise` turns a PID and an implementation into the coefficients of the
discrete algorithm (:class:`DiscretePID`), in the position form and as the velocity
form's increment. The setpoint weights b, c are the PID's.

Algorithm (the definitions an independent check uses)
-----------------------------------------------------
The controller samples r and y at t_k = k Ts and holds u_k on [t_k, t_k+1) (zero-order
hold, no computation delay); everything is at rest before t = 0 (r, y, u, I, D = 0), so
a setpoint step at t = 0 is seen at k = 0. With e_k = r_k - y_k and v^D_k = c r_k - y_k:

backward (forward-Euler integral, backward-difference filtered derivative)::

    P_k   = kp (b r_k - y_k)
    D_k   = ad D_k-1 + bd (v^D_k - v^D_k-1),   ad = tf/(tf + Ts), bd = kd/(tf + Ts)
    v     = P_k + I_k + D_k
    u_k   = clip(v, lo, hi)
    I_k+1 = I_k + bi e_k + aw_k,                bi = ki Ts

tustin (the bilinear transform s = (2/Ts)(z - 1)/(z + 1) of both the integral and the
derivative filter)::

    D_k   = ad D_k-1 + bd (v^D_k - v^D_k-1),   ad = (2tf - Ts)/(2tf + Ts), bd = 2kd/(2tf + Ts)
    v     = P_k + I_k + (bi/2) e_k + D_k
    I_k+1 = I_k + bi e_k + aw_k

The tustin integral is the causal trapezoidal one, I^T_k = I^T_k-1 + (bi/2)(e_k + e_k-1)
with e_-1 = 0 (it uses the current error e_k, measured at t_k, and the previous one),
written as the state I_k = bi (e_0 + ... + e_k-1) plus the current error's half share
(bi/2) e_k: the two are the same sequence (I^T_k = I_k + (bi/2) e_k), and anti-windup
acts on the state I_k, as in the backward form. Without saturation the tustin controller
is exactly the bilinear transform of C(s) (and of C_r(s) for the setpoint path).

Anti-windup, with v the unsaturated output and u_k = clip(v, lo, hi):

* ``none``: aw_k = 0.
* ``back_calculation``: aw_k = ao (u_k - v), ao = Ts/Tt (tracking time Tt in s).
* ``clamping`` (conditional integration): I_k+1 = I_k (the integral is not updated)
  when u_k != v and the increment bi e_k has the sign of v - u_k, i.e. e_k drives the
  output further into the limit; else I_k+1 = I_k + bi e_k. The test is on the sign of
  ki e_k, not of e_k, so a reverse-acting loop (kp, ki < 0) is clamped correctly.

Tracking time by rule (:func:`tracking_time_rule`): Tt = sqrt(Ti Td) for a PID, Ti for a
PI (Ti = kp/ki, Td = kd/kp) [1]_.

Velocity form: with q = z^-1 the controller is u (1 - q)(1 - ad q) = N_r(q) r - N_y(q) y,
so the increment du_k = u_k - u_k-1 is

    du_k = ad du_k-1 + sum_i=0..2 (nr_i r_k-i - ny_i y_k-i)

(:meth:`DiscretePID.velocity_form`; ad = 0 without a derivative, and then du_k is the
textbook q0 e_k + q1 e_k-1 + q2 e_k-2 for b = c = 1).

This module imports only numpy, :mod:`optune.errors`, :mod:`optune.validation`,
:mod:`optune.model.controller` and :mod:`optune.model.difference` (the coefficients'
formulas), python-control lazily, for :meth:`DiscretePID.to_control`.

References
----------
.. [1] K. J. Åström, T. Hägglund, *Advanced PID Control*, ISA, 2006, sect. 3.5
       (integrator windup, back-calculation, Tt = sqrt(Ti Td)) and ch. 13 (the computer
       code of a PID: the same recursion with ad, bd, bi, ao).
.. [2] K. J. Åström, B. Wittenmark, *Computer-Controlled Systems*, 3rd ed., Prentice
       Hall, 1997, ch. 8 (discretisation of the PID, the velocity form).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError, require_finite
from ..validation import check_limits
from .controller import PID
from .difference import (
    DISCRETISATIONS,
    difference_coefficients,
    difference_tf,
    integral_numerator,
)

__all__ = ["ANTI_WINDUP", "DISCRETISATIONS", "RULE", "TUNE", "DiscretePID", "Implementation",
           "discretise", "tracking_time_rule"]


#: The anti-windup schemes.
ANTI_WINDUP: tuple[str, ...] = ("none", "clamping", "back_calculation")

#: ``tracking_time`` value meaning :func:`tracking_time_rule`.
RULE = "rule"

#: A setting (a setpoint weight, the tracking time) left to the tuner: a decision variable.
TUNE = "tune"


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if isinstance(value, str) and value.lower() in allowed:
        return value.lower()
    raise ParameterError(f"{name}: must be one of {', '.join(allowed)}, got {value!r}")


def _limits(value: Any) -> tuple[float, float] | None:
    """(lo, hi) with lo < hi and lo <= 0 <= hi (infinite ends allowed), or None."""
    if value is None:
        return None
    return check_limits(value, "output_limits")


@dataclass(frozen=True)
class Implementation:
    """How a PID is run: sampled or continuous, its actuator range and anti-windup.

    Parameters
    ----------
    sample_time : float or None
        Ts in seconds, finite and > 0; None = continuous (today's controller).
    discretisation : {"backward", "tustin"}
        Of the integral and the derivative filter (module docstring).
    output_limits : (float, float) or None
        The actuator range (lo, hi) in the deviation variables of the step (u = 0 before
        it): lo < hi, lo <= 0 <= hi; an end may be infinite. None = unbounded.
    anti_windup : {"none", "clamping", "back_calculation"}
        Without ``output_limits`` it does nothing: allowed, and said in :attr:`notes`.
    tracking_time : float or "rule"
        Tt in seconds (> 0) of back-calculation, or "rule" (:func:`tracking_time_rule`).
        Used only with ``anti_windup="back_calculation"``.

    Raises
    ------
    ParameterError
        One line naming the field: ``sample_time`` <= 0 or not finite, an unknown
        discretisation or anti-windup, limits not two numbers, reversed or not
        containing 0, ``tracking_time`` <= 0 or not finite.
    """

    sample_time: float | None = None
    discretisation: str = "backward"
    output_limits: tuple[float, float] | None = None
    anti_windup: str = "none"
    tracking_time: float | str = RULE

    def __post_init__(self) -> None:
        ts = self.sample_time
        if ts is not None:
            x = math.nan
            if not isinstance(ts, (bool, str, bytes)):
                try:
                    x = float(ts)
                except (TypeError, ValueError):
                    pass
            if not (x > 0.0 and math.isfinite(x)):
                raise ParameterError(f"sample_time: must be a finite number > 0 s "
                                     f"(null = continuous), got {ts!r}")
            object.__setattr__(self, "sample_time", x)
        object.__setattr__(self, "discretisation",
                           _choice("discretisation", self.discretisation, DISCRETISATIONS))
        object.__setattr__(self, "anti_windup",
                           _choice("anti_windup", self.anti_windup, ANTI_WINDUP))
        object.__setattr__(self, "output_limits", _limits(self.output_limits))
        tt = self.tracking_time
        if isinstance(tt, str):
            if tt.lower() != RULE:
                raise ParameterError(f"tracking_time: must be a number > 0 s or 'rule', "
                                     f"got {tt!r}")
            object.__setattr__(self, "tracking_time", RULE)
        else:
            x = require_finite("tracking_time", tt)
            if not x > 0.0:
                raise ParameterError(f"tracking_time: must be a number > 0 s or 'rule', "
                                     f"got {tt!r}")
            object.__setattr__(self, "tracking_time", x)

    @property
    def sampled(self) -> bool:
        """True if the controller is sampled (``sample_time`` given)."""
        return self.sample_time is not None

    @property
    def limited(self) -> bool:
        """True if the output saturates (``output_limits`` given)."""
        return self.output_limits is not None

    @property
    def notes(self) -> tuple[str, ...]:
        """What is allowed but does nothing (one sentence each)."""
        out = []
        if self.anti_windup != "none" and not self.limited:
            out.append(f"anti_windup: {self.anti_windup} does nothing without output_limits "
                       "(the output never saturates)")
        if self.tracking_time != RULE and self.anti_windup != "back_calculation":
            out.append("tracking_time: used only by anti_windup: back_calculation")
        return tuple(out)

    def as_dict(self) -> dict[str, Any]:
        """The implementation as plain values (the YAML's names)."""
        return {"sample_time": self.sample_time, "discretisation": self.discretisation,
                "output_limits": None if self.output_limits is None
                else list(self.output_limits),
                "anti_windup": self.anti_windup, "tracking_time": self.tracking_time}


def tracking_time_rule(pid: PID) -> float:
    """The back-calculation tracking time by rule: sqrt(Ti Td) for a PID, Ti for a PI (s).

    Ti = kp/ki and Td = kd/kp (the ideal form) [1]_.

    Raises
    ------
    ParameterError
        If the PID has no integral action (nothing winds up) or kp = 0.
    """
    if pid.ki == 0.0:
        raise ParameterError("tracking_time: needs integral action (ki != 0): without it "
                             "nothing winds up")
    _, Ti, Td = pid.ideal()
    Ti, Td = abs(Ti), abs(Td)
    return math.sqrt(Ti * Td) if Td > 0.0 else Ti


@dataclass(frozen=True)
class DiscretePID:
    """The coefficients of the discrete algorithm of a PID as implemented (module docstring).

    Its methods mirror :class:`~optune.model.controller.PID`'s (``feedback_tf``,
    ``frequency_response``, ``to_control``, ``to_control_2dof``, ``as_dict``) in discrete
    time.

    Attributes
    ----------
    pid : PID
        The gains (kp, ki, kd, tf; b, c the setpoint weights).
    implementation : Implementation
        A sampled one.
    Ts : float
        Sample time in s.
    bi : float
        ki Ts: the integral's increment per unit error.
    bt : float
        The current error's share of the tustin integral, bi/2 (0 for backward).
    ad, bd : float
        The derivative filter D_k = ad D_k-1 + bd (v^D_k - v^D_k-1) (0, 0 without a
        derivative, kd = 0).
    ao : float
        Ts/Tt of back-calculation (0 otherwise).
    Tt : float or None
        The tracking time in s (back-calculation with integral action), else None.
    lo, hi : float
        The output limits (-inf, inf when unbounded).
    """

    pid: PID
    implementation: Implementation
    Ts: float
    bi: float
    bt: float
    ad: float
    bd: float
    ao: float
    Tt: float | None
    lo: float
    hi: float

    @property
    def anti_windup(self) -> str:
        """The anti-windup scheme of the implementation."""
        return self.implementation.anti_windup

    @property
    def notes(self) -> tuple[str, ...]:
        """What is allowed but does nothing or rings (one sentence each)."""
        out = list(self.implementation.notes)
        p = self.pid
        if p.kd != 0.0 and p.tf < self.Ts:
            out.append(f"tf: {p.tf:g} is below the sample time {self.Ts:g} (the problem's "
                       "time unit; the filter does little)")
        if p.kd != 0.0 and self.ad < 0.0:
            out.append(f"tf: the tustin filter pole (2tf - Ts)/(2tf + Ts) = {self.ad:.3g} "
                       "is negative (the derivative rings, sign alternating)")
        if self.ao >= 2.0:
            out.append(f"tracking_time: Ts/Tt = {self.ao:.3g} >= 2 (the back-calculation "
                       "overcorrects)")
        return tuple(out)

    # ------------------------------------------------------------------ forms
    def _integral(self) -> np.ndarray:
        """I(q): the integral's numerator in q = z^-1 over (1 - q)."""
        return integral_numerator(self.bi, self.bt, self.implementation.discretisation)

    def _numerator(self, wp: float, wd: float) -> np.ndarray:
        """N(q) (q = z^-1, ascending, 3 terms) over (1 - q)(1 - ad q), weights wp, wd."""
        one_q = np.array([1.0, -1.0])
        filt = np.array([1.0, -self.ad])
        kp = self.pid.kp
        n = wp * kp * np.convolve(one_q, filt)
        n = n + np.convolve(self._integral(), filt)
        return n + wd * self.bd * np.convolve(one_q, one_q)

    def velocity_form(self) -> dict[str, Any]:
        """The increment du_k = a du_k-1 + sum_i (nr_i r_k-i - ny_i y_k-i), i = 0, 1, 2.

        Returns
        -------
        dict
            ``a`` (= ad), ``nr`` and ``ny`` (three coefficients each, for k, k-1, k-2).
            Without saturation u_k = u_k-1 + du_k is the position form's output.
        """
        return {"a": self.ad, "nr": self._numerator(self.pid.b, self.pid.c).tolist(),
                "ny": self._numerator(1.0, 1.0).tolist()}

    def position_form(self) -> dict[str, Any]:
        """The position form's coefficients (module docstring): what a PLC block needs.

        Returns
        -------
        dict
            ``Ts``, ``kp``, ``b``, ``c``, ``bi`` (ki Ts), ``bt`` (the tustin integral's
            current share, 0 for backward), ``ad``, ``bd``, ``ao`` (Ts/Tt), ``Tt``,
            ``lo``, ``hi`` (None for an unbounded end), ``discretisation``,
            ``anti_windup``.
        """
        p = self.pid
        return {"Ts": self.Ts, "kp": p.kp, "b": p.b, "c": p.c, "bi": self.bi, "bt": self.bt,
                "ad": self.ad, "bd": self.bd, "ao": self.ao, "Tt": self.Tt,
                "lo": self.lo if math.isfinite(self.lo) else None,
                "hi": self.hi if math.isfinite(self.hi) else None,
                "discretisation": self.implementation.discretisation,
                "anti_windup": self.anti_windup}

    def _tf(self, wp: float, wd: float) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) in descending powers of z of wp kp + I(z) + wd D(z), minimal."""
        p = self.pid
        return difference_tf(p.kp, p.ki, p.kd, (self.bi, self.bt, self.ad, self.bd),
                             self.implementation.discretisation, wp, wd)

    def feedback_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """C_y(z) = kp + I(z) + D(z), the feedback path (u = -C_y y for r = 0, no
        saturation): (num, den) in descending powers of z."""
        return self._tf(1.0, 1.0)

    def setpoint_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """C_r(z) = b kp + I(z) + c D(z), the setpoint path: (num, den), descending z."""
        return self._tf(self.pid.b, self.pid.c)

    def frequency_response(self, w: Any) -> np.ndarray:
        """C_y(e^(j w Ts)) of the feedback path on the unit circle, w in rad/s (the
        discrete counterpart of :meth:`PID.frequency_response`)."""
        z = np.exp(1j * np.asarray(w, dtype=float) * self.Ts)
        num, den = self.feedback_tf()
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.polyval(num, z) / np.polyval(den, z)

    def to_control(self) -> Any:
        """C_y(z) as a python-control discrete-time ``TransferFunction`` (dt = Ts).

        Raises
        ------
        OptionalDependencyError
            If python-control is not installed.
        """
        from .interop import import_control

        ct = import_control("DiscretePID.to_control")
        return ct.tf(*self.feedback_tf(), self.Ts)

    def to_control_2dof(self) -> tuple[Any, Any]:
        """(C_r(z), C_y(z)) as python-control discrete-time transfer functions (dt = Ts):
        u = C_r r - C_y y without saturation.

        Raises
        ------
        OptionalDependencyError
            If python-control is not installed.
        """
        from .interop import import_control

        ct = import_control("DiscretePID.to_control_2dof")
        return ct.tf(*self.setpoint_tf(), self.Ts), self.to_control()

    def as_dict(self) -> dict[str, Any]:
        """Implementation, position form and velocity form, as plain values."""
        return {"implementation": self.implementation.as_dict(),
                "position_form": self.position_form(),
                "velocity_form": self.velocity_form()}


def discretise(pid: PID, implementation: Implementation) -> DiscretePID:
    """The coefficients of ``pid`` run as ``implementation`` (module docstring).

    Parameters
    ----------
    pid : PID
        Gains and setpoint weights.
    implementation : Implementation
        A sampled implementation (``sample_time`` given).

    Returns
    -------
    DiscretePID

    Raises
    ------
    ParameterError
        If the implementation is continuous, or back-calculation by rule needs an ideal
        form (kp = 0 with integral action).
    """
    if not isinstance(pid, PID):
        raise ParameterError(f"pid: must be a PID, got {type(pid).__name__}")
    if not isinstance(implementation, Implementation):
        raise ParameterError(f"implementation: must be an Implementation, got "
                             f"{type(implementation).__name__}")
    Ts = implementation.sample_time
    if Ts is None:
        raise ParameterError("sample_time: the discrete algorithm needs a sample time "
                             "(the implementation is continuous)")
    tf, kd = pid.tf, pid.kd
    bi, bt, ad, bd = difference_coefficients(pid.ki, kd, tf, Ts, implementation.discretisation,
                                             derivative=kd != 0.0)
    Tt: float | None = None
    ao = 0.0
    if implementation.anti_windup == "back_calculation" and pid.ki != 0.0:
        tt = implementation.tracking_time
        Tt = tracking_time_rule(pid) if tt == RULE else float(tt)
        ao = Ts / Tt
    lo, hi = implementation.output_limits or (-math.inf, math.inf)
    return DiscretePID(pid=pid, implementation=implementation, Ts=Ts, bi=bi, bt=bt, ad=ad,
                       bd=bd, ao=ao, Tt=Tt, lo=lo, hi=hi)
