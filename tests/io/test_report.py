"""Tests of optune.io.report and optune.io.format: strict JSON, required keys, the comparison
table, UNVERIFIED."""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest

from optune.analysis.simulation import simulate
from optune.io.format import (
    dumps_json,
    format_number,
    markdown_table,
    text_table,
    with_model,
    wrap_line,
)
from optune.io.report import (
    VERIFICATION_STATEMENT,
    compare_dict,
    compare_markdown,
    compare_text,
    comparison_headers,
    comparison_rows,
    comparison_table,
    polish_note,
    responses_csv,
    result_dict,
    result_markdown,
    solver_line,
    summary_text,
)
from optune.model.controller import PID
from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec
from optune.tuning import TuneResult, tune

PLANT = FOPTD(k=1.0, tau=1.0, theta=0.3)
BASELINES = ("imc", "simc-pid", "zn-exact")


@pytest.fixture(scope="module")
def result() -> TuneResult:
    """A fast, real tuning run (fixed Padé order, no polish): about 2 s."""
    spec = TuneSpec(structure="pid", tf=0.01, criterion="itae", horizon=10.0,
                    constraints=Constraints(max_overshoot_pct=0.0), pade_order=4,
                    baselines=BASELINES, polish=False)
    res = tune(PLANT, spec)
    assert res.verified, res.notes
    return res


# --------------------------------------------------------------------------- helpers
def _table_rows(markdown: str) -> list[list[str]]:
    """Cells of the comparison table (the first Markdown table of the text)."""
    lines = [ln for ln in markdown.splitlines() if ln.startswith("| ")]
    header, rows = lines[0], []
    for ln in lines[1:]:
        if ln.startswith("| start |"):  # the starts table begins
            break
        rows.append([c.strip() for c in ln.strip().strip("|").split(" | ")])
    return [[c.strip() for c in header.strip().strip("|").split(" | ")]] + rows


def _split(cell: str) -> tuple[str, str | None]:
    m = re.fullmatch(r"(\S+) \(Padé (\S+)\)", cell)
    return (m.group(1), m.group(2)) if m else (cell, None)


def _flat(text: str) -> str:
    """``text`` with its line breaks (and wrapping indents) as single spaces: for finding a
    sentence of prose that stdout wraps at 100 columns."""
    return " ".join(text.split())


def _close(text: str, value: float) -> bool:
    """The printed ``text`` is ``value`` rounded to the digits shown."""
    if text == "-":
        return value is None or math.isnan(value)
    if text in ("inf", "-inf"):
        return math.isinf(value) and (text == "inf") == (value > 0)
    x = float(text)
    mant = text.split("e")[0]
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    exp = int(text.split("e")[1]) if "e" in text else 0
    unit = 10.0 ** (exp - decimals)
    return abs(x - value) <= 0.5 * unit * (1 + 1e-9) + 1e-12


def _has_nonfinite(obj) -> bool:
    if isinstance(obj, float):
        return not math.isfinite(obj)
    if isinstance(obj, dict):
        return any(_has_nonfinite(v) for v in obj.values())
    if isinstance(obj, list):
        return any(_has_nonfinite(v) for v in obj)
    return False


# --------------------------------------------------------------------------- JSON
REQUIRED = {
    "plant": {"gain", "time_constant", "delay"},
    "optimum": {"kp", "ki", "kd", "tf", "b", "c", "Kc", "Ti", "Td"},
    "objective": {"criterion", "scenario", "value_model", "value_exact"},
    "verification": {"model", "stable", "overshoot_pct", "rise_time", "settling_time", "peak",
                     "ess", "ms", "gain_margin", "phase_margin", "max_control"},
    "solver": {"status", "iterations", "wall_time_s", "pade_order", "warm_start"},
}
TOP = {"plant", "optimum", "objective", "verification", "solver", "baselines", "verified",
       "success", "starts", "notes", "config", "optune_version"}


def test_result_json_is_strict_and_has_required_keys(result: TuneResult) -> None:
    d = result_dict(result, config={"name": "x"})
    text = json.dumps(d, allow_nan=False)  # raises on NaN/inf
    assert not _has_nonfinite(json.loads(text))
    assert TOP <= d.keys()
    for section, keys in REQUIRED.items():
        assert keys <= d[section].keys(), section
    assert d["verification"]["model"] == "exact-delay"
    assert d["verified"] is True and d["status"] == "verified"
    assert d["optimum"]["kp"] == result.pid.kp
    assert d["objective"]["value_exact"] == result.objective_exact
    assert d["objective"]["value_model"] == result.objective_model
    assert d["solver"]["pade_order"] == result.pade_order == 4
    assert [b["name"] for b in d["baselines"]] == [b.name for b in result.baselines]
    for b in d["baselines"]:
        assert {"name", "kp", "ki", "kd", "tf", "meets_constraints", "metrics"} <= b.keys()
        assert b["metrics"]["model"] == "exact-delay"
    assert len(d["starts"]) == len(result.starts)
    assert [s["basin_of"] for s in d["skipped_starts"]] == [s.basin_of for s in result.skipped]
    assert d["config"] == {"name": "x"}
    assert dumps_json(d).endswith("\n")


