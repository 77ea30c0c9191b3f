"""The plant classes: one base class and the FOPTD, SOPTD, IPTD and any proper rational
transfer function with one input delay.

    Plant         the base class: G(s) = G0(s) e^(-theta s), G0 rational
    FOPTD         k e^(-theta s) / (tau s + 1)
    SOPTD         k e^(-theta s) / ((tau1 s + 1)(tau2 s + 1))
                  k e^(-theta s) / (tau0^2 s^2 + 2 zeta tau0 s + 1)   (natural period tau0)
    IPTD          k e^(-theta s) / s,   k e^(-theta s) / (s (tau s + 1))
    RationalPlant num(s)/den(s) e^(-theta s), proper, stable or with one pole at s = 0

Each class is a frozen value with its delay ``theta``, a gain ``k`` (the steady-state gain
G0(0); for an integrating plant the velocity gain lim s G0(s), in 1/s), its YAML
:attr:`~Plant.kind`, :meth:`~Plant.rational` (num, den), :meth:`~Plant.realisation`
(:class:`~optune.model.realisation.Realisation`), :meth:`~Plant.frequency_response` (the
exact e^(-j w theta)), :meth:`~Plant.time_scales`, :meth:`~Plant.default_horizon`,
:meth:`~Plant.with_gain`, :meth:`~Plant.same_as`, :meth:`~Plant.to_config` (the YAML
mapping), :meth:`~Plant.describe` and :meth:`~Plant.to_control` /
:meth:`~Plant.from_control` (python-control). :class:`Plant` writes them once on
:meth:`~Plant.rational`; the :class:`FOPTD` overrides them with its closed forms (the
numbers optune has always given for it). :class:`PlantBox` is a box of FOPTDs (robust
tuning).

References
----------
.. [1] D. E. Seborg, T. F. Edgar, D. A. Mellichamp, F. J. Doyle III, *Process Dynamics
       and Control*, 3rd ed., Wiley, 2010, ch. 5 (tau0, the natural period, and zeta).
.. [2] S. Skogestad, "Simple analytic rules for model reduction and PID controller
       tuning", J. Process Control 13 (2003) 291-309.
"""

from __future__ import annotations

import cmath
import functools
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, TypeGuard

import numpy as np

from ..errors import ParameterError, require_finite, require_number
from .realisation import Realisation, proper_realisation

__all__ = ["AXES", "TIME_FIELDS", "BENCHMARK_PLANTS",
           "FOPTD", "IPTD", "KINDS", "NAMES", "PAPER_PLANT",
           "Plant", "PlantBox", "RationalPlant", "SOPTD", "as_foptd", "as_plant",
           "default_horizon", "is_plant", "plant_kind", "time_scales"]

#: The plant classes by their YAML ``type``.
KINDS: tuple[str, ...] = ("foptd", "soptd", "iptd", "tf")
#: The YAML keys of the plants' fields that are times (s, or the problem's time unit).
TIME_FIELDS: frozenset[str] = frozenset(
    {"time_constant", "time_constants", "natural_period", "delay"})


#: The magnitudes a plant's gain, lags and delay may have: outside it the loop's
#: arithmetic (products of gains and times, their squares, e^(-s theta)) leaves double
#: precision somewhere between the rules and the simulators; change the units instead.
MAGNITUDE = (1e-100, 1e100)


def _finite(name: str, value: Any, *, zero: bool = False) -> float:
    """``value`` as a finite float of a magnitude in :data:`MAGNITUDE` (``zero``: or 0)."""
    x = require_finite(name, value)
    lo, hi = MAGNITUDE
    if not (lo <= abs(x) <= hi or (zero and x == 0.0)):
        what = "0 or of magnitude" if zero else "of magnitude"
        raise ParameterError(f"{name}: must be {what} {lo:g} to {hi:g} (use other units), "
                             f"got {value!r}")
    return x


def _positive(name: str, value: Any) -> float:
    x = require_finite(name, value)
    if not x > 0.0:
        raise ParameterError(f"{name}: must be > 0 s, got {value!r}")
    return _finite(name, value)


def _gain(name: str, value: Any) -> float:
    x = require_finite(name, value)
    if x == 0.0:
        raise ParameterError(f"{name}: must be non-zero (negative = reverse acting), got 0")
    return _finite(name, value)


def _delay(value: Any) -> float:
    x = require_finite("delay", value)
    if not x >= 0.0:
        raise ParameterError(f"delay: must be >= 0 s, got {value!r}")
    return _finite("delay", value, zero=True)


def _g(x: float) -> str:
    return f"{x:g}"


