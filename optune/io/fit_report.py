"""What ``optune fit`` writes: ``fit.json`` (the fit in the YAML names) and
``config.yaml`` (a tuning config with the fitted plant and its uncertainty box).

The plant is written as the YAML has it: a FOPTD as ``{gain, time_constant, delay}``, a
SOPTD as ``{type: soptd, gain, time_constants: [tau1, tau2], delay}`` (or
``natural_period``, ``damping``), an IPTD as ``{type: iptd, gain, delay}`` (and
``time_constant``), each with ``plant.uncertainty``: the fit's intervals as absolute
ranges of the plant's fields (an SOPTD's ``time_constants.0``, ``time_constants.1`` or
``natural_period``, ``damping``; :func:`uncertainty_ranges`).

Without ``--config`` the rest of config.yaml is a template for the plant's class
(:func:`template_for`): for a self-regulating plant (FOPTD, SOPTD) the paper config's
setpoint ITAE with zero overshoot (:data:`DEFAULT_TEMPLATE`); for an integrating plant
(IPTD) a PI for the IAE of a load step at the plant input with M_s <= 1.6
(:data:`INTEGRATING_TEMPLATE`): a zero-overshoot setpoint objective drives an
integrating loop's integral action to 0 (its setpoint error integrates to kp (1 -
b)/ki), and a level loop's task is the load. A PID's derivative filter keeps the
paper's ratio to the delay, tf = θ/30, but is never faster than the data's sampling
interval (:func:`derivative_filter`).

The controller as it will run (issue 21): config.yaml's ``controller.sample_time`` is the
data's sampling interval (:func:`~optune.identification.sampling_interval`: the median of
the positive time steps, in the config's ``units.time``, 12 significant digits), written
as the real key so that ``optune tune`` designs a sampled controller, with a comment
above it: it is the logging interval, a suggestion, not necessarily the controller's
scan time (set that, or null for a continuous design, then without output limits). A
template's own ``sample_time`` is kept. With the actuator's range (``--input-range LO
HI``, in input units as logged; :func:`check_input_range`) ``controller.output_limits`` is
``[LO - u0, HI - u0]``, u0 the input before the step (the config's deviation variables:
u = 0 at rest), and a PI or PID gets ``anti_windup: back_calculation`` with
``tracking_time: rule`` (Tt = √(Ti·Td), Ti for a PI; Åström & Hägglund, Advanced PID
Control, 2006, sec. 3.5): the anti-windup a PLC's PID block has, its tracking time by
the textbook rule; a template's ``anti_windup`` is kept. A robust config (a FOPTD's
``plant.uncertainty``, a template's ``plants``) gets these keys as comments: the box is
what the fit measured and is tuned continuous by default (the established robust design,
seconds); uncommented, the controller as deployed is tuned on the box, every plant on the
exact hybrid loop (:func:`optune.tuning.deployed.deploy_robust`, slower), or without
``plant.uncertainty`` on the nominal plant.

A fit that is not identified (:attr:`~optune.identification.StepFit.unidentified`)
gets no config (:func:`fit_config` refuses it) unless forced; a forced config.yaml
says so in its first lines and fit.json has ``identified: false, forced: true``.

Pure functions returning JSON-ready objects or text; nothing is printed or written.
"""

from __future__ import annotations

import copy
import math
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from ..errors import ParameterError
from ..identification import IPTDFit, SamplingInterval, StepFit, sampling_interval
from ..model.forms import TIME_UNITS
from ..model.plants import FOPTD, IPTD, SOPTD
from ..model.reduction import half_rule
from ..spec import FIELD
from .config import TuneConfig, parse_config
from .format import clean_json

__all__ = ["YAML_NAMES", "DEFAULT_TEMPLATE", "INTEGRATING_TEMPLATE", "FILTER_PER_DELAY",
           "InputRange", "check_input_range", "suggested_sample_time",
           "suggested_controller", "deployed_notes", "fit_dict", "uncertainty_ranges",
           "fit_config", "config_text",
           "effective_delay", "derivative_filter", "template_for",
           "template_time_unit"]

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
    sampling = sampling_interval(fit.t).median if fit.t.size > 1 else 0.0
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