def test_nan_and_inf_become_null(result: TuneResult) -> None:
    ver = result.verification
    bad = replace(result, pid=PID(kp=1.0),  # no integral action: Ti = inf
                  verification=replace(ver, metrics=replace(ver.metrics, rise_time=math.nan),
                                       frequency=replace(ver.frequency, gain_margin=math.inf)))
    text = dumps_json(result_dict(bad))
    d = json.loads(text)
    assert d["optimum"]["Ti"] is None
    assert d["verification"]["rise_time"] is None
    assert d["verification"]["gain_margin"] is None
    assert "NaN" not in text and "Infinity" not in text


def test_compare_dict_has_null_optimum(result: TuneResult) -> None:
    d = compare_dict(PLANT, result.spec, result.baselines, config={"name": "c"})
    json.dumps(d, allow_nan=False)
    assert d["optimum"] is None and d["verification"] is None
    assert [b["name"] for b in d["baselines"]] == list(BASELINES)
    assert {"plant", "baselines", "config", "optune_version"} <= d.keys()


# --------------------------------------------------------------------------- markdown
def test_markdown_has_a_row_per_controller(result: TuneResult) -> None:
    md = result_markdown(result, title="t")
    rows = _table_rows(md)
    header, body = rows[0], rows[1:]
    assert header == comparison_headers(result.spec)
    assert [r[0] for r in body] == ["optimum"] + [b.name for b in result.baselines]
    assert all(len(r) == len(header) for r in body)
    for word in ("kp", "ki", "kd", "t_s [s]", "t_r [s]", "OV [%]", "peak", "e_ss", "ITAE",
                 "M_s", "GM", "PM [deg]"):
        assert word in header
    assert VERIFICATION_STATEMENT in md
    assert "VERIFIED on the exact delay" in md and "UNVERIFIED" not in md
    for key in ("Solve", "Padé order", "warm start", "## Starts", "## Notes"):
        assert key in md


def test_table_values_equal_the_result(result: TuneResult) -> None:
    rows = _table_rows(result_markdown(result))
    header, body = rows[0], rows[1:]
    col = {h: i for i, h in enumerate(header)}
    controllers = comparison_rows(result)
    assert len(controllers) == len(body)
    n_pade = 0
    for cells, c in zip(body, controllers, strict=True):
        m, f, mp = c.verification.metrics, c.verification.frequency, c.metrics_pade
        exact = {"kp": c.pid.kp, "ki": c.pid.ki, "kd": c.pid.kd, "t_s [s]": m.settling_time,
                 "t_r [s]": m.rise_time, "OV [%]": m.overshoot_pct, "peak": m.peak,
                 "e_ss": m.ess, "ITAE": c.verification.objective, "M_s": f.ms,
                 "GM": f.gain_margin, "PM [deg]": f.phase_margin}
        model = {"t_s [s]": mp.settling_time, "t_r [s]": mp.rise_time,
                 "OV [%]": mp.overshoot_pct, "peak": mp.peak, "e_ss": mp.ess,
                 "ITAE": c.objective_model}
        for name, value in exact.items():
            text, pade = _split(cells[col[name]])
            assert _close(text, value), (c.name, name, cells[col[name]], value)
            if pade is not None:
                n_pade += 1
                assert _close(pade, model[name]), (c.name, name, pade, model[name])
                assert pade != text
            elif name in model:  # not shown: equal at the printed precision
                assert text == _split(cells[col[name]])[0]
        assert cells[col["meets constraints"]] == ("yes" if c.meets else "NO")
    assert n_pade > 0  # zn-exact differs a lot between Padé and exact delay
    # the optimum row: its objective on the exact delay is the result's
    opt = body[0]
    assert _close(_split(opt[col["ITAE"]])[0], result.objective_exact)


def test_unverified_is_marked(result: TuneResult) -> None:
    bad = replace(result, verified=False, success=False)
    md = result_markdown(bad, title="bad")
    assert "UNVERIFIED" in md
    assert "**UNVERIFIED" in md  # bold on its own line, before the tables
    assert md.index("UNVERIFIED") < md.index("## Comparison")
    rows = _table_rows(md)
    assert rows[1][0] == "optimum (UNVERIFIED)"
    assert rows[1][-1] == "NO"
    text = summary_text(bad, title="bad")
    assert "UNVERIFIED" in text and VERIFICATION_STATEMENT in _flat(text)
    d = result_dict(bad)
    assert d["verified"] is False and d["status"] == "unverified"


