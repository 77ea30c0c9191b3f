"""First-order-plus-time-delay (FOPTD) plant model.

G(s) = k e^(-theta s) / (tau s + 1)

References
----------
.. [1] Seborg, Edgar, Mellichamp, Doyle, *Process Dynamics and Control*, 3rd ed., Wiley, 2010.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ParameterError, require_finite, require_number

__all__ = ["FOPTD", "NAMES", "PlantBox", "as_foptd", "default_horizon", "PAPER_PLANT",
           "BENCHMARK_PLANTS"]


#: The FOPTD's attribute names and the YAML's (keyword) names for them.
NAMES: tuple[tuple[str, str], ...] = (("k", "gain"), ("tau", "time_constant"),
                                      ("theta", "delay"))


@dataclass(frozen=True, init=False)
class FOPTD:
    """A first-order-plus-time-delay process k e^(-theta s)/(tau s + 1).

    Parameters
    ----------
    k, gain : float
        Steady-state gain (non-zero; negative means reverse acting).
    tau, time_constant : float
        Time constant in seconds, > 0.
    theta, delay : float
        Dead time in seconds, >= 0.

    Each parameter is given once, positionally (``FOPTD(1.0, 1.0, 0.3)``), by its symbol
    (``k=``, ``tau=``, ``theta=``) or by the YAML config's name (``gain=``,
    ``time_constant=``, ``delay=``). The attributes are ``k``, ``tau`` and ``theta``;
    ``gain``, ``time_constant`` and ``delay`` read them.

    Raises
    ------
    ParameterError
        If a value is not finite, ``k == 0``, ``tau <= 0`` or ``theta < 0`` (the message
        names the parameter as it was given), if a parameter is missing, or if it is
        given by both of its names (``k=`` and ``gain=``).
    """

    k: float
    tau: float
    theta: float

    def __init__(self, k: float | None = None, tau: float | None = None,
                 theta: float | None = None, *, gain: float | None = None,
                 time_constant: float | None = None, delay: float | None = None) -> None:
        given = {"k": k, "tau": tau, "theta": theta, "gain": gain,
                 "time_constant": time_constant, "delay": delay}
        values: dict[str, float] = {}
        for short, long in NAMES:
            if given[short] is not None and given[long] is not None:
                raise ParameterError(f"{long}: given twice, as {short}= and {long}= "
                                     "(use one name)")
            name = long if given[long] is not None else short
            value = given[name]
            if value is None:
                raise ParameterError(f"{short}: missing (give {short}= or {long}=)")
            values[short] = _checked(name, short, value)
        for short, _ in NAMES:
            object.__setattr__(self, short, values[short])

    @property
    def gain(self) -> float:
        """The steady-state gain k (the YAML's ``gain``)."""
        return self.k

    @property
    def time_constant(self) -> float:
        """The time constant tau in seconds (the YAML's ``time_constant``)."""
        return self.tau

    @property
    def delay(self) -> float:
        """The dead time theta in seconds (the YAML's ``delay``)."""
        return self.theta

    @property
    def ratio(self) -> float:
        """Delay-to-time-constant ratio theta/tau (dimensionless)."""
        return self.theta / self.tau

    #: The YAML ``type``.
    kind = "foptd"

    @property
    def integrating(self) -> bool:
        """False: the FOPTD's pole is at -1/tau."""
        return False

    @property
    def order(self) -> int:
        """One state."""
        return 1

    def rational(self) -> tuple[Any, Any]:
        """(num, den) of the delay-free part k/(tau s + 1), descending powers of s."""
        import numpy as np

        return np.array([self.k]), np.array([self.tau, 1.0])

    def realisation(self) -> Any:
        """x' = (-x + k w)/tau, y = x (:class:`~optune.model.realisation.Realisation`)."""
        import numpy as np

        from .realisation import Realisation

        return Realisation(A=np.array([[-1.0]]), B=np.array([self.k]), C=np.array([1.0]),
                           D=0.0, T=np.array([self.tau]))

    def poles(self) -> Any:
        """The pole -1/tau (rad/s)."""
        import numpy as np

        return np.array([-1.0 / self.tau])

    def zeros(self) -> Any:
        """None: an empty array."""
        import numpy as np

        return np.zeros(0)

    def to_config(self) -> dict[str, Any]:
        """The YAML mapping (``gain``, ``time_constant``, ``delay``)."""
        return {"gain": self.k, "time_constant": self.tau, "delay": self.theta}

    def time_scaled(self, factor: float) -> FOPTD:
        """The same plant in a time unit ``factor`` times shorter: G(factor s).

        ``factor`` is the old time unit in the new one (60: minutes to seconds): tau and
        theta are multiplied by it, k is unchanged.

        Raises
        ------
        ParameterError
            ``factor`` not a finite number > 0.
        """
        f = require_number("factor", factor, "> 0")
        return FOPTD(self.k, self.tau * f, self.theta * f)

    def describe(self) -> str:
        """The transfer function in one line."""
        return f"{self.k:g} e^(-{self.theta:g} s)/({self.tau:g} s + 1)"

    def frequency_response(self, w: object) -> object:
        """Exact complex response G(jw) = k e^(-j w theta)/(j w tau + 1), w in rad/s."""
        import numpy as np

        jw = 1j * np.asarray(w, dtype=float)
        return self.k * np.exp(-jw * self.theta) / (self.tau * jw + 1.0)

    # ------------------------------------------------------------------ python-control
    def to_control(self, pade: int | None = None) -> Any:
        """The plant as a python-control ``TransferFunction``, the delay by Padé.

        Parameters
        ----------
        pade : int, optional
            Order n (1..12) of the [n/n] Padé approximant of e^(-theta s)
            (``control.pade(theta, n)``). Needed when theta > 0: a transfer function
            cannot hold the delay exactly, and dropping it silently would change the
            loop. Ignored when theta = 0.

        Returns
        -------
        control.TransferFunction
            k/(tau s + 1), times the Padé approximant when theta > 0 (degree n + 1).

        Raises
        ------
        ParameterError
            If theta > 0 and ``pade`` is None or 0, or ``pade`` is not an integer 1..12.
        OptionalDependencyError
            If python-control is not installed.
        """
        from .interop import delayed_tf

        return delayed_tf([self.k], [self.tau, 1.0], self.theta, pade, "FOPTD.to_control")

    @classmethod
    def from_control(cls, G: Any, *, delay: float) -> FOPTD:
        """The FOPTD k e^(-delay s)/(tau s + 1) of a python-control first-order lag.

        Parameters
        ----------
        G : control.TransferFunction or control.StateSpace
            k/(tau s + 1): continuous time, SISO, one stable real pole, no zero.
        delay : float
            The dead time theta in seconds, >= 0 (python-control's transfer functions
            carry none; 0 for a delay-free plant).

        Returns
        -------
        FOPTD

        Raises
        ------
        ParameterError
            One line saying what ``G`` is instead of a first-order lag (not SISO,
            discrete, higher order, a zero, an integrator, an unstable pole), or if
            ``delay`` is not a number >= 0.
        OptionalDependencyError
            If python-control is not installed.
        """
        from .interop import first_order_parameters

        k, tau = first_order_parameters(G)
        return cls(k, tau, delay=delay)


def _checked(name: str, short: str, value: float) -> float:
    """``value`` as a float if it is allowed for the parameter ``short`` (k, tau or
    theta), else a ParameterError naming it ``name`` (as the caller gave it)."""
    x = require_finite(name, value)
    if short == "k" and x == 0.0:
        raise ParameterError(f"{name}: must be non-zero (negative = reverse acting), got 0")
    if short == "tau" and not x > 0.0:
        raise ParameterError(f"{name}: must be > 0 s, got {value!r}")
    if short == "theta" and not x >= 0.0:
        raise ParameterError(f"{name}: must be >= 0 s, got {value!r}")
    return x


def as_foptd(plant: Any, *, delay: float | None = None) -> FOPTD:
    """``plant`` as an FOPTD: an FOPTD as it is, a python-control first-order lag with
    its dead time ``delay`` (s) through :meth:`FOPTD.from_control`.

    Raises
    ------
    ParameterError
        If ``plant`` is neither, if ``delay`` is missing for a python-control plant, or
        if it is given with an FOPTD (which has its own theta).
    """
    from .interop import is_control_system

    if isinstance(plant, FOPTD):
        if delay is not None:
            raise ParameterError(f"delay: only for a python-control plant; the FOPTD has "
                                 f"its own theta = {plant.theta:g} s")
        return plant
    if is_control_system(plant):
        if delay is None:
            raise ParameterError("delay: a python-control plant carries no dead time: "
                                 "give delay=theta in s (0 for none)")
        return FOPTD.from_control(plant, delay=delay)
    raise ParameterError(f"plant: must be an FOPTD (or a python-control first-order "
                         f"TransferFunction with delay=), got {type(plant).__name__}")


#: The plant parameters a box spans, in FOPTD's attribute names.
AXES: tuple[str, ...] = ("k", "tau", "theta")


@dataclass(frozen=True)
class PlantBox:
    """A box of FOPTD plants: k, tau, theta each in a closed interval around a nominal plant.

    Parameters
    ----------
    nominal : FOPTD
        The plant the box is built around (inside it).
    k, tau, theta : (float, float)
        (lo, hi) of each parameter (lo = hi: not uncertain); seconds for tau and theta.

    Raises
    ------
    ParameterError
        If an interval is reversed, does not contain the nominal value, spans k = 0, or
        leaves tau > 0 / theta >= 0.

    Notes
    -----
    Overshoot, M_s and the criteria are not monotone in (k, tau, theta): the vertices of
    a box do not bound its interior. :meth:`grid` and :meth:`at` serve the searches of
    its interior (:mod:`optune.analysis.robust`).
    """

    nominal: FOPTD
    k: tuple[float, float]
    tau: tuple[float, float]
    theta: tuple[float, float]

    def __post_init__(self) -> None:
        for name in AXES:
            lo, hi = (require_finite(f"{name} interval", v) for v in getattr(self, name))
            if not lo <= hi:
                raise ParameterError(f"{name}: interval must have lo <= hi, got [{lo}, {hi}]")
            x = getattr(self.nominal, name)
            if not lo <= x <= hi:
                raise ParameterError(
                    f"{name}: interval [{lo:g}, {hi:g}] must contain the nominal {x:g}")
            object.__setattr__(self, name, (lo, hi))
        if self.k[0] <= 0.0 <= self.k[1]:
            raise ParameterError(f"k: interval [{self.k[0]:g}, {self.k[1]:g}] must not "
                                 "contain 0 (the loop would change sign)")
        if not self.tau[0] > 0.0:
            raise ParameterError(f"tau: interval must stay > 0 s, got lo = {self.tau[0]:g}")
        if not self.theta[0] >= 0.0:
            raise ParameterError(f"theta: interval must stay >= 0 s, got lo = {self.theta[0]:g}")

    @property
    def axes(self) -> tuple[str, ...]:
        """The uncertain parameters (lo < hi), in the order k, tau, theta."""
        return tuple(a for a in AXES if getattr(self, a)[0] < getattr(self, a)[1])

    def at(self, u: Sequence[float]) -> FOPTD:
        """The plant at unit coordinates ``u`` (one in [0, 1] per uncertain axis)."""
        values = {a: getattr(self.nominal, a) for a in AXES}
        for a, ua in zip(self.axes, u, strict=True):
            lo, hi = getattr(self, a)
            values[a] = lo + min(max(float(ua), 0.0), 1.0) * (hi - lo)
        return FOPTD(k=values["k"], tau=values["tau"], theta=values["theta"])

    def unit(self, plant: FOPTD) -> tuple[float, ...]:
        """The unit coordinates of ``plant`` (inverse of :meth:`at`)."""
        out = []
        for a in self.axes:
            lo, hi = getattr(self, a)
            out.append((getattr(plant, a) - lo) / (hi - lo))
        return tuple(out)

    def vertices(self) -> tuple[FOPTD, ...]:
        """The 2^n corners (n uncertain parameters)."""
        return tuple(self.at(u) for u in itertools.product((0.0, 1.0), repeat=len(self.axes)))

    def centre(self) -> FOPTD:
        """The plant at the middle of every interval (the nominal one if it is centred)."""
        return self.at([0.5] * len(self.axes))

    def grid(self, n: int) -> tuple[FOPTD, ...]:
        """The n^m plants of a regular grid with ``n`` points per uncertain axis (the
        vertices included)."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 2:
            raise ParameterError(f"n: must be an integer >= 2, got {n!r}")
        ticks = [i / (n - 1) for i in range(n)]
        return tuple(self.at(u) for u in itertools.product(ticks, repeat=len(self.axes)))


def default_horizon(plant: Any) -> float:
    """A horizon (s) long enough for reasonable PID loops on ``plant`` to settle.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        Any plant class (its ``theta``, ``integrating`` and :meth:`poles`).

    Returns
    -------
    float
        * FOPTD: 8 theta + 4 tau, at least 10 theta.
        * Stable plants: 8 theta + 4 T_sum, at least 10 theta, with T_sum the sum of the
          decay time constants 1/|Re p| of G0's poles (the FOPTD's rule with tau ->
          T_sum: tau1 + tau2 for two lags, 2 tau0/zeta for an underdamped pair, whose
          envelope decays like e^(-zeta t/tau0)), and theta plus 1/z for each
          right-half-plane zero z (an inverse response delays the output as a dead
          time does, the half rule).
        * Integrating plants: 40 theta_e with theta_e = theta + T_sum/2 (T_sum over the
          non-zero poles) the effective delay of Skogestad's half rule: SIMC gives
          tau_I = 8 theta_e for a PI on the integrator, and the load response of such a
          loop settles in about five tau_I. A pure integrator without a delay has no
          time scale: 40 s.
        At least 1e-6 s.

    References
    ----------
    .. [1] S. Skogestad, "Simple analytic rules for model reduction and PID controller
           tuning", J. Process Control 13 (2003) 291-309 (the half rule, SIMC for
           integrating processes).
    """
    if isinstance(plant, FOPTD):
        return float(max(8.0 * plant.theta + 4.0 * plant.tau, 10.0 * plant.theta, 1e-6))
    import numpy as np

    z = np.asarray(plant.zeros())
    # an inverse response (a right-half-plane zero z) delays the output as a dead time
    # 1/z does (the half rule)
    theta = float(plant.theta) + float(np.sum(1.0 / z.real[z.real > 0.0]))
    p = np.asarray(plant.poles())
    p = p[np.abs(p) > 0.0]
    t_sum = float(np.sum(1.0 / np.abs(p.real))) if p.size else 0.0
    if plant.integrating:
        theta_e = theta + 0.5 * t_sum
        return float(max(40.0 * theta_e if theta_e > 0.0 else 40.0, 1e-6))
    return float(max(8.0 * theta + 4.0 * t_sum, 10.0 * theta, 1e-6))


#: The paper's plant, G(s) = e^(-0.3 s)/(s + 1) (Enwerem & Okoro).
PAPER_PLANT = FOPTD(k=1.0, tau=1.0, theta=0.3)

#: A catalogue of benchmark plants spanning lag-dominant to delay-dominant.
BENCHMARK_PLANTS: dict[str, FOPTD] = {
    "paper": PAPER_PLANT,
    "lag-dominant": FOPTD(k=1.0, tau=10.0, theta=0.5),
    "balanced": FOPTD(k=1.0, tau=1.0, theta=1.0),
    "delay-dominant": FOPTD(k=1.0, tau=1.0, theta=5.0),
    "reverse-acting": FOPTD(k=-2.0, tau=3.0, theta=0.6),
}
