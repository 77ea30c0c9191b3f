"""The page's form (optune.app.form): a bad value gets the CLI's message, word for word
(the oracle: ``optune validate --set PATH=VALUE``), and every shipped config survives the
trip config -> form texts -> config."""

from __future__ import annotations

from pathlib import Path

import pytest

from optune.app.form import FORM, check_form, field_of_message, form_values, value_text
from optune.cli import main
from optune.io.config import load_config

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.yaml"


@pytest.mark.parametrize("path, text", [
    ("plant.delay", "-1"), ("plant.gain", "0"), ("plant.time_constant", ".nan"),
    ("constraints.max_sensitivity", "0.9"), ("controller.type", "pidd"),
    ("objective.criterion", "mse"), ("model.pade_order", "13"),
    ("controller.derivative_filter", "{n: -1}"), ("objective.horizon", "1e9"),
    ("plant.uncertainty.delay", "[0.5, 0.2]"), ("baselines", "[imc, nope]"),
])
def test_a_bad_value_gets_the_clis_message(capsys: pytest.CaptureFixture[str], path: str,
                                           text: str) -> None:
    cfg = load_config(PAPER)
    values = form_values(cfg)
    values[path] = text
    checked = check_form(values, cfg.raw)
    assert checked.config is None
    ((where, message),) = checked.errors.items()
    assert main(["validate", str(PAPER), "--set", f"{path}={text}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"optune: error: {message} (in --set {path}={text})"
    assert where == path


@pytest.mark.parametrize("config", sorted(p.name for p in (ROOT / "configs").glob("*.yaml")))
def test_every_shipped_config_survives_the_form(config: str) -> None:
    cfg = load_config(ROOT / "configs" / config)
    checked = check_form(form_values(cfg), cfg.raw)
    assert checked.errors == {}
    got = checked.config
    assert got is not None
    assert got.plant == cfg.plant and got.spec() == cfg.spec()


def test_a_plant_type_shows_its_own_fields() -> None:
    shown = {kind: {f.path for f in FORM if f.section == "plant" and f.applies(kind)}
             for kind in ("foptd", "soptd", "iptd", "tf")}
    assert shown["foptd"] == {"plant.type", "plant.gain", "plant.time_constant",
                              "plant.delay"}
    assert {"plant.time_constants", "plant.natural_period", "plant.damping"} <= shown["soptd"]
    assert {"plant.num", "plant.den"} <= shown["tf"] and "plant.gain" not in shown["tf"]


def test_the_field_of_a_message() -> None:
    paths = [f.path for f in FORM]
    assert field_of_message("plant.delay: must be >= 0, got -1", paths) == "plant.delay"
    assert field_of_message("plant.uncertainty.delay: [lo, hi] ...", paths) == \
        "plant.uncertainty.delay"
    assert field_of_message("config: must be a mapping", paths) == ""
    assert value_text(None) == "" and value_text([10.0, 2.0]) == "[10.0, 2.0]"
    assert value_text({"n": 10.0}) == "{n: 10.0}" and value_text(0.3) == "0.3"
