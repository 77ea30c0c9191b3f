"""A biproper plant's neutral loop in the tuner (issue 24, item 16).

On G0(s) e^(-theta s) with a feedthrough D = G0(inf) != 0 the delayed loop is neutral:
stable only if |L(j inf)| = |(kp + kd/tf) D| < 1. With tf = kd/(N kp) that is (1 + N)|kp D|
the moment kd leaves 0, but |kp D| at kd = 0. The issue's case, (0.5 s + 1) e^(-0.5 s)/(2 s
+ 1), PID, default filter {n: 10}, ISE setpoint, exited 2 ("kp: with the plant's
feedthrough, |L(j inf)| = 4.125 >= 1", a kp the user never gave): a polished point was
verified unguarded. D here is computed from the coefficients (num[0]/den[0]), not by
optune.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from optune.cli import main
from optune.errors import ParameterError
from optune.model.controller import PID, Structure
from optune.model.plants import FOPTD, RationalPlant
from optune.spec import TuneSpec
from optune.tuning.advice import result_warnings
from optune.tuning.exact_polish import feedthrough_row
from optune.tuning.nlp import FEEDTHROUGH_MAX, P, build
from optune.tuning.pipeline import tune, verify
from optune.tuning.scaling import Scaling, graded_grid, param_vector
from optune.tuning.selection import kd_zero_face, polish_candidate, verify_candidate
from optune.tuning.solver import nlp_key

NUM, DEN, THETA = [0.5, 1.0], [2.0, 1.0], 0.5
PLANT = RationalPlant(NUM, DEN, THETA)
D = NUM[0] / DEN[0]                       # 0.25: the feedthrough, from the coefficients
ISSUE = TuneSpec(structure=Structure.PID, criterion="ise", filter_n=10.0)

CONFIG = """name: biproper
plant: {{type: tf, num: [0.5, 1], den: [2, 1], delay: 0.5}}
controller: {controller}
objective: {{criterion: ise, scenario: setpoint}}
"""


def _rho(pid: PID) -> float:
    """|L(j inf)| = |(kp + kd/tf) D| of ``pid`` as it stands."""
    return abs((pid.kp + (pid.kd / pid.tf if pid.kd else 0.0)) * D)


def test_the_issues_neutral_point_fails_as_a_candidate_not_as_bad_input() -> None:
    # kd leaving 0 with tf = kd/(10 kp): |L(j inf)| = 11 kp D = 4.125 at kp = 1.5
    pid = ISSUE.pid_from(1.5, 1.0, 1e-6)
    assert _rho(pid) == pytest.approx(4.125)
    with pytest.raises(ParameterError, match="feedthrough"):
        verify(PLANT, pid, ISSUE)        # a user's gains: bad input, as before
    ver, why = verify_candidate(PLANT, pid, ISSUE)
    assert ver is None and "4.125 >= 1" in why
    ver, why = verify_candidate(PLANT, ISSUE.pid_from(1.5, 1.0, 0.0), ISSUE)   # kd = 0: 0.375
    assert ver is not None and ver.stable and why == ""


@pytest.mark.parametrize("controller", ["{type: pid}", "{type: pid, derivative_filter: 0.05}",
                                        "{type: pd}"],
                         ids=["n-default", "fixed-tf", "pd"])
def test_cli_tunes_the_issues_case_exit_0_or_1_never_2(tmp_path: Path, controller: str,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    cfg = tmp_path / "biproper.yaml"
    cfg.write_text(CONFIG.format(controller=controller))
    out = tmp_path / "out"
    rc = main(["tune", str(cfg), "--out", str(out), "-q"])
    text = capsys.readouterr()
    assert rc in (0, 1), text.err
    assert "error" not in text.err
    res = json.loads((out / "result.json").read_text())
    o = res["optimum"]
    pid = PID(kp=o["kp"], ki=o["ki"], kd=o["kd"], tf=o["tf"])
    assert _rho(pid) < 1.0
    if controller == "{type: pid}":
        # the issue's own case verifies, and beats every verified rule
        assert rc == 0 and res["verified"]
        rules = [b["objective_exact"] for b in res["baselines"] if b["meets_constraints"]]
        assert rules and res["objective"]["value_exact"] <= min(rules) * (1 + 1e-9)


def test_the_nlp_bounds_the_loops_high_frequency_gain_on_a_biproper_plant_only() -> None:
    sc = Scaling.of(PLANT)
    key = nlp_key(ISSUE, 2, graded=graded_grid(PLANT, ISSUE, sc), plant_form=sc.form)
    built = build(key)
    rows = [i for i, n in enumerate(built.g_names) if n == "feedthrough"]
    assert rows == [len(built.g_names) - 1]           # one row, after every other one
    assert (built.g_lb[rows[0]], built.g_ub[rows[0]]) == (-FEEDTHROUGH_MAX, FEEDTHROUGH_MAX)
    p = param_vector(PLANT, ISSUE, sc)
    assert p[P["tf"]] == 10.0
    for kp, ki, kd in [(0.3, 0.2, 0.05), (1.5, 1.0, 0.2)]:
        x = sc.to_x(PLANT, PID(kp=kp, ki=ki, kd=kd), ISSUE.structure)
        g = np.asarray(built.cons(x, p)[0]).ravel()
        assert g[rows[0]] == pytest.approx(11.0 * kp * D, rel=1e-12)   # (1 + N) kp D
    # a fixed tf: (kp + kd/tf) D
    spec_tf = TuneSpec(structure=Structure.PID, criterion="ise", tf=0.05)
    built_tf = build(nlp_key(spec_tf, 2, graded=graded_grid(PLANT, spec_tf, sc),
                             plant_form=sc.form))
    p_tf = param_vector(PLANT, spec_tf, sc)
    x = sc.to_x(PLANT, PID(kp=0.8, ki=0.5, kd=0.01), spec_tf.structure)
    g = np.asarray(built_tf.cons(x, p_tf)[0]).ravel()
    assert g[built_tf.g_names.index("feedthrough")] == pytest.approx((0.8 + 0.01 / 0.05) * D,
                                                                     rel=1e-12)
    # a strictly proper plant's NLP has no such row
    lags = RationalPlant([1.0], [2.0, 3.0, 1.0], 0.5)
    sc_l = Scaling.of(lags)
    built_l = build(nlp_key(ISSUE, 2, graded=graded_grid(lags, ISSUE, sc_l),
                            plant_form=sc_l.form))
    assert "feedthrough" not in built_l.g_names


def test_feedthrough_row_of_each_filter() -> None:
    assert feedthrough_row(FOPTD(1.0, 1.0, 0.3), ISSUE) is None
    assert feedthrough_row(PLANT, ISSUE) == pytest.approx([11 * D, 0.0, 0.0])
    spec_tf = TuneSpec(structure=Structure.PID, tf=0.05)
    assert feedthrough_row(PLANT, spec_tf) == pytest.approx([D, 0.0, D / 0.05])
    assert feedthrough_row(PLANT, TuneSpec(structure=Structure.PI)) == pytest.approx([D, 0.0])


def test_the_polish_stays_inside_the_bound_and_polishes_a_pi_start_on_the_face_kd_0() -> None:
    # a PID start: the polish keeps (1 + N) kp D <= FEEDTHROUGH_MAX (+ SLSQP's tolerance)
    start = ISSUE.pid_from(0.3, 0.2, 0.05)
    j0 = verify(PLANT, start, ISSUE).objective
    pol = polish_candidate(PLANT, start, ISSUE, j0)
    assert pol is not None and pol.pid.kd > 0.0
    assert 11.0 * pol.pid.kp * D <= FEEDTHROUGH_MAX * (1 + 1e-6)
    # a PI rule's start (kd = 0, kp D = 0.375 but 11 kp D = 4.125): polished as a PI
    pi = ISSUE.pid_from(1.5, 1.0, 0.0)
    face = kd_zero_face(PLANT, pi, ISSUE)
    assert face is not None and face.structure is Structure.PI
    assert kd_zero_face(PLANT, start, ISSUE) is None
    ver0 = verify(PLANT, pi, ISSUE)
    pol = polish_candidate(PLANT, pi, ISSUE, ver0.objective)
    assert pol is not None and pol.pid.kd == 0.0 and "kd = 0" in pol.message
    ver = verify(PLANT, pol.pid, ISSUE)
    assert ver.feasible and ver.objective < ver0.objective
    assert _rho(pol.pid) < 1.0


def test_tune_with_a_gain_bound_on_kd_above_0_never_takes_the_face() -> None:
    spec = TuneSpec(structure=Structure.PID, criterion="ise", filter_n=10.0,
                    gain_bounds={"kd": (0.01, 1.0)})
    assert kd_zero_face(PLANT, spec.pid_from(1.5, 1.0, 0.0), spec) is None
    res = tune(PLANT, spec, baseline_starts=False)
    assert res.pid.kd >= 0.01 * (1 - 1e-9)
    assert _rho(res.pid) < 1.0


def test_a_result_at_the_feedthrough_bound_carries_a_warning() -> None:
    spec = TuneSpec(structure=Structure.PI, criterion="ise")
    at = PID(kp=FEEDTHROUGH_MAX / D, ki=0.5)          # kp D = FEEDTHROUGH_MAX
    inside = PID(kp=0.5 / D, ki=0.5)
    warn = [w for w in result_warnings(PLANT, spec, at, verify(PLANT, at, spec))
            if "high-frequency gain" in w]
    assert len(warn) == 1 and f"{FEEDTHROUGH_MAX:g}" in warn[0]
    assert not [w for w in result_warnings(PLANT, spec, inside, verify(PLANT, inside, spec))
                if "high-frequency gain" in w]
