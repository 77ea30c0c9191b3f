"""Skogestad's half rule: any plant of :mod:`optune.model.plants` reduced to an FOPTD or an
SOPTD (a stable plant) or to an IPTD (an integrating plant), for the classic tuning rules.

The plant is written in Skogestad's form [1]_ (sec. 3)

    G(s) = k prod_j (-T_j^inv s + 1) prod_l (T_l s + 1) / prod_i (tau_i s + 1)  e^(-theta_0 s)

(an integrating plant has one more factor 1/s and k its velocity gain). Then, with the
lags sorted largest first:

* LHP zeros (T_l s + 1) are cancelled first, each against a neighbouring lag by his
  rules T1, T1a, T1b, T2, T3 (eq. (10) of [1]_, see :func:`cancel_zero`);
* first order (his eq. (8)):  tau1 = tau_1 + tau_2/2,
  theta = theta_0 + tau_2/2 + sum_{i>=3} tau_i + sum_j T_j^inv;
* second order (eq. (9)):  tau1 = tau_1,  tau2 = tau_2 + tau_3/2,
  theta = theta_0 + tau_3/2 + sum_{i>=4} tau_i + sum_j T_j^inv.

(The paper's sampling-period term h/2 is 0 here: optune's controllers are continuous.)

optune's choices where the paper says nothing (each named in the description a
:class:`Reduction` carries):

* **Integrating plants.** Skogestad obtains his integrating rules from the FOPTD as
  tau_1 -> infinity with k' = k/tau_1 [1]_ (sec. 4); optune reduces the same way: the
  integrator is the largest lag, so the first real lag is the "second" one of the half
  rule. Order 1 gives k' e^(-theta s)/s with theta = theta_0 + tau_1/2 + the rest (half
  of the largest lag goes to tau_1 = infinity, where it changes nothing); order 2 keeps
  one lag, tau = tau_1 + tau_2/2. An LHP zero is never cancelled against the integrator
  (that would turn the model stable): a zero with no real lag left is refused.
* **Complex pole pairs** tau0^2 s^2 + 2 zeta tau0 s + 1 (zeta < 1): the half rule is for
  real lags. A pair counts as two lags zeta tau0 each (the same first moment, 2 zeta
  tau0: the pair's mean delay). For order 2 a pair that is the slowest dynamics (tau0 at
  least every real lag's time constant) is kept as an underdamped SOPTD instead, and the
  other lags and inverse-response time constants go to theta whole (the pair has no tau2
  to take the half rule's other half; this errs towards more delay).
* **Complex zero pairs** count the same way as two numerator time constants zeta tau
  each (inverse response when in the right half-plane); zeros on the imaginary axis
  (zeta = 0) are dropped.
* **Which lag a zero meets** (eq. (10) leaves it open): zeros in decreasing T0, each
  against the smallest lag >= T0 not yet used, else the largest smaller one.
* **theta in eq. (10)** is the final model's effective delay, which depends on the
  cancellations: optune iterates (the first pass with theta = infinity, i.e. plain
  cancellation) until theta repeats; a 2-cycle keeps the larger theta.
* **Biproper plants** (D != 0) are reduced the same way: every zero goes through
  eq. (10), so the model is strictly proper and the feedthrough D survives only in the
  gain factors of rules T1/T1a/T2.

An FOPTD reduces to itself; an SOPTD, and an IPTD, to themselves at order 2 (and an
IPTD without a lag, or an SOPTD-shaped tf, wherever nothing needs approximating).

References
----------
.. [1] S. Skogestad, "Simple analytic rules for model reduction and PID controller
       tuning", J. Process Control 13 (2003) 291-309, sec. 3 (the half rule, eqs. (8)-(9);
       LHP zeros, eq. (10), rules T1-T3) and sec. 4 (integrating processes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral
from typing import TypeGuard

import numpy as np

from ..errors import ParameterError
from .forms import TIME_UNITS
from .plants import FOPTD, IPTD, SOPTD, Plant, RationalPlant, is_plant

__all__ = ["Model", "Reduction", "cancel_zero", "half_rule", "half_rule_reduction"]

#: What the half rule gives: a stable plant's FOPTD or SOPTD, an integrating plant's IPTD.
Model = FOPTD | SOPTD | IPTD

#: A root whose imaginary part is within this fraction of its modulus counts as real (a
#: repeated real root comes out of numpy.roots split by about eps^(1/m); the pair it
#: would make has zeta > 1 - 5e-9).
_REAL_TOL = 1e-4
#: Passes of the theta iteration of eq. (10).
_MAX_PASSES = 20


def _g(x: float) -> str:
    return f"{x:.4g}"


@dataclass(frozen=True)
class Reduction:
    """The half-rule model of a plant and how it was obtained.

    Attributes
    ----------
    plant : Plant
        The plant reduced.
    order : int
        The order asked for (1 or 2); the model has at most this many lags.
    model : FOPTD, SOPTD or IPTD
        The reduced model (``plant`` itself when it already has that form).
    steps : tuple of str
        What was done, one short sentence each (the description's parts).
    exact : bool
        True when nothing was approximated (the model is the plant).
    time_unit : {"s", "min", "h"}
        The unit the plant's times are in (the problem's ``units.time``), as the steps
        name it.
    """

    plant: Plant
    order: int
    model: Model
    steps: tuple[str, ...] = field(default=())
    exact: bool = False
    time_unit: str = "s"

    @property
    def description(self) -> str:
        """One line: ``half rule: <steps>`` (e.g. ``tau1 = 6 + 2/2 = 7 s; theta = 1 + 2/2
        = 2 s``), or that the plant already has the model's form."""
        if self.exact:
            return f"half rule: none needed, {self.model.describe()}"
        return "half rule: " + "; ".join(self.steps) + f" -> {self.model.describe()}"


