"""The controller as deployed through the spec, the YAML and the command line (issue 21):
optune.tune with a sample time is the deployed tuner's answer, result.json carries the
discrete algorithm, the warnings and the refusals name their field.

Independent references: the issue's table (the paper optimum run as deployed overshoots
8.6 % at Ts = 0.05 s), python-control's discrete-time step of the written difference
equations at the samples, and the continuous tuner's own numbers for a continuous config.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import optune
from optune.errors import ParameterError
from optune.model.plants import FOPTD
from optune.spec import Constraints, TuneSpec
from optune.tuning.deployed import deploy, deployed_spec

PAPER = FOPTD(1.0, 1.0, 0.3)
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def sampled():
    spec = TuneSpec(tf=0.01, sample_time=0.05, constraints=Constraints(max_overshoot_pct=0.0))
    return optune.tune(PAPER, spec)


def test_tune_with_a_sample_time_is_the_deployed_tuners_answer(sampled):
    r = sampled
    assert r.deployed is not None and r.verified
    assert r.verification.model == "exact-hybrid"
    assert r.verification.metrics.overshoot_pct <= 0.01
    # the continuous optimum typed into the sampled PID: the 8.6 %
    row = r.deployed.row("continuous optimum as deployed").check
    assert round(row.overshoot_pct, 1) == 8.6 and not row.verified
    assert r.objective_exact < row.objective
    # every rule is a row run as deployed
    names = [b.name for b in r.baselines]
    assert names[0] == "continuous optimum as deployed" and "simc-pid" in names
    # the same problem through the keyword API gives the same gains
    kw = deploy(PAPER, deployed_spec("pid", r.deployed.implementation, max_overshoot_pct=0.0,
                                     tf=0.01), continuous=r.deployed.continuous)
    assert kw.pid.kp == pytest.approx(r.pid.kp, rel=1e-9)


def test_the_written_algorithm_is_the_loop_verified(sampled):
    """The closed loop of the written C(z) (its 2-DOF transfer functions) with the ZOH
    equivalent of 1/(s + 1) worked by hand, (1 - a)/(z - a) with a = e^(-Ts), and the delay
    a whole number of samples (0.3 s = 6 Ts): y_k by scipy's lfilter equals the hybrid
    simulation's samples (linear loop)."""
    from scipy.signal import lfilter

    from optune.analysis.deployed import simulate_deployed
    r = sampled
    c = r.deployed.controller
    Ts = c.Ts
    a = np.exp(-Ts)
    Bg = np.array([1.0 - a])                      # G(z) = Bg/Ag, descending powers of z
    Ag = np.polymul([1.0, -a], [1.0] + [0.0] * 6)
    Nr, D = c.setpoint_tf()
    Ny, Dy = c.feedback_tf()
    np.testing.assert_allclose(D, Dy)
    num = np.polymul(Nr, Bg)
    den = np.polyadd(np.polymul(D, Ag), np.polymul(Ny, Bg))
    num = np.concatenate([np.zeros(den.size - num.size), num])
    y = lfilter(num, den, np.ones(200))
    res = simulate_deployed(PAPER, r.pid, r.deployed.implementation, 10.0)
    np.testing.assert_allclose(res.y_k[:200], y, atol=1e-9)


