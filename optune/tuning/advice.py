"""Warnings on a result that verifies but that an engineer should look at twice.

VERIFIED keeps its meaning (every constraint met on the exact delay); these notes say
what the constraints did not ask about. Each is a note starting with :data:`WARNING`, so
that every report (and a Python user reading ``result.notes``) can pick them out:

* the setpoint kick: max |u| of the setpoint step more than :data:`KICK_RATIO` times the
  steady-state |u| (a derivative on the error, ``c = 1``, through a short filter);
* t_s = inf: the response never settles in the 2 % band within the horizon;
* gains at the upper bound of the search (the problem may be unbounded): the warning names
  the constraints that bound the gains (:data:`GAIN_BOUNDS`);
* a biproper plant's loop at the tuner's bound on its high-frequency gain |L(j inf)|
  (:data:`~optune.tuning.nlp.FEEDTHROUGH_MAX`; M_s >= 1/(1 - |L(j inf)|));
* an integrating plant with integral action, b = 1 and an overshoot limit: the setpoint
  error then integrates to kp (1 - b)/ki = 0 (the final-value theorem on
  (1 - T_r(s))/s with G ~ k/s), so every such response overshoots unless ki -> 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..analysis.simulation import steady_state
from ..analysis.verification import Verification
from ..model.controller import PID
from ..model.plants import Plant
from ..spec import CONSTRAINTS, Constraint, TuneSpec
from .feedthrough import FEEDTHROUGH_MAX, loop_feedthrough
from .result import DeployedResult

__all__ = ["AT_FEEDTHROUGH_MAX", "GAIN_BOUNDS", "KICK_RATIO", "SAMPLE_TIME_RATIO", "WARNING",
           "deployed_warnings", "is_warning", "result_warnings"]

#: The prefix of every warning note.
WARNING = "warning: "
#: max |u| of the setpoint step above this many times its steady state: a warning.
KICK_RATIO = 10.0
#: |L(j inf)| above this fraction of FEEDTHROUGH_MAX counts as at the bound.
AT_FEEDTHROUGH_MAX = 0.99


#: The constraints that bound the gains: every frequency-domain figure (the loop gain's
#: peaks and margins) and a limit in plant-input units (the controller's output), in the
#: table's order.
GAIN_BOUNDS: tuple[Constraint, ...] = tuple(c for c in CONSTRAINTS
                                            if c.scope == "frequency" or c.unit == "u")


def _at_bound_text(spec: TuneSpec, at_bound: Sequence[str]) -> str:
    """The warning on gains at the search's upper bound, naming the constraints of
    :data:`GAIN_BOUNDS` not given (and those given, which did not bound them)."""
    limits = spec.constraints.to_dict()
    given = [c.key for c in GAIN_BOUNDS if limits.get(c.key) is not None]
    missing = [c.key for c in GAIN_BOUNDS if limits.get(c.key) is None]
    text = f"{WARNING}{', '.join(at_bound)} at the upper gain bound: the problem may be unbounded"
    if missing:
        text += f" without a limit that bounds the gains (constraints: {', '.join(missing)})"
    if given:
        text += f"{';' if missing else ':'} the given {', '.join(given)} did not bound them"
    return text


def is_warning(note: str) -> bool:
    """True for a note made by :func:`result_warnings`."""
    return note.startswith(WARNING)


def result_warnings(plant: Plant, spec: TuneSpec, pid: PID, ver: Verification,
                    at_bound: Sequence[str] = ()) -> list[str]:
    """The warnings on ``pid`` (verified or not) as notes starting with :data:`WARNING`.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    spec : TuneSpec
    pid : PID
    ver : Verification
        ``pid`` on the exact delay (:func:`optune.verify`).
    at_bound : sequence of str
        Gains that ended at the upper bound of the search.

    Returns
    -------
    list of str
    """
    out: list[str] = []
    c = spec.constraints
    if (plant.integrating and spec.structure.has_i and spec.simulates_setpoint
            and spec.b == 1.0 and c.max_overshoot_pct is not None):
        out.append(f"{WARNING}an integrating plant under integral action with b = 1 overshoots "
                   "every setpoint step (the error integrates to kp (1 - b)/ki = 0), so the "
                   f"overshoot limit drives ki towards 0 (ki = {pid.ki:.3g}); a setpoint "
                   "weight b < 1 (controller.setpoint_weights.b) or a load-disturbance "
                   "objective avoids it")
    if at_bound:
        out.append(_at_bound_text(spec, at_bound))
    D = float(plant.realisation().D)
    if D != 0.0 and (pid.kd == 0.0 or pid.tf > 0.0):   # (an ideal derivative is refused)
        rho = abs(loop_feedthrough(pid.kp, pid.kd, pid.tf, D, has_d=pid.kd != 0.0,
                                   filter_mode="tf"))
        if rho >= AT_FEEDTHROUGH_MAX * FEEDTHROUGH_MAX:
            out.append(f"{WARNING}the loop's high-frequency gain |(kp + kd/tf) D| = {rho:.4g} "
                       f"is at the search's bound {FEEDTHROUGH_MAX:g} (the delayed loop is "
                       f"unstable from 1 on; M_s >= 1/(1 - {rho:.3g})): the problem may be "
                       "unbounded without a max_sensitivity limit")
    if math.isinf(ver.metrics.settling_time):
        out.append(f"{WARNING}t_s = inf: the response never settles within the 2 % band "
                   f"over the horizon ({spec.horizon_for(plant):g} {spec.time_unit}); lengthen "
                   "objective.horizon or tighten the constraints")
    if spec.simulates_setpoint and ver.stable:
        u_ss = abs(steady_state(plant, pid, "setpoint") / plant.k)
        u_max = ver.metrics.max_u
        if u_ss > 0.0 and u_max > KICK_RATIO * u_ss:
            if pid.kd != 0.0 and pid.c > 0.0:
                fix = ("derivative on error kicks at the step: derivative on the measurement, "
                       "controller.setpoint_weights.c: 0, avoids it")
            else:
                fix = ("the proportional kick: a smaller controller.setpoint_weights.b "
                       "softens it")
            out.append(f"{WARNING}setpoint kick: max |u| = {u_max:.4g} is "
                       f"{u_max / u_ss:.3g} x the steady-state |u| = {u_ss:.4g} "
                       f"(more than {KICK_RATIO:g} x); {fix} (or set "
                       "constraints.max_control)")
    return out


#: Ts above this fraction of the delay (or of the closed loop's rise time): a warning.
SAMPLE_TIME_RATIO = 0.25


def deployed_warnings(plant: Plant, spec: TuneSpec, dep: DeployedResult) -> list[str]:
    """The warnings on the controller as deployed, as notes starting with :data:`WARNING`:

    * a sample time large against the delay or the closed loop's rise time
      (:data:`SAMPLE_TIME_RATIO`), with the objective lost against the continuous optimum;
    * what the discrete algorithm says does little or rings
      (:attr:`~optune.model.discrete.DiscretePID.notes`: tf < Ts, a negative Tustin pole);
    * output limits without anti-windup (the integral winds up during saturation);
    * a setpoint kick into the limit: the first sample's output (kp b + bd c) r beyond it.
    """
    out: list[str] = []
    impl, c, t = dep.implementation, dep.controller, spec.time_unit
    Ts = c.Ts
    scales = [("the delay", plant.theta)] if plant.theta > 0 else []
    tr = dep.check.metrics.rise_time
    if math.isfinite(tr) and tr > 0:
        scales.append(("the closed loop's rise time", tr))
    big = [(name, x) for name, x in scales if Ts > SAMPLE_TIME_RATIO * x]
    if big:
        cont = dep.continuous.objective_exact
        lost = (f"; {spec.criterion.upper()} {dep.objective:.4g} as deployed against "
                f"{cont:.4g} continuous (+{100 * (dep.objective / cont - 1):.0f} %)"
                if cont > 0 and math.isfinite(dep.objective) else "")
        said = " and ".join(f"{Ts / x:.2g} x {name}" for name, x in big)
        out.append(f"{WARNING}controller.sample_time: Ts = {Ts:g} {t} is {said} (more than "
                   f"{SAMPLE_TIME_RATIO:g}): the sampling costs performance{lost}")
    out += [f"{WARNING}{n}" for n in c.notes]
    if impl.limited and impl.anti_windup == "none" and spec.structure.has_i:
        out.append(f"{WARNING}controller.anti_windup: none with output limits: the integral "
                   "winds up while the output saturates (clamping or back_calculation "
                   "prevent it)")
    if impl.limited and "setpoint" in (spec.scenarios + (("setpoint",)
                                                         if spec.simulates_setpoint else ())):
        pf = c.position_form()
        r = spec.setpoint_step
        v0 = (pf["kp"] * pf["b"] + pf["bd"] * pf["c"]) * r
        lo, hi = impl.output_limits  # type: ignore[misc]
        if not lo <= v0 <= hi:
            out.append(f"{WARNING}a setpoint step of {r:g} asks u = {v0:.4g} at the first "
                       f"sample, beyond the output limits [{lo:g}, {hi:g}]: a kick into the "
                       "limit (a smaller c takes the derivative's part out of it)")
    return out
