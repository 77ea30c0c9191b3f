"""Classical tuning rules, each returning a :class:`~optune.model.controller.PID`: the FOPTD
rules, SIMC for every model class, and what each rule does for every plant class.

Plant G(s) = k e^(-theta s)/(tau s + 1); the rules' own symbols are K = k, T = tau,
L = theta and r = theta/tau. Every rule is a small pure function; the registry
:data:`BASELINE_RULES` names them (the names of ``baselines:`` in a config) and says
which controller structures each can serve.

Conventions
-----------
* Gains come back in the parallel form kp, ki = Kc/Ti, kd = Kc Td with an ideal
  derivative (``tf = 0``); :func:`baseline` and :func:`baselines_for` apply a run's
  derivative filter afterwards.
* Reverse-acting plants (k < 0): every rule is evaluated for |k| and all gains take the
  sign of 1/k. C -> -C with k -> -k leaves the loop unchanged, so this is exact for every
  rule (and it avoids the ultimate point of a reverse-acting loop lying at negative K).
* A rule that cannot be evaluated for a plant (no ultimate point when theta = 0, a
  correlation giving Ti <= 0 far outside its range, ...) raises
  :class:`~optune.errors.ParameterError`.

Rules and what they serve
-------------------------
=============  ===========================================  ===================
name           rule                                         structures
=============  ===========================================  ===================
zn-pade        Z-N ultimate cycle, k_u/T_u of Padé loop     p, pi, pd (P), pid
zn-exact       Z-N ultimate cycle, exact ultimate point     p, pi, pd (P), pid
imc            IMC-PI, Taylor delay (Rivera et al. 1986)    pi, pid (as PI)
simc-tight     SIMC-PI, tau_c = theta                       pi, pid (as PI)
simc-smooth    SIMC-PI, tau_c = 1.5 theta                   pi, pid (as PI)
simc-pid       improved SIMC PID (Grimholt-Skogestad 2018)  pid
amigo          AMIGO (Åström-Hägglund 2004)                 pi, pid
cohen-coon     Cohen-Coon (1953)                            pi, pid
tyreus-luyben  Tyreus-Luyben (1992), exact ultimate point   pi, pid
itae-rovira    ITAE setpoint (Rovira et al. 1969)           pi, pid
itae-lopez     ITAE load (Lopez et al. 1967)                pi, pid
=============  ===========================================  ===================

A rule serves a structure when it produces that structure or a sub-structure of it:
a PI rule serves a PID loop (kd = 0), the P row of the Z-N table serves P and PD loops.
No rule here has a PD row.

Plants that are not an FOPTD
----------------------------
The registry's rules take any plant of :mod:`optune.model.plants` (SOPTD, IPTD,
RationalPlant); the row's name says when a rule ran on the plant's half-rule model
(:func:`optune.model.reduction.half_rule_reduction`, Skogestad 2003 sec. 3) rather than
on the plant: ``"imc (half rule)"``. An FOPTD plant is unchanged in every respect.

=============  ==================================  ===================================
name           stable plant (SOPTD, tf)            integrating plant (IPTD, tf)
=============  ==================================  ===================================
zn-pade        Routh on the plant's Padé(1) loop   the same
zn-exact       exact ultimate point of G(jw)       the same
tyreus-luyben  exact ultimate point of G(jw)       the same (the rule's own class)
simc-tight     SIMC PI on the order-1 half rule    SIMC integrating PI, order-1 half rule
simc-smooth    the same, tau_c = 1.5 theta         the same, tau_c = 1.5 theta
simc-pid       SIMC PID on the order-2 half rule   SIMC PID for k'/(s (tau2 s + 1)) on
               (SOPTD: tauD = tau2; one lag: the   the order-2 half rule; none for
               improved SIMC PID of the FOPTD)     k' e^(-theta s)/s (SIMC: PI only)
imc            the FOPTD rule on the order-1       none: an FOPTD rule, and an
               half-rule FOPTD, "(half rule)"      integrating plant has no FOPTD model
amigo          as imc                              none (as imc)
cohen-coon     as imc                              none (as imc)
itae-rovira    as imc                              none (as imc)
itae-lopez     as imc                              none (as imc)
=============  ==================================  ===================================

tau_c = theta (tight) is the model's effective delay. A half-rule model that is the plant
itself (an SOPTD at order 2, an IPTD without a lag) keeps the rule's plain name.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import lru_cache

from ..analysis.frequency import UltimatePoint, ultimate_point
from ..errors import ParameterError, require_finite
from ..model.controller import PID, Structure
from ..model.loop import p_gain_stability_interval
from ..model.pade import check_order
from ..model.plants import FOPTD, IPTD, SOPTD, Plant, as_foptd, is_plant
from ..model.reduction import Model, half_rule_reduction

__all__ = [
    "BASELINE_RULES",
    "BaselineRule",
    "HALF_RULE",
    "amigo",
    "applicable",
    "baseline",
    "baseline_skips",
    "baselines_for",
    "cohen_coon",
    "imc_pi",
    "itae_lopez",
    "itae_rovira",
    "simc",
    "simc_pi",
    "simc_pid",
    "simc_smooth",
    "simc_tight",
    "tyreus_luyben",
    "zn_exact",
    "zn_pade",
]


# ----------------------------------------------------------------------------- helpers
def _abs_plant(plant: FOPTD) -> FOPTD:
    if not isinstance(plant, FOPTD):   # the FOPTD rules' guard
        raise ParameterError(f"plant: must be an FOPTD (for another plant use its "
                             f"half_rule model), got {type(plant).__name__}")
    return plant if plant.k > 0 else plant.with_gain(-plant.k)


def _abs_any(plant: Plant) -> Plant:
    """``plant`` with the gain |k| (any plant class; :meth:`~optune.model.Plant.with_gain`)."""
    if not is_plant(plant):
        raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, "
                             f"got {type(plant).__name__}")
    return plant if plant.k > 0 else plant.with_gain(-plant.k)


def _signed(pid: PID, plant: Plant) -> PID:
    """All gains take the sign of 1/k (a no-op for direct-acting plants)."""
    if plant.k > 0:
        return pid
    return PID(kp=-pid.kp, ki=-pid.ki, kd=-pid.kd, tf=pid.tf, b=pid.b, c=pid.c)


def _ideal(plant: Plant, Kc: float, Ti: float = math.inf, Td: float = 0.0) -> PID:
    """PID from ideal-form settings computed for |k|, signed for the plant."""
    for name, v in (("Kc", Kc), ("Ti", Ti), ("Td", Td)):
        if math.isnan(v) or (name != "Ti" and math.isinf(v)):
            raise ParameterError(f"{name}: the rule gave {v!r} for this plant")
    if not Ti > 0.0:
        if not isinstance(plant, FOPTD):   # the FOPTD rules' ranges are in theta/tau
            raise ParameterError(f"Ti: the rule gives Ti = {Ti:.4g} <= 0 for this plant")
        raise ParameterError(
            f"Ti: the rule gives Ti = {Ti:.4g} <= 0 for theta/tau = {plant.ratio:.4g}"
            " (far outside its range)"
        )
    return _signed(PID.from_ideal(Kc, Ti, Td), plant)


def _structure(structure: str | Structure, rows: tuple[Structure, ...], rule: str) -> Structure:
    s = Structure.parse(structure)
    if s not in rows:
        allowed = ", ".join(r.value for r in rows)
        raise ParameterError(f"structure: the {rule} rule has rows {allowed}, got {s.value!r}")
    return s


def _need_delay(plant: FOPTD, rule: str) -> None:
    if not plant.theta > 0.0:
        raise ParameterError(f"theta: the {rule} rule needs a delay > 0 s, got {plant.theta!r}")


@lru_cache(maxsize=64)
def _pade_interval(plant: Plant, order: int) -> tuple[float, float, float]:
    """Cached :func:`p_gain_stability_interval` (it scans a fine frequency grid)."""
    return p_gain_stability_interval(plant, order)


_ZN_ROWS = (Structure.P, Structure.PI, Structure.PID)
_PI_PID = (Structure.PI, Structure.PID)


def _zn_table(plant: Plant, s: Structure, ku: float, tu: float) -> PID:
    if s is Structure.P:
        return _ideal(plant, 0.5 * ku)
    if s is Structure.PI:
        return _ideal(plant, 0.45 * ku, 0.83 * tu)
    return _ideal(plant, 0.6 * ku, 0.5 * tu, 0.125 * tu)


def _ultimate(plant: Plant) -> UltimatePoint:
    """Exact ultimate point of |k| G (:func:`~optune.analysis.frequency.ultimate_point`)."""
    return ultimate_point(plant)


# ----------------------------------------------------------------------------- Z-N
def zn_pade(
    plant: Plant, structure: str | Structure = "pid", order: int = 1, tu: float | None = None
) -> PID:
    """Ziegler-Nichols ultimate-cycle settings from the Padé(order) loop (the paper's Case 1).

    k_u is the upper end of the P-gain stability interval of the loop with the delay
    replaced by its [order/order] Padé approximant (the Routh-Hurwitz limit, k_u = 7.67
    for the paper plant), and T_u = 2 pi / w with w the frequency of the sustained
    oscillation at K = k_u (w = 7.601 rad/s, T_u = 0.8266 s for the paper plant).
    Table: P Kc = 0.5 k_u; PI Kc = 0.45 k_u, Ti = 0.83 T_u; PID Kc = 0.6 k_u,
    Ti = 0.5 T_u, Td = 0.125 T_u.

    Any plant class: the interval is :func:`optune.model.loop.p_gain_stability_interval`'s
    for the plant's own realisation with the Padé block (a plant other than an FOPTD
    may have a finite k_u without a delay, e.g. three lags or a right-half-plane zero).

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    structure : {"p", "pi", "pid"}
        Which row of the table.
    order : int
        Padé order 1..12 (the paper uses 1).
    tu : float, optional
        Ultimate period in seconds overriding 2 pi / w (the paper read T_u = 0.8219 s
        off its Fig. 2; with it this reproduces the paper's Table 3).

    Returns
    -------
    PID
        Ideal derivative (tf = 0).

    Raises
    ------
    ParameterError
        If the loop has no finite ultimate gain (an FOPTD with theta = 0) or ``tu`` is
        not > 0.

    Notes
    -----
    The paper rounds PI Ti to 0.83 T_u; Ziegler and Nichols give T_u/1.2 = 0.833 T_u.

    References
    ----------
    .. [1] J. G. Ziegler, N. B. Nichols, "Optimum settings for automatic controllers",
           Trans. ASME 64 (1942) 759-768 (ultimate-sensitivity table).
    .. [2] C. Enwerem, I. Okoro, "Optimal Controller Tuning Technique for a First-Order
           Process with Time Delay", Table 2 (the table above), Tables 1 and 3.
    """
    s = _structure(structure, _ZN_ROWS, "zn-pade")
    ap = _abs_any(plant)
    _, ku, w = _pade_interval(ap, check_order(order))
    if not (math.isfinite(ku) and ku > 0.0):
        why = f"the Padé({order}) loop has no finite ultimate gain"
        if not ap.theta > 0.0:   # a lag alone (an FOPTD without theta): say it needs one
            raise ParameterError(f"theta: the zn-pade rule needs a delay > 0 s ({why}), got "
                                 f"{ap.theta!r}")
        raise ParameterError(f"plant: {why}")
    if tu is None:
        if not (math.isfinite(w) and w > 0.0):
            raise ParameterError(f"plant: the Padé({order}) loop has no oscillation at k_u")
        tu = 2.0 * math.pi / w
    else:
        tu = require_finite("tu", tu)
        if not tu > 0.0:
            raise ParameterError(f"tu: must be > 0 s, got {tu!r}")
    return _zn_table(plant, s, ku, tu)


def zn_exact(plant: Plant, structure: str | Structure = "pid") -> PID:
    """Ziegler-Nichols ultimate-cycle settings from the exact ultimate point (paper's Case 2).

    w_c solves w theta + atan(w tau) = pi, k_u = 1/|G(j w_c)|, T_u = 2 pi / w_c
    (k_u = 5.8902, T_u = 1.0824 s for the paper plant); the table is that of
    :func:`zn_pade`. For the paper plant the PID row is Kc = 3.5341, Ti = 0.5412 s,
    Td = 0.1353 s (ki = 6.5301, kd = 0.4782), the paper's Table 4.

    For another plant class the ultimate point is found on the exact G(jw) (the
    smallest K = -1/G(jw) where G(jw) is real and negative; see
    :func:`~optune.analysis.frequency.ultimate_point`).

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    structure : {"p", "pi", "pid"}

    Returns
    -------
    PID
        Ideal derivative (tf = 0).

    Raises
    ------
    ParameterError
        If the phase never reaches -180 degrees (an FOPTD or SOPTD with theta = 0): no
        ultimate point.

    References
    ----------
    .. [1] Ziegler & Nichols, Trans. ASME 64 (1942) 759-768.
    .. [2] Enwerem & Okoro, eqs. (9)-(11) and Table 4.
    """
    s = _structure(structure, _ZN_ROWS, "zn-exact")
    up = _ultimate(plant)
    return _zn_table(plant, s, up.ku, up.tu)


# ----------------------------------------------------------------------------- IMC / SIMC
def _check_tau_c(tau_c: float, plant: Plant) -> float:
    tau_c = require_finite("tau_c", tau_c)
    if not tau_c >= 0.0:
        raise ParameterError(f"tau_c: must be >= 0 s, got {tau_c!r}")
    if not tau_c + plant.theta > 0.0:
        raise ParameterError("tau_c: tau_c + theta must be > 0 s (theta = 0 needs tau_c > 0)")
    return tau_c


def imc_pi(plant: FOPTD, tau_c: float | None = None) -> PID:
    """IMC-PI with the Taylor approximation e^(-theta s) ~ 1 - theta s.

    Kc = tau / (k (tau_c + theta)), Ti = tau.

    Parameters
    ----------
    plant : FOPTD
    tau_c : float, optional
        Desired closed-loop time constant in seconds, >= 0. Default 1.5 tau: the
        paper chose tau_c = 1.5 s for its tau = 1 s plant (Kp = Ki = 1/1.8 = 0.5556,
        printed as 0.555); the default scales that choice with the plant.

    Returns
    -------
    PID
        A PI controller.

    References
    ----------
    .. [1] D. E. Rivera, M. Morari, S. Skogestad, "Internal model control. 4. PID
           controller design", Ind. Eng. Chem. Process Des. Dev. 25 (1986) 252-265.
    .. [2] D. E. Seborg, T. F. Edgar, D. A. Mellichamp, F. J. Doyle, *Process Dynamics
           and Control*, 3rd ed., Wiley, 2010, ch. 12 (IMC settings, Taylor delay).
    .. [3] Enwerem & Okoro, eqs. (12)-(13).
    """
    ap = _abs_plant(plant)
    tau_c = 1.5 * ap.tau if tau_c is None else tau_c
    tau_c = _check_tau_c(tau_c, ap)
    return _ideal(plant, ap.tau / (ap.k * (tau_c + ap.theta)), ap.tau)


def simc_pi(plant: FOPTD, tau_c: float) -> PID:
    """SIMC-PI: Kc = tau / (k (tau_c + theta)), tauI = min(tau, 4 (tau_c + theta)).

    Parameters
    ----------
    plant : FOPTD
    tau_c : float
        Desired closed-loop time constant in seconds, >= 0 (tau_c + theta > 0).

    Returns
    -------
    PID
        A PI controller.

    References
    ----------
    .. [1] S. Skogestad, "Simple analytic rules for model reduction and PID controller
           tuning", J. Process Control 13 (2003) 291-309 (the SIMC PI rule).
    .. [2] Enwerem & Okoro, eqs. (15)-(16).
    """
    ap = _abs_plant(plant)
    tau_c = _check_tau_c(tau_c, ap)
    return _ideal(plant, ap.tau / (ap.k * (tau_c + ap.theta)),
                  min(ap.tau, 4.0 * (tau_c + ap.theta)))


def simc_tight(plant: FOPTD) -> PID:
    """SIMC-PI with the "tight" tau_c = theta (Kp = Ki = 1.67 for the paper plant).

    Raises ParameterError for theta = 0 (tau_c = 0). See :func:`simc_pi`;
    Skogestad (2003) recommends tau_c = theta; Enwerem & Okoro eq. (17).
    """
    return simc_pi(plant, plant.theta)


def simc_smooth(plant: FOPTD) -> PID:
    """SIMC-PI with the "smoother" tau_c = 1.5 theta (Kp = Ki = 1.33 for the paper plant).

    Raises ParameterError for theta = 0. See :func:`simc_pi`; Enwerem & Okoro eq. (18).
    """
    return simc_pi(plant, 1.5 * plant.theta)


def simc_pid(plant: FOPTD, tau_c: float | None = None) -> PID:
    """Improved SIMC PID ("iSIMC") of Grimholt & Skogestad (2018), series form.

    Series settings: tau' = tau + theta/3,
    Kc' = tau' / (k (tau_c + theta)), tauI = min(tau', 4 (tau_c + theta)),
    tauD = theta / 3, converted to parallel gains with :meth:`PID.from_series`.
    For the paper plant (tau_c = theta): Kc' = 1.8333, tauI = 1.1 s, tauD = 0.1 s, i.e.
    kp = 2.0, ki = 1.6667, kd = 0.18333.

    Parameters
    ----------
    plant : FOPTD
    tau_c : float, optional
        Closed-loop time constant in seconds; default theta (tight tuning).

    Returns
    -------
    PID
        Ideal derivative (tf = 0).

    Raises
    ------
    ParameterError
        If theta = 0 with the default tau_c (tau_c + theta = 0).

    Notes
    -----
    The rule adds a serial derivative tauD = theta/3 to the SIMC PI rule; for
    delay-dominant plants, where the SIMC PI degenerates towards pure integral action,
    tau is replaced by tau + theta/3 (Grimholt & Skogestad 2012, 2018). Choice made here:
    the replacement is applied for every plant, not only delay-dominant ones, so the
    rule is one continuous formula. For lag-dominant plants (tau > 8 theta with
    tau_c = theta) tauI = 4 (tau_c + theta) either way and Kc' changes by the factor
    1 + theta/(3 tau) < 1.042, so the choice only matters where it was intended to.

    References
    ----------
    .. [1] C. Grimholt, S. Skogestad, "Optimal PI and PID control of first-order plus
           delay processes and evaluation of the original and improved SIMC rules",
           J. Process Control 70 (2018) 36-46 (the improved SIMC rule).
    .. [2] C. Grimholt, S. Skogestad, "Optimal PI-control and verification of the SIMC
           tuning rule", IFAC PID'12, Brescia, 2012 (tau + theta/3 for delay-dominant).
    """
    ap = _abs_plant(plant)
    tau_c = ap.theta if tau_c is None else tau_c
    tau_c = _check_tau_c(tau_c, ap)
    tau1 = ap.tau + ap.theta / 3.0
    Kc = tau1 / (ap.k * (tau_c + ap.theta))
    tauI = min(tau1, 4.0 * (tau_c + ap.theta))
    return _signed(PID.from_series(Kc, tauI, ap.theta / 3.0), plant)


def simc(model: Model, tau_c: float | None = None) -> PID:
    """SIMC settings (Skogestad 2003, Table 1) for the model classes of the half rule.

    With the closed-loop time constant tau_c (default theta, "tight"), |k|,
    a = tau_c + theta and z the damping zeta:

    ============================================  ==============  ==================  ==========
    model                                         Kc              tauI                tauD
    ============================================  ==============  ==================  ==========
    k e^(-theta s)/(tau1 s + 1)                   tau1/(k a)      min(tau1, 4 a)      0
    k e^(-theta s)/((tau1 s + 1)(tau2 s + 1))     tau1/(k a)      min(tau1, 4 a)      tau2
    k e^(-theta s)/(tau0^2 s^2 + 2 z tau0 s + 1)  2 z tau0/(k a)  min(2 z tau0, 4 a)  tau0/(2 z)
    k' e^(-theta s)/s                             1/(k' a)        4 a                 0
    k' e^(-theta s)/(s (tau2 s + 1))              1/(k' a)        4 a                 tau2
    ============================================  ==============  ==================  ==========

    The settings are of the series PID Kc (1 + 1/(tauI s))(1 + tauD s) (converted with
    :meth:`PID.from_series`), except for the complex pair (zeta < 1), whose controller
    zeros are complex: there the settings are of the ideal form (:meth:`PID.from_ideal`).
    They come from the SIMC synthesis c(s) = (1/g0(s)) / ((tau_c + theta) s) with the
    delay's first-order Taylor expansion; for the complex pair this gives
    (tau0^2 s^2 + 2 zeta tau0 s + 1)/(k (tau_c + theta) s), i.e. the row above, and tauI
    is limited by 4 (tau_c + theta) as for the lags. An SOPTD given by natural period and
    damping zeta >= 1 has the two real lags tau0 (zeta +- sqrt(zeta^2 - 1)).

    Parameters
    ----------
    model : FOPTD, SOPTD or IPTD
        A RationalPlant is refused: use its half-rule model
        (:func:`optune.model.reduction.half_rule`) as the registry's rules do.
    tau_c : float, optional
        Closed-loop time constant in s, >= 0 with tau_c + theta > 0; default theta.

    Returns
    -------
    PID
        PI (FOPTD, IPTD without a lag) or PID; ideal derivative (tf = 0).

    References
    ----------
    .. [1] S. Skogestad, "Simple analytic rules for model reduction and PID controller
           tuning", J. Process Control 13 (2003) 291-309 (Table 1, the SIMC rules;
           sec. 4, integrating processes).
    """
    if isinstance(model, FOPTD):   # SIMC's FOPTD row: a PI
        return simc_pi(model, model.theta if tau_c is None else tau_c)
    if not isinstance(model, (SOPTD, IPTD)):
        raise ParameterError(f"plant: SIMC needs an FOPTD, SOPTD or IPTD model (use the "
                             f"plant's half_rule model), got {type(model).__name__}")
    k, theta = abs(model.k), model.theta
    tc = _check_tau_c(theta if tau_c is None else tau_c, model) + theta
    if isinstance(model, IPTD):
        tauD = 0.0 if model.time_constant is None else model.time_constant
        return _signed(PID.from_series(1.0 / (k * tc), 4.0 * tc, tauD), model)
    if model.time_constants is not None:
        t1, t2 = model.time_constants
    else:
        t0, z = model.natural_period, model.damping
        assert t0 is not None and z is not None
        if z < 1.0:
            return _ideal(model, 2.0 * z * t0 / (k * tc), min(2.0 * z * t0, 4.0 * tc),
                          t0 / (2.0 * z))
        r = math.sqrt(z * z - 1.0)
        t1, t2 = t0 * (z + r), t0 * (z - r)
    return _signed(PID.from_series(t1 / (k * tc), min(t1, 4.0 * tc), t2), model)


# ----------------------------------------------------------------------------- AMIGO etc.
def amigo(plant: FOPTD, structure: str | Structure = "pid") -> PID:
    """AMIGO step-response rules (designed for M_s ~ 1.4).

    PI:  Kc = 0.15/K + (0.35 - L T/(L + T)^2) T/(K L),
         Ti = 0.35 L + 13 L T^2/(T^2 + 12 L T + 7 L^2);
    PID: Kc = (0.2 + 0.45 T/L)/K, Ti = L (0.4 L + 0.8 T)/(L + 0.1 T),
         Td = 0.5 L T/(0.3 L + T).

    Parameters
    ----------
    plant : FOPTD
        Needs theta > 0.
    structure : {"pi", "pid"}

    Returns
    -------
    PID
        Ideal derivative (tf = 0), setpoint weights b = c = 1 (AMIGO also recommends a
        setpoint weight b, which is left to the caller).

    References
    ----------
    .. [1] K. J. Åström, T. Hägglund, "Revisiting the Ziegler-Nichols step response method
           for PID control", J. Process Control 14 (2004) 635-650 (AMIGO PI and PID).
    """
    s = _structure(structure, _PI_PID, "amigo")
    ap = _abs_plant(plant)
    _need_delay(ap, "amigo")
    K, T, L = ap.k, ap.tau, ap.theta
    if s is Structure.PI:
        Kc = 0.15 / K + (0.35 - L * T / (L + T) ** 2) * T / (K * L)
        Ti = 0.35 * L + 13.0 * L * T**2 / (T**2 + 12.0 * L * T + 7.0 * L**2)
        return _ideal(plant, Kc, Ti)
    Kc = (0.2 + 0.45 * T / L) / K
    Ti = L * (0.4 * L + 0.8 * T) / (L + 0.1 * T)
    Td = 0.5 * L * T / (0.3 * L + T)
    return _ideal(plant, Kc, Ti, Td)


def cohen_coon(plant: FOPTD, structure: str | Structure = "pid") -> PID:
    """Cohen-Coon process-reaction-curve rules, r = L/T.

    PI:  Kc = (T/(K L)) (0.9 + r/12),  Ti = L (30 + 3 r)/(9 + 20 r);
    PID: Kc = (T/(K L)) (4/3 + r/4),   Ti = L (32 + 6 r)/(13 + 8 r),  Td = 4 L/(11 + 2 r).

    Parameters
    ----------
    plant : FOPTD
        Needs theta > 0.
    structure : {"pi", "pid"}

    References
    ----------
    .. [1] G. H. Cohen, G. A. Coon, "Theoretical consideration of retarded control",
           Trans. ASME 75 (1953) 827-834.
    .. [2] Seborg et al. (2010), ch. 12 (tabulated Cohen-Coon settings).
    """
    s = _structure(structure, _PI_PID, "cohen-coon")
    ap = _abs_plant(plant)
    _need_delay(ap, "cohen-coon")
    K, T, L = ap.k, ap.tau, ap.theta
    r = L / T
    if s is Structure.PI:
        return _ideal(plant, T / (K * L) * (0.9 + r / 12.0),
                      L * (30.0 + 3.0 * r) / (9.0 + 20.0 * r))
    return _ideal(plant, T / (K * L) * (4.0 / 3.0 + r / 4.0),
                  L * (32.0 + 6.0 * r) / (13.0 + 8.0 * r), 4.0 * L / (11.0 + 2.0 * r))


def tyreus_luyben(plant: Plant, structure: str | Structure = "pid") -> PID:
    """Tyreus-Luyben ultimate-cycle rules on the exact ultimate point.

    PI: Kc = k_u/3.2, Ti = 2.2 T_u;  PID: Kc = k_u/2.2, Ti = 2.2 T_u, Td = T_u/6.3.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        Needs an ultimate point (an FOPTD: theta > 0, see
        :func:`optune.analysis.frequency.ultimate_point`; another plant: as :func:`zn_exact`).
        The rule was designed for integrator/dead-time processes.
    structure : {"pi", "pid"}

    References
    ----------
    .. [1] B. D. Tyreus, W. L. Luyben, "Tuning PI controllers for integrator/dead time
           processes", Ind. Eng. Chem. Res. 31 (1992) 2625-2628.
    """
    s = _structure(structure, _PI_PID, "tyreus-luyben")
    up = _ultimate(plant)
    if s is Structure.PI:
        return _ideal(plant, up.ku / 3.2, 2.2 * up.tu)
    return _ideal(plant, up.ku / 2.2, 2.2 * up.tu, up.tu / 6.3)


def _ratio(plant: FOPTD, rule: str) -> float:
    _need_delay(plant, rule)
    return plant.ratio


def itae_rovira(plant: FOPTD, structure: str | Structure = "pid") -> PID:
    """ITAE-optimal settings for setpoint steps (Rovira et al.), r = theta/tau.

    PI:  K Kc = 0.586 r^-0.916,  tau/Ti = 1.03 - 0.165 r;
    PID: K Kc = 0.965 r^-0.85,   tau/Ti = 0.796 - 0.1465 r,  Td/tau = 0.308 r^0.929.

    The correlations were fitted for 0.1 <= r <= 1; outside that range they are
    extrapolated, and where tau/Ti <= 0 (r > 6.2 for PI, r > 5.4 for PID) the rule
    raises ParameterError.

    Parameters
    ----------
    plant : FOPTD
        Needs theta > 0.
    structure : {"pi", "pid"}

    References
    ----------
    .. [1] A. A. Rovira, P. W. Murrill, C. L. Smith, "Tuning controllers for setpoint
           changes", Instrum. Control Syst. 42 (1969) 67-69.
    .. [2] Seborg et al. (2010), ch. 12, ITAE table (setpoint change).
    """
    s = _structure(structure, _PI_PID, "itae-rovira")
    ap = _abs_plant(plant)
    r = _ratio(ap, "itae-rovira")
    K, tau = ap.k, ap.tau
    if s is Structure.PI:
        return _ideal(plant, 0.586 * r**-0.916 / K, _ti(tau, 1.03 - 0.165 * r))
    return _ideal(plant, 0.965 * r**-0.85 / K, _ti(tau, 0.796 - 0.1465 * r),
                  0.308 * r**0.929 * tau)


def itae_lopez(plant: FOPTD, structure: str | Structure = "pid") -> PID:
    """ITAE-optimal settings for load (disturbance) steps (Lopez et al.), r = theta/tau.

    PI:  K Kc = 0.859 r^-0.977,  tau/Ti = 0.674 r^-0.680;
    PID: K Kc = 1.357 r^-0.947,  tau/Ti = 0.842 r^-0.738,  Td/tau = 0.381 r^0.995.

    Fitted for 0.1 <= r <= 1; extrapolated outside (the power laws stay positive).

    Parameters
    ----------
    plant : FOPTD
        Needs theta > 0.
    structure : {"pi", "pid"}

    References
    ----------
    .. [1] A. M. Lopez, P. W. Murrill, C. L. Smith, "Controller tuning relationships based
           on integral performance criteria", Instrum. Technol. 14 (1967) 57-62.
    .. [2] Seborg et al. (2010), ch. 12, ITAE table (disturbance change).
    """
    s = _structure(structure, _PI_PID, "itae-lopez")
    ap = _abs_plant(plant)
    r = _ratio(ap, "itae-lopez")
    K, tau = ap.k, ap.tau
    if s is Structure.PI:
        return _ideal(plant, 0.859 * r**-0.977 / K, _ti(tau, 0.674 * r**-0.680))
    return _ideal(plant, 1.357 * r**-0.947 / K, _ti(tau, 0.842 * r**-0.738),
                  0.381 * r**0.995 * tau)


def _ti(tau: float, tau_over_ti: float) -> float:
    return tau / tau_over_ti if tau_over_ti > 0.0 else -math.inf


# ----------------------------------------------------------------------------- registry
#: The suffix of a row's name when the rule ran on the plant's half-rule model.
HALF_RULE = " (half rule)"


@dataclass(frozen=True)
class BaselineRule:
    """One entry of :data:`BASELINE_RULES`.

    Attributes
    ----------
    name : str
        Registry key (the config's ``baselines:`` name).
    compute : callable
        ``compute(plant, row) -> PID`` for an FOPTD and a row structure of the rule.
    rows : dict
        Requested structure -> the rule's row that serves it (itself or a sub-structure).
    title : str
        One line naming the rule and its source.
    general : callable, optional
        ``general(plant, row) -> (PID, reduced)`` for any other plant class; ``reduced``
        is True when the rule ran on the plant's half-rule model. None: FOPTD only.
    integrating : bool
        Whether the rule serves integrating plants (False: an FOPTD rule).
    half_rule_order : int
        The order of the half-rule model ``general`` runs the rule on (1: an FOPTD or
        k' e^(-theta s)/s; 2: SIMC PID's SOPTD); a report describes that reduction.
    """

    name: str
    compute: Callable[[FOPTD, Structure], PID]
    rows: dict[Structure, Structure]
    title: str
    general: Callable[[Plant, Structure], tuple[PID, bool]] | None = None
    integrating: bool = True
    half_rule_order: int = 1

    def evaluate(self, plant: Plant, structure: str | Structure = "pid") -> tuple[str, PID]:
        """(row name, PID): the name is :attr:`name`, with :data:`HALF_RULE` appended when
        the rule ran on the plant's half-rule model."""
        s = Structure.parse(structure)
        if s not in self.rows:
            raise ParameterError(_not_applicable(self, s))
        if isinstance(plant, FOPTD):   # an FOPTD rule's own plant: its table directly
            return self.name, self.compute(plant, self.rows[s])
        if not is_plant(plant):
            raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, "
                                 f"got {type(plant).__name__}")
        if self.general is None or (plant.integrating and not self.integrating):
            raise ParameterError(
                f"plant: the {self.name} rule is an FOPTD rule; an integrating plant has no "
                "FOPTD model (its half rule gives k' e^(-theta s)/s)")
        pid, reduced = self.general(plant, self.rows[s])
        return (self.name + HALF_RULE if reduced else self.name), pid

    def serves(self, plant: Plant) -> bool:
        """True if the rule has settings for ``plant``'s class (an FOPTD rule: not for an
        integrating plant); a rule may still fail for particular values."""
        return isinstance(plant, FOPTD) or (   # every rule serves the FOPTD
            self.general is not None and (self.integrating or not plant.integrating))

    def __call__(self, plant: Plant, structure: str | Structure = "pid") -> PID:
        return self.evaluate(plant, structure)[1]