# ============================================================================ factors
@dataclass
class _Factors:
    """G0 in Skogestad's factors (mutable working copy)."""

    k: float
    theta0: float
    integrating: bool
    lags: list[float]                       # real lags tau_i > 0 (s)
    pairs: list[tuple[float, float]]        # complex pole pairs (tau0, zeta), zeta < 1
    inverse: list[float]                    # inverse-response time constants T^inv > 0
    leads: list[float]                      # LHP zero time constants T0 > 0
    notes: list[str]
    unit: str = "s"                         # the unit of the times, as the text names it


def _pair(r: complex) -> tuple[float, float]:
    """(tau0, zeta) of the quadratic factor with roots r, conj(r)."""
    m = abs(r)
    return 1.0 / m, -r.real / m


def _factors(plant: Plant, unit: str = "s") -> _Factors:
    """Skogestad's factors of ``plant`` (closed forms for the named classes, roots for a
    RationalPlant); ``unit`` names its times in the notes."""
    if isinstance(plant, SOPTD):
        if plant.time_constants is not None:
            lags, pairs = list(plant.time_constants), []
        else:
            t0, z = plant.natural_period, plant.damping
            assert t0 is not None and z is not None
            if z < 1.0:
                lags, pairs = [], [(t0, z)]
            else:
                r = math.sqrt(z * z - 1.0)
                lags, pairs = [t0 * (z + r), t0 * (z - r)], []
        return _Factors(plant.k, plant.theta, False, lags, pairs, [], [], [], unit)
    if isinstance(plant, IPTD):
        lags = [] if plant.time_constant is None else [plant.time_constant]
        return _Factors(plant.k, plant.theta, True, lags, [], [], [], [], unit)
    if not is_plant(plant):
        raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, "
                             f"got {type(plant).__name__}")
    num, den = plant.rational()   # a RationalPlant (an FOPTD is its own model: _already)
    integrating = bool(den[-1] == 0.0)
    if integrating:
        den = den[:-1]
    f = _Factors(plant.k, plant.theta, integrating, [], [], [], [], [], unit)
    for p in (np.roots(den) if den.size > 1 else ()):
        if abs(p.imag) <= _REAL_TOL * abs(p):
            f.lags.append(-1.0 / p.real)
        elif p.imag > 0.0:
            f.pairs.append(_pair(complex(p)))
    num = np.trim_zeros(num, "f")
    for z in (np.roots(num) if num.size > 1 else ()):
        if abs(z.imag) <= _REAL_TOL * abs(z):
            (f.leads if z.real < 0.0 else f.inverse).append(1.0 / abs(z.real))
        elif z.imag > 0.0:
            tz, zeta = _pair(complex(z))
            if zeta == 0.0:
                f.notes.append(f"zeros +-{_g(1.0 / tz)}j on the imaginary axis dropped")
                continue
            T = abs(zeta) * tz
            (f.leads if zeta > 0.0 else f.inverse).extend([T, T])
            kind = "LHP" if zeta > 0.0 else "RHP"
            f.notes.append(f"{kind} zero pair tau = {_g(tz)} {unit}, zeta = {_g(abs(zeta))} "
                           f"as two zeros {_g(T)} {unit} (optune's approximation)")
    if f.inverse:
        f.notes.append("inverse response " + " + ".join(_g(T) for T in sorted(
            f.inverse, reverse=True)) + f" {unit} to theta")
    return f


