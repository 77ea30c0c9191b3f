"""PID controller: parallel gains, first-order derivative filter, setpoint weights.

The control law, in the Laplace domain, is

    U(s) = kp (b R - Y) + (ki / s) (R - Y) + kd s / (tf s + 1) (c R - Y)

with ``tf = 0`` meaning an ideal (unfiltered) derivative. ``c = 0`` puts the
derivative on the measurement only, ``b < 1`` softens the proportional kick.

Forms
-----
parallel  C = kp + ki/s + kd s                         (this class)
ideal     C = Kc (1 + 1/(Ti s) + Td s),  kp = Kc, ki = Kc/Ti, kd = Kc Td
series    C = Kc' (1 + 1/(tauI s)) (1 + tauD s); to ideal with f = 1 + tauD/tauI:
          Kc = Kc' f, Ti = tauI f, Td = tauD / f

References
----------
.. [1] K. J. Åström, T. Hägglund, *Advanced PID Control*, ISA, 2006, ch. 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

import numpy as np

from ..errors import ParameterError, require_finite, require_number
from .difference import DISCRETISATIONS, difference_coefficients, difference_tf

__all__ = ["DERIVATIVES", "PID", "Structure", "derivative_kind", "feedback_polynomials"]

#: How a PID's derivative acts: absent, unfiltered (tf = 0) or through the filter.
DERIVATIVES = ("none", "ideal", "filter")


def derivative_kind(kd: float, tf: float) -> str:
    """"none" if kd = 0, "ideal" if tf = 0, else "filter" (numeric gains)."""
    if kd == 0.0:
        return "none"
    return "ideal" if tf == 0.0 else "filter"


def feedback_polynomials(kp: Any, ki: Any, kd: Any, tf: Any, *, integral: bool,
                         derivative: str) -> tuple[list[Any], list[Any]]:
    """Numerator and denominator (descending powers) of C(s) = kp + ki/s + kd s/(tf s + 1),
    the feedback path, for numbers or symbolic scalars alike.

    ``integral`` and ``derivative`` (one of :data:`DERIVATIVES`) say which actions are
    present, so that gains may be symbolic; absent actions' gains are not used.
    """
    if derivative == "none":
        if not integral:
            return [kp], [1.0]
        return [kp, ki], [1.0, 0.0]
    if not integral:
        if derivative == "ideal":
            return [kd, kp], [1.0]
        return [kp * tf + kd, kp], [tf, 1.0]
    if derivative == "ideal":
        return [kd, kp, ki], [1.0, 0.0]
    return [kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0]


class Structure(str, Enum):
    """Controller structure: which of the P, I and D actions are present."""

    P = "p"
    PI = "pi"
    PD = "pd"
    PID = "pid"

    @property
    def has_i(self) -> bool:
        return self in (Structure.PI, Structure.PID)

    @property
    def has_d(self) -> bool:
        return self in (Structure.PD, Structure.PID)

    @classmethod
    def parse(cls, value: str | Structure) -> Structure:
        if isinstance(value, Structure):
            return value
        try:
            return cls(str(value).lower())
        except ValueError:
            allowed = ", ".join(s.value for s in cls)
            raise ParameterError(
                f"structure: must be one of {allowed}, got {value!r}"
            ) from None


@dataclass(frozen=True)
class PID:
    """Parallel PID with first-order derivative filter and setpoint weights.

    Parameters
    ----------
    kp : float
        Proportional gain (plant-input units per output unit).
    ki : float
        Integral gain in 1/s, >= 0 for a direct-acting loop (sign follows kp).
    kd : float
        Derivative gain in s.
    tf : float, optional
        Derivative-filter time constant in seconds, >= 0 (0 = ideal derivative).
    b, c : float, optional
        Setpoint weights of the proportional and derivative actions, in [0, 1]
        (default 1).

    Raises
    ------
    ParameterError
        If a value is not finite, ``tf < 0`` or a setpoint weight is outside [0, 1].
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    tf: float = 0.0
    b: float = 1.0
    c: float = 1.0

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "tf", "b", "c"):
            object.__setattr__(self, name, require_finite(name, getattr(self, name)))
        for name in ("b", "c"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ParameterError(
                    f"{name}: setpoint weight must be in [0, 1], got {getattr(self, name)!r}")
        if not self.tf >= 0.0:
            raise ParameterError(f"tf: must be >= 0 s (0 = ideal derivative), got {self.tf!r}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_ideal(
        cls, Kc: float, Ti: float = math.inf, Td: float = 0.0, *, tf: float = 0.0,
        b: float = 1.0, c: float = 1.0,
    ) -> PID:
        """Build from the ideal (standard) form Kc (1 + 1/(Ti s) + Td s).

        ``Ti = inf`` means no integral action. Times in seconds.
        """
        if not Ti > 0.0:
            raise ParameterError(f"Ti: must be > 0 s (inf = no integral action), got {Ti!r}")
        if not Td >= 0.0:
            raise ParameterError(f"Td: must be >= 0 s, got {Td!r}")
        ki = 0.0 if math.isinf(Ti) else Kc / Ti
        return cls(kp=Kc, ki=ki, kd=Kc * Td, tf=tf, b=b, c=c)

    @classmethod
    def from_series(
        cls, Kc: float, tauI: float = math.inf, tauD: float = 0.0, *, tf: float = 0.0,
        b: float = 1.0, c: float = 1.0,
    ) -> PID:
        """Build from the series form Kc (1 + 1/(tauI s)) (1 + tauD s)."""
        if not tauI > 0.0:
            raise ParameterError(f"tauI: must be > 0 s, got {tauI!r}")
        if not tauD >= 0.0:
            raise ParameterError(f"tauD: must be >= 0 s, got {tauD!r}")
        if math.isinf(tauI):
            return cls.from_ideal(Kc, math.inf, tauD, tf=tf, b=b, c=c)
        f = 1.0 + tauD / tauI
        return cls.from_ideal(Kc * f, tauI * f, tauD / f, tf=tf, b=b, c=c)

    @staticmethod
    def tf_from_n(kp: float, kd: float, n: float) -> float:
        """Filter time constant tf = kd / (N kp) in seconds for a filter factor N > 0."""
        kp, kd = require_finite("kp", kp), require_finite("kd", kd)
        n = require_number("derivative_filter.n", n, "> 0")
        if kd == 0.0:
            return 0.0
        if kp == 0.0:
            raise ParameterError("derivative_filter.n: needs kp != 0 (tf = kd/(N kp))")
        return abs(kd / (n * kp))

    def with_tf(self, tf: float) -> PID:
        """A copy with another derivative-filter time constant (seconds)."""
        return replace(self, tf=tf)

    # ------------------------------------------------------------------ properties
    def time_scaled(self, factor: float) -> PID:
        """The same controller in a time unit ``factor`` times shorter: C(factor s).

        ``factor`` is the old time unit in the new one: 60 turns a controller in minutes
        (ki in 1/min, kd and tf in min) into seconds, 1/60 turns it back. kp and the
        setpoint weights are unchanged; ki/factor, kd factor, tf factor.

        Raises
        ------
        ParameterError
            ``factor`` not a finite number > 0.
        """
        f = require_number("factor", factor, "> 0")
        return replace(self, ki=self.ki / f, kd=self.kd * f, tf=self.tf * f)

    @property
    def structure(self) -> Structure:
        """P, PI, PD or PID, from which gains are non-zero."""
        has_i, has_d = self.ki != 0.0, self.kd != 0.0
        if has_i and has_d:
            return Structure.PID
        if has_i:
            return Structure.PI
        if has_d:
            return Structure.PD
        return Structure.P

    def ideal(self) -> tuple[float, float, float]:
        """Ideal-form parameters (Kc, Ti, Td); Ti = inf without integral action.

        Raises
        ------
        ParameterError
            If kp = 0 (the ideal form does not exist).
        """
        if self.kp == 0.0:
            raise ParameterError("kp: the ideal form needs kp != 0")
        Ti = math.inf if self.ki == 0.0 else self.kp / self.ki
        return self.kp, Ti, self.kd / self.kp

    def series(self) -> tuple[float, float, float]:
        """Series-form parameters (Kc', tauI, tauD).

        Raises
        ------
        ParameterError
            If the ideal form has Ti < 4 Td (complex zeros: no series form).
        """
        Kc, Ti, Td = self.ideal()
        if math.isinf(Ti) or Td == 0.0:
            return Kc, Ti, Td
        disc = 1.0 - 4.0 * Td / Ti
        if disc < 0.0:
            raise ParameterError(
                f"series form needs Ti >= 4 Td (real zeros), got Ti = {Ti:.4g}, Td = {Td:.4g}"
            )
        root = math.sqrt(disc)
        tauI = 0.5 * Ti * (1.0 + root)
        tauD = 0.5 * Ti * (1.0 - root)
        return Kc * tauI / Ti, tauI, tauD

    def feedback_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator (highest power first) of C(s) = kp + ki/s + kd s/(tf s+1).

        This is the feedback path (from -Y to U); setpoint weights do not enter it.
        """
        num, den = feedback_polynomials(self.kp, self.ki, self.kd, self.tf,
                                        integral=self.ki != 0.0,
                                        derivative=derivative_kind(self.kd, self.tf))
        return np.array(num), np.array(den)

    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """C(jw) of the feedback path, w in rad/s."""
        s = 1j * np.asarray(w, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.kp + self.ki / s + self.kd * s / (self.tf * s + 1.0)

    # ------------------------------------------------------------------ python-control
    def to_control(self, sample_time: float | None = None,
                   discretisation: str = "backward") -> Any:
        """The feedback path C(s) = kp + ki/s + kd s/(tf s + 1) as a python-control
        ``TransferFunction`` (:meth:`feedback_tf`; u = -C(s) y for r = 0); with a
        ``sample_time``, the sampled controller's C(z) as a discrete-time one (dt = Ts).

        The structure decides the degree: P kp, PI (kp s + ki)/s, PD (kp tf + kd) s + kp
        over tf s + 1, PID ((kp tf + kd) s^2 + (kp + ki tf) s + ki)/(tf s^2 + s). With
        tf = 0 the derivative is ideal and C(s) improper (numerator degree above the
        denominator's), as python-control allows. Setpoint weights do not enter it
        (:meth:`to_control_2dof`).

        Parameters
        ----------
        sample_time : float, optional
            Ts > 0 (s): the difference equations of the controller as deployed
            (:func:`optune.model.discrete.discretise`, without saturation:
            :meth:`optune.model.discrete.DiscretePID.to_control`).
        discretisation : {"backward", "tustin"}
            Of the sampled controller's integral and derivative filter.

        Raises
        ------
        OptionalDependencyError
            If python-control is not installed.
        ParameterError
            ``sample_time`` <= 0 or not finite, an unknown discretisation.
        """
        from .interop import import_control

        ct = import_control("PID.to_control")
        if sample_time is not None:
            Ts = require_number("sample_time", sample_time, "> 0")
            if discretisation not in DISCRETISATIONS:
                raise ParameterError(f"discretisation: must be one of "
                                     f"{', '.join(DISCRETISATIONS)}, got {discretisation!r}")
            coeffs = difference_coefficients(self.ki, self.kd, self.tf, Ts, discretisation,
                                             derivative=self.kd != 0.0)
            return ct.tf(*difference_tf(self.kp, self.ki, self.kd, coeffs, discretisation),
                         Ts)
        num, den = self.feedback_tf()
        return ct.tf(num, den)

    def to_control_2dof(self) -> tuple[Any, Any]:
        """The two-degree-of-freedom controller u = C_r(s) r - C_y(s) y as two
        python-control ``TransferFunction`` objects.

        Returns
        -------
        C_r : control.TransferFunction
            Setpoint path b kp + ki/s + c kd s/(tf s + 1).
        C_y : control.TransferFunction
            Feedback path kp + ki/s + kd s/(tf s + 1) (= :meth:`to_control`).

        Notes
        -----
        With b = c = 1 both are C(s). The setpoint-to-output map of the loop with plant
        G is G C_r/(1 + G C_y).

        Raises
        ------
        OptionalDependencyError
            If python-control is not installed.
        """
        from .interop import import_control

        ct = import_control("PID.to_control_2dof")
        kd_r = self.c * self.kd
        num, den = feedback_polynomials(self.b * self.kp, self.ki, kd_r, self.tf,
                                        integral=self.ki != 0.0,
                                        derivative=derivative_kind(kd_r, self.tf))
        return ct.tf(np.array(num, dtype=float), np.array(den, dtype=float)), self.to_control()

    def as_dict(self) -> dict[str, float]:
        """Gains as a plain dict (kp, ki, kd, tf, b, c)."""
        return {"kp": self.kp, "ki": self.ki, "kd": self.kd, "tf": self.tf,
                "b": self.b, "c": self.c}
