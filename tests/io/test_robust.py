"""Tests of optune.io.robust (and the robust parts of optune.io.report): the ``robust``
section of result.json, the verdict on the set, the Robustness section of report.md, the
stdout lines. One small real robust run (PI, a gain and delay box, an extra plant)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from optune.io.format import dumps_json
from optune.io.report import result_dict, result_markdown, summary_text
from optune.io.robust import (
    BASE_ROLES,
    checked_counts,
    robust_dict,
    robust_verdict_line,
    set_text,
    worst_plant,
)
from optune.model.controller import PID
from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec, Uncertainty
from optune.tuning import TuneResult, tune

PLANT = FOPTD(k=1.0, tau=1.0, theta=0.3)
EXTRA = FOPTD(k=1.02, tau=1.1, theta=0.3)
SPEC = TuneSpec(structure="pi", criterion="iae", horizon=10.0,
                constraints=Constraints(max_overshoot_pct=5.0),
                uncertainty=Uncertainty(gain=0.1, delay=0.1), plants=(EXTRA,),
                baselines=("imc", "simc-tight", "zn-exact"), pade_order=2)
HOWS = set(BASE_ROLES) | {"grid", "search", "design"}


@pytest.fixture(scope="module")
def result() -> TuneResult:
    res = tune(PLANT, SPEC)
    assert res.robust is not None and res.verified, res.notes
    return res


def _in_box(p: dict, box: dict) -> bool:
    return all(box[k][0] - 1e-12 <= p[k] <= box[k][1] + 1e-12
               for k in ("gain", "time_constant", "delay"))


def _in_set(p: dict, d: dict) -> bool:
    return _in_box(p, d["set"]["box"]) or p in d["extra_plants"]


def test_result_json_has_the_robust_section(result: TuneResult) -> None:
    d = json.loads(dumps_json(result_dict(result)))      # strict JSON
    r = d["robust"]
    for key in ("mode", "set", "extra_plants", "design", "rounds", "worst_case", "grid_size",
                "grid_points", "counts", "checks", "price_of_robustness", "price",
                "nominal_optimum", "baselines", "verified", "binding_plant", "horizon"):
        assert key in r, key
    assert r["mode"] == "nominal" and r["verified"] is True
    box = r["set"]["box"]
    assert box["gain"] == pytest.approx([0.9, 1.1]) and box["delay"] == pytest.approx([0.27, 0.33])
    assert box["time_constant"] == [1.0, 1.0] and box["uncertain"] == ["gain", "delay"]
    assert r["extra_plants"] == [{"gain": 1.02, "time_constant": 1.1, "delay": 0.3}]
    assert r["grid_size"] == 25 and r["grid_points"] == 5
    # what was checked and how: the grid is all there, every check says how it was found
    hows = [c["how"] for c in r["checks"]]
    assert set(hows) <= HOWS and hows.count("grid") + hows.count("nominal") >= 1
    assert r["counts"]["plants"] == len(r["checks"]) >= r["grid_size"]
    assert all(c["feasible"] for c in r["checks"])
    # the design set with roles; the nominal and the extra plant are in it
    roles = {x["role"] for x in r["design"]}
    assert {"nominal", "extra", "vertex"} <= roles
    assert len(r["rounds"]) >= 1 and r["rounds"][-1]["verified"] is True


def test_worst_case_values_occur_at_plants_of_the_set(result: TuneResult) -> None:
    r = robust_dict(result)
    wc = r["worst_case"]
    assert {"stable", "max_overshoot_pct", "objective"} <= wc.keys()
    ov = wc["max_overshoot_pct"]
    assert ov["limit"] == 5.0 and ov["meets"] is True and ov["how"] in HOWS
    assert 0.0 <= ov["value"] <= 5.0 + 1e-3
    for q, w in wc.items():
        assert _in_set(w["plant"], r), (q, w)
    # the worst overshoot is the largest of every check's
    checks = result.robust.verification.checks
    assert ov["value"] == pytest.approx(max(c.verification.metrics.overshoot_pct
                                            for c in checks))
    assert wc["objective"]["value"] == pytest.approx(result.robust.verification.worst_objective)
    for b in r["baselines"] + [r["nominal_optimum"]]:
        for w in b["worst_case"].values():
            assert _in_set(w["plant"], r)


def test_price_of_robustness_is_the_ratio_of_the_nominal_objectives(result: TuneResult
                                                                     ) -> None:
    r = robust_dict(result)
    p = r["price"]
    assert p["value"] == r["price_of_robustness"] == pytest.approx(
        p["robust_nominal_objective"] / p["nominal_optimum_objective"], rel=1e-12)
    assert p["nominal_optimum_objective"] == pytest.approx(
        result.robust.nominal.objective_exact)
    assert r["price_of_robustness"] >= 1.0 - 1e-6


def test_baselines_on_the_set_say_what_was_checked(result: TuneResult) -> None:
    r = robust_dict(result)
    names = [b["name"] for b in r["baselines"]]
    assert names == ["imc", "simc-tight", "zn-exact"]
    for b in r["baselines"]:
        assert b["checked"] in ("set", "base")
        assert b["robustly_feasible"] == (b["full"] and not b["violations"])
        if b["checked"] == "base":          # stopped at a failing base plant, no grid
            assert b["counts"]["grid"] == 0 and not b["robustly_feasible"]
            assert {c for c in (w["how"] for w in b["worst_case"].values())} <= set(BASE_ROLES)
    zn = r["baselines"][2]
    assert zn["robustly_feasible"] is False and zn["worst_overshoot_pct"] > 5.0


def test_mean_objective_of_a_base_only_row_is_over_the_base_plants(result: TuneResult
                                                                   ) -> None:
    rr = result.robust
    for b in rr.baselines:
        rv = b.verification
        if not b.full:
            objs = [c.verification.objective for c in rv.checks]
            assert rv.mean_objective == pytest.approx(sum(objs) / len(objs), rel=1e-12)
            assert "design" not in {c.how for c in rv.checks}


def test_verdict_and_stdout(result: TuneResult) -> None:
    line = robust_verdict_line(result)
    counts = checked_counts(result.robust.verification, design=len(result.robust.design))
    assert line.startswith("VERIFIED (robust) on the exact delay")
    assert f"{counts['plants']} plants" in line and "grid 25" in line
    out = summary_text(result)
    assert "VERIFIED (robust)" in out and "price of robustness" in out
    assert "on the nominal plant:" in out
    assert "rules robustly feasible:" in out
    assert "robust optimum" in out and "nominal optimum" in out
    assert set_text(result.spec) in out
    assert set_text(result.spec).startswith("±10 % gain, ±10 % delay, 1 extra plant")


def test_report_has_the_robustness_section(result: TuneResult) -> None:
    md = result_markdown(result, files=["envelope.png"])
    assert "## Robustness" in md and "### Rounds" in md and "### Controllers on the set" in md
    sec = md.split("## Robustness", 1)[1].split("## Solver", 1)[0]
    assert "**VERIFIED (robust)" in sec
    assert "price of robustness" in sec
    assert "| extra |" in sec and "| vertex |" in sec and "worst overshoot" in sec
    assert "Final design set:" in sec
    # a vertex row holds the vertex
    rows = [ln for ln in sec.splitlines() if ln.startswith("| vertex |")]
    assert len(rows) == 4
    assert any("| 1.100 |" in ln and "| 0.3300 |" in ln for ln in rows)


def test_unverified_verdict_names_the_binding_plant(result: TuneResult) -> None:
    rr = result.robust
    rv = rr.verification
    # the same run, as if a plant of its checks had failed
    c = rv.checks[-1]
    bad_ver = type(c.verification)(**{**c.verification.__dict__, "feasible": False,
                                      "violations": ("overshoot 9 % > 5 %",)})
    bad = type(c)(c.plant, c.how, bad_ver, {**c.excess, "max_overshoot_pct": 0.04})
    worst = {**rv.worst, "max_overshoot_pct": (0.04, bad)}
    rv2 = type(rv)(**{**rv.__dict__, "verified": False, "checks": rv.checks[:-1] + (bad,),
                      "worst": worst, "violations": ("overshoot 9 % > 5 % (plant ...)",)})
    res2 = type(result)(**{**result.__dict__, "verified": False,
                           "robust": type(rr)(**{**rr.__dict__, "verification": rv2})})
    line = robust_verdict_line(res2)
    assert line.startswith("UNVERIFIED (robust)")
    assert f"k = {c.plant.k:.4g}, tau = {c.plant.tau:.4g}, theta = {c.plant.theta:.4g}" in line
    assert "overshoot 9 % > 5 %" in line
    assert worst_plant(rv2) == (bad, "max_overshoot_pct")
    assert "UNVERIFIED" in result_markdown(res2)


# --------------------------------------------------------------------------- unstable rules
def _closed_loop_poles(plant: FOPTD, pid: PID) -> np.ndarray:
    """Poles of the loop with the delay as a Padé(10) approximant, by python-control only
    (an oracle independent of optune's Nyquist count)."""
    import control as ct

    s = ct.tf("s")
    num, den = ct.pade(plant.theta, 10)
    G = plant.k / (plant.tau * s + 1) * ct.tf(num, den)
    C = pid.kp + pid.ki / s + pid.kd * s / (pid.tf * s + 1)
    return ct.poles(ct.feedback(G * C, 1))


def test_a_rule_unstable_on_the_set_reads_unstable_not_a_huge_overshoot() -> None:
    """Issue 24 (10): ``optune compare`` on a robust config printed ``worst OV
    6532850188.017 %`` for a rule that destabilises a plant of the set. The tables say
    "unstable" (text and Markdown) and result.json keeps its numbers beside
    stable_on_set: false; a rule stable on every plant keeps its figures."""
    from optune.analysis import PlantSet, screen_set
    from optune.io.robust import (
        UNSTABLE,
        robust_compare_dict,
        robust_compare_lines,
        robust_rows_table,
        unstable_checks,
    )
    from optune.rules import baseline_rows
    from optune.tuning import RobustBaseline

    spec = TuneSpec(structure="pid", tf=0.01, criterion="itae", horizon=10.0,
                    constraints=Constraints(max_overshoot_pct=0.0),
                    uncertainty=Uncertainty(gain=0.1, time_constant=0.1, delay=0.5),
                    baselines=("zn-pade", "imc"))
    pset = PlantSet.of(PLANT, spec)
    spec = replace(spec, horizon=pset.horizon(spec))   # as optune compare checks a set
    rows = []
    for row in baseline_rows(PLANT, spec.nominal()):
        rv, full = screen_set(pset, row.pid, spec)
        rows.append(RobustBaseline(row.name, row.pid, rv, full))
    zn, imc = rows
    bad = unstable_checks(zn.verification)
    assert bad and not unstable_checks(imc.verification)
    # the oracle: the loop of zn-pade on that plant has a pole in the right half plane,
    # imc's on every plant it was checked on has none
    assert np.max(_closed_loop_poles(bad[0].plant, zn.pid).real) > 0
    assert all(np.max(_closed_loop_poles(c.plant, imc.pid).real) < 0
               for c in imc.verification.checks)
    for markdown in (False, True):
        table = robust_rows_table(None, rows, spec=spec, markdown=markdown,
                                  narrow=not markdown)
        zn_line = next(ln for ln in table.splitlines() if "zn-pade" in ln)
        imc_line = next(ln for ln in table.splitlines() if "imc" in ln)
        assert zn_line.count(UNSTABLE) == 2, zn_line          # worst OV and worst M_s
        assert UNSTABLE not in imc_line and "%" not in zn_line
        assert max(len(c) for c in zn_line.replace("|", " ").split()) < 12  # no 10-digit %
    text = "\n".join(robust_compare_lines(pset, spec, rows, markdown=False, narrow=True))
    assert max(map(len, text.splitlines())) <= 100
    d = json.loads(dumps_json(robust_compare_dict(pset, spec, rows)))
    by = {b["name"]: b for b in d["baselines"]}
    assert by["zn-pade"]["stable_on_set"] is False
    assert by["zn-pade"]["unstable_plants"] == len(bad)
    assert by["zn-pade"]["worst_overshoot_pct"] > 100.0     # the number is kept
    assert by["imc"]["stable_on_set"] is True and by["imc"]["unstable_plants"] == 0
    assert by["imc"]["worst_overshoot_pct"] == pytest.approx(
        max(c.verification.metrics.overshoot_pct for c in imc.verification.checks))


def test_the_summary_says_unstable_where_the_nominal_optimum_destabilises_the_set(
        result: TuneResult) -> None:
    """The tune's lines on the set: "unstable on N of M plants" instead of the worst
    overshoot, M_s and t_s when the controller destabilises a plant checked."""
    from optune.io.robust import robust_summary_lines, unstable_checks

    rr = result.robust
    assert not unstable_checks(rr.verification)
    lines = robust_summary_lines(result)
    assert "unstable" not in lines[2] and "overshoot" in lines[2]
    # the robust optimum's own checks with one plant's loop made unstable
    check = rr.verification.checks[0]
    freq = replace(check.verification.frequency, stable=False, encirclements=2)
    bad = replace(check, verification=replace(check.verification, frequency=freq))
    assert not bad.verification.stable
    rv = replace(rr.verification, checks=(bad,) + rr.verification.checks[1:])
    res = replace(result, robust=replace(rr, verification=rv))
    line = robust_summary_lines(res)[2]
    n = len(rv.checks)
    assert line.startswith(f"worst case on the set: unstable on 1 of {n} plants checked "
                           "(the most: k = ")
    assert robust_dict(res)["stable_on_set"] is False


def _phase_margin_deg(plant: FOPTD, pid: PID) -> float:
    """Brute force: the smallest 180 + arg L(jw) over the crossovers |L| = 1 of the PI loop
    L = (kp + ki/(jw)) k e^(-jw theta)/(tau jw + 1) on a dense grid (refined by bisection),
    independent of optune's frequency module."""
    def L(w: np.ndarray) -> np.ndarray:
        s = 1j * w
        return (pid.kp + pid.ki / s) * plant.k * np.exp(-s * plant.theta) / (plant.tau * s + 1)

    w = np.logspace(-3, 3, 200001)
    mag = np.abs(L(w)) - 1.0
    pms = []
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        lo, hi = w[i], w[i + 1]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if np.sign(abs(L(np.array([mid]))[0]) - 1.0) == np.sign(mag[i]):
                lo = mid
            else:
                hi = mid
        pms.append(np.degrees(np.angle(L(np.array([lo]))[0])) + 180.0)
    return float(min(pms))


def test_the_worst_case_line_shows_every_constraint_given() -> None:
    """The robust tune's "worst case on the set" line shows, beside overshoot, M_s and t_s,
    the worst value of each other constraint given (here PM): the smallest phase margin
    over the plants checked, computed by brute force on each plant."""
    from optune.io.robust import robust_summary_lines

    spec = replace(SPEC, constraints=Constraints(max_overshoot_pct=5.0, min_phase_margin=45.0),
                   baselines=("imc",))
    res = tune(PLANT, spec)
    assert res.robust is not None and res.verified, res.notes
    lines = robust_summary_lines(res)
    line = lines[2]
    assert line.startswith("worst case on the set: overshoot ")
    pm_text = line.split(", PM ", 1)[1]
    value, rest = pm_text.split(" deg (k = ", 1)
    pms = {c.plant: _phase_margin_deg(c.plant, res.pid) for c in res.robust.verification.checks}
    worst = min(pms, key=lambda p: pms[p])
    assert float(value) == pytest.approx(pms[worst], abs=5e-3)
    assert float(value) >= 45.0 * (1 - 1e-3)
    assert rest.startswith(f"{worst.k:.4g}, tau = {worst.tau:.4g}, theta = {worst.theta:.4g}, ")
    # the nominal optimum's line on the set has it too
    assert ", PM " in lines[4] and " deg (k = " in lines[4]