def _reduced(plant: Plant, order: int) -> tuple[Model, bool]:
    """The plant's half-rule model of ``order`` and whether it differs from the plant."""
    r = half_rule_reduction(plant, order)
    return r.model, not r.exact


#: ``general(plant, row) -> (PID, reduced)`` of :class:`BaselineRule`.
_General = Callable[[Plant, Structure], tuple[PID, bool]]


def _direct(fn: Callable[[Plant, Structure], PID]) -> _General:
    """A rule that applies to the plant itself (the ultimate-point rules)."""
    return lambda p, s: (fn(p, s), False)


def _on_foptd(fn: Callable[[FOPTD, Structure], PID]) -> _General:
    """An FOPTD rule on the plant's order-1 half-rule FOPTD (stable plants)."""
    def general(plant: Plant, s: Structure) -> tuple[PID, bool]:
        model, reduced = _reduced(plant, 1)
        return fn(as_foptd(model), s), reduced
    return general


def _simc_pi_general(factor: float) -> _General:
    """SIMC PI, tau_c = factor x theta, on the order-1 half-rule model (FOPTD or IPTD)."""
    def general(plant: Plant, s: Structure) -> tuple[PID, bool]:
        model, reduced = _reduced(plant, 1)
        return simc(model, factor * model.theta), reduced
    return general