# ============================================================================ eq. (10)
def cancel_zero(T0: float, tau0: float, theta: float) -> tuple[str, float, float | None]:
    """Skogestad's approximation of (T0 s + 1)/(tau0 s + 1) for an effective delay theta.

    ===========================  ======================================  =====
    case                         approximation                           rule
    ===========================  ======================================  =====
    T0 >= tau0 >= theta          T0/tau0                                 T1
    T0 >= theta >= tau0          T0/theta                                T1a
    theta >= T0 >= tau0          1                                       T1b
    tau0 >= T0 >= 5 theta        T0/tau0                                 T2
    tau~0 = min(tau0, 5 theta)   (tau~0/tau0) / ((tau~0 - T0) s + 1)     T3
    >= T0
    ===========================  ======================================  =====

    Parameters
    ----------
    T0 : float
        The numerator (LHP zero) time constant in s, > 0.
    tau0 : float
        The denominator lag it meets, in s, > 0.
    theta : float
        The effective delay of the final model in s (``inf``: plain cancellation).

    Returns
    -------
    (str, float, float or None)
        The rule's name, the gain factor and the lag that replaces tau0 (None: none).

    References
    ----------
    .. [1] Skogestad (2003), sec. 3.2, eq. (10).
    """
    if tau0 >= T0:
        if T0 >= 5.0 * theta:
            return "T2", T0 / tau0, None
        tt = min(tau0, 5.0 * theta)
        lag = tt - T0
        return "T3", tt / tau0, (lag if lag > 0.0 else None)
    if tau0 >= theta:
        return "T1", T0 / tau0, None
    if T0 >= theta:
        return "T1a", T0 / theta, None
    return "T1b", 1.0, None


def _cancel(f: _Factors, lags: list[float], theta: float
            ) -> tuple[float, list[float], list[str]]:
    """Every LHP zero of ``f`` against ``lags`` by eq. (10): (gain factor, lags left,
    what was done)."""
    lags = list(lags)
    gain, said = 1.0, []
    for T0 in sorted(f.leads, reverse=True):
        if not lags:
            raise ParameterError(
                f"plant: half rule: the LHP zero ({_g(T0)} s + 1) has no lag left to be "
                "cancelled against (optune never cancels a zero against the integrator)")
        larger = [t for t in lags if t >= T0]
        tau0 = min(larger) if larger else max(lags)
        lags.remove(tau0)
        rule, factor, lag = cancel_zero(T0, tau0, theta)
        gain *= factor
        new = "1" if factor == 1.0 else _g(factor)
        if lag is not None:
            lags.append(lag)
            new = f"{new}/({_g(lag)} s + 1)" if factor != 1.0 else f"1/({_g(lag)} s + 1)"
        said.append(f"({_g(T0)} s + 1)/({_g(tau0)} s + 1) ~ {new} (rule {rule})")
    return gain, lags, said


