"""TuneResult as a user meets it: a short repr, ``summary()`` (the command line's text)
and the Jupyter reprs (issue 14)."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import pytest

import optune
from optune.io.report import result_markdown, summary_text
from optune.tuning import RobustResult, TuneResult
from optune.tuning import result as result_module

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def result() -> TuneResult:
    """The paper's problem (configs/paper.yaml) from Python keywords."""
    return optune.tune(optune.FOPTD(1.0, 1.0, 0.3), criterion="itae", horizon=10.0,
                       tf=0.01, constraints=optune.Constraints(max_overshoot_pct=0.0))


def test_tune_takes_the_spec_as_keywords(result: TuneResult) -> None:
    assert result.verified
    assert result.spec == optune.TuneSpec(
        criterion="itae", horizon=10.0, tf=0.01,
        constraints=optune.Constraints(max_overshoot_pct=0.0))


@pytest.fixture(scope="module")
def from_file() -> TuneResult:
    """configs/paper.yaml (the same problem, the paper's baselines only)."""
    return optune.tune_config(ROOT / "configs" / "paper.yaml")


def test_tune_config_takes_a_path_and_overrides(result: TuneResult,
                                                from_file: TuneResult) -> None:
    assert from_file.plant == result.plant and from_file.verified
    assert from_file.spec.criterion == "itae" and from_file.spec.tf == 0.01
    assert from_file.pid.kp == pytest.approx(result.pid.kp, rel=1e-5)
    moved = optune.tune_config(str(ROOT / "configs" / "paper.yaml"),
                               overrides=["plant.delay=0.5"])
    assert moved.plant.theta == 0.5 and moved.verified
    cfg = optune.load_config(ROOT / "configs" / "paper.yaml")
    again = optune.tune_config(cfg, overrides=["plant.delay=0.5"])
    assert again.plant == moved.plant and again.pid.kp == pytest.approx(moved.pid.kp)


def test_repr_is_one_short_line_with_the_gains(result: TuneResult) -> None:
    text = repr(result)
    assert len(text) < 300 and "\n" not in text
    assert str(result) == text  # print(result) too
    assert text.startswith("TuneResult(VERIFIED, FOPTD(k=1, tau=1, theta=0.3), PID: ")
    for name in ("kp", "ki", "kd"):
        assert f"{name}={getattr(result.pid, name):.6g}" in text
    assert f"ITAE {result.objective_exact:.6g}" in text


def test_repr_says_unverified_and_the_structure() -> None:
    r = optune.tune(optune.FOPTD(1.0, 1.0, 0.3), structure="pi", criterion="iae",
                    horizon=10.0)
    flagged = replace(r, verified=False)
    assert repr(flagged).startswith("TuneResult(UNVERIFIED, ")
    assert "PI: kp=" in repr(r) and "kd=" not in repr(r) and "IAE " in repr(r)


def test_robust_reprs_are_short(result: TuneResult) -> None:
    robust = SimpleNamespace(verification=SimpleNamespace(verified=True),
                             design=((result.plant, "nominal"),) * 9, rounds=(None,),
                             price=2.732)
    text = RobustResult.__repr__(robust)  # type: ignore[arg-type]
    assert text == ("RobustResult(VERIFIED on the set, 9 design plants, 1 rounds, "
                    "price of robustness 2.732)")
    assert repr(replace(result, robust=robust)).startswith("TuneResult(VERIFIED (robust), ")


def test_summary_is_the_command_lines_text(result: TuneResult) -> None:
    assert result.summary() == summary_text(result)
    assert result.summary(title="paper", verbose=True) == summary_text(
        result, title="paper", verbose=True)


def test_summary_matches_the_cli_stdout(
        from_file: TuneResult, shipped_tune: Callable[[str], SimpleNamespace]) -> None:
    """``optune tune configs/paper.yaml`` (the run tests/test_cli.py checks) prints the
    summary (then the files it wrote); only the wall time on the solver line differs
    between two runs."""
    run = shipped_tune("paper.yaml")
    assert run.code == 0
    stdout = run.stdout

    def timeless(text: str) -> str:
        return re.sub(r"; [0-9.]+ s$", "", text, flags=re.MULTILINE)

    cfg = optune.load_config(ROOT / "configs" / "paper.yaml")
    expected = timeless(from_file.summary(title=cfg.name or "paper"))
    assert timeless(stdout).startswith(expected)
    assert timeless(stdout)[len(expected):].startswith("wrote ")


def test_markdown_is_the_report_without_files(result: TuneResult) -> None:
    md = result._repr_markdown_()
    assert md == result_markdown(result)
    assert "**VERIFIED on the exact delay" in md and "## Files" not in md
    assert "| **optimum** |" in md or "| optimum |" in md


def test_html_has_the_verdict_and_the_gains_table(result: TuneResult) -> None:
    html = result._repr_html_()
    assert html.startswith('<div class="optune-report">')
    assert "<strong>VERIFIED on the exact delay" in html
    assert "<table>" in html and "<th" in html and ">kp</th>" in html
    assert f">{result.pid.kp:.4g}</td>" in html  # the optimum's row: 2.598
    assert "&lt;=" in html  # the spec line "overshoot <= 0 %" is escaped


def test_without_renderers_summary_says_what_to_do(result: TuneResult,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(result_module, "_RENDERERS", {})
    monkeypatch.setattr(result_module, "RENDERERS_MODULE", "optune.version")  # registers none
    with pytest.raises(RuntimeError, match="no text renderer .* optune.version did not"):
        result.summary()
    with pytest.raises(RuntimeError, match="no markdown renderer"):
        result._repr_markdown_()
    assert len(repr(result)) < 300  # the repr needs no renderer


def test_baseline_rows_show_one_line_each(result: TuneResult) -> None:
    row = next(b for b in result.baselines if b.name == "simc-pid")
    assert repr(row) == (f"BaselineRow('simc-pid', kp=2, ki=1.66667, kd=0.183333; objective "
                         f"{row.verification.objective:.6g} on the exact delay, "
                         "meets constraints: True)")
    assert all(len(repr(b)) < 200 for b in result.baselines)