def _simc_pid_general(plant: Plant, s: Structure) -> tuple[PID, bool]:
    """SIMC PID on the order-2 half-rule model: SOPTD or IPTD with a lag; the improved
    SIMC PID when the model has one lag (an FOPTD)."""
    model, reduced = _reduced(plant, 2)
    if isinstance(model, FOPTD):   # one lag: the improved SIMC PID of the FOPTD
        return simc_pid(model), reduced
    if isinstance(model, IPTD) and model.time_constant is None:
        raise ParameterError("plant: SIMC has no PID rule for k' e^(-theta s)/s (it gives "
                             "PI: simc-tight, simc-smooth)")
    return simc(model), reduced


_P, _PI, _PD, _PID = Structure.P, Structure.PI, Structure.PD, Structure.PID
_ZN_MAP = {_P: _P, _PI: _PI, _PD: _P, _PID: _PID}
_PI_MAP = {_PI: _PI, _PID: _PI}
_TABLE_MAP = {_PI: _PI, _PID: _PID}

#: The tuning rules by config name, in the order of ``optune.spec.BASELINE_NAMES``.
BASELINE_RULES: dict[str, BaselineRule] = {
    r.name: r
    for r in (
        BaselineRule("zn-pade", zn_pade, _ZN_MAP,
                     "Ziegler-Nichols ultimate cycle, k_u/T_u of the Padé(1) loop (paper Case 1)",
                     _direct(zn_pade)),
        BaselineRule("zn-exact", zn_exact, _ZN_MAP,
                     "Ziegler-Nichols ultimate cycle, exact ultimate point (paper Case 2)",
                     _direct(zn_exact)),
        BaselineRule("imc", lambda p, s: imc_pi(p), _PI_MAP,
                     "IMC-PI, Taylor delay, tau_c = 1.5 tau (Rivera et al. 1986)",
                     _on_foptd(lambda p, s: imc_pi(p)), integrating=False),
        BaselineRule("simc-tight", lambda p, s: simc_tight(p), _PI_MAP,
                     "SIMC-PI, tau_c = theta (Skogestad 2003)", _simc_pi_general(1.0)),
        BaselineRule("simc-smooth", lambda p, s: simc_smooth(p), _PI_MAP,
                     "SIMC-PI, tau_c = 1.5 theta (Skogestad 2003)", _simc_pi_general(1.5)),
        BaselineRule("simc-pid", lambda p, s: simc_pid(p), {_PID: _PID},
                     "improved SIMC PID, tauD = theta/3 (Grimholt & Skogestad 2018)",
                     _simc_pid_general, half_rule_order=2),
        BaselineRule("amigo", amigo, _TABLE_MAP,
                     "AMIGO (Åström & Hägglund 2004)", _on_foptd(amigo), integrating=False),
        BaselineRule("cohen-coon", cohen_coon, _TABLE_MAP,
                     "Cohen-Coon (1953)", _on_foptd(cohen_coon), integrating=False),
        BaselineRule("tyreus-luyben", tyreus_luyben, _TABLE_MAP,
                     "Tyreus-Luyben (1992), exact ultimate point", _direct(tyreus_luyben)),
        BaselineRule("itae-rovira", itae_rovira, _TABLE_MAP,
                     "ITAE setpoint (Rovira et al. 1969), fitted for 0.1 <= theta/tau <= 1",
                     _on_foptd(itae_rovira), integrating=False),
        BaselineRule("itae-lopez", itae_lopez, _TABLE_MAP,
                     "ITAE load (Lopez et al. 1967), fitted for 0.1 <= theta/tau <= 1",
                     _on_foptd(itae_lopez), integrating=False),
    )
}