class Plant:
    """A plant optune tunes, G(s) = G0(s) e^(-theta s) with G0 proper and rational: the
    base class of :class:`FOPTD`, :class:`SOPTD`, :class:`IPTD` and :class:`RationalPlant`.

    What every plant class shares is written here once, on :meth:`rational`; a subclass
    gives :meth:`rational`, :meth:`realisation`, :meth:`to_config`, :meth:`describe`,
    :meth:`with_gain`, :meth:`from_control` and its ``kind``, and may override the rest
    with closed forms (the :class:`FOPTD` does, keeping its numbers).

    Attributes
    ----------
    theta : float
        The dead time in seconds, >= 0.
    k : float
        The steady-state gain G0(0); for an integrating plant the velocity gain
        lim s G0(s) in 1/s.
    kind : str
        The YAML ``type`` ("foptd", "soptd", "iptd" or "tf"; :data:`KINDS`).
    """

    theta: float
    #: The YAML ``type``.
    kind: ClassVar[str] = ""
    #: The symbol of :meth:`time_scales`' fast one in messages ("T"; the FOPTD's "tau").
    time_scale_symbol: ClassVar[str] = "T"

    if TYPE_CHECKING:   # a field of the dataclasses, a property of RationalPlant
        @property
        def k(self) -> float: ...

    # ---------------------------------------------------------------- the subclasses'
    def rational(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - abstract
        """(num, den) of G0, descending powers of s."""
        raise NotImplementedError

    def realisation(self) -> Realisation:  # pragma: no cover - abstract
        """A state-space realisation of G0."""
        raise NotImplementedError

    def to_config(self) -> dict[str, Any]:  # pragma: no cover - abstract
        """The YAML mapping (``type`` first; the FOPTD's has none)."""
        raise NotImplementedError

    def describe(self) -> str:  # pragma: no cover - abstract
        """The transfer function in one line."""
        raise NotImplementedError

    def with_gain(self, k: float) -> Plant:  # pragma: no cover - abstract
        """The same plant with the gain ``k`` (G0 times k/self.k, the delay kept).

        Raises
        ------
        ParameterError
            ``k`` not a finite non-zero number (named ``gain``).
        """
        raise NotImplementedError

    def _scaled(self, f: float) -> Plant:  # pragma: no cover - abstract
        raise NotImplementedError

    # ---------------------------------------------------------------- shared
    @property
    def delay(self) -> float:
        """The dead time theta in seconds (the YAML's ``delay``)."""
        return self.theta

    @property
    def gain(self) -> float:
        """The gain k (the YAML's ``gain``)."""
        return self.k

    @property
    def integrating(self) -> bool:
        """True if G0 has a pole at s = 0 (one; optune refuses more)."""
        return bool(self.rational()[1][-1] == 0.0)

    @property
    def order(self) -> int:
        """The degree of G0's denominator (states of its realisation)."""
        return int(self.rational()[1].size - 1)

    def poles(self) -> np.ndarray:
        """The poles of G0 in rad/s (sorted by real part)."""
        p = np.roots(self.rational()[1])
        return p[np.lexsort((p.imag, p.real))]

    def zeros(self) -> np.ndarray:
        """The finite zeros of G0 in rad/s."""
        num = np.trim_zeros(self.rational()[0], "f")
        z = np.roots(num) if num.size > 1 else np.zeros(0)
        return z[np.lexsort((z.imag, z.real))]

    def frequency_response(self, w: object) -> Any:
        """Exact complex response G(jw) = G0(jw) e^(-j w theta), w in rad/s."""
        w = np.asarray(w, dtype=float)
        num, den = self.rational()
        jw = 1j * w
        return np.polyval(num, jw) / np.polyval(den, jw) * np.exp(-jw * self.theta)

    def evaluator(self) -> Callable[[complex], complex]:
        """s -> G(s) = G0(s) e^(-theta s) at one complex s, on Python complex numbers
        (Horner on G0's coefficients; for the scalar root searches, which call it
        tens of times)."""
        num, den = (tuple(float(a) for a in p) for p in self.rational())
        theta = self.theta

        def G(s: complex) -> complex:
            n = d = 0j
            for a in num:
                n = n * s + a
            for a in den:
                d = d * s + a
            return n / d * cmath.exp(-s * theta)

        return G

    def time_scales(self) -> tuple[float, float]:
        """(fast, slow): the smallest and largest time constant of G0's poles and zeros in
        s, 1/|p| over the non-zero poles and zeros (complex ones by their modulus).

        A pure integrator without other dynamics has none: then both are the delay (or
        1 s without a delay). Cached per plant value (plants are frozen; a simulator asks
        for them several times per run, and each asks for the roots of G0)."""
        return _time_scales(self)

    def default_horizon(self) -> float:
        """A horizon (s) long enough for reasonable PID loops on the plant to settle.

        Returns
        -------
        float
            * Stable plants: 8 theta + 4 T_sum, at least 10 theta, with T_sum the sum of
              the decay time constants 1/|Re p| of G0's poles (the FOPTD's rule with tau
              -> T_sum: tau1 + tau2 for two lags, 2 tau0/zeta for an underdamped pair,
              whose envelope decays like e^(-zeta t/tau0)), and theta plus 1/z for each
              right-half-plane zero z (an inverse response delays the output as a dead
              time does, the half rule).
            * Integrating plants: 40 theta_e with theta_e = theta + T_sum/2 (T_sum over
              the non-zero poles) the effective delay of Skogestad's half rule: SIMC
              gives tau_I = 8 theta_e for a PI on the integrator, and the load response
              of such a loop settles in about five tau_I. A pure integrator without a
              delay has no time scale: 40 s.
            At least 1e-6 s. (:meth:`FOPTD.default_horizon`: 8 theta + 4 tau, at least
            10 theta.)

        References
        ----------
        .. [1] S. Skogestad, "Simple analytic rules for model reduction and PID
               controller tuning", J. Process Control 13 (2003) 291-309 (the half rule,
               SIMC for integrating processes).
        """
        z = np.asarray(self.zeros())
        # an inverse response (a right-half-plane zero z) delays the output as a dead
        # time 1/z does (the half rule)
        theta = float(self.theta) + float(np.sum(1.0 / z.real[z.real > 0.0]))
        p = np.asarray(self.poles())
        p = p[np.abs(p) > 0.0]
        t_sum = float(np.sum(1.0 / np.abs(p.real))) if p.size else 0.0
        if self.integrating:
            theta_e = theta + 0.5 * t_sum
            return float(max(40.0 * theta_e if theta_e > 0.0 else 40.0, 1e-6))
        return float(max(8.0 * theta + 4.0 * t_sum, 10.0 * theta, 1e-6))

    def ratio_time_constant(self) -> float | None:
        """The time constant tau of the delay ratio theta/tau: the FOPTD's tau, the SOPTD's
        larger lag tau1 (its natural period tau0 when given so); None for a plant with no
        one time constant (an IPTD, a transfer function)."""
        return None

    def parameters(self) -> dict[str, Any]:
        """The parameters by their symbols, in :meth:`to_config`'s order and values
        (``gain`` as ``k``, ``delay`` as ``theta``; the FOPTD's k, tau, theta)."""
        names = {"gain": "k", "delay": "theta"}
        return {names.get(key, key): v for key, v in self.to_config().items() if key != "type"}

    def fields(self) -> dict[str, float]:
        """The numeric fields of :meth:`to_config` by their YAML paths, a list's items by
        index (``gain``, ``time_constants.0``, ``num.1``, ``delay``), in its order: what an
        uncertainty box (:class:`PlantBox`) can span."""
        out: dict[str, float] = {}
        for key, value in self.to_config().items():
            if key == "type" or value is None:
                continue
            if isinstance(value, list):
                out.update({f"{key}.{i}": float(v) for i, v in enumerate(value)})
            else:
                out[key] = float(value)
        return out

    def field_symbol(self, path: str) -> str:
        """The symbol of the field ``path`` of :meth:`fields` in messages (``gain`` is k,
        ``delay`` theta, the FOPTD's ``time_constant`` tau; the others their path)."""
        return self._SYMBOLS.get(path, path)

    _SYMBOLS: ClassVar[dict[str, str]] = {"gain": "k", "delay": "theta"}

    def is_time(self, path: str) -> bool:
        """True if the field ``path`` of :meth:`fields` is a time (:data:`TIME_FIELDS`)."""
        return path.partition(".")[0] in TIME_FIELDS

    def label(self, fmt: str = ".4g") -> str:
        """The plant by its fields in one line, ``k = 1, tau = 1, theta = 0.3`` (each
        field of :meth:`fields` by its :meth:`field_symbol`, formatted with ``fmt``)."""
        return ", ".join(f"{self.field_symbol(key)} = {value:{fmt}}"
                         for key, value in self.fields().items())

    def with_fields(self, values: dict[str, float]) -> Plant:
        """The plant of the same class and parametrisation with the fields ``values``
        (paths of :meth:`fields`) replaced.

        Raises
        ------
        ParameterError
            A path that is not a field of the plant (the message lists the fields), or the
            class's refusal of the new values (a zero gain, a lag <= 0, an unstable
            denominator, ...), named by the class's keyword.
        """
        config = self.to_config()
        config.pop("type", None)
        allowed = self.fields()
        for path, value in values.items():
            if path not in allowed:
                raise ParameterError(f"{path}: not a numeric field of type {self.kind}; the "
                                     f"fields are {', '.join(allowed)}")
            key, _, index = path.partition(".")
            if index:
                config[key] = list(config[key])
                config[key][int(index)] = float(value)
            else:
                config[key] = float(value)
        return type(self)(**config)

    def readings(self) -> tuple[dict[str, float], ...]:
        """The ways :meth:`fields` can describe this plant (one; an SOPTD's two lags in
        either order, as a box may have given them)."""
        return (self.fields(),)

    def family(self) -> tuple[str, int, bool, bool]:
        """(kind, order, integrating, feedthrough): plants with the same family share the
        tuner's NLP (its plant form); a box and the extra plants stay in the nominal's."""
        num, den = self.rational()
        num = np.trim_zeros(np.asarray(num, dtype=float), "f")
        return (self.kind, self.order, self.integrating, bool(num.size == den.size))

    def same_as(self, other: object, rel: float = 1e-9) -> bool:
        """True if ``other`` is a plant of the same class whose parameters (those of
        :meth:`to_config`) are each within ``rel`` max(1, |x|) of this plant's x."""
        if type(other) is not type(self):
            return False
        assert isinstance(other, Plant)
        a, b = self.to_config(), other.to_config()
        if a.keys() != b.keys():
            return False
        return all(_close(a[key], b[key], rel) for key in a)

    def time_scaled(self, factor: float) -> Plant:
        """The same plant in a time unit ``factor`` times shorter: G(factor s).

        ``factor`` is the old time unit in the new one (60: minutes to seconds): every
        time constant, period and the delay are multiplied by it, an integrating plant's
        velocity gain is divided by it, and a rational plant's coefficient of s^n is
        multiplied by factor^n; the class and its parametrisation are kept.

        Raises
        ------
        ParameterError
            ``factor`` not a finite number > 0.
        """
        return self._scaled(require_number("factor", factor, "> 0"))

    def to_control(self, pade: int | None = None) -> Any:
        """G0 as a python-control ``TransferFunction``, the delay by a Padé [n/n] approximant
        (``pade`` 1..12, needed when theta > 0; see :meth:`FOPTD.to_control`)."""
        from .interop import delayed_tf

        num, den = self.rational()
        return delayed_tf(num, den, self.theta, pade, f"{type(self).__name__}.to_control")

    @classmethod
    def from_control(cls, G: Any, *, delay: float) -> Plant:  # pragma: no cover - abstract
        """The plant of a python-control system and the dead time ``delay`` in s."""
        raise NotImplementedError


def _close(a: Any, b: Any, rel: float) -> bool:
    """``a`` and ``b`` (numbers, lists of numbers, None or strings) equal to ``rel``."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b, strict=True))
    if isinstance(a, float | int) and isinstance(b, float | int):
        return abs(a - b) <= rel * max(1.0, abs(a))
    return bool(a == b)


# ============================================================================ FOPTD
#: The FOPTD's attribute names and the YAML's (keyword) names for them.
NAMES: tuple[tuple[str, str], ...] = (("k", "gain"), ("tau", "time_constant"),
                                      ("theta", "delay"))


@dataclass(frozen=True, init=False)
class FOPTD(Plant):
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
    #: Its one time constant names its time scale.
    time_scale_symbol = "tau"
    _SYMBOLS: ClassVar[dict[str, str]] = {"gain": "k", "time_constant": "tau",
                                          "delay": "theta"}

    @property
    def integrating(self) -> bool:
        """False: the FOPTD's pole is at -1/tau."""
        return False

    @property
    def order(self) -> int:
        """One state."""
        return 1

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) of the delay-free part k/(tau s + 1), descending powers of s."""
        return np.array([self.k]), np.array([self.tau, 1.0])

    def realisation(self) -> Realisation:
        """x' = (-x + k w)/tau, y = x (:class:`~optune.model.realisation.Realisation`)."""
        return Realisation(A=np.array([[-1.0]]), B=np.array([self.k]), C=np.array([1.0]),
                           D=0.0, T=np.array([self.tau]))

    def poles(self) -> np.ndarray:
        """The pole -1/tau (rad/s)."""
        return np.array([-1.0 / self.tau])

    def zeros(self) -> np.ndarray:
        """None: an empty array."""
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

    def with_gain(self, k: float) -> FOPTD:
        """The FOPTD k e^(-theta s)/(tau s + 1) with this tau and theta."""
        return FOPTD(gain=k, time_constant=self.tau, delay=self.theta)

    def ratio_time_constant(self) -> float:
        """tau (:attr:`ratio` = theta/tau)."""
        return self.tau

    def parameters(self) -> dict[str, Any]:
        """k, tau and theta."""
        return {"k": self.k, "tau": self.tau, "theta": self.theta}

    def time_scales(self) -> tuple[float, float]:
        """(tau, tau): the one time constant."""
        return self.tau, self.tau

    def default_horizon(self) -> float:
        """8 theta + 4 tau, at least 10 theta (and 1e-6 s): see
        :meth:`Plant.default_horizon`."""
        return float(max(8.0 * self.theta + 4.0 * self.tau, 10.0 * self.theta, 1e-6))

    def evaluator(self) -> Callable[[complex], complex]:
        """s -> k e^(-theta s)/(tau s + 1) at one complex s (Python complex numbers)."""
        k, tau, theta = self.k, self.tau, self.theta

        def G(s: complex) -> complex:
            return k * cmath.exp(-s * theta) / (tau * s + 1.0)

        return G

    def frequency_response(self, w: object) -> Any:
        """Exact complex response G(jw) = k e^(-j w theta)/(j w tau + 1), w in rad/s."""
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
    return _finite(name, value, zero=short == "theta")