def test_result_json_carries_the_controller_as_deployed(tmp_path):
    cfg = tmp_path / "dep.yaml"
    cfg.write_text(
        "name: dep\nplant: {gain: 1.0, time_constant: 1.0, delay: 0.3}\n"
        "controller: {type: pi, sample_time: 0.1, output_limits: [-2, 2],"
        " anti_windup: clamping}\n"
        "objective: {criterion: iae, scenario: disturbance, load_step: 1.5}\n",
        encoding="utf-8")
    out = tmp_path / "out"
    run = subprocess.run([sys.executable, "-m", "optune.cli", "tune", str(cfg), "--out",
                          str(out), "-q"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    d = json.loads((out / "result.json").read_text())
    ctl = d["controller"]
    assert ctl["implementation"]["sample_time"] == 0.1
    assert ctl["implementation"]["anti_windup"] == "clamping"
    assert ctl["position_form"]["kp"] == pytest.approx(d["optimum"]["kp"])
    assert ctl["position_form"]["bi"] == pytest.approx(d["optimum"]["ki"] * 0.1)
    sizes = [s["size"] for s in ctl["verified_steps"]]
    assert sizes == pytest.approx([1.5, 0.75, 0.375, 0.15])
    assert d["verification"]["model"] == "exact-hybrid"
    assert "as deployed" in run.stdout and "VERIFIED" in run.stdout
    report = (out / "report.md").read_text()
    assert "## Comparison as deployed" in report and "difference equations" in report


def test_limits_the_steady_state_needs_more_than_exit_1_with_the_needed_u(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("plant: {gain: 1.0, time_constant: 1.0, delay: 0.3}\n"
                   "controller: {type: pi, sample_time: 0.1, output_limits: [-0.5, 0.5]}\n",
                   encoding="utf-8")
    run = subprocess.run([sys.executable, "-m", "optune.cli", "tune", str(cfg), "--out",
                          str(tmp_path / "o"), "-q"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 1
    assert "controller.output_limits: [-0.5, 0.5]" in run.stderr   # named as in the YAML
    assert "needs u = 1" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(("overrides", "path"), [
    (["controller.sample_time=-1"], "controller.sample_time"),
    (["controller.sample_time=0.1", "controller.output_limits=[1, 2]"],
     "controller.output_limits"),
    (["controller.sample_time=0.1", "controller.output_limits=[2, -2]"],
     "controller.output_limits"),
    (["controller.sample_time=0.1", "controller.tracking_time=0"], "controller.tracking_time"),
    (["controller.setpoint_weights.b=tune"], "controller.setpoint_weights.b"),
    (["objective.setpoint_step=0"], "objective.setpoint_step"),
])
def test_bad_deployed_input_exits_2_naming_the_field(tmp_path, overrides, path):
    args = [a for o in overrides for a in ("--set", o)]
    run = subprocess.run([sys.executable, "-m", "optune.cli", "validate",
                          str(ROOT / "configs" / "paper.yaml"), *args],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2
    line = run.stderr.strip()
    assert "\n" not in line and line.startswith(f"optune: error: {path}:")


def test_warnings_of_the_deployed_loop():
    spec = TuneSpec(structure="pi", sample_time=0.2, output_limits=(-2.0, 2.0),
                    constraints=Constraints(max_overshoot_pct=0.0))
    r = optune.tune(PAPER, spec)
    warned = [n for n in r.notes if n.startswith("warning: ")]
    assert any("controller.sample_time" in w and "x the delay" in w for w in warned)
    assert any("controller.anti_windup: none" in w for w in warned)


def test_a_continuous_spec_is_not_deployed():
    spec = TuneSpec(tf=0.01, constraints=Constraints(max_overshoot_pct=0.0))
    assert not spec.deployed and spec.continuous() == spec
    with pytest.raises(ParameterError, match="^output_limits: needs sample_time"):
        TuneSpec(output_limits=(-1.0, 1.0))


@pytest.mark.slow
def test_the_deployed_loop_on_an_uncertainty_box_is_verified_on_every_plant():
    """The paper's plant +-10 % in gain and delay, Ts = 0.05 s, robust: worst, no overshoot:
    VERIFIED on the set as deployed; 40 random plants of the box (not the tuner's grid)
    each run on the exact hybrid loop meet the bound too, and the nominal deployed optimum
    does not (the box costs something)."""
    from optune.analysis.deployed import simulate_deployed
    from optune.analysis.verification import OVERSHOOT_TOL_PCT
    from optune.spec import Uncertainty

    spec = TuneSpec(tf=0.01, sample_time=0.05, robust="worst",
                    uncertainty=Uncertainty(gain=0.1, delay=0.1),
                    constraints=Constraints(max_overshoot_pct=0.0))
    r = optune.tune(PAPER, spec)
    assert r.verified and r.robust is not None and r.deployed is not None
    assert r.verification.model == "exact-hybrid"
    rng = np.random.default_rng(7)
    impl = r.deployed.implementation
    for k, theta in zip(rng.uniform(0.9, 1.1, 40), rng.uniform(0.27, 0.33, 40), strict=True):
        ov = simulate_deployed(FOPTD(k, 1.0, theta), r.pid, impl,
                               r.robust.horizon).metrics.overshoot_pct
        assert ov <= OVERSHOOT_TOL_PCT, (k, theta, ov)
    assert not r.robust.nominal_on_set.verified
    assert r.robust.price > 1.0
    # every row (the continuous optimum and each rule, as deployed) is checked on the set
    # on the exact hybrid loop: its worst overshoot re-run by the deployed simulator
    rows = {row.name: row.check.implementation for row in r.deployed.rows}
    assert [b.name for b in r.robust.baselines] == list(rows)
    for b in r.robust.baselines:
        worst = max(b.verification.checks, key=lambda c: c.verification.metrics.overshoot_pct)
        rerun = simulate_deployed(worst.plant, b.pid, rows[b.name], r.robust.horizon)
        assert rerun.metrics.overshoot_pct == pytest.approx(
            worst.verification.metrics.overshoot_pct, rel=1e-6, abs=1e-6), b.name
    as_deployed = r.robust.baselines[0]       # 8.6 % nominal: fails on the base plants
    assert as_deployed.name == "continuous optimum as deployed"
    assert not as_deployed.robustly_feasible


def test_compare_of_a_deployed_config_runs_the_rules_as_deployed(tmp_path):
    """`optune compare` of a config with a sample time compares the rules as deployed:
    each row's ITAE and overshoot are those of the exact hybrid loop (re-run here by
    simulate_deployed), not of the continuous loop (simulate), and the texts say so."""
    from optune.analysis.deployed import simulate_deployed
    from optune.analysis.metrics import step_metrics
    from optune.analysis.simulation import simulate
    from optune.model.controller import PID
    from optune.model.discrete import Implementation

    cfg = tmp_path / "dep.yaml"
    cfg.write_text("plant: {gain: 1.0, time_constant: 1.0, delay: 0.3}\n"
                   "controller: {type: pid, derivative_filter: 0.01, sample_time: 0.1}\n",
                   encoding="utf-8")
    out = tmp_path / "o"
    run = subprocess.run([sys.executable, "-m", "optune.cli", "compare", str(cfg), "--out",
                          str(out), "-q", "--no-figures"], capture_output=True, text=True,
                         cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert "comparison as deployed (exact hybrid loop" in run.stdout
    assert "re-checked on the exact hybrid loop" in run.stdout
    d = json.loads((out / "result.json").read_text())
    assert "exact hybrid loop" in d["statement"]
    H = d["objective"]["horizon"]
    names = []
    for b in d["baselines"]:
        pid = PID(kp=b["kp"], ki=b["ki"], kd=b["kd"], tf=b["tf"], b=b["b"], c=b["c"])
        sampled = simulate_deployed(PAPER, pid, Implementation(0.1), H).metrics
        assert b["metrics"]["model"] == "exact-hybrid"
        assert "simulate_deployed" in b["metrics"]["method"]
        if not np.isfinite(sampled.itae):
            continue
        assert b["objective_exact"] == pytest.approx(sampled.itae, rel=1e-6), b["name"]
        assert b["metrics"]["overshoot_pct"] == pytest.approx(
            sampled.overshoot_pct, rel=1e-6, abs=1e-6), b["name"]
        names.append(b["name"])
        continuous = step_metrics(simulate(PAPER, pid, H)).itae
        assert abs(sampled.itae - continuous) > 1e-3 * continuous, b["name"]
    assert {"simc-pid", "amigo", "imc"} <= set(names)
    assert "## Comparison as deployed" in (out / "report.md").read_text()