def _rule(name: str) -> BaselineRule:
    try:
        return BASELINE_RULES[name]
    except (KeyError, TypeError):
        allowed = ", ".join(BASELINE_RULES)
        raise ParameterError(f"baselines: must be one of {allowed}, got {name!r}") from None


def _not_applicable(rule: BaselineRule, s: Structure) -> str:
    serves = ", ".join(x.value for x in rule.rows)
    return f"structure: the {rule.name} rule serves {serves}, got {s.value!r}"


def applicable(name: str, structure: str | Structure, plant: Plant | None = None) -> bool:
    """True if rule ``name`` can produce ``structure`` or a sub-structure of it (and, with
    ``plant``, has settings for the plant's class: :meth:`BaselineRule.serves`).

    Raises
    ------
    ParameterError
        If ``name`` or ``structure`` is unknown.
    """
    rule = _rule(name)
    return Structure.parse(structure) in rule.rows and (plant is None or rule.serves(plant))


def _apply_filter(pid: PID, tf: float | None, filter_n: float | None) -> PID:
    if pid.kd == 0.0:
        return pid
    if tf is not None:
        return pid.with_tf(tf)
    if filter_n is not None:
        return pid.with_tf(PID.tf_from_n(pid.kp, pid.kd, filter_n))
    return pid


