"""The specification in words: the one line ``optune validate`` prints and every report
opens with (:func:`describe_spec`), and its parts (the constraints, the controller as
deployed, the set of plants). Only the spec and the model: a validation needs nothing of
the analysis or the tuner.
"""

from __future__ import annotations

from ..model.plants import TIME_FIELDS, Plant
from ..spec import TuneSpec

__all__ = ["PARAM_WORDS", "TIMES", "constraint_text", "describe_spec", "implementation_text",
           "set_text"]

#: The uncertain parameters in words (any other field by its path, ``time_constants.0``).
PARAM_WORDS = {"gain": "gain", "time_constant": "time constant", "delay": "delay",
               "natural_period": "natural period", "damping": "damping"}
#: Which parameters are times (shown in the spec's time unit).
TIMES = ("time_constant", "delay")


def set_text(spec: TuneSpec) -> str:
    """The set in words: ``±10 % gain, ±10 % delay, 2 extra plants (objective: worst)``."""
    parts = []
    unc = spec.uncertainty
    if unc is not None:
        for key, v in unc.given().items():
            if key not in unc.uncertain:
                continue
            word = PARAM_WORDS.get(key, key)
            if isinstance(v, tuple):
                unit = f" {spec.time_unit}" if key.partition(".")[0] in TIME_FIELDS else ""
                parts.append(f"{word} in [{v[0]:g}, {v[1]:g}]{unit}")
            else:
                parts.append(f"±{100 * v:g} % {word}")
    n = len(spec.plants)
    if n:
        parts.append(f"{n} extra plant{'s' if n != 1 else ''}")
    grid = "" if unc is None or not unc.uncertain else f", grid {unc.grid} per parameter"
    return f"{', '.join(parts)} (objective: {spec.robust}{grid})"


def constraint_text(spec: TuneSpec) -> str:
    """``overshoot <= 0 %, M_s <= 1.6`` (:meth:`~optune.spec.Constraint.text`), or none."""
    parts = [c.text(limit, spec.time_unit) for c, limit in spec.constraints.given()]
    return ", ".join(parts) if parts else "none"


def _setting(value: float | str) -> str:
    """A setting that may be left to the tuner: ``0.5`` or ``tuned``."""
    return "tuned" if isinstance(value, str) else f"{value:g}"


def implementation_text(spec: TuneSpec) -> str:
    """``sampled every 0.05 s (backward), output in [-2, 2], back-calculation (Tt tuned),
    steps up to 1 (setpoint)``: the controller as it runs, in the spec's time unit."""
    t = spec.time_unit
    parts = [f"sampled every {spec.sample_time:g} {t} ({spec.discretisation})"
             if spec.sample_time is not None else "continuous"]
    if spec.output_limits is not None:
        lo, hi = spec.output_limits
        parts.append(f"output in [{lo:g}, {hi:g}]")
        aw = spec.anti_windup.replace("_", "-")
        if spec.anti_windup == "back_calculation" and spec.structure.has_i:
            tt = spec.tracking_time
            aw += (" (Tt tuned)" if tt == "tune" else " (Tt = sqrt(Ti Td) rule)" if tt == "rule"
                   else f" (Tt = {tt:g} {t})")
        parts.append("no anti-windup" if spec.anti_windup == "none" else f"{aw} anti-windup")
        sizes = [f"{spec.setpoint_step:g} (setpoint)" if s == "setpoint"
                 else f"{spec.load_step:g} (load)" for s in spec.scenarios]
        parts.append("verified for steps up to " + ", ".join(sizes))
    return ", ".join(parts)


def describe_spec(plant: Plant, spec: TuneSpec) -> str:
    """One line: plant, controller, objective, constraints, Padé order."""
    st, t = spec.structure, spec.time_unit
    ctl = st.value.upper()
    if st.has_d:
        ctl += (f", tf = {spec.tf:g} {t}" if spec.tf is not None
                else f", tf = kd/({spec.filter_n:g} kp)")
    if spec.b != 1.0 or spec.c != 1.0:
        ctl += f", b = {_setting(spec.b)}, c = {_setting(spec.c)}"
    if spec.deployed:
        ctl += f"; as deployed: {implementation_text(spec)}"
    scen = {"setpoint": "setpoint step", "disturbance": "load-disturbance step",
            "both": f"setpoint {spec.weights[0]:g} + load disturbance {spec.weights[1]:g}"}
    # FOPTD.describe() is k e^(-theta s)/(tau s + 1) in %g, the line as it always was
    return (f"plant G(s) = {plant.describe()}; "
            f"{ctl}; minimise {spec.criterion.upper()} of the {scen[spec.scenario]} over "
            f"{spec.horizon_for(plant):g} {t}; constraints: {constraint_text(spec)}; "
            f"Padé order {spec.pade_order}"
            + (f"; robust over {set_text(spec)}" if spec.is_robust else ""))