def _stable_or_integrating(name: str, den: np.ndarray) -> None:
    """Refuse a denominator with a root in the open right half-plane, on the imaginary
    axis away from 0, or more than one root at 0 (naming ``name``)."""
    n_zero = 0
    d = den.copy()
    while d.size > 1 and d[-1] == 0.0:
        n_zero += 1
        d = d[:-1]
    if n_zero > 1:
        raise ParameterError(f"{name}: {n_zero} poles at s = 0; optune tunes stable plants "
                             "or plants with one integrator")
    roots = np.roots(d) if d.size > 1 else np.zeros(0)
    scale = max(1.0, float(np.max(np.abs(roots)))) if roots.size else 1.0
    bad = roots[roots.real >= -1e-12 * scale]
    if bad.size:
        r = bad[np.argmax(bad.real)]
        re = float(r.real) + 0.0 if abs(r.real) > 1e-12 * scale else 0.0   # no "-0"
        where = f"{re:.4g}{abs(r.imag):+.4g}j" if abs(r.imag) > 0 else f"{re:.4g}"
        raise ParameterError(f"{name}: unstable pole at s = {where}; optune tunes stable "
                             "plants or plants with one integrator (a pole at s = 0)")


# ============================================================================ SOPTD
@dataclass(frozen=True, init=False)
class SOPTD(Plant):
    """A second-order-plus-time-delay process.

    Two real lags, k e^(-theta s)/((tau1 s + 1)(tau2 s + 1)), given as
    ``time_constants=(tau1, tau2)``; or a natural period tau0 and damping zeta,
    k e^(-theta s)/(tau0^2 s^2 + 2 zeta tau0 s + 1) (Seborg et al. [1]_ ch. 5), given as
    ``natural_period=, damping=``.

    Parameters
    ----------
    gain : float
        Steady-state gain k, non-zero.
    time_constants : (float, float), optional
        The two lags in seconds, each > 0 (stored largest first).
    natural_period, damping : float, optional
        tau0 > 0 s and zeta > 0 (instead of ``time_constants``).
    delay : float
        theta >= 0 s.

    Raises
    ------
    ParameterError
        One line naming the field: a missing or doubly given shape, a non-positive time
        constant, period or damping, a zero gain, a negative delay.
    """

    k: float
    theta: float
    time_constants: tuple[float, float] | None
    natural_period: float | None
    damping: float | None

    kind = "soptd"

    def __init__(self, gain: float, time_constants: Sequence[float] | None = None, *,
                 natural_period: float | None = None, damping: float | None = None,
                 delay: float = 0.0) -> None:
        set_ = object.__setattr__
        set_(self, "k", _gain("gain", gain))
        set_(self, "theta", _delay(delay))
        if time_constants is not None:
            if natural_period is not None or damping is not None:
                raise ParameterError("time_constants: give either time_constants or "
                                     "natural_period and damping, not both")
            if isinstance(time_constants, (str, bytes)) or not isinstance(
                    time_constants, Sequence) or len(time_constants) != 2:
                raise ParameterError("time_constants: must be a list of two time constants "
                                     f"in s, got {time_constants!r}")
            taus = [_positive(f"time_constants.{i}", v) for i, v in enumerate(time_constants)]
            set_(self, "time_constants", (max(taus), min(taus)))
            set_(self, "natural_period", None)
            set_(self, "damping", None)
        else:
            if natural_period is None or damping is None:
                raise ParameterError("time_constants: missing (give time_constants: [tau1, "
                                     "tau2], or natural_period and damping)")
            set_(self, "time_constants", None)
            set_(self, "natural_period", _positive("natural_period", natural_period))
            z = require_finite("damping", damping)
            if not z > 0.0:
                raise ParameterError(f"damping: must be > 0, got {damping!r}")
            set_(self, "damping", z)

    @property
    def gain(self) -> float:
        """The steady-state gain k."""
        return self.k

    def ratio_time_constant(self) -> float | None:
        """tau1, the larger lag (tau0 for a natural period and damping)."""
        if self.time_constants is not None:
            return self.time_constants[0]
        return self.natural_period

    @property
    def underdamped(self) -> bool:
        """True for complex poles (damping < 1)."""
        return self.damping is not None and self.damping < 1.0

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) of G0, descending powers of s."""
        if self.time_constants is not None:
            t1, t2 = self.time_constants
            return np.array([self.k]), np.array([t1 * t2, t1 + t2, 1.0])
        t0, z = self.natural_period, self.damping
        assert t0 is not None and z is not None
        return np.array([self.k]), np.array([t0 * t0, 2.0 * z * t0, 1.0])

    def realisation(self) -> Realisation:
        """Two lags in cascade x1' = (-x1 + k w)/tau1, x2' = (-x2 + x1)/tau2, y = x2; or
        x1' = x2/tau0, x2' = (-x1 - 2 zeta x2 + k w)/tau0, y = x1."""
        if self.time_constants is not None:
            t1, t2 = self.time_constants
            return Realisation(A=np.array([[-1.0, 0.0], [1.0, -1.0]]), B=np.array([self.k, 0.0]),
                               C=np.array([0.0, 1.0]), D=0.0, T=np.array([t1, t2]))
        t0, z = self.natural_period, self.damping
        assert t0 is not None and z is not None
        return Realisation(A=np.array([[0.0, 1.0], [-1.0, -2.0 * z]]), B=np.array([0.0, self.k]),
                           C=np.array([1.0, 0.0]), D=0.0, T=np.array([t0, t0]))

    def _scaled(self, f: float) -> SOPTD:
        if self.time_constants is not None:
            t1, t2 = self.time_constants
            return SOPTD(self.k, (t1 * f, t2 * f), delay=self.theta * f)
        assert self.natural_period is not None
        return SOPTD(self.k, natural_period=self.natural_period * f, damping=self.damping,
                     delay=self.theta * f)

    def with_gain(self, k: float) -> SOPTD:
        if self.time_constants is not None:
            return SOPTD(k, self.time_constants, delay=self.theta)
        return SOPTD(k, natural_period=self.natural_period, damping=self.damping,
                     delay=self.theta)

    def readings(self) -> tuple[dict[str, float], ...]:
        """The fields with the two lags in either order (a box may span tau2 above tau1:
        the plant stores them largest first)."""
        out = self.fields()
        if self.time_constants is None:
            return (out,)
        swapped = dict(out)
        swapped["time_constants.0"], swapped["time_constants.1"] = (
            out["time_constants.1"], out["time_constants.0"])
        return (out, swapped)

    def to_config(self) -> dict[str, Any]:
        """The YAML mapping (``type: soptd``)."""
        out: dict[str, Any] = {"type": "soptd", "gain": self.k}
        if self.time_constants is not None:
            out["time_constants"] = list(self.time_constants)
        else:
            out["natural_period"] = self.natural_period
            out["damping"] = self.damping
        out["delay"] = self.theta
        return out

    def describe(self) -> str:
        """The transfer function in one line."""
        d = f" e^(-{_g(self.theta)} s)" if self.theta else ""
        if self.time_constants is not None:
            t1, t2 = self.time_constants
            return f"{_g(self.k)}{d}/(({_g(t1)} s + 1)({_g(t2)} s + 1))"
        t0, z = self.natural_period, self.damping
        assert t0 is not None and z is not None
        return f"{_g(self.k)}{d}/({_g(t0 * t0)} s^2 + {_g(2 * z * t0)} s + 1)"

    @classmethod
    def from_control(cls, G: Any, *, delay: float) -> SOPTD:
        """The SOPTD of a python-control second-order system with no zero (two real lags
        or a complex pair) and the dead time ``delay`` in s."""
        num, den = _control_polynomials(G, "SOPTD.from_control")
        if den.size != 3 or num.size != 1:
            raise ParameterError(f"G: must be second order with no zero, got degrees "
                                 f"{num.size - 1}/{den.size - 1}")
        _stable_or_integrating("G", den)
        if den[-1] == 0.0:
            raise ParameterError("G: has an integrator (a pole at s = 0); use IPTD")
        a2, a1, a0 = den / den[-1]
        k = float(num[0] / den[-1])
        disc = a1 * a1 - 4.0 * a2
        if disc >= 0.0:
            r = np.sqrt(disc)
            return cls(k, ((a1 + r) / 2.0, (a1 - r) / 2.0), delay=delay)
        t0 = math.sqrt(a2)
        return cls(k, natural_period=t0, damping=a1 / (2.0 * t0), delay=delay)


# ============================================================================ IPTD
@dataclass(frozen=True, init=False)
class IPTD(Plant):
    """An integrating-plus-time-delay process k e^(-theta s)/s, optionally with a lag,
    k e^(-theta s)/(s (tau s + 1)) (levels, some pressures).

    Parameters
    ----------
    gain : float
        The velocity gain k in 1/s (the output's slope per unit input), non-zero.
    delay : float
        theta >= 0 s.
    time_constant : float, optional
        A lag tau > 0 s in series with the integrator.

    Raises
    ------
    ParameterError
        One line naming the field.
    """

    k: float
    theta: float
    time_constant: float | None

    kind = "iptd"

    def __init__(self, gain: float, delay: float = 0.0, *,
                 time_constant: float | None = None) -> None:
        object.__setattr__(self, "k", _gain("gain", gain))
        object.__setattr__(self, "theta", _delay(delay))
        object.__setattr__(self, "time_constant", None if time_constant is None
                           else _positive("time_constant", time_constant))

    @property
    def gain(self) -> float:
        """The velocity gain k in 1/s."""
        return self.k

    @property
    def integrating(self) -> bool:
        return True

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) of G0: k/s or k/(tau s^2 + s)."""
        if self.time_constant is None:
            return np.array([self.k]), np.array([1.0, 0.0])
        return np.array([self.k]), np.array([self.time_constant, 1.0, 0.0])

    def realisation(self) -> Realisation:
        """x' = k w, y = x; with a lag x1' = (-x1 + k w)/tau, x2' = x1, y = x2."""
        if self.time_constant is None:
            return Realisation(A=np.zeros((1, 1)), B=np.array([self.k]), C=np.array([1.0]),
                               D=0.0, T=np.ones(1))
        return Realisation(A=np.array([[-1.0, 0.0], [1.0, 0.0]]), B=np.array([self.k, 0.0]),
                           C=np.array([0.0, 1.0]), D=0.0, T=np.array([self.time_constant, 1.0]))

    def _scaled(self, f: float) -> IPTD:
        return IPTD(self.k / f, self.theta * f, time_constant=None
                    if self.time_constant is None else self.time_constant * f)

    def with_gain(self, k: float) -> IPTD:
        return IPTD(k, self.theta, time_constant=self.time_constant)

    def to_config(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "iptd", "gain": self.k, "delay": self.theta}
        if self.time_constant is not None:
            out["time_constant"] = self.time_constant
        return out

    def describe(self) -> str:
        d = f" e^(-{_g(self.theta)} s)" if self.theta else ""
        lag = f"({_g(self.time_constant)} s + 1)" if self.time_constant is not None else ""
        return f"{_g(self.k)}{d}/(s{lag})" if lag else f"{_g(self.k)}{d}/s"

    @classmethod
    def from_control(cls, G: Any, *, delay: float) -> IPTD:
        """The IPTD of a python-control k/s or k/(s (tau s + 1))."""
        num, den = _control_polynomials(G, "IPTD.from_control")
        if num.size != 1 or den.size not in (2, 3) or den[-1] != 0.0:
            raise ParameterError("G: must be k/s or k/(s (tau s + 1)) (no zero, one pole "
                                 "at s = 0)")
        _stable_or_integrating("G", den)
        if den.size == 2:
            return cls(float(num[0] / den[0]), delay)
        return cls(float(num[0] / den[1]), delay, time_constant=float(den[0] / den[1]))


# ============================================================================ rational
@dataclass(frozen=True, init=False)
class RationalPlant(Plant):
    """Any proper rational plant with one input delay, num(s)/den(s) e^(-theta s).

    Parameters
    ----------
    num, den : sequence of float
        Coefficients in descending powers of s; deg num <= deg den (proper); den stable
        or with one root at s = 0 (an integrating plant); num(0) != 0 unless ... a zero
        at s = 0 is refused (no steady-state gain).
    delay : float
        theta >= 0 s.

    Raises
    ------
    ParameterError
        One line naming ``num``, ``den`` or ``delay``: not a list of finite numbers, a
        zero leading coefficient, not proper, an unstable pole (or a pole at 0 twice),
        a zero at s = 0 or a zero polynomial.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    theta: float

    kind = "tf"

    def __init__(self, num: Sequence[float] | np.ndarray, den: Sequence[float] | np.ndarray,
                 delay: float = 0.0) -> None:
        n = _coefficients("num", num)
        d = _coefficients("den", den)
        n = np.trim_zeros(n, "f")
        if n.size == 0:
            raise ParameterError("num: must not be all zeros (the plant would be G = 0)")
        if d[0] == 0.0:
            raise ParameterError("den: leading coefficient must be non-zero")
        if n.size > d.size:
            raise ParameterError(f"num: degree {n.size - 1} above den's degree {d.size - 1}; "
                                 "the plant must be proper")
        if d.size == 1:
            raise ParameterError("den: must have degree >= 1 (a plant with dynamics)")
        _stable_or_integrating("den", d)
        if n[-1] == 0.0:
            raise ParameterError("num: has a zero at s = 0 (no steady-state gain); optune "
                                 "needs num(0) != 0")
        object.__setattr__(self, "num", tuple(float(x) for x in n))
        object.__setattr__(self, "den", tuple(float(x) for x in d))
        object.__setattr__(self, "theta", _delay(delay))

    def rational(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.num), np.array(self.den)

    @property
    def k(self) -> float:
        """G0(0), or for an integrating plant the velocity gain lim s G0(s) (1/s)."""
        n, d = self.num, self.den
        return n[-1] / (d[-2] if d[-1] == 0.0 else d[-1])

    @property
    def gain(self) -> float:
        return self.k

    def realisation(self) -> Realisation:
        """A balanced controllable-canonical realisation (T = 1)."""
        return proper_realisation(np.array(self.num), np.array(self.den))

    def _scaled(self, f: float) -> RationalPlant:
        def scaled(c: tuple[float, ...]) -> list[float]:   # descending: c_i s^(n - i)
            n = len(c) - 1
            return [x * f ** (n - i) for i, x in enumerate(c)]

        return RationalPlant(scaled(self.num), scaled(self.den), self.theta * f)

    def with_gain(self, k: float) -> RationalPlant:
        """num times k/self.k (-1: each coefficient negated exactly)."""
        f = _gain("gain", k) / self.k
        return RationalPlant([x * f for x in self.num], self.den, self.theta)

    def to_config(self) -> dict[str, Any]:
        return {"type": "tf", "num": list(self.num), "den": list(self.den),
                "delay": self.theta}

    def describe(self) -> str:
        d = f" e^(-{_g(self.theta)} s)" if self.theta else ""
        return f"({_poly(self.num)}){d}/({_poly(self.den)})"

    @classmethod
    def from_control(cls, G: Any, *, delay: float) -> RationalPlant:
        """The plant of any python-control SISO continuous-time system and a delay in s."""
        num, den = _control_polynomials(G, "RationalPlant.from_control")
        return cls(num, den, delay)


def _poly(c: Sequence[float]) -> str:
    n = len(c) - 1
    terms = []
    for i, a in enumerate(c):
        p = n - i
        if a == 0.0:
            continue
        s = "" if p == 0 else ("s" if p == 1 else f"s^{p}")
        coef = _g(a) if (p == 0 or a != 1.0) else ""
        terms.append(f"{coef} {s}".strip() if coef and s else (coef or s))
    return " + ".join(terms).replace("+ -", "- ")


def _coefficients(name: str, value: Any) -> np.ndarray:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray) \
            or len(value) == 0:
        raise ParameterError(f"{name}: must be a list of coefficients (descending powers of "
                             f"s), got {value!r}")
    return np.array([require_finite(f"{name}.{i}", v) for i, v in enumerate(value)])


def _control_polynomials(G: Any, feature: str) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of a SISO continuous-time python-control system (leading zeros cut;
    :func:`optune.model.interop.siso_polynomials`), refusing G = 0."""
    from .interop import siso_polynomials

    num, den = siso_polynomials(G, feature)
    if not np.any(num != 0.0):
        raise ParameterError("G: must have a finite non-zero gain, got G = 0")
    return num, den


def is_plant(obj: object) -> TypeGuard[Plant]:
    """True for an instance of one of the plant classes."""
    return isinstance(obj, Plant)


def as_plant(plant: Any, *, delay: float | None = None) -> Plant:
    """``plant`` as one of the plant classes: a plant as it is; a python-control system
    with its dead time ``delay`` (s) as an :class:`FOPTD` when it is a first-order lag
    k/(tau s + 1), else as a :class:`RationalPlant`.

    Raises
    ------
    ParameterError
        If ``plant`` is neither, if ``delay`` is missing for a python-control plant, or
        if it is given with a plant class (which has its own theta).
    """
    from .interop import is_control_system

    if is_plant(plant):
        if delay is not None:
            raise ParameterError(f"delay: only for a python-control plant; the "
                                 f"{type(plant).__name__} has its own theta = "
                                 f"{plant.theta:g} s")
        return plant
    if is_control_system(plant):
        if delay is None:
            raise ParameterError("delay: a python-control plant carries no dead time: "
                                 "give delay=theta in s (0 for none)")
        num, den = _control_polynomials(plant, "tune")
        if num.size == 1 and den.size == 2 and den[-1] != 0.0:
            return FOPTD.from_control(plant, delay=delay)
        return RationalPlant.from_control(plant, delay=delay)
    raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant (or a "
                         f"python-control TransferFunction with delay=), got "
                         f"{type(plant).__name__}")


def plant_kind(plant: Plant) -> str:
    """The YAML ``type`` of ``plant`` ("foptd", "soptd", "iptd" or "tf"): its
    :attr:`~Plant.kind`."""
    return plant.kind


@functools.lru_cache(maxsize=256)
def _time_scales(plant: Plant) -> tuple[float, float]:
    """:meth:`Plant.time_scales` from the roots of G0 (cached: plants are frozen values)."""
    roots = np.concatenate([plant.poles(), plant.zeros()])
    roots = roots[np.abs(roots) > 0.0]
    if roots.size == 0:
        s = plant.theta if plant.theta > 0.0 else 1.0
        return s, s
    tc = 1.0 / np.abs(roots)
    return float(np.min(tc)), float(np.max(tc))


def time_scales(plant: Plant) -> tuple[float, float]:
    """(fast, slow) time constants of ``plant`` in s: :meth:`Plant.time_scales`."""
    return plant.time_scales()


def default_horizon(plant: Plant) -> float:
    """The settling horizon of ``plant`` in s: :meth:`Plant.default_horizon`."""
    return plant.default_horizon()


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

    if isinstance(plant, FOPTD):   # the FOPTD-only entry point (the fits, the rules)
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


# ============================================================================ boxes, catalogue
def _family_words(p: Plant) -> str:
    """``order 2, not integrating, no feedthrough`` (:meth:`Plant.family`)."""
    _, order, integrating, feedthrough = p.family()
    return (f"order {order}, {'integrating' if integrating else 'not integrating'}, "
            f"{'a' if feedthrough else 'no'} feedthrough")


#: The parameters an FOPTD's box spans, in its attribute names (:attr:`PlantBox.axes`).
AXES: tuple[str, ...] = ("k", "tau", "theta")
#: The FOPTD's box keywords (its attribute names) and their field paths.
_FOPTD_AXES: dict[str, str] = {"k": "gain", "tau": "time_constant", "theta": "delay"}


@dataclass(frozen=True, init=False)
class PlantBox:
    """A box of plants of one class: each numeric field (:meth:`Plant.fields`) in a closed
    interval around a nominal plant.

    Parameters
    ----------
    nominal : Plant
        The plant the box is built around (inside it): an FOPTD, SOPTD (either
        parametrisation), IPTD or RationalPlant.
    k, tau, theta : (float, float), optional
        An FOPTD's intervals by its attribute names (seconds for tau and theta).
    ranges : mapping, optional
        (lo, hi) by field path (``gain``, ``time_constants.0``, ``num.1``, ``delay``);
        a field not given is certain.

    Raises
    ------
    ParameterError
        One line naming the field (by its :meth:`Plant.field_symbol`): a path that is not
        a field of the nominal's class (the message lists them), a reversed interval, one
        that does not contain the nominal value or whose end leaves the class (a lag
        <= 0, a delay < 0), one across 0 where 0 is not allowed (a zero gain), or a
        corner of the box that leaves the nominal's class or family (an unstable or
        differently integrating transfer function, another order; named by its fields).

    Notes
    -----
    Overshoot, M_s and the criteria are not monotone in the fields: the vertices of a box
    do not bound its interior. :meth:`grid` and :meth:`at` serve the searches of its
    interior (:mod:`optune.analysis.robust`). Every plant of the box is of the nominal's
    class when its corners are: each field of the FOPTD, SOPTD and IPTD has an interval
    rule (> 0, >= 0, non-zero: one sign), and a family of interval polynomials is stable
    when its four Kharitonov polynomials are [1]_, which are corners of the box.

    References
    ----------
    .. [1] V. L. Kharitonov, "Asymptotic stability of an equilibrium position of a family
           of systems of linear differential equations", Differential Equations 14 (1979)
           1483-1485.
    """

    nominal: Plant
    intervals: tuple[tuple[str, float, float], ...]

    def __init__(self, nominal: Plant, k: Sequence[float] | None = None,
                 tau: Sequence[float] | None = None, theta: Sequence[float] | None = None,
                 *, ranges: Mapping[str, Sequence[float]] | None = None,
                 names: Callable[[str | None], str] | None = None) -> None:
        if not isinstance(nominal, Plant):
            raise ParameterError(f"nominal: must be a plant, got {type(nominal).__name__}")
        given: dict[str, Sequence[float]] = dict(ranges or {})
        for name, value in (("k", k), ("tau", tau), ("theta", theta)):
            if value is not None:
                given[_FOPTD_AXES[name]] = value
        x = nominal.fields()
        for path in given:
            if path not in x:
                raise ParameterError(f"{nominal.field_symbol(path)}: not a numeric field of "
                                     f"type {nominal.kind}; the fields are {', '.join(x)}")
        out = []
        for path, x0 in x.items():
            sym = nominal.field_symbol(path)
            pair = given.get(path, (x0, x0))
            lo, hi = (require_finite(f"{sym} interval", v) for v in pair)
            if not lo <= hi:
                raise ParameterError(f"{sym}: interval must have lo <= hi, got [{lo}, {hi}]")
            if not lo <= x0 <= hi:
                raise ParameterError(
                    f"{sym}: interval [{lo:g}, {hi:g}] must contain the nominal {x0:g}")
            out.append((path, lo, hi))
        object.__setattr__(self, "nominal", nominal)
        object.__setattr__(self, "intervals", tuple(out))
        self._check_family(names or (lambda path: "box" if path is None
                                     else nominal.field_symbol(path)))

    def _check_family(self, names: Callable[[str | None], str]) -> None:
        """Each end of each interval, a 0 inside one, and every corner: a plant of the
        nominal's class and family (:meth:`Plant.family`) with the nominal's gain sign
        (``names``: a field's name in messages, None the box's)."""
        nominal = self.nominal
        family = nominal.family()
        sign = math.copysign(1.0, nominal.k)

        def build(values: dict[str, float]) -> Plant:
            return nominal.with_fields(values)

        for path, lo, hi in self.intervals:
            if lo == hi:
                continue
            sym = names(path)
            for end, v in (("lo", lo), ("hi", hi)):
                try:
                    build({path: v})
                except ParameterError as exc:
                    raise ParameterError(f"{sym}: the range [{lo:g}, {hi:g}] leaves type "
                                         f"{nominal.kind} at {end} = {v:g} ({exc})") from None
            if lo < 0.0 < hi:
                try:
                    zero = build({path: 0.0})
                except ParameterError as exc:
                    raise ParameterError(f"{sym}: the range [{lo:g}, {hi:g}] must not contain "
                                         f"0 ({exc})") from None
                if zero.family() != family or math.copysign(1.0, zero.k) != sign:
                    raise ParameterError(f"{sym}: the range [{lo:g}, {hi:g}] must not contain "
                                         f"0 (the plant there is {zero.describe()})")
        for corner in itertools.product(*(((p, lo), (p, hi)) if lo < hi else ((p, lo),)
                                          for p, lo, hi in self.intervals)):
            values = dict(corner)
            where = ", ".join(f"{p} = {v:g}" for p, v in corner
                              if self.interval(p)[0] < self.interval(p)[1])
            try:
                q = build(values)
            except ParameterError as exc:
                raise ParameterError(f"{names(None)}: the corner {where} is not a plant of type "
                                     f"{nominal.kind} ({exc})") from None
            if q.family() != family:
                raise ParameterError(f"{names(None)}: the corner {where} leaves the "
                                     "nominal's family "
                                     f"({q.describe()}: {_family_words(q)}; the nominal: "
                                     f"{_family_words(nominal)})")
            if math.copysign(1.0, q.k) != sign:
                raise ParameterError(f"{names(None)}: the corner {where} has the gain "
                                     f"{q.k:g}, of the "
                                     "other sign than the nominal's (the loop would change "
                                     "sign)")

    def interval(self, path: str) -> tuple[float, float]:
        """(lo, hi) of the field ``path``."""
        for p, lo, hi in self.intervals:
            if p == path:
                return (lo, hi)
        raise ParameterError(f"{path}: not a numeric field of type {self.nominal.kind}")

    @property
    def k(self) -> tuple[float, float]:
        """The gain's interval."""
        return self.interval("gain")

    @property
    def theta(self) -> tuple[float, float]:
        """The delay's interval (s)."""
        return self.interval("delay")

    @property
    def tau(self) -> tuple[float, float]:
        """An FOPTD's (or an IPTD's lag's) time constant interval (s)."""
        return self.interval("time_constant")

    @property
    def uncertain(self) -> tuple[str, ...]:
        """The field paths with lo < hi, in the plant's field order."""
        return tuple(p for p, lo, hi in self.intervals if lo < hi)

    @property
    def axes(self) -> tuple[str, ...]:
        """The uncertain fields by their symbols (an FOPTD's in the order k, tau, theta)."""
        return tuple(self.nominal.field_symbol(p) for p in self.uncertain)

    def at(self, u: Sequence[float] | np.ndarray) -> Plant:
        """The plant at unit coordinates ``u`` (one in [0, 1] per uncertain field)."""
        values = {}
        for path, ua in zip(self.uncertain, u, strict=True):
            lo, hi = self.interval(path)
            values[path] = lo + min(max(float(ua), 0.0), 1.0) * (hi - lo)
        return self.nominal.with_fields(values)

    def unit(self, plant: Plant) -> tuple[float, ...]:
        """The unit coordinates of ``plant`` (inverse of :meth:`at`; of the reading of
        its fields inside the box, :meth:`Plant.readings`)."""
        found: tuple[float, ...] | None = None
        for reading in plant.readings():
            out = []
            inside = True
            for path, lo, hi in self.intervals:
                if lo < hi:
                    out.append((reading[path] - lo) / (hi - lo))
                    inside = inside and -1e-9 <= out[-1] <= 1.0 + 1e-9
                else:
                    inside = inside and abs(reading[path] - lo) <= 1e-9 * max(1.0, abs(lo))
            if inside:
                return tuple(out)
            found = tuple(out) if found is None else found
        assert found is not None
        return found

    def vertices(self) -> tuple[Plant, ...]:
        """The 2^n corners (n uncertain fields)."""
        return tuple(self.at(u) for u in itertools.product((0.0, 1.0),
                                                           repeat=len(self.uncertain)))

    def centre(self) -> Plant:
        """The plant at the middle of every interval (the nominal one if it is centred)."""
        return self.at([0.5] * len(self.uncertain))

    def grid(self, n: int) -> tuple[Plant, ...]:
        """The n^m plants of a regular grid with ``n`` points per uncertain field (the
        vertices included)."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 2:
            raise ParameterError(f"n: must be an integer >= 2, got {n!r}")
        ticks = [i / (n - 1) for i in range(n)]
        return tuple(self.at(u) for u in itertools.product(ticks, repeat=len(self.uncertain)))

    def as_dict(self) -> dict[str, Any]:
        """Every field's [lo, hi] by its path, and ``uncertain``: the uncertain paths."""
        out: dict[str, Any] = {p: [lo, hi] for p, lo, hi in self.intervals}
        out["uncertain"] = list(self.uncertain)
        return out

    @staticmethod
    def serves(plant: object) -> TypeGuard[Plant]:
        """True if boxes (and so robust tuning) are defined for ``plant``'s class: every
        plant class (its :meth:`Plant.fields`); the one place that says so."""
        return isinstance(plant, Plant)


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