def _check_filter(tf: float | None, filter_n: float | None) -> None:
    if tf is not None and filter_n is not None:
        raise ParameterError("derivative_filter: give tf (seconds) or filter_n (N), not both")
    if tf is not None:
        x = require_finite("tf", tf)
        if not x >= 0.0:
            raise ParameterError(f"tf: must be >= 0 s (0 = ideal derivative), got {tf!r}")
    if filter_n is not None:
        x = require_finite("filter_n", filter_n)
        if not x > 0.0:
            raise ParameterError(f"derivative_filter.n: must be > 0, got {filter_n!r}")


def baseline(
    name: str,
    plant: Plant,
    structure: str | Structure = "pid",
    *,
    tf: float | None = None,
    filter_n: float | None = None,
) -> PID:
    """Settings of rule ``name`` for ``plant`` and ``structure``, with the run's filter.

    Parameters
    ----------
    name : str
        A key of :data:`BASELINE_RULES`.
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        Another plant than an FOPTD as the module docstring's table says (maybe on its
        half-rule model; :meth:`BaselineRule.evaluate` gives the row's name too).
    structure : {"p", "pi", "pd", "pid"}
        The loop's structure; the rule's row for it (maybe a sub-structure) is used.
    tf : float, optional
        Derivative-filter time constant in seconds applied when kd != 0.
    filter_n : float, optional
        Filter factor N: tf = kd/(N kp) (:meth:`PID.tf_from_n`), when kd != 0.
        At most one of ``tf`` and ``filter_n``; neither = ideal derivative.

    Raises
    ------
    ParameterError
        Unknown name (the message lists the allowed names), a structure the rule does
        not serve, bad filter values, or a rule that cannot be evaluated for the plant.
    """
    rule = _rule(name)
    _check_filter(tf, filter_n)
    return _apply_filter(rule(plant, structure), tf, filter_n)