# ============================================================================ the rule
def _check_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, Integral) or order not in (1, 2):
        raise ParameterError(f"order: must be 1 or 2, got {order!r}")
    return int(order)


def _sum_text(theta0: float, half: float | None, whole: list[float]) -> str:
    terms = [_g(theta0)] if theta0 > 0.0 or (half is None and not whole) else []
    if half is not None:
        terms.append(f"{_g(half)}/2")
    terms += [_g(x) for x in whole]
    return " + ".join(terms)


def _reduce_once(f: _Factors, order: int, theta_guess: float, keep_pair: bool
                 ) -> tuple[Model, float, list[str], bool]:
    """One pass: cancel the zeros with ``theta_guess``, then the half rule. Returns
    (model, its theta, steps, exact)."""
    steps: list[str] = list(f.notes)
    u = f.unit
    lags = list(f.lags)
    pairs = sorted(f.pairs, reverse=True)
    kept = pairs.pop(0) if keep_pair else None
    for t0, z in pairs:
        lags += [z * t0, z * t0]
        steps.append(f"pole pair tau0 = {_g(t0)} {u}, zeta = {_g(z)} as two lags zeta tau0 = "
                     f"{_g(z * t0)} {u} (optune's approximation: same 2 zeta tau0)")
    gain, lags, said = _cancel(f, lags, theta_guess)
    steps += said
    lags.sort(reverse=True)
    k = f.k * gain
    inv = sorted(f.inverse, reverse=True)
    exact = not (f.notes or pairs or f.leads)
    if kept is not None:
        theta = f.theta0 + sum(lags) + sum(inv)
        if lags or inv:
            exact = False
            steps.append(f"theta = {_sum_text(f.theta0, None, lags + inv)} = {_g(theta)} {u} "
                         "(the pole pair kept: the other lags go to theta whole)")
        return (SOPTD(k, natural_period=kept[0], damping=kept[1], delay=theta), theta,
                steps, exact)
    # the integrator is the largest lag (tau_1 = infinity): one real lag fewer is kept
    keep = order - 1 if f.integrating else order
    if not f.integrating and not lags:
        raise ParameterError("plant: half rule: no lag is left after the zeros' "
                             "cancellation (nearly a static gain with delay): no FOPTD model")
    kept_lags = lags[:keep]
    half = lags[keep] if len(lags) > keep else None
    whole = lags[keep + 1:] + inv
    theta = f.theta0 + (half / 2.0 if half is not None else 0.0) + sum(whole)
    if half is not None or whole:
        exact = False
    if half is not None and kept_lags:
        last = kept_lags[-1] + half / 2.0
        name = f"tau{len(kept_lags)}" if not f.integrating else "tau"
        steps.append(f"{name} = {_g(kept_lags[-1])} + {_g(half)}/2 = {_g(last)} {u}")
        kept_lags[-1] = last
    elif half is not None and f.integrating:
        steps.append(f"the integrator is the largest lag: {_g(half)}/2 {u} of the lag "
                     f"{_g(half)} {u} to theta")
    if half is not None or whole:
        steps.append(f"theta = {_sum_text(f.theta0, half, whole)} = {_g(theta)} {u}")
    if f.integrating:
        model: Model = IPTD(k, theta, time_constant=kept_lags[0] if kept_lags else None)
    elif len(kept_lags) == 2:
        model = SOPTD(k, (kept_lags[0], kept_lags[1]), delay=theta)
    else:
        model = FOPTD(k=k, tau=kept_lags[0], theta=theta)
    return model, theta, steps, exact


