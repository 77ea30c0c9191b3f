"""What ``optune fit`` writes: ``fit.json`` (the fit in the YAML names) and
``config.yaml`` (a tuning config with the fitted plant and, for a FOPTD, its uncertainty
box).

The plant is written as the YAML has it: a FOPTD as ``{gain, time_constant, delay}``, a
SOPTD as ``{type: soptd, gain, time_constants: [tau1, tau2], delay}`` (or
``natural_period``, ``damping``), an IPTD as ``{type: iptd, gain, delay}`` (and
``time_constant``). ``plant.uncertainty`` is written for a FOPTD only: robust tuning of
the other classes is not supported (:func:`robust_note` says so in the header and on
the command line); their intervals are in ``fit.json``.

Without ``--config`` the rest of config.yaml is a template for the plant's class
(:func:`template_for`): for a self-regulating plant (FOPTD, SOPTD) the paper config's
setpoint ITAE with zero overshoot (:data:`DEFAULT_TEMPLATE`); for an integrating plant
(IPTD) a PI for the IAE of a load step at the plant input with M_s <= 1.6
(:data:`INTEGRATING_TEMPLATE`): a zero-overshoot setpoint objective drives an
integrating loop's integral action to 0 (its setpoint error integrates to kp (1 -
b)/ki), and a level loop's task is the load. A PID's derivative filter keeps the
paper's ratio to the delay, tf = θ/30, but is never faster than the data's sampling
interval (:func:`derivative_filter`).

A fit that is not identified (:attr:`~optune.identification.StepFit.unidentified`)
gets no config (:func:`fit_config` refuses it) unless forced; a forced config.yaml
says so in its first lines and fit.json has ``identified: false, forced: true``.

Pure functions returning JSON-ready objects or text; nothing is printed or written.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np
import yaml

from ..errors import ParameterError
from ..identification import IPTDFit, StepFit
from ..model.forms import TIME_UNITS
from ..model.plants import FOPTD, IPTD, SOPTD, PlantBox
from ..model.reduction import half_rule
from .config import TuneConfig, parse_config
from .format import clean_json

__all__ = ["YAML_NAMES", "DEFAULT_TEMPLATE", "INTEGRATING_TEMPLATE", "FILTER_PER_DELAY",
           "fit_dict", "uncertainty_ranges", "fit_config", "config_text", "effective_delay",
           "derivative_filter", "template_for", "robust_note", "template_time_unit"]

#: The fitted parameters' names in the YAML (attribute -> config key; the SOPTD's two
#: lags by their dotted path, as ``--set`` and a study sweep name them).
YAML_NAMES: dict[str, str] = {"k": "gain", "tau": "time_constant", "theta": "delay",
                              "y0": "y0", "drift": "drift", "tau1": "time_constants.0",
                              "tau2": "time_constants.1", "natural_period": "natural_period",
                              "damping": "damping"}

#: The template of ``config.yaml`` for a FOPTD or SOPTD without ``--config``: the paper
#: config's objective, constraints and baselines (``configs/paper.yaml``), with the
#: horizon chosen automatically for the fitted plant (the paper's 10 s suit its 1 s time
#: constant only) and a PID whose derivative filter is :func:`derivative_filter`'s.
DEFAULT_TEMPLATE: dict[str, Any] = {
    "objective": {"criterion": "itae", "scenario": "setpoint", "horizon": None},
    "constraints": {"max_overshoot_pct": 0.0, "max_sensitivity": None, "max_control": None,
                    "max_settling_time": None, "max_rise_time": None},
    "model": {"pade_order": "auto"},
    "baselines": ["zn-pade", "zn-exact", "imc", "simc-tight", "simc-smooth", "simc-pid",
                  "amigo"],
}
#: ... for an IPTD (``configs/iptd_level.yaml``'s): a PI for the IAE of a unit load step
#: at the plant input, M_s <= 1.6, the horizon automatic, the baselines the config's
#: default for the plant class.
INTEGRATING_TEMPLATE: dict[str, Any] = {
    "controller": {"type": "pi"},
    "objective": {"criterion": "iae", "scenario": "disturbance", "horizon": None},
    "constraints": {"max_sensitivity": 1.6},
    "model": {"pade_order": "auto"},
}

#: Where the default templates' settings come from (config.yaml's header).
DEFAULT_ORIGIN = ("the paper config (configs/paper.yaml), horizon automatic, derivative "
                  "filter tf = max(theta/30, the data's sampling interval): the paper's "
                  "0.01 s at theta = 0.3 s, never faster than the samples")
#: ... for a SOPTD (:func:`effective_delay`).
DEFAULT_ORIGIN_HALF_RULE = (
    "the paper config (configs/paper.yaml), horizon automatic, derivative filter tf = "
    "max(theta_eff/30, the data's sampling interval): the paper's 0.01 s at theta = 0.3 s, "
    "never faster than the samples; theta_eff the half rule's delay (theta + tau2/2)")
#: ... for an IPTD.
INTEGRATING_ORIGIN = (
    "the template for an integrating plant (configs/iptd_level.yaml's): a PI for the IAE "
    "of a load step at the plant input with M_s <= 1.6, horizon automatic (a zero-"
    "overshoot setpoint ITAE would drive the integral action to 0)")
#: The default template's derivative filter time over the fitted delay (the paper's).
FILTER_PER_DELAY = 0.01 / 0.3


def effective_delay(plant: FOPTD | SOPTD | IPTD) -> float:
    """The delay of the default template's derivative filter: the delay of the plant's
    half-rule FOPTD/IPTD (:func:`optune.model.reduction.half_rule`; Skogestad, J.
    Process Control 13 (2003) 291, sec. 3.1): θ for a FOPTD, θ + τ2/2 with a second lag
    τ2 (two lags; the IPTD's lag)."""
    return half_rule(plant, 1).theta


def derivative_filter(fit: StepFit) -> float:
    """The default template's derivative filter time tf (s): the paper's ratio to the
    delay, :data:`FILTER_PER_DELAY` × :func:`effective_delay`, but never below the data's
    sampling interval (the median of the fit's): the controller is unlikely to run
    faster than the data were logged, and a filter faster than its samples would pass
    the noise the loop cannot act on. Three significant digits."""
    sampling = float(np.median(np.diff(fit.t))) if fit.t.size > 1 else 0.0
    return float(f"{max(FILTER_PER_DELAY * effective_delay(fit.plant), sampling):.3g}")


def template_for(fit: StepFit) -> tuple[dict[str, Any], str]:
    """The default template for the fitted plant's class, and its origin (the header):
    :data:`INTEGRATING_TEMPLATE` for an IPTD, else :data:`DEFAULT_TEMPLATE` with a PID of
    :func:`derivative_filter`'s tf."""
    if fit.plant.integrating:
        return copy.deepcopy(INTEGRATING_TEMPLATE), INTEGRATING_ORIGIN
    raw = copy.deepcopy(DEFAULT_TEMPLATE)
    raw["controller"] = {"type": "pid", "derivative_filter": derivative_filter(fit)}
    # one lag: theta itself; two: the half rule's theta + tau2/2
    return raw, DEFAULT_ORIGIN if fit.plant.order == 1 else DEFAULT_ORIGIN_HALF_RULE


def robust_note(fit: StepFit) -> str | None:
    """Why ``config.yaml`` has no ``plant.uncertainty`` (None for a FOPTD, which has)."""
    if PlantBox.serves(fit.plant):
        return None
    return (f"config.yaml has no plant.uncertainty: robust tuning of {fit.model} plants is "
            f"not supported yet (the fit's {100 * fit.confidence:g} % intervals are in "
            "fit.json)")


def fit_dict(fit: StepFit, *, source: str | None = None,
             columns: Mapping[str, str] | None = None, forced: bool = False,
             time: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The fit as a JSON-ready mapping in the YAML names (``fit.json``).

    Parameters
    ----------
    fit : StepFit
        A FOPTD, SOPTD or IPTD fit.
    source : str, optional
        The data file.
    columns : Mapping, optional
        ``{"time": ..., "input": ..., "output": ...}``: the columns used.
    forced : bool
        A config.yaml was written for a fit that is not identified (``--force``).
    time : Mapping, optional
        How the time column was read (``data.time``: its ``unit``, the ``origin`` of
        date-time stamps, the ``rows`` read).
    """
    names = [YAML_NAMES[k] for k in fit.parameters]
    extra: dict[str, Any] = {}
    if isinstance(fit, IPTDFit):
        extra["lag"] = {"significant": fit.lag_chosen, "covered": fit.lag_covered}
    if not PlantBox.serves(fit.plant):
        extra["robust_tuning"] = robust_note(fit)
    return clean_json({
        "model": fit.model,
        "identified": fit.identified,
        "not_identified": list(fit.unidentified),
        "forced": bool(forced),
        "plant": fit.plant.to_config(),
        "y0": fit.y0,
        "u0": fit.u0,
        "confidence": fit.confidence,
        "standard_errors": {YAML_NAMES[k]: v for k, v in fit.standard_errors.items()},
        "intervals": {YAML_NAMES[k]: list(v) for k, v in fit.intervals.items()},
        "noise_intervals": {YAML_NAMES[k]: list(v) for k, v in fit.noise_intervals.items()},
        "input_timing_s": fit.timing,
        "drift": fit.drift if "drift" in fit.parameters else None,
        "rmse": fit.rmse,
        "r2": fit.r2,
        "residual_autocorrelation_lag1": fit.residual_lag1,
        "verdicts": list(fit.verdicts),
        "notes": list(fit.notes),
        "condition": fit.condition,
        "correlation": {"order": names, "matrix": fit.correlation},
        "noise": {"ar": list(fit.noise.ar), "sigma_innovation": fit.noise.sigma_e,
                  "sigma": fit.noise.sigma},
        "interval_widening": fit.widening,
        "misfit": fit.misfit,
        "settled_time_constants": fit.settled,
        "data": {"file": source, "columns": dict(columns or {}), "samples": int(fit.t.size),
                 "t_start": float(fit.t[0]) if fit.t.size else None,
                 "t_end": float(fit.t[-1]) if fit.t.size else None,
                 "time": dict(time or {"unit": "s"})},
        **extra,
    })


def uncertainty_ranges(fit: StepFit) -> tuple[dict[str, list[float]], list[str]]:
    """The intervals of a FOPTD fit as absolute ``plant.uncertainty`` ranges, and what
    was clipped.

    A range must contain the nominal value (it does), keep the gain's sign, keep τ > 0
    and θ >= 0: a gain interval across 0 is cut at a tenth of the gain, a τ interval
    below a tenth of τ there, a θ interval at 0.

    Returns
    -------
    (dict, list of str)
        ``{gain: [lo, hi], time_constant: [...], delay: [...]}`` and notes on clipping.

    Raises
    ------
    ParameterError
        A SOPTD or IPTD fit (robust tuning of those is not supported).
    """
    p = fit.plant
    if not PlantBox.serves(p):
        raise ParameterError(f"plant.uncertainty: robust tuning of {fit.model} plants is not "
                             "supported (only foptd)")
    out: dict[str, list[float]] = {}
    notes: list[str] = []
    for key, x in (("k", p.k), ("tau", p.tau), ("theta", p.theta)):
        lo, hi = fit.intervals[key]
        new_lo, new_hi = lo, hi
        if key == "k" and x < 0.0:
            new_hi = min(hi, 0.1 * x)
        elif key in ("k", "tau"):
            new_lo = max(lo, 0.1 * x)
        else:
            new_lo = max(lo, 0.0)
        if (new_lo, new_hi) != (lo, hi):
            notes.append(f"{YAML_NAMES[key]}: the interval [{lo:.4g}, {hi:.4g}] cut to "
                         f"[{new_lo:.4g}, {new_hi:.4g}]")
        out[YAML_NAMES[key]] = [float(min(new_lo, x)), float(max(new_hi, x))]
    return out, notes


def fit_config(fit: StepFit, template: Mapping[str, Any] | None = None, *,
               name: str | None = None, force: bool = False
               ) -> tuple[dict[str, Any], TuneConfig]:
    """The tuning config of the fitted plant: ``template`` with ``plant`` replaced.

    Parameters
    ----------
    fit : StepFit
        A FOPTD fit (the plant with ``uncertainty``: its intervals, the template's
        ``plant.uncertainty.grid`` kept), or a SOPTD or IPTD fit (the plant without).
    template : Mapping, optional
        A raw config mapping (YAML names); default :func:`template_for` the plant's
        class. Its ``plant`` and ``name`` are replaced, the rest is kept as written.
    name : str, optional
        The config's ``name``.
    force : bool
        Write the config of a fit that is not identified.

    Returns
    -------
    (dict, TuneConfig)
        The raw mapping (for ``config.yaml``) and the config it parses to.

    Raises
    ------
    ParameterError
        The fit is not identified and ``force`` is False.
    ConfigError
        The template with the fitted plant is not a valid config.
    """
    if not fit.identified and not force:
        raise ParameterError(f"fit: the {fit.model} model is not identified "
                             f"({fit.unidentified[0]}): no config; force=True writes it")
    raw = (template_for(fit)[0] if template is None else copy.deepcopy(dict(template)))
    out: dict[str, Any] = {}
    if name is not None or "name" in raw:
        out["name"] = name if name is not None else raw["name"]
    # the fit is in seconds; the template's times are in its units.time
    per_second = 1.0 / TIME_UNITS.get(template_time_unit(raw), 1.0)
    if PlantBox.serves(fit.plant):
        ranges, _ = uncertainty_ranges(fit)
        old_plant = raw.get("plant")
        old: Mapping[str, Any] = old_plant if isinstance(old_plant, Mapping) else {}
        grid = (old.get("uncertainty") or {}).get("grid") if isinstance(
            old.get("uncertainty"), Mapping) else None
        p = fit.plant.time_scaled(per_second)
        plant: dict[str, Any] = {"gain": p.k, "time_constant": p.tau, "delay": p.theta,
                                 "uncertainty": {key: [x * per_second for x in r]
                                                 if key in ("time_constant", "delay") else r
                                                 for key, r in ranges.items()}}
        if grid is not None:
            plant["uncertainty"]["grid"] = grid
        out["plant"] = plant
    else:
        out["plant"] = fit.plant.time_scaled(per_second).to_config()
    out.update({k: v for k, v in raw.items() if k not in ("name", "plant")})
    return out, parse_config(out)


def template_time_unit(raw: Mapping[str, Any]) -> str:
    """The time unit of a raw config mapping (``units.time``, default ``s``; as given, the
    config's parser judges it)."""
    units = raw.get("units")
    unit = units.get("time", "s") if isinstance(units, Mapping) else "s"
    return unit.strip().lower() if isinstance(unit, str) else unit


def config_text(raw: Mapping[str, Any], fit: StepFit, *, source: str | None = None,
                template: str | None = None, forced: bool = False) -> str:
    """``config.yaml``: a comment header on where the plant came from, then ``raw``
    (``forced``: first, that the fit is not identified and the config was forced)."""
    pct = f"{100 * fit.confidence:g} %"
    note = robust_note(fit)
    if note is None:
        _, notes = uncertainty_ranges(fit)
        second = (f"# plant.uncertainty: the fit's {pct} intervals as absolute ranges; "
                  "`optune tune` designs for the whole box.")
    else:
        notes, second = [], f"# plant: the fitted {fit.model}; {note}."
    head = []
    if forced or not fit.identified:
        head += ["# FORCED (--force): the fitted model is NOT IDENTIFIED; a design on it "
                 "rests on parameters the data do not determine:"]
        head += [f"#   {v}" for v in fit.unidentified]
    head += [
        f"# The plant fitted by `optune fit` to {source or 'a step test'} "
        f"(RMSE {fit.rmse:.4g}, R² {fit.r2:.5f}).",
        second,
        f"# The rest is {template or template_for(fit)[1]}.",
    ]
    head += [f"# {n}" for n in notes]
    if (unit := template_time_unit(raw)) != "s":
        head.append(f"# The fit is in seconds; the plant is written in the template's "
                    f"units.time, {unit}.")
    head += [f"# note: {n}" for n in fit.notes]
    head += [f"# verdict: {v}" for v in fit.verdicts]
    body = yaml.safe_dump(clean_json(raw), sort_keys=False, default_flow_style=None)
    return "\n".join(head) + "\n" + body