def baselines_for(
    plant: Plant,
    structure: str | Structure = "pid",
    names: Iterable[str] | None = None,
    *,
    tf: float | None = None,
    filter_n: float | None = None,
) -> list[tuple[str, PID]]:
    """(name, PID) of every requested rule that serves ``structure`` and works for ``plant``.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    structure : {"p", "pi", "pd", "pid"}
    names : iterable of str, optional
        Rules to evaluate, in this order; None = every rule in :data:`BASELINE_RULES`.
    tf, filter_n : float, optional
        Derivative filter, as in :func:`baseline`.

    Returns
    -------
    list of (str, PID)
        Rules that do not serve the structure (e.g. ``imc`` for a P loop) and rules
        that cannot be evaluated for the plant (e.g. every ultimate-point or
        step-response rule when theta = 0, which has no ultimate point; an FOPTD rule
        for an integrating plant) are skipped, never raised; an empty list is possible.
        The name is the rule's, with " (half rule)" when it ran on the plant's
        half-rule model (never for an FOPTD plant).

    Raises
    ------
    ParameterError
        For an unknown name (listing the allowed ones), an unknown structure or bad
        filter values - errors of the call, not of the plant.
    """
    return _evaluate(plant, structure, names, tf, filter_n)[0]


def baseline_skips(
    plant: Plant,
    structure: str | Structure = "pid",
    names: Iterable[str] | None = None,
) -> list[tuple[str, str]]:
    """(name, why) of every requested rule that serves ``structure`` but was skipped for
    ``plant`` by :func:`baselines_for` (e.g. ``imc`` for an integrating plant: "the imc
    rule is an FOPTD rule; ..."), in the order of ``names``.

    Raises
    ------
    ParameterError
        For an unknown name or structure.
    """
    return _evaluate(plant, structure, names, None, None)[1]


def _evaluate(plant: Plant, structure: str | Structure, names: Iterable[str] | None,
              tf: float | None, filter_n: float | None
              ) -> tuple[list[tuple[str, PID]], list[tuple[str, str]]]:
    """:func:`baselines_for`'s rows and :func:`baseline_skips`'s reasons."""
    s = Structure.parse(structure)
    _check_filter(tf, filter_n)
    chosen = list(BASELINE_RULES) if names is None else list(names)
    rules = [_rule(n) for n in chosen]
    out: list[tuple[str, PID]] = []
    skipped: list[tuple[str, str]] = []
    for rule in rules:
        if s not in rule.rows:
            continue
        try:
            name, pid = rule.evaluate(plant, s)
        except (ParameterError, ValueError, ZeroDivisionError, OverflowError) as e:
            skipped.append((rule.name, str(e) or type(e).__name__))
            continue
        out.append((name, _apply_filter(pid, tf, filter_n)))
    return out, skipped