def test_summary_text(result: TuneResult) -> None:
    text = summary_text(result, title="t", verbose=True)
    assert "kp = " in text and "Kc = " in text and "Ti = " in text
    assert "on the exact delay" in text and "Padé(4) model" in text
    assert VERIFICATION_STATEMENT in _flat(text)
    for b in result.baselines:
        assert b.name in text
    assert "starts:" in text


# --------------------------------------------------------------------------- 100 columns
def test_wrap_line_keeps_the_start_and_indents_the_rest() -> None:
    text = "warning: " + " ".join(f"word{i}" for i in range(40))
    lines = wrap_line(text)
    assert lines[0].startswith("warning: word0 ") and len(lines) > 1
    assert all(len(ln) <= 100 for ln in lines)
    assert all(ln.startswith("  ") and not ln.startswith("   ") for ln in lines[1:])
    assert _flat("\n".join(lines)) == text
    assert wrap_line("  - " + "x " * 60)[1].startswith("    x")   # an indented note
    assert wrap_line("short") == ["short"]
    # words stay whole: no break at a hyphen, a long path on a line of its own
    path = "/a/" + "b" * 120
    assert any(f"{path}:" in ln for ln in wrap_line(f"wrote {path}: result.json"))
    assert all("zn-" not in ln[-3:] for ln in wrap_line("zn-pade, " * 30))


def test_stdout_prose_fits_100_columns(result: TuneResult) -> None:
    """Issue 24 (12): description, warning, statement and solver lines of up to 326
    characters. Every line of tune's and compare's stdout fits 100 columns now, and the
    wrapped text says what the long lines said."""
    long_spec = replace(result.spec, constraints=Constraints(
        max_overshoot_pct=0.0, max_sensitivity=1.9, max_control=80.0, max_settling_time=9.0))
    res = replace(result, spec=long_spec, notes=result.notes + (
        "warning: " + "a long warning that goes on " * 12,))
    for text in (summary_text(res, title="t"),
                 compare_text(PLANT, long_spec, result.baselines, title="t")):
        lines = text.splitlines()
        assert max(map(len, lines)) <= 100, max(lines, key=len)
    # -v adds the table of the IPOPT starts (wider) and the notes, wrapped
    verbose = summary_text(res, title="t", verbose=True).split("\nnotes:\n")[1]
    assert max(map(len, verbose.splitlines())) <= 100
    text = summary_text(res, title="t")
    assert VERIFICATION_STATEMENT in _flat(text) and solver_line(res) in _flat(text)
    warning = next(ln for ln in text.splitlines() if ln.startswith("warning: a long"))
    following = text.splitlines()[text.splitlines().index(warning) + 1]
    assert following.startswith("  ") and "goes on" in following     # continued, indented


# --------------------------------------------------------------------------- polish note
POLISHED = "Solve_Succeeded; polished on the exact delay (SLSQP (finite differences): {})"


def test_a_polish_stopped_by_its_iteration_limit_says_why_the_result_stands(
        result: TuneResult) -> None:
    """Issue 24 (11): "SLSQP (finite differences): Iteration limit reached" beside
    VERIFIED. The note says the verdict does not rest on the polish."""
    res = replace(result, status=POLISHED.format("Iteration limit reached"), polished=True)
    note = polish_note(res)
    assert note is not None
    assert note.startswith("polish: SLSQP stopped before its convergence test (Iteration "
                           "limit reached). The result stands")
    assert "independent of the polish and of its status" in note
    assert "only because they verify with a lower ITAE" in note
    assert note in _flat(summary_text(res, title="t"))
    assert f"- {note}" in result_markdown(res, title="t")
    ok = replace(res, status=POLISHED.format("Optimization terminated successfully"))
    assert polish_note(ok) is None and polish_note(result) is None
    assert "polish: SLSQP" not in summary_text(ok, title="t")


