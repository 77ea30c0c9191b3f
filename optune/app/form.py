"""The page's form: the config's fields, each a YAML path and the text typed for it.

A field's text is read as ``optune tune --set PATH=TEXT`` reads its VALUE (YAML: ``0.3``,
``[10, 2]``, ``{n: 10}``, ``null``; empty = the field's default), and the whole form is
validated by the config reader itself (:func:`optune.io.config.parse_config`, then the
simulator's work limit, as the CLI's ``_load`` does), so a bad value gets the CLI's
one-line message, which the page shows beside the field its path names. The fields are
those of :data:`optune.spec.FIELDS` that have a YAML path, the plant's keys by its type
(:data:`optune.spec.PLANT_KEYS`), and the uncertainty box of a FOPTD.

No web framework is imported here: the page (:mod:`optune.app.page`) reads this table.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from ..errors import ConfigError, ParameterError
from ..io.config import TuneConfig, apply_overrides, config_error, parse_config
from ..spec import FIELD, PLANT_KEYS, PLANT_TYPES, ROBUST_TYPES

__all__ = ["FormField", "FORM", "SECTIONS", "Checked", "form_values", "value_text",
           "check_form", "field_of_message", "plant_fields", "field"]


@dataclass(frozen=True)
class FormField:
    """One input of the page.

    Parameters
    ----------
    path : str
        The YAML path (``plant.delay``), as ``--set`` names it.
    label : str
        What the page shows beside the input.
    section : str
        ``plant``, ``uncertainty``, ``controller``, ``objective``, ``constraints``,
        ``model``.
    choices : tuple of str
        A dropdown's values (empty: a text input holding a YAML value).
    plant_types : tuple of str
        The plant types the field belongs to (empty: every type).
    """

    path: str
    label: str
    section: str
    choices: tuple[str, ...] = ()
    plant_types: tuple[str, ...] = ()

    @property
    def dom_id(self) -> str:
        """The input's element id in the page (``f-plant-delay``)."""
        return "f-" + self.path.replace(".", "-").replace("_", "-")

    def applies(self, plant_type: str) -> bool:
        """Whether the field is part of a config of ``plant_type``."""
        return not self.plant_types or plant_type in self.plant_types


def _choice(key: str) -> tuple[str, ...]:
    f = FIELD[key]
    return tuple(f.choices) if f.kind in ("choice", "structure") else ()


def plant_fields() -> tuple[FormField, ...]:
    """The plant's fields: its type, then every type's keys (each field for the types
    that have it), then the uncertainty box's ranges of the scalar keys (gain,
    time_constant, delay) for the types that have them, and its grid."""
    out = [FormField("plant.type", "plant type", "plant", PLANT_TYPES)]
    seen: dict[str, list[str]] = {}
    for kind in PLANT_TYPES:
        for key in PLANT_KEYS[kind]:
            seen.setdefault(key, []).append(kind)
    out += [FormField(f"plant.{key}", key.replace("_", " "), "plant",
                      plant_types=tuple(kinds)) for key, kinds in seen.items()]
    out += [FormField(f"plant.uncertainty.{key}", f"{key.replace('_', ' ')} range [lo, hi]"
                      if key != "grid" else "grid points per parameter", "uncertainty",
                      plant_types=tuple(k for k in ROBUST_TYPES if key in (*PLANT_KEYS[k],
                                                                           "grid")))
            for key in ("gain", "time_constant", "delay", "grid")]
    return tuple(out)


#: The spec's fields by YAML path (the parts of a pair and the derivative filter's
#: ``{n: N}`` form are typed in their parent's field).
_SPEC_KEYS: tuple[str, ...] = (
    "structure", "tf", "b", "c", "sample_time", "discretisation", "output_limits",
    "anti_windup", "tracking_time",
    "criterion", "scenario", "horizon", "setpoint_step", "load_step", "weights.setpoint",
    "weights.disturbance", "robust",
    "max_overshoot_pct", "max_sensitivity", "max_control", "max_settling_time",
    "max_rise_time", "min_phase_margin", "min_gain_margin", "min_delay_margin",
    "max_complementary_sensitivity", "max_control_sensitivity",
    "pade_order", "baselines",
)


def _spec_field(key: str) -> FormField:
    f = FIELD[key]
    assert f.path is not None
    section = f.path.split(".")[0] if "." in f.path else "model"
    label = f.path.split(".", 1)[-1].replace("_", " ")
    if key == "robust":
        return FormField(f.path, "robust mode", "objective", _choice(key))
    return FormField(f.path, label, section, _choice(key))