@dataclass(frozen=True)
class InputRange:
    """The actuator's range in input units, absolute as the data log the input
    (:func:`check_input_range` checks it against the data).

    Parameters
    ----------
    low, high : float
        The range's ends, ``low < high``, finite.
    """

    low: float
    high: float

    def output_limits(self, u0: float) -> tuple[float, float]:
        """``controller.output_limits``: the range in the deviation variables of the step,
        ``(low - u0, high - u0)`` (u0 the input before the step), to 12 significant
        digits (``100 - 22.7`` is 77.3, not 77.30000000000001)."""
        return (float(f"{self.low - u0:.12g}") + 0.0, float(f"{self.high - u0:.12g}") + 0.0)


def check_input_range(low: Any, high: Any, u: Sequence[float] | np.ndarray, *,
                      name: str = "input_range", column: str = "u"
                      ) -> tuple[InputRange, list[str]]:
    """The actuator's range checked against the recorded input, and warnings.

    Parameters
    ----------
    low, high : float or str
        The range's ends in input units (as logged).
    u : array_like
        The recorded input, one value per data row (``u[0]`` the input before the step,
        ``u[-1]`` the step's final input).
    name, column : str
        The range's and the input's names in messages (``--input-range``, the CSV's
        column).

    Returns
    -------
    (InputRange, list of str)
        The range, and a warning where the recorded input leaves it.

    Raises
    ------
    ParameterError
        One line starting with ``name``: not two finite numbers, ``low >= high``, the
        range not containing the input before the step (u0) or the step's final input.
    """
    ends = []
    for v in (low, high):
        try:
            x = float(v) if not isinstance(v, bool) else math.nan
        except (TypeError, ValueError):
            x = math.nan
        if not math.isfinite(x):
            raise ParameterError(f"{name}: must be two finite numbers LO HI (the actuator's "
                                 f"range in input units), got {low!s} {high!s}")
        ends.append(x)
    lo, hi = ends
    if not lo < hi:
        raise ParameterError(f"{name}: LO must be below HI (the actuator's range in input "
                             f"units), got {lo:g} {hi:g}")
    u = np.asarray(u, dtype=float)
    for value, what in ((u[0], f"the input before the step, u0 = {u[0]:g} ('{column}', "
                                "row 1)"),
                        (u[-1], f"the step's final input, {u[-1]:g} ('{column}', row "
                                f"{u.size})")):
        if not lo <= value <= hi:
            raise ParameterError(f"{name}: [{lo:g}, {hi:g}] must contain {what}: the "
                                 "actuator must be able to hold it")
    warnings = []
    out = np.flatnonzero((u < lo) | (u > hi))
    if out.size:
        warnings.append(f"the recorded '{column}' leaves {name} [{lo:g}, {hi:g}] in "
                        f"{out.size} of {u.size} rows (from row {out[0] + 1}; it spans "
                        f"{u.min():g} to {u.max():g}): an actuator of that range could not "
                        "have given the test's input")
    return InputRange(lo, hi), warnings


def suggested_sample_time(sampling: SamplingInterval, per_second: float = 1.0) -> float:
    """The data's sampling interval as ``controller.sample_time`` in a time unit
    (``per_second``: that unit per second), to 12 significant digits (a millisecond log's
    0.09999999999999998 s is 0.1)."""
    return float(f"{sampling.median * per_second:.12g}")


def _has_integral(controller: Mapping[str, Any]) -> bool:
    kind = controller.get("type", "pid")
    return isinstance(kind, str) and kind.strip().lower() in ("pi", "pid")