def test_what_the_polish_note_says_is_what_the_tuner_does(monkeypatch) -> None:
    """The note's claims, checked on the tuner: a polish that stops at its iteration limit
    is kept only if its gains verify on the exact delay (by optune.verify, which knows
    nothing of the polish) with a lower objective; gains that fail the verification are
    dropped whatever the polish's status."""
    import optune.tuning.selection as selection
    from optune.analysis import verify
    from optune.tuning.exact_polish import PolishResult
    from optune.tuning.selection import Candidate, best_outcome

    spec = TuneSpec(structure="pi", criterion="iae", horizon=10.0,
                    constraints=Constraints(max_overshoot_pct=0.0))
    start = PID(kp=0.6, ki=0.6)
    ver0 = verify(PLANT, start, spec)
    assert ver0.feasible
    cand = Candidate("start", start, ver0.objective, True, "Solve_Succeeded", 10,
                     verification=ver0)

    def run(pid: PID) -> Candidate:
        monkeypatch.setattr(selection, "polish_candidate", lambda *a, **k: PolishResult(
            pid=pid, message="SLSQP (finite differences): Iteration limit reached",
            converged=False, iterations=40, gradients="finite differences"))
        outcome = type("O", (), {"feasible_exact": True, "pid": start, "name": "start",
                                 "objective_exact": ver0.objective, "status": "ok",
                                 "iterations": 10})()
        best = selection.select(PLANT, spec, [cand], outcome, n_polish=1, first_only=True,
                                notes=[], done=[])
        assert best is not None
        return best

    better = PID(kp=0.9, ki=0.8)          # verifies with a lower IAE
    ver = verify(PLANT, better, spec)
    assert ver.feasible and ver.objective < ver0.objective
    best = run(better)
    assert best.pid == better and best.polished
    assert "Iteration limit reached" in best.status
    fails = PID(kp=3.0, ki=6.0)           # overshoots: fails the exact check
    assert not verify(PLANT, fails, spec).feasible
    best = run(fails)
    assert best.pid == start and not best.polished
    assert best_outcome is not None


def test_compare_markdown(result: TuneResult) -> None:
    md = compare_markdown(PLANT, result.spec, result.baselines, title="cmp")
    rows = _table_rows(md)
    assert [r[0] for r in rows[1:]] == list(BASELINES)
    assert "No optimisation" in md and VERIFICATION_STATEMENT in md
    md_empty = compare_markdown(PLANT, result.spec, [], title="none")
    assert "No baseline rule applies" in md_empty


# --------------------------------------------------------------------------- table helpers
@pytest.mark.parametrize(("value", "kw", "text"), [
    (None, {}, "-"),
    (math.nan, {}, "-"),
    (math.inf, {}, "inf"),
    (-math.inf, {"decimals": 2}, "-inf"),
    (0.0, {}, "0"),
    (-1e-9, {"decimals": 3}, "0.000"),
    (0.112129, {}, "0.1121"),
    (2.6091, {}, "2.609"),
    (784.73, {}, "784.7"),
    (12345.6, {}, "12346"),
    (1.5e-7, {}, "1.500e-07"),
    (1.23456, {"decimals": 2}, "1.23"),
    (1.23456, {"sig": 6}, "1.23456"),
])
def test_format_number(value, kw, text) -> None:
    assert format_number(value, **kw) == text


def test_with_model() -> None:
    assert with_model("0.1125", "0.1128") == "0.1125 (Padé 0.1128)"
    assert with_model("0.1125", "0.1125") == "0.1125"
    assert with_model("0.1125", None) == "0.1125"
    assert with_model("0.1125", "-") == "0.1125"


def test_markdown_and_text_tables() -> None:
    md = markdown_table(["a", "b"], [["x|y", 1], ["z", 2.5]])
    lines = md.splitlines()
    assert lines[0] == "| a | b |"
    assert lines[1] == "|:--|--:|"
    assert lines[2] == "| x\\|y | 1 |"
    txt = text_table(["name", "v"], [["long name", "1"], ["s", "22"]])
    t = txt.splitlines()
    assert t[0].startswith("name") and t[2].startswith("long name")
    assert t[3].endswith("22") and len(t[2]) == len(t[3])
    with pytest.raises(ValueError):
        markdown_table(["a", "b"], [["only one"]])


def test_comparison_table_text_and_markdown_agree(result: TuneResult) -> None:
    rows = comparison_rows(result)
    md = comparison_table(rows, result.spec)
    txt = comparison_table(rows, result.spec, markdown=False)
    for r in rows:
        assert r.name in md and r.name in txt


# --------------------------------------------------------------------------- CSV
def test_responses_csv(result: TuneResult) -> None:
    curves = [("optimum", simulate(PLANT, result.pid, 10.0)),
              ("imc", simulate(PLANT, result.baselines[0].pid, 10.0))]
    text = responses_csv(curves, n=101)
    rows = list(csv.DictReader(io.StringIO(text)))
    assert list(rows[0].keys()) == ["controller", "scenario", "t", "r", "d", "y", "u"]
    assert len(rows) == 2 * 101
    assert {r["controller"] for r in rows} == {"optimum", "imc"}
    opt = [r for r in rows if r["controller"] == "optimum"]
    t = np.array([float(r["t"]) for r in opt])
    assert t[0] == 0.0 and t[-1] == pytest.approx(10.0)
    assert np.allclose(np.diff(t), 0.1)
    y = np.array([float(r["y"]) for r in opt])
    assert np.allclose(y, curves[0][1].y_at(t), atol=1e-8)
    assert float(opt[0]["u"]) == pytest.approx(curves[0][1].u[0], rel=1e-8)
    assert all(r["r"] == "1" and r["d"] == "0" for r in opt)
