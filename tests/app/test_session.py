"""A session's design (optune.app.session): the knob's mapping, the warm re-tune equal to
a fresh tune of the same limit (the oracle: optune.tune in a fresh cache), the sweep's
curve, config.yaml read back to the same config."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from optune.app.session import (
    KNOB_STEPS,
    Session,
    config_yaml,
    knob_of_ms,
    ms_of_knob,
    verdict_word,
)
from optune.io.config import load_config, parse_config
from optune.tuning import SolverCache, tune

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.yaml"


def test_the_knob_maps_fast_to_robust_linearly_in_ms() -> None:
    assert ms_of_knob(0) == 2.0 and ms_of_knob(KNOB_STEPS) == 1.2 and ms_of_knob(50) == 1.6
    for pos in (0, 13, 50, 99, 100):
        assert knob_of_ms(ms_of_knob(pos)) == pytest.approx(pos)
    assert knob_of_ms(None) == 0 and knob_of_ms(3.0) == 0 and knob_of_ms(1.05) == KNOB_STEPS
    with pytest.raises(ValueError, match=r"knob: a position in \[0, 100\]"):
        ms_of_knob(101)


def test_config_yaml_reads_back_to_the_same_config() -> None:
    cfg = load_config(PAPER)
    again = parse_config(yaml.safe_load(config_yaml(cfg)))
    assert again == cfg


@pytest.fixture(scope="module")
def session() -> Session:
    s = Session()
    s.tune(load_config(PAPER))
    return s


def test_the_warm_retune_equals_a_fresh_tune(session: Session) -> None:
    d = session.retune_ms(1.5)
    fresh = tune(*_paper(1.5), cache=SolverCache())
    assert verdict_word(d.result) == "VERIFIED" and fresh.verified
    for k in ("kp", "ki", "kd"):
        assert getattr(d.result.pid, k) == pytest.approx(getattr(fresh.pid, k), rel=1e-3)
    assert d.ms() <= 1.5 + 1e-3
    d = session.with_rules()
    assert [b.name for b in d.result.baselines] == [b.name for b in fresh.baselines]
    assert [b.meets_constraints for b in d.result.baselines] == \
        [b.meets_constraints for b in fresh.baselines]


def _paper(ms: float) -> tuple[object, object]:
    cfg = load_config(PAPER, [f"constraints.max_sensitivity={ms}"])
    return cfg.plant, cfg.spec()


def test_the_sweep_trades_performance_for_robustness(session: Session) -> None:
    to = session.sweep((1.3, 1.5, 1.7, 2.0))
    assert all(to.verified)
    for limit, ms in zip(to.limits, to.ms, strict=True):
        assert ms <= limit + 1e-3
    # a looser M_s limit cannot make the optimum worse
    pairs = sorted(zip(to.limits, to.objective, strict=True))
    assert all(b[1] <= a[1] * (1 + 1e-3) for a, b in zip(pairs, pairs[1:], strict=False))
    assert to.objective[0] == pytest.approx(0.112129, rel=1e-3)   # M_s 2.0: not binding