#: Every field of the page, in page order.
FORM: tuple[FormField, ...] = plant_fields() + tuple(_spec_field(k) for k in _SPEC_KEYS)
#: The page's sections, in order, with their headings.
SECTIONS: tuple[tuple[str, str], ...] = (
    ("plant", "Plant"), ("uncertainty", "Uncertainty (robust tuning)"),
    ("controller", "Controller"), ("objective", "Objective"),
    ("constraints", "Constraints"), ("model", "Model and rules"))
_BY_PATH: dict[str, FormField] = {f.path: f for f in FORM}


def value_text(value: Any) -> str:
    """The text of a config value in its field: flow YAML (``0.3``, ``[10, 2]``,
    ``{n: 10.0}``), empty for null."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    text = yaml.safe_dump(value, default_flow_style=True, sort_keys=False).strip()
    return text[:-4].strip() if text.endswith("\n...") else text


def _get(mapping: Mapping[str, Any], path: str) -> Any:
    node: Any = mapping
    for key in path.split("."):
        if not isinstance(node, Mapping) or key not in node:
            return None
        node = node[key]
    return node


def form_values(cfg: TuneConfig) -> dict[str, str]:
    """The text of every field for ``cfg`` (its canonical mapping,
    :meth:`TuneConfig.to_dict`); ``plant.type`` always given."""
    full = cfg.to_dict()
    values = {f.path: value_text(_get(full, f.path)) for f in FORM}
    values["plant.type"] = cfg.plant.to_config().get("type", "foptd")
    return values


@dataclass(frozen=True)
class Checked:
    """A form checked by the config reader.

    Attributes
    ----------
    config : TuneConfig or None
        The valid config (None if any field is refused).
    errors : dict
        Field path -> the CLI's one-line message (empty if valid); a message naming no
        field of the form is under ``""``.
    raw : dict
        The raw mapping the form makes (YAML names), as ``optune tune`` would read it.
    """

    config: TuneConfig | None
    errors: dict[str, str]
    raw: dict[str, Any]


def field_of_message(message: str, paths: Sequence[str]) -> str:
    """The field a config message names: the longest of ``paths`` the message starts
    with (``plant.delay: ...``, ``plant.time_constants[1]: ...``), else ``""``."""
    best = ""
    for path in paths:
        if message.startswith(path) and message[len(path):len(path) + 1] in (":", "[", ".", " "):
            best = path if len(path) > len(best) else best
    return best


def check_form(values: Mapping[str, str], base: Mapping[str, Any] | None = None) -> Checked:
    """Validate the form ``values`` (path -> text) as the CLI validates a config.

    ``base`` gives the keys the form has no field for (``name``, ``units``, ``plants``,
    ``plant.units``, ``study`` is dropped). Each field's text is applied as ``--set
    PATH=TEXT`` (empty: left out, the default); the mapping is then parsed by
    :func:`optune.io.config.parse_config` and the simulator's work limit checked
    (:func:`optune.analysis.check_spec_work`).
    """
    base = base or {}
    kind = (values.get("plant.type") or "foptd").strip() or "foptd"
    raw: dict[str, Any] = {k: base[k] for k in ("name", "units", "plants") if k in base}
    plant_base = base.get("plant") if isinstance(base.get("plant"), Mapping) else {}
    raw["plant"] = ({"units": plant_base["units"]}
                    if isinstance(plant_base, Mapping) and "units" in plant_base else {})
    errors: dict[str, str] = {}
    for f in FORM:
        text = str(values.get(f.path, "") or "")
        if not text.strip() or not f.applies(kind if kind in PLANT_TYPES else "foptd"):
            continue
        try:
            raw = apply_overrides(raw, [f"{f.path}={text}"])
        except ConfigError as exc:
            errors[f.path] = str(exc)
    if kind not in PLANT_TYPES:   # the reader's message for the type itself
        raw["plant"]["type"] = kind
    if errors:
        return Checked(None, errors, raw)
    paths = [f.path for f in FORM]
    try:
        cfg = parse_config(raw)
        from ..analysis import check_spec_work  # once the config parses, as the CLI

        check_spec_work(cfg.plant, cfg.spec())
    except ParameterError as exc:   # ConfigError included
        message = str(config_error(exc))
        return Checked(None, {field_of_message(message, paths): message}, raw)
    return Checked(cfg, {}, raw)


def field(path: str) -> FormField:
    """The form field of ``path`` (KeyError if the form has none)."""
    return _BY_PATH[path]
