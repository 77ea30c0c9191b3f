"""How a result of the controller as deployed is written: its verdict, its objective, the
discrete algorithm a PLC block needs, and the ``controller`` block of result.json.

A spec with a sample time (:attr:`optune.spec.TuneSpec.deployed`) is tuned and verified
on the exact hybrid loop (:mod:`optune.tuning.deployed`); the reports say so instead of
"on the exact delay", name the step sizes it was verified for, and show the discrete
algorithm's coefficients beside the faceplate forms. :mod:`optune.io.report` calls these
where a result has ``deployed`` set; a continuous result's text is unchanged.
"""

from __future__ import annotations

import math
from typing import Any

from ..model.discrete import TUNE
from ..tuning.result import DeployedResult, TuneResult
from .format import format_number

__all__ = ["DEPLOYED_STATEMENT", "controller_dict", "controller_lines", "deployed_objective_line",
           "deployed_solver_line", "deployed_verdict_line", "sizes_text"]

#: What the verification of a deployed result is (the counterpart of
#: :data:`optune.io.report.VERIFICATION_STATEMENT`).
DEPLOYED_STATEMENT = (
    "Every gain was re-checked on the exact hybrid loop: the plant with its exact delay "
    "between samples, the controller's difference equations, saturation and anti-windup "
    "as deployed; the output between samples too.")


def _dep(result: TuneResult) -> DeployedResult:
    assert result.deployed is not None
    return result.deployed


def sizes_text(result: TuneResult) -> str:
    """``setpoint steps 1, 0.5, 0.25, 0.1``: the step sizes the verification ran."""
    by: dict[str, list[float]] = {}
    for scenario, size, _, _ in _dep(result).check.sizes:
        by.setdefault(scenario, []).append(size)
    words = {"setpoint": "setpoint steps", "disturbance": "load steps"}
    return "; ".join(f"{words[s]} {', '.join(f'{x:g}' for x in v)}" for s, v in by.items())


def deployed_verdict_line(result: TuneResult, figures: str) -> str:
    """VERIFIED / UNVERIFIED as deployed, with the step sizes checked and ``figures``."""
    ver = result.verification
    where = f"as deployed (exact hybrid loop; {sizes_text(result)})"
    if result.verified:
        return f"VERIFIED {where}: every constraint met ({figures})"
    why = "; ".join(ver.violations) if ver.violations else "not verified"
    return f"UNVERIFIED: the best controller found FAILS {where}: {why} ({figures})"


def deployed_objective_line(result: TuneResult) -> str:
    """The objective as deployed, beside the continuous optimum's, idealised and deployed."""
    dep = _dep(result)
    spec = result.spec
    crit = spec.criterion.upper()
    row = dep.row("continuous optimum as deployed").check
    as_deployed = (f"{format_number(row.objective, sig=6)} as deployed"
                   + ("" if row.verified else " (fails: " + "; ".join(row.violations) + ")"))
    return (f"objective {crit} ({spec.scenario}): "
            f"{format_number(result.objective_exact, sig=6)} on the exact hybrid loop; the "
            f"continuous optimum: {format_number(dep.continuous.objective_exact, sig=6)} "
            f"idealised, {as_deployed}")


def deployed_solver_line(result: TuneResult) -> str:
    """Where the deployed answer came from: the idealised optimum, IPOPT on the sampled NLP,
    the exact polish."""
    dep = _dep(result)
    runs = ", ".join(f"{name} ({status}, {iters} it.)" for name, status, iters, _ in dep.nlp)
    polish = ("; polished on the exact hybrid loop (Nelder-Mead)" if dep.polished
              else "; the NLP's outcome verified as it stood")
    return (f"solver: the idealised optimum (Padé order {dep.continuous.pade_order}), then IPOPT "
            f"on the sampled NLP (exact ZOH plant and delay, the difference equations"
            f"{', a smooth saturation' if dep.implementation.limited else ''}) from {runs}"
            f"{polish}; {result.wall_time_s:.1f} s")


def _tt_text(result: TuneResult) -> str:
    impl = _dep(result).implementation
    if impl.anti_windup != "back_calculation" or not impl.limited:
        return ""
    tt = impl.tracking_time
    how = {TUNE: "tuned", "rule": "by rule"}.get(str(result.spec.tracking_time), "given")
    value = "-" if isinstance(tt, str) else format_number(float(tt), sig=5)
    return f", Tt = {value} {result.spec.time_unit} ({how})"


def controller_lines(result: TuneResult) -> list[str]:
    """The controller as deployed, for the faceplate: the implementation, b and c (tuned or
    given), the tracking time, and the position form's coefficients."""
    dep = _dep(result)
    impl, c, spec = dep.implementation, dep.controller, result.spec
    t = spec.time_unit
    lim = ("unbounded" if impl.output_limits is None else
           f"[{impl.output_limits[0]:g}, {impl.output_limits[1]:g}]")
    weights = ", ".join(f"{n} = {format_number(getattr(dep.pid, n), sig=4)}"
                        + (" (tuned)" if getattr(spec, n) == TUNE else "") for n in ("b", "c"))
    pf = c.position_form()
    integral = "bt" if impl.discretisation == "tustin" else "bi"
    coeffs = ", ".join(f"{k} = {format_number(float(pf[k]), sig=6)}"
                       for k in (integral, "ad", "bd") if pf.get(k) is not None)
    lines = [f"as deployed:  Ts = {c.Ts:g} {t} ({impl.discretisation}), u in {lim}, "
             f"anti-windup {impl.anti_windup}{_tt_text(result)}; {weights}",
             f"  difference equations (position form): kp = {format_number(pf['kp'], sig=6)}, "
             f"{coeffs}" + (f", ao = Ts/Tt = {format_number(float(pf['ao']), sig=6)}"
                            if pf.get("ao") else "")]
    return lines


def _finite(x: Any) -> Any:
    return x if not isinstance(x, float) or math.isfinite(x) else None


def controller_dict(result: TuneResult) -> dict[str, Any]:
    """result.json's ``controller``: the implementation, b, c and Tt as tuned, the discrete
    algorithm's coefficients (position and velocity form), the step sizes verified, and
    the continuous optimum (idealised and as deployed)."""
    dep = _dep(result)
    row = dep.row("continuous optimum as deployed").check
    return {
        **dep.controller.as_dict(),
        "setpoint_weights": {"b": dep.pid.b, "c": dep.pid.c,
                             "tuned": [n for n in ("b", "c") if getattr(result.spec, n) == TUNE]},
        "tracking_time": _finite(dep.implementation.tracking_time)
        if not isinstance(dep.implementation.tracking_time, str) else None,
        "verified_steps": [{"scenario": s, "size": size, "overshoot_pct": _finite(ov),
                            "settled": ok} for s, size, ov, ok in dep.check.sizes],
        "spectral_radius": dep.check.spectral_radius,
        "continuous_optimum": {
            "kp": dep.continuous.pid.kp, "ki": dep.continuous.pid.ki,
            "kd": dep.continuous.pid.kd, "tf": dep.continuous.pid.tf,
            "objective_idealised": dep.continuous.objective_exact,
            "objective_as_deployed": _finite(row.objective),
            "overshoot_pct_as_deployed": _finite(row.overshoot_pct),
            "verified_as_deployed": row.verified,
        },
        "nlp": [{"start": n, "status": st, "iterations": it, "penalised_objective": _finite(f)}
                for n, st, it, f in dep.nlp],
        "polished": dep.polished,
    }