def _already(plant: Plant, order: int) -> TypeGuard[Model]:
    """True when ``plant`` already has the form of its order-``order`` model."""
    # a named class's model of order n is itself when it has at most n lags (FOPTD,
    # k/s: 1; SOPTD, k/(s (tau s + 1)): 2); a RationalPlant is always reduced
    return not isinstance(plant, RationalPlant) and plant.order <= order


def half_rule_reduction(plant: Plant, order: int = 1, *, time_unit: str = "s") -> Reduction:
    """Skogestad's half-rule reduction of ``plant`` with its description.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    order : {1, 2}
        1: an FOPTD (an integrating plant: k' e^(-theta s)/s); 2: an SOPTD with two real
        lags or, for a dominant complex pair, an underdamped one (an integrating plant:
        k' e^(-theta s)/(s (tau s + 1))). A plant with fewer lags gives fewer.
    time_unit : {"s", "min", "h"}
        The unit of the plant's times (the problem's ``units.time``,
        :attr:`optune.TuneSpec.time_unit`): the description names it (the rule itself is
        time-scale invariant).

    Returns
    -------
    Reduction
        ``.model`` and ``.description`` (e.g. ``half rule: tau1 = 6 + 2/2 = 7 s;
        theta = 1 + 2/2 = 2 s -> 1 e^(-2 s)/(7 s + 1)``).

    Raises
    ------
    ParameterError
        For an order other than 1, 2; a time unit other than s, min, h; a plant that is
        none of optune's classes; a zero
        of an integrating plant with no lag to cancel against, or a stable plant with no
        lag left after its zeros' cancellation.

    References
    ----------
    .. [1] Skogestad (2003), sec. 3, eqs. (8)-(10); see the module docstring for
           optune's choices beyond the paper.
    """
    order = _check_order(order)
    if time_unit not in TIME_UNITS:
        raise ParameterError(f"time_unit: must be one of {', '.join(TIME_UNITS)}, "
                             f"got {time_unit!r}")
    if not is_plant(plant):
        raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, "
                             f"got {type(plant).__name__}")
    if _already(plant, order):
        return Reduction(plant=plant, order=order, model=plant, exact=True,
                         time_unit=time_unit)
    f = _factors(plant, time_unit)
    keep_pair = (order == 2 and not f.integrating and bool(f.pairs)
                 and max(t for t, _ in f.pairs) >= max(f.lags, default=0.0))
    if keep_pair:
        try:
            _cancel(f, list(f.lags) + [z * t for t, z in sorted(f.pairs, reverse=True)[1:]
                                      for _ in (0, 1)], math.inf)
        except ParameterError:
            keep_pair = False      # a zero needs the pair's lags: count the pair as lags
    theta, seen = math.inf, []
    for _ in range(_MAX_PASSES):
        result = _reduce_once(f, order, theta, keep_pair)
        if not f.leads or result[1] == theta:
            break
        seen.append(result)
        if len(seen) >= 3 and seen[-3][1] == result[1]:       # a 2-cycle
            result = max(seen[-2:], key=lambda r: r[1])
            break
        theta = result[1]
    model, _, steps, exact = result
    return Reduction(plant=plant, order=order, model=model, steps=tuple(steps), exact=exact,
                     time_unit=time_unit)


def half_rule(plant: Plant, order: int = 1) -> Model:
    """The half-rule model of ``plant`` (:func:`half_rule_reduction`'s ``.model``).

    ``half_rule(SOPTD(1, (6, 2), delay=1))`` is FOPTD(1, 7, 2) (tau1 = 6 + 2/2,
    theta = 1 + 2/2); with ``order=2`` the SOPTD itself.
    """
    return half_rule_reduction(plant, order).model