def fit_dict(fit: StepFit, *, source: str | None = None,
             columns: Mapping[str, str] | None = None, forced: bool = False,
             time: Mapping[str, Any] | None = None,
             sampling: SamplingInterval | None = None,
             input_range: InputRange | None = None) -> dict[str, Any]:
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
    sampling : SamplingInterval, optional
        The file's time steps (default: the fit's samples'): ``sample_time_suggested``
        (s, :func:`suggested_sample_time`) and ``data.sampling``.
    input_range : InputRange, optional
        The actuator's range: ``input_range`` and ``output_limits`` (null without).
    """
    names = [YAML_NAMES[k] for k in fit.parameters]
    steps = sampling_interval(fit.t) if sampling is None else sampling
    extra: dict[str, Any] = {}
    if isinstance(fit, IPTDFit):
        extra["lag"] = {"significant": fit.lag_chosen, "covered": fit.lag_covered}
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
        "sample_time_suggested": suggested_sample_time(steps),
        "input_range": None if input_range is None else [input_range.low, input_range.high],
        "output_limits": None if input_range is None
        else list(input_range.output_limits(fit.u0)),
        "data": {"file": source, "columns": dict(columns or {}), "samples": int(fit.t.size),
                 "t_start": float(fit.t[0]) if fit.t.size else None,
                 "t_end": float(fit.t[-1]) if fit.t.size else None,
                 "time": dict(time or {"unit": "s"}),
                 "sampling": {"median_s": steps.median, "shortest_s": steps.shortest,
                              "longest_s": steps.longest, "steps": steps.steps,
                              "repeated_stamps": steps.repeated, "regular": steps.regular}},
        **extra,
    })


def uncertainty_ranges(fit: StepFit) -> tuple[dict[str, list[float]], list[str]]:
    """The intervals of a fit as absolute ``plant.uncertainty`` ranges of its plant's
    fields, and what was clipped.

    A range must contain the nominal value (it does), keep the gain's sign, keep the lags,
    a period and a damping > 0 and θ >= 0: a gain interval across 0 is cut at a tenth of
    the gain, a lag's (period's, damping's) interval below a tenth of its value there, a
    θ interval at 0.

    Returns
    -------
    (dict, list of str)
        ``{gain: [lo, hi], time_constant: [...], delay: [...]}`` (an FOPTD; an SOPTD's
        ``time_constants.0``, ``time_constants.1`` or ``natural_period``, ``damping``, an
        IPTD's lag ``time_constant``) and notes on clipping.
    """
    p = fit.plant
    fields = p.fields()
    out: dict[str, list[float]] = {}
    notes: list[str] = []
    for key, (lo, hi) in fit.intervals.items():
        path = YAML_NAMES.get(key)
        if path not in fields:
            continue        # y0, the drift: not the plant's
        x = fields[path]
        rule = FIELD[f"plant.{path.partition('.')[0]}"].rule
        new_lo, new_hi = lo, hi
        if rule == "non-zero" and x < 0.0:
            new_hi = min(hi, 0.1 * x)
        elif rule in ("non-zero", "> 0"):
            new_lo = max(lo, 0.1 * x)
        else:
            new_lo = max(lo, 0.0)
        if (new_lo, new_hi) != (lo, hi):
            notes.append(f"{path}: the interval [{lo:.4g}, {hi:.4g}] cut to "
                         f"[{new_lo:.4g}, {new_hi:.4g}]")
        out[path] = [float(min(new_lo, x)), float(max(new_hi, x))]
    ordered = {path: out[path] for path in fields if path in out}
    return ordered, notes


def fit_config(fit: StepFit, template: Mapping[str, Any] | None = None, *,
               name: str | None = None, force: bool = False,
               sampling: SamplingInterval | None = None,
               input_range: InputRange | None = None
               ) -> tuple[dict[str, Any], TuneConfig]:
    """The tuning config of the fitted plant: ``template`` with ``plant`` replaced and
    the controller as deployed suggested by the data (the module's description).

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
    sampling : SamplingInterval, optional
        The data file's time steps (default: the fit's samples'; the same median, a
        repeated stamp being one sample): ``controller.sample_time`` unless the template
        has one.
    input_range : InputRange, optional
        The actuator's range (:func:`check_input_range`): ``controller.output_limits``
        about the fit's u0 and, for a PI or PID without a template's ``anti_windup``,
        back-calculation with its tracking time by rule.

    Returns
    -------
    (dict, TuneConfig)
        The raw mapping (for ``config.yaml``) and the config it parses to. A robust
        config (``plant.uncertainty`` or ``plants``) gets none of the suggested keys
        (the box is tuned continuous by default): :func:`config_text` writes them as
        comments.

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
    ranges, _ = uncertainty_ranges(fit)
    old_plant = raw.get("plant")
    old: Mapping[str, Any] = old_plant if isinstance(old_plant, Mapping) else {}
    grid = (old.get("uncertainty") or {}).get("grid") if isinstance(
        old.get("uncertainty"), Mapping) else None
    p = fit.plant.time_scaled(per_second)
    # each field scales by one factor in a new time unit (a time by it, an integrating
    # plant's velocity gain by its inverse): its range by the same
    factor = {key: p.fields()[key] / x for key, x in fit.plant.fields().items() if x != 0.0}
    plant: dict[str, Any] = {**p.to_config(),
                             "uncertainty": {key: [v * factor.get(key, 1.0) for v in r]
                                             for key, r in ranges.items()}}
    if grid is not None:
        plant["uncertainty"]["grid"] = grid
    out["plant"] = plant
    out.update({k: v for k, v in raw.items() if k not in ("name", "plant")})
    cfg = parse_config(out)
    ctrl = suggested_controller(out, fit, sampling=sampling, input_range=input_range)
    if ctrl is None or cfg.spec().is_robust:   # robust: the suggestions are comments
        return out, cfg
    out["controller"] = ctrl
    return out, parse_config(out)


def suggested_controller(raw: Mapping[str, Any], fit: StepFit, *,
                         sampling: SamplingInterval | None = None,
                         input_range: InputRange | None = None) -> dict[str, Any] | None:
    """The controller section of the config ``raw`` with the keys as deployed that the
    data suggest (the module's description; the template's own kept), in ``raw``'s
    ``units.time``; None if ``raw``'s controller is not a mapping (the parser says why)."""
    controller = raw.get("controller")
    if not (controller is None or isinstance(controller, Mapping)):
        return None
    ctrl = dict(controller or {})
    steps = sampling_interval(fit.t) if sampling is None else sampling
    per_second = 1.0 / TIME_UNITS.get(template_time_unit(raw), 1.0)
    ctrl.setdefault("sample_time", suggested_sample_time(steps, per_second))
    if input_range is not None:
        ctrl["output_limits"] = list(input_range.output_limits(fit.u0))
        if "anti_windup" not in ctrl and _has_integral(ctrl):
            ctrl["anti_windup"] = "back_calculation"
            ctrl.setdefault("tracking_time", "rule")
    return ctrl


def _commented(raw: Mapping[str, Any], fit: StepFit, sampling: SamplingInterval | None,
               input_range: InputRange | None) -> dict[str, Any]:
    """The suggested keys :func:`fit_config` left out of a robust config (written as
    comments: the box is tuned continuous by default)."""
    ctrl = suggested_controller(raw, fit, sampling=sampling, input_range=input_range)
    given = raw.get("controller") or {}
    return {} if ctrl is None else {k: v for k, v in ctrl.items() if k not in given}


def template_time_unit(raw: Mapping[str, Any]) -> str:
    """The time unit of a raw config mapping (``units.time``, default ``s``; as given, the
    config's parser judges it)."""
    units = raw.get("units")
    unit = units.get("time", "s") if isinstance(units, Mapping) else "s"
    return unit.strip().lower() if isinstance(unit, str) else unit


def deployed_notes(raw: Mapping[str, Any], fit: StepFit, *,
                   sampling: SamplingInterval | None = None,
                   input_range: InputRange | None = None) -> dict[str, str]:
    """What config.yaml's controller keys as deployed mean, one sentence per key written
    (``sample_time``; with ``input_range``, ``output_limits`` and the anti-windup; for a
    robust config, why they are comments): config.yaml's comments above them and
    ``optune fit``'s notes."""
    commented = _commented(raw, fit, sampling, input_range)
    given = raw.get("controller")
    if not isinstance(given, Mapping) and given is not None:
        return {}
    ctrl = {**(given or {}), **commented}
    steps = sampling_interval(fit.t) if sampling is None else sampling
    unit = template_time_unit(raw)
    value = suggested_sample_time(steps, 1.0 / TIME_UNITS.get(unit, 1.0))
    limits = "output_limits" in ctrl and ctrl["output_limits"] is not None
    notes: dict[str, str] = {}
    if commented:
        one = len(commented) == 1
        notes["robust"] = (
            f"{', '.join(commented)} as {'a comment' if one else 'comments'}: the box "
            "(plant.uncertainty) is tuned continuous by default; uncomment "
            f"{'it' if one else 'them'} to tune the controller as deployed on the box (every "
            "plant on the exact hybrid loop, slower), and remove plant.uncertainty for the "
            "nominal plant alone")
    if "sample_time" in ctrl:
        if ctrl["sample_time"] == value:
            how = steps.describe() if unit != "s" else steps.irregularities()
            how = f" ({how})" if how else ""
            notes["sample_time"] = (
                f"sample_time: {value:g} {unit}, the data's sampling interval{how}, as a "
                "suggestion: the logging interval need not be the controller's scan time; "
                "set the scan time, or null for a continuous design"
                + (" (without output_limits)" if limits else ""))
        else:
            kept = " (null: a continuous design)" if ctrl["sample_time"] is None else ""
            notes["sample_time"] = (f"sample_time: the template's{kept}; the data were "
                                    f"logged every {steps.describe()}")
    if input_range is not None and limits:
        notes["output_limits"] = (
            f"output_limits: the actuator's range [{input_range.low:g}, "
            f"{input_range.high:g}] less u0 = {fit.u0:g}, the input before the step (the "
            "config's deviation variables: u = 0 at rest)")
        if ctrl.get("anti_windup") == "back_calculation" and ctrl.get("tracking_time") == \
                "rule":
            notes["anti_windup"] = (
                "anti_windup: back-calculation, its tracking time by rule (sqrt(Ti Td); Ti "
                "for a PI); clamping, or a tracking_time in s or tune, are the alternatives")
    return notes


def _entry(key: str, value: Any) -> str:
    """``key: value`` as YAML: a collection of scalars in flow style (``[lo, hi]``), as
    one ``yaml.safe_dump(default_flow_style=None)`` of the whole config writes it."""
    flow = None if isinstance(value, (Mapping, list, tuple)) else False
    return yaml.safe_dump({key: value}, sort_keys=False, default_flow_style=flow)


def _body(raw: Mapping[str, Any], comments: Mapping[str, str],
          commented: Mapping[str, Any]) -> str:
    """``raw`` as YAML, the controller section in block style with ``comments`` above
    its keys (without the key's name: the key follows), and the ``commented`` keys at
    its end as comment lines."""
    def note(key: str) -> list[str]:
        if key not in comments:
            return []
        text = comments[key].removeprefix(f"{key}: ")   # the key follows
        return [f"  # {line}\n" for line in textwrap.wrap(text + ".", 86,
                                                         break_on_hyphens=False)]

    def controller(value: Mapping[str, Any]) -> list[str]:
        lines = ["controller:\n"]
        for k, v in value.items():
            lines += note(k) + [textwrap.indent(_entry(k, v), "  ")]
        if commented:
            lines += note("robust")
            for k, v in commented.items():
                lines += note(k) + [textwrap.indent(_entry(k, v), "  # ")]
        return lines

    parts = []
    for key, value in raw.items():
        if key == "controller" and isinstance(value, Mapping) and (value or commented):
            parts += controller(value)
        else:
            parts.append(_entry(key, value))
    if commented and "controller" not in raw:
        parts += controller({})
    return "".join(parts)


def config_text(raw: Mapping[str, Any], fit: StepFit, *, source: str | None = None,
                template: str | None = None, forced: bool = False,
                sampling: SamplingInterval | None = None,
                input_range: InputRange | None = None) -> str:
    """``config.yaml``: a comment header on where the plant came from, then ``raw``
    (``forced``: first, that the fit is not identified and the config was forced), the
    controller's keys as deployed with :func:`deployed_notes` as comments above them."""
    pct = f"{100 * fit.confidence:g} %"
    _, notes = uncertainty_ranges(fit)
    second = (f"# plant.uncertainty: the fit's {pct} intervals as absolute ranges; "
              "`optune tune` designs for the whole box.")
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
    comments = deployed_notes(raw, fit, sampling=sampling, input_range=input_range)
    commented = clean_json(_commented(raw, fit, sampling, input_range))
    return "\n".join(head) + "\n" + _body(clean_json(raw), comments, commented)
