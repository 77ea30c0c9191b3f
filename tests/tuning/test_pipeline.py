"""Tests of optune.tuning.pipeline.tune: results verified on the exact delay, failures visible.

Every check of a returned controller is made here, independently of the tuner's own
verification:

* overshoot, criteria, max |u| and settling time from this file's own call of the
  exact-delay simulator :func:`optune.analysis.simulation.simulate` +
  :func:`optune.analysis.metrics.step_metrics`;
* a second simulator: the Padé(10) LTI loop assembled with python-control
  (tests/conftest.py ``build_ct_loop``), its step response and its poles;
* M_s from this file's own evaluation of |1/(1 + C(jw) G(jw))| on a dense grid with
  G = k e^(-j w theta)/(j w tau + 1) and C = kp + ki/(jw) + kd jw/(tf jw + 1);
* baselines evaluated here the same way (the rules themselves come from optune.rules.classic).

Speed is not asserted here (see scripts/bench_tune.py). To keep the default run short,
only the paper case uses the full multi-start; the other specs run with
``baseline_starts=False`` (the baselines are still evaluated, reported and compared with;
tests/tuning/test_reference.py runs the full multi-start against a global search).
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from types import SimpleNamespace

import control as ct
import numpy as np
import pytest
from conftest import build_ct_loop
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as hs

from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate
from optune.analysis.verification import OVERSHOOT_TOL_PCT, RELATIVE_TOL
from optune.errors import InfeasibleSpecError, ParameterError
from optune.io.config import Constraints
from optune.model.controller import PID, Structure
from optune.model.plants import FOPTD, RationalPlant, as_plant
from optune.rules.classic import baselines_for
from optune.tuning.pipeline import TuneSpec, tune, verify

PAPER = FOPTD(1.0, 1.0, 0.3)
NAN = math.nan

#: Return statuses of IPOPT (IpReturnCodes.inc, as CasADi spells them).
IPOPT_STATUSES = {
    "Solve_Succeeded", "Solved_To_Acceptable_Level", "Infeasible_Problem_Detected",
    "Search_Direction_Becomes_Too_Small", "Diverging_Iterates", "User_Requested_Stop",
    "Feasible_Point_Found", "Maximum_Iterations_Exceeded", "Restoration_Failed",
    "Error_In_Step_Computation", "Maximum_CpuTime_Exceeded", "Maximum_WallTime_Exceeded",
    "Not_Enough_Degrees_Of_Freedom", "Invalid_Problem_Definition", "Invalid_Option",
    "Invalid_Number_Detected", "Unrecoverable_Exception", "NonIpopt_Exception_Thrown",
    "Insufficient_Memory", "Internal_Error",
}
#: Rules that serve a PID loop (baselines module table; shared/literature.md).
PID_RULES = {"zn-pade", "zn-exact", "imc", "simc-tight", "simc-smooth", "simc-pid", "amigo",
             "cohen-coon", "tyreus-luyben", "itae-rovira", "itae-lopez"}


def _xfail(reason: str):
    """A known library bug: the test must keep failing until it is fixed (strict)."""
    return pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason)


# --------------------------------------------------------------------------- own checks
def dense_ms(plant: FOPTD, pid: PID) -> float:
    """max |1/(1 + C G)| on a dense log grid (exact delay), evaluated here."""
    scales = [plant.tau] + ([plant.theta] if plant.theta > 0 else [])
    w = np.logspace(math.log10(1e-3 / max(scales)), math.log10(2e3 / min(scales)), 400001)
    jw = 1j * w
    G = plant.k * np.exp(-jw * plant.theta) / (jw * plant.tau + 1.0)
    C = pid.kp + pid.ki / jw + (pid.kd * jw / (pid.tf * jw + 1.0) if pid.kd else 0.0)
    return float(np.max(np.abs(1.0 / (1.0 + C * G))))


def pade10_stable(plant: FOPTD, pid: PID) -> bool:
    """Closed-loop poles of the python-control Padé(10) loop all in the open LHP."""
    return bool(np.all(ct.poles(build_ct_loop(plant, pid, 10).T).real < 0.0))


def pade10_overshoot(plant: FOPTD, pid: PID, H: float) -> float:
    """Setpoint overshoot (%) of the python-control Padé(10) loop on a 0.25 ms grid."""
    T = build_ct_loop(plant, pid, 10).Ryw
    t = np.linspace(0.0, H, int(H / 2.5e-4) + 1)
    y = np.ravel(ct.step_response(ct.ss(T), T=t).outputs)
    yf = 1.0 if pid.ki != 0 else plant.k * pid.kp * pid.b / (1 + plant.k * pid.kp)
    return max(0.0, 100.0 * (float(np.max(np.sign(yf) * y)) - abs(yf)) / abs(yf))


def exact_check(plant: FOPTD, pid: PID, spec: TuneSpec, *, fine: bool = False
                ) -> SimpleNamespace:
    """Every constraint of ``spec`` evaluated here on the exact delay (``fine``: with half
    the simulator's default step)."""
    H = spec.horizon_for(plant)
    c = spec.constraints
    step = None
    if fine and plant.theta > 0:
        # half the default step, but at most 900 nodes per delay interval (the
        # simulator refuses more than 1000)
        step = max(min(min(plant.theta, plant.tau) / 30.0, H / 400.0) / 2.0,
                   plant.theta / 900.0)
    ms_r = step_metrics(simulate(plant, pid, H, scenario="setpoint", step=step))
    need_d = spec.scenario != "setpoint"
    md = step_metrics(simulate(plant, pid, H, scenario="disturbance", step=step)) \
        if need_d else None
    ws, wd = spec.weights
    if spec.scenario == "setpoint":
        J = ms_r.criterion(spec.criterion)
    elif spec.scenario == "disturbance":
        J = md.criterion(spec.criterion)
    else:
        J = ws * ms_r.criterion(spec.criterion) + wd * md.criterion(spec.criterion)
    ms = dense_ms(plant, pid)
    stable = pade10_stable(plant, pid) and math.isfinite(J)
    fails = []
    if not stable:
        fails.append("unstable")
    if c.max_overshoot_pct is not None and not (
            ms_r.overshoot_pct <= c.max_overshoot_pct + OVERSHOOT_TOL_PCT):
        fails.append(f"overshoot {ms_r.overshoot_pct:.4g} %")
    if c.max_sensitivity is not None and not ms <= c.max_sensitivity * (1 + RELATIVE_TOL):
        fails.append(f"M_s {ms:.4g}")
    if c.max_control is not None:
        # the responses the spec is about: the setpoint step unless the spec is
        # disturbance-only without setpoint constraints, and the load step if simulated
        uses_r = spec.scenario != "disturbance" or c.max_overshoot_pct is not None \
            or c.max_rise_time is not None
        umax = max([ms_r.max_u] * uses_r + ([md.max_u] if md is not None else []))
        if not umax <= c.max_control * (1 + RELATIVE_TOL):
            fails.append(f"max|u| {umax:.4g}")
    if c.max_settling_time is not None:
        ts = (md if spec.scenario == "disturbance" else ms_r).settling_time
        if not ts <= c.max_settling_time * (1 + RELATIVE_TOL):
            fails.append(f"t_s {ts:.4g}")
    if c.max_rise_time is not None and not ms_r.rise_time <= c.max_rise_time * (1 + RELATIVE_TOL):
        fails.append(f"t_r {ms_r.rise_time:.4g}")
    return SimpleNamespace(objective=J, setpoint=ms_r, disturbance=md, ms=ms, stable=stable,
                           feasible=not fails, fails=fails)


def feasible_baselines(plant: FOPTD, spec: TuneSpec) -> dict[str, float]:
    """{rule: exact objective} of every applicable baseline meeting the constraints here."""
    out = {}
    for name, pid in baselines_for(plant, spec.structure, spec.baselines, tf=spec.tf,
                                   filter_n=spec.filter_n):
        try:
            chk = exact_check(plant, pid, spec)
        except (ValueError, ArithmeticError):
            continue
        if chk.feasible:
            out[name] = chk.objective
    return out


def root_name(name: str) -> str:
    """'amigo@pade2@pade6+margin' / 'baseline amigo' -> 'amigo'."""
    name = name.removeprefix("baseline ")
    return name.split("@", 1)[0].split("+", 1)[0]


def assert_verified_result(res, spec: TuneSpec, *, rel: float = 1e-6) -> SimpleNamespace:
    """res is verified, and this file's own exact check agrees constraint by constraint."""
    assert res.verified, res.notes
    assert not any("UNVERIFIED" in n for n in res.notes)
    chk = exact_check(res.plant, res.pid, spec)
    assert chk.feasible, chk.fails
    assert res.objective_exact == pytest.approx(chk.objective, rel=rel)
    assert res.pid.structure in (spec.structure, Structure.P, Structure.PI, Structure.PD)
    if not spec.structure.has_i:
        assert res.pid.ki == 0.0
    if not spec.structure.has_d:
        assert res.pid.kd == 0.0
    return chk


def assert_beats_feasible_baselines(res, spec: TuneSpec) -> None:
    base = feasible_baselines(res.plant, spec)
    for name, J in base.items():
        assert res.objective_exact <= J * (1 + 1e-9), f"{name}: {J:.6g} < {res.objective_exact:.6g}"


# --------------------------------------------------------------------------- the paper case
PAPER_SPEC = TuneSpec(structure="pid", criterion="itae", scenario="setpoint", horizon=10.0,
                      tf=0.01, constraints=Constraints(max_overshoot_pct=0.0))


@pytest.fixture(scope="module")
def paper_result():
    return tune(PAPER, PAPER_SPEC)


def test_paper_case_is_verified_with_zero_overshoot(paper_result) -> None:
    res = paper_result
    chk = assert_verified_result(res, PAPER_SPEC)
    assert chk.setpoint.overshoot_pct <= 0.001                      # exact delay, own call
    # second simulator: a python-control Padé(10) loop. It is not the exact plant: the
    # delayed derivative kick (time scale tf = 0.01 s << theta) makes even Padé(10) ring
    # (measured 0.045 pp for the optimum), so the bound is 0.1 pp, not the 0.001 pp of
    # the exact check; the exact simulator itself is validated against an independent
    # LSODA method-of-steps solver in tests/analysis/test_simulation.py.
    assert pade10_overshoot(PAPER, res.pid, 10.0) <= 0.1
    assert res.pid.tf == 0.01 and res.pid.kd > 0 and res.pid.ki > 0
    # the ITAE is a real number of the right size (ITAE of a first-order response with
    # time constant ~ the delay is ~ 0.1; SIMC-PID's is 0.30)
    assert 0.05 < res.objective_exact < 0.3


def test_paper_case_beats_every_feasible_baseline(paper_result) -> None:
    base = feasible_baselines(PAPER, PAPER_SPEC)
    assert {"imc", "simc-pid"} <= set(base)       # the two zero-overshoot rules
    assert_beats_feasible_baselines(paper_result, PAPER_SPEC)
    # the report's baseline rows carry the same verdicts as this file's own check
    rows = {b.name: b for b in paper_result.baselines}
    assert PID_RULES <= set(rows)
    for name, row in rows.items():
        assert row.meets_constraints == (name in base), name
        if name in base:
            assert row.verification.objective == pytest.approx(base[name], rel=1e-6)


def test_paper_case_reports_its_starts_and_model(paper_result) -> None:
    res = paper_result
    start_names = {root_name(s.name) for s in res.starts}
    skipped = {s.name: s for s in res.skipped}
    # a start per applicable rule: an IPOPT run, or skipped for sharing a run's basin
    assert PID_RULES <= start_names | set(skipped)
    assert not start_names & set(skipped)
    for s in skipped.values():
        assert s.basin_of in start_names and s.pade_order == res.starts[0].pade_order
    assert root_name(res.warm_start) in start_names | PID_RULES
    assert isinstance(res.pade_order, int) and 1 <= res.pade_order <= 12
    for s in res.starts:
        assert s.status in IPOPT_STATUSES
    # the reported model objective is the Padé(n) model's (a different number from the
    # exact one, but close once the order is high enough)
    assert res.objective_model == pytest.approx(res.objective_exact, rel=0.05)


BASELINE_WINNER = ("tune() can return a (polished) baseline as its answer; its status is "
                   "then 'not an IPOPT result[; polished ...]', not an IPOPT status")


def test_paper_case_status_is_an_ipopt_status(paper_result) -> None:
    status = paper_result.status.split(";")[0].strip()
    if paper_result.warm_start.startswith("baseline ") and status not in IPOPT_STATUSES:
        # which candidate wins the polish is a tie at the 1e-9 level here, so the known
        # bug (reproduced deterministically below) shows up only in some runs
        pytest.xfail(BASELINE_WINNER)
    assert status in IPOPT_STATUSES, paper_result.status


@_xfail(BASELINE_WINNER)
def test_status_is_an_ipopt_status_when_a_baseline_wins() -> None:
    """Deterministic reproduction: Padé(1), no polish, only the generic start. IPOPT's
    answer overshoots ~90 % on the exact delay, the tightened re-solve is poor, and the
    SIMC-PID baseline is returned with status 'not an IPOPT result'."""
    spec = TuneSpec(criterion="itae", horizon=10.0, tf=0.01, pade_order=1, polish=False,
                    constraints=Constraints(max_overshoot_pct=0.0))
    res = tune(PAPER, spec, baseline_starts=False)
    assert res.status.split(";")[0].strip() in IPOPT_STATUSES, (res.status, res.warm_start)


# --------------------------------------------------------------------------- more specs
def test_ise_with_5pct_overshoot() -> None:
    spec = TuneSpec(criterion="ise", horizon=10.0, tf=0.01,
                    constraints=Constraints(max_overshoot_pct=5.0))
    res = tune(PAPER, spec, baseline_starts=False)
    chk = assert_verified_result(res, spec)
    assert chk.setpoint.overshoot_pct <= 5.0 + OVERSHOOT_TOL_PCT
    assert pade10_overshoot(PAPER, res.pid, 10.0) <= 5.05
    assert_beats_feasible_baselines(res, spec)


def test_ms_limit_with_5pct_overshoot() -> None:
    spec = TuneSpec(criterion="itae", horizon=10.0, tf=0.01,
                    constraints=Constraints(max_overshoot_pct=5.0, max_sensitivity=1.6))
    res = tune(PAPER, spec, baseline_starts=False)
    chk = assert_verified_result(res, spec)
    assert chk.ms <= 1.6 * (1 + RELATIVE_TOL)
    assert chk.ms > 1.3               # the limit is (nearly) active: ITAE wants a fast loop
    assert_beats_feasible_baselines(res, spec)


def test_ms_limit_met_for_both_signs_delay_balanced_pd() -> None:
    spec = TuneSpec(structure="pd", criterion="itae",
                    constraints=Constraints(max_sensitivity=1.8))
    out = {}
    for k in (1.0, -1.0):
        res = tune(FOPTD(k, 1.0, 1.0), spec, baseline_starts=False)
        chk = assert_verified_result(res, spec)
        assert chk.ms <= 1.8 * (1 + RELATIVE_TOL)
        out[k] = res.objective_exact
    assert out[1.0] == pytest.approx(out[-1.0], rel=0.01)


def test_max_control() -> None:
    """|u| <= 10 with tf = 0.01 s: the derivative kick kp + kd/tf is limited."""
    spec = TuneSpec(criterion="ise", horizon=10.0, tf=0.01,
                    constraints=Constraints(max_overshoot_pct=5.0, max_control=10.0))
    res = tune(PAPER, spec, baseline_starts=False)
    chk = assert_verified_result(res, spec)
    assert chk.setpoint.max_u <= 10.0 * (1 + RELATIVE_TOL)
    # the unconstrained ISE optimum kicks far harder: the constraint is active
    assert res.pid.kp + res.pid.kd / res.pid.tf == pytest.approx(10.0, rel=0.02)


def test_max_settling_time() -> None:
    spec = TuneSpec(structure="pi", criterion="ise", horizon=10.0,
                    constraints=Constraints(max_settling_time=2.0))
    res = tune(PAPER, spec, baseline_starts=False)
    chk = assert_verified_result(res, spec)
    assert chk.setpoint.settling_time <= 2.0 * (1 + RELATIVE_TOL)


@pytest.mark.parametrize("structure,criterion", [("pi", "itae"), ("p", "ise")])
def test_pi_and_p_structures(structure: str, criterion: str) -> None:
    spec = TuneSpec(structure=structure, criterion=criterion, horizon=10.0,
                    constraints=Constraints(max_overshoot_pct=5.0))
    res = tune(PAPER, spec, baseline_starts=False)
    assert_verified_result(res, spec)
    assert_beats_feasible_baselines(res, spec)


@pytest.mark.parametrize("scenario", ["disturbance", "both"])
def test_disturbance_and_both(scenario: str) -> None:
    spec = TuneSpec(criterion="iae", scenario=scenario, weights=(0.3, 0.7), horizon=15.0,
                    tf=0.01, constraints=Constraints(max_sensitivity=1.8))
    res = tune(PAPER, spec, baseline_starts=False)
    chk = assert_verified_result(res, spec)
    assert chk.disturbance is not None
    assert_beats_feasible_baselines(res, spec)


@pytest.fixture(scope="module")
def pi_reference():
    """PI, ITAE, 5 % overshoot on k = 1, tau = 3, theta = 0.6: the scaling reference."""
    spec = TuneSpec(structure="pi", criterion="itae", horizon=15.0,
                    constraints=Constraints(max_overshoot_pct=5.0))
    return spec, tune(FOPTD(1.0, 3.0, 0.6), spec, baseline_starts=False)


@pytest.mark.parametrize("k", [-2.0, 100.0, 0.01, -0.01])
def test_plant_gain_scaling(pi_reference, k: float) -> None:
    """The loop depends on k kp and k ki only: same normalised gains, same setpoint ITAE;
    a reverse-acting plant gets negative gains."""
    spec, ref = pi_reference
    assert_verified_result(ref, spec)
    res = tune(FOPTD(k, 3.0, 0.6), spec, baseline_starts=False)
    assert_verified_result(res, spec)
    assert math.copysign(1.0, res.pid.kp) == math.copysign(1.0, k)
    assert math.copysign(1.0, res.pid.ki) == math.copysign(1.0, k)
    assert res.objective_exact == pytest.approx(ref.objective_exact, rel=0.01)
    assert k * res.pid.kp == pytest.approx(ref.pid.kp, rel=0.05)
    assert k * res.pid.ki == pytest.approx(ref.pid.ki, rel=0.05)


# --------------------------------------------------------------------------- failures
def test_settling_time_below_the_delay_is_infeasible() -> None:
    spec = TuneSpec(criterion="itae", horizon=10.0, tf=0.01,
                    constraints=Constraints(max_overshoot_pct=0.0, max_settling_time=0.25))
    with pytest.raises(InfeasibleSpecError, match="max_settling_time") as exc:
        tune(PAPER, spec)
    assert exc.value.constraint == "max_settling_time"


def test_max_control_below_the_steady_state_need_is_infeasible() -> None:
    """k = 2: a unit setpoint needs u = 0.5 at steady state; 0.4 cannot be met."""
    spec = TuneSpec(structure="pi", criterion="ise", horizon=10.0,
                    constraints=Constraints(max_control=0.4))
    with pytest.raises(InfeasibleSpecError, match="max_control") as exc:
        tune(FOPTD(2.0, 1.0, 0.3), spec)
    assert exc.value.constraint == "max_control"


def test_max_control_below_the_load_step_need_is_infeasible_for_both() -> None:
    """k = 2, scenario 'both': the setpoint needs u = 0.5 but the unit load step needs
    |u| = 1 at steady state, so max_control = 0.8 cannot be met by any PI."""
    spec = TuneSpec(structure="pi", criterion="ise", scenario="both", horizon=10.0,
                    constraints=Constraints(max_control=0.8))
    plant = FOPTD(2.0, 1.0, 0.3)
    try:
        res = tune(plant, spec, baseline_starts=False)
    except InfeasibleSpecError as exc:
        assert exc.constraint == "max_control"
        return
    # if a result comes back it must not claim to meet |u| <= 0.8 (it cannot, in the
    # steady state of the load response)
    u_late = abs(simulate(plant, res.pid, 100.0, scenario="disturbance").u[-1])
    assert u_late > 0.8 * (1 + RELATIVE_TOL)
    assert not res.verified, f"verified, but |u| -> {u_late:.4g} > 0.8 after the horizon"


def test_exploitable_pade1_model_is_never_silently_verified() -> None:
    """Padé(1), no polish: the zero-overshoot ITAE optimum of the model may overshoot on
    the exact delay. Whatever the result, ``verified`` must equal this file's own check."""
    spec = TuneSpec(criterion="itae", horizon=10.0, tf=0.01, pade_order=1, polish=False,
                    constraints=Constraints(max_overshoot_pct=0.0))
    res = tune(PAPER, spec, baseline_starts=False)
    chk = exact_check(PAPER, res.pid, spec)
    assert res.verified == chk.feasible, (res.notes, chk.fails)
    assert res.pade_order == 1
    if not res.verified:
        assert not res.success
        assert any("UNVERIFIED" in n for n in res.notes)


# --------------------------------------------------------------------------- property test
def _plants_and_specs():
    log_r = hs.floats(math.log10(0.01), math.log10(20.0))
    log_k = hs.floats(-2.0, 2.0)
    return hs.tuples(
        log_r, log_k, hs.sampled_from([1.0, -1.0]),
        hs.sampled_from(["p", "pi", "pd", "pid"]),
        hs.sampled_from(["ise", "iae", "itae", "itse"]),
        hs.sampled_from([0.0, 5.0, None]), hs.sampled_from([1.4, 1.8, None]),
        hs.sampled_from(["setpoint", "setpoint", "disturbance", "both"]),
        hs.sampled_from([(1.0, 1.0), (0.0, 0.0), (0.5, 1.0)]),
        hs.sampled_from([None, None, 4.0]),       # t_s limit, in units of theta + tau
    )


def _case_problem(case) -> tuple[FOPTD, TuneSpec]:
    log_r, log_k, sign, structure, criterion, ov, ms, scenario, (b, c), ts = case
    plant = FOPTD(sign * 10.0**log_k, 1.0, 10.0**log_r)
    if structure in ("p", "pd") and b == 0.0:
        b = 0.5        # refused: without integral action b = 0 never reaches the setpoint
    spec = TuneSpec(structure=structure, criterion=criterion, scenario=scenario,
                    horizon=None, b=b, c=c, constraints=Constraints(
                        max_overshoot_pct=ov, max_sensitivity=ms,
                        max_settling_time=None if ts is None else ts * (plant.theta + 1.0)))
    return plant, spec


def _property(case, *, mirror: bool = False) -> None:
    plant, spec = _case_problem(case)
    what = (f"{plant} {spec.structure.value} {spec.criterion} {spec.scenario} b={spec.b} "
            f"c={spec.c} {spec.constraints}")
    try:
        res = tune(plant, spec, baseline_starts=False)
    except InfeasibleSpecError as exc:
        if VERBOSE:
            print(f"\n{what}: infeasible: {exc}")
        return
    if VERBOSE:
        print(f"\n{what}: verified={res.verified} "
              f"n={res.pade_order} J={res.objective_exact:.5g} t={res.wall_time_s:.1f}s "
              f"start={res.warm_start} status={res.status[:40]}")
    if res.verified:
        # this file's own check, on a grid twice as fine as the simulator's default
        chk = exact_check(plant, res.pid, spec, fine=True)
        assert chk.feasible, (plant, spec, res.pid, chk.fails)
        assert res.objective_exact == pytest.approx(chk.objective, rel=1e-3)
        assert (res.pid.b, res.pid.c) == (spec.b, spec.c)
        assert math.copysign(1.0, res.pid.kp) == math.copysign(1.0, plant.k)
    else:
        assert not res.success
        assert any("UNVERIFIED" in n for n in res.notes), res.notes
    if mirror:
        neg = tune(replace(plant, k=-plant.k), spec, baseline_starts=False)
        assert neg.verified == res.verified
        assert neg.objective_exact == pytest.approx(res.objective_exact, rel=1e-6)
        assert neg.pid.kp == pytest.approx(-res.pid.kp, rel=1e-6)


VERBOSE = bool(os.environ.get("OPTUNE_PROPERTY_VERBOSE"))
N_PROPERTY = int(os.environ.get("OPTUNE_PROPERTY_EXAMPLES", "5"))


@settings(max_examples=N_PROPERTY, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(_plants_and_specs())
def test_tune_is_verified_or_says_so(case) -> None:
    """theta/tau 0.01-20, |k| 0.01-100 (log-uniform, both signs), any structure,
    criterion and scenario, overshoot in {0, 5, None}, M_s in {1.4, 1.8, None},
    setpoint weights, a settling-time limit, automatic horizon: tune raises nothing but
    InfeasibleSpecError; a verified result passes this file's own exact check of every
    constraint (twice as fine a step, a dense M_s grid, Padé(10) poles), an unverified
    one says so."""
    _property(case)


@pytest.mark.slow
@settings(max_examples=60, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(_plants_and_specs())
def test_tune_is_verified_or_says_so_many(case) -> None:
    """As above on 60 cases, and the mirror plant (-k) gives the mirror result."""
    _property(case, mirror=True)


def test_stalled_limited_memory_run_continues_with_the_exact_hessian() -> None:
    """Lag-dominant PI with an M_s limit (theta/tau = 0.06): IPOPT's L-BFGS crawls along
    the curved M_s boundary and hits its iteration cap from every start. The tuner
    continues each run with the exact Hessian, which converges, says so in a note, and
    the result verifies with IPOPT success."""
    spec = TuneSpec(structure=Structure.PI, criterion="iae", scenario="both",
                    constraints=Constraints(max_sensitivity=1.59),
                    baselines=("simc-tight", "amigo"))
    res = tune(FOPTD(1.0, 1.0, 0.06), spec)
    assert any("exact Hessian" in n for n in res.notes), res.notes
    assert all(s.status in IPOPT_STATUSES for s in res.starts)
    assert any(s.status == "Solve_Succeeded" and s.iterations > 80 for s in res.starts)
    assert res.verified and res.success
    assert res.verification.frequency.ms <= 1.59 * (1 + RELATIVE_TOL)


def test_auto_order_says_when_its_highest_order_misses_the_model_gap() -> None:
    """Delay-dominant PI (theta/tau = 10) on a load step: at the verified answer the
    Padé(6) objective is still several % off the exact one (this file's own exact
    simulation). auto ends at its highest order, verified, and says so."""
    plant = FOPTD(1.0, 0.1, 1.0)
    spec = TuneSpec(structure=Structure.PI, criterion="iae", scenario="disturbance",
                    constraints=Constraints(max_sensitivity=1.4))
    res = tune(plant, spec, baseline_starts=False)
    chk = assert_verified_result(res, spec)
    assert res.pade_order == 6
    gap = abs(res.objective_model - chk.objective) / chk.objective
    assert gap > 0.01
    assert any("no higher automatic order" in n and "Padé(6)" in n for n in res.notes), \
        res.notes


def test_start_order_skips_the_lower_orders_of_auto() -> None:
    """A re-solve from a neighbour's result can pass its Padé order: auto then starts
    there (one IPOPT run from the warm start, no Padé(2) screening), and the result
    still verifies."""
    warm = PID(kp=2.6, ki=2.31, kd=0.288, tf=0.01)
    res = tune(FOPTD(1.0, 1.0, 0.35), PAPER_SPEC, warm_starts=[("prev", warm)],
               baseline_starts=False, start_order=6)
    assert [s.pade_order for s in res.starts] == [6]
    assert res.pade_order == 6 and res.verified
    # an order above every auto order falls back to the highest one
    res2 = tune(FOPTD(1.0, 1.0, 0.35), PAPER_SPEC, warm_starts=[("prev", warm)],
                baseline_starts=False, start_order=12)
    assert {s.pade_order for s in res2.starts} == {6}


# --------------------------------------------------------------------------- issue 10
# Regressions of the defects found by fuzzing (each the repro of the issue): every
# returned controller is checked here against this file's own exact check.
def _weights_cases():
    yield pytest.param(
        PAPER, TuneSpec(criterion="itae", horizon=10.0, tf=0.01, b=0.0,
                        constraints=Constraints(max_overshoot_pct=0.0, max_settling_time=2.1)),
        id="pid-b0-settling")
    yield pytest.param(
        PAPER, TuneSpec(structure="pi", criterion="itse", horizon=10.0, b=0.0,
                        constraints=Constraints(max_overshoot_pct=5.0)), id="pi-b0-itse")
    yield pytest.param(
        FOPTD(2.0, 3.0, 0.6), TuneSpec(criterion="iae", scenario="both", tf=0.05, b=0.5,
                                       c=0.0, constraints=Constraints(max_sensitivity=1.7)),
        id="pid-b05-c0-both")


@pytest.mark.parametrize("plant, spec", list(_weights_cases()))
def test_setpoint_weights_answer_and_rows_are_the_weighted_controller(plant, spec) -> None:
    """b, c != 1: the answer carries the spec's weights and its verdict, objective and
    settling time are those of that controller (a winning baseline used to carry the
    verification of the rule built with b = c = 1); every baseline row too."""
    res = tune(plant, spec)
    assert (res.pid.b, res.pid.c) == (spec.b, spec.c)
    chk = assert_verified_result(res, spec)
    assert res.verification.metrics.settling_time == pytest.approx(
        (chk.disturbance if spec.scenario == "disturbance" else chk.setpoint).settling_time,
        rel=1e-9)
    assert res.baselines
    for row in res.baselines:
        assert (row.pid.b, row.pid.c) == (spec.b, spec.c), row.name
        own = exact_check(plant, row.pid, spec)
        assert row.verification.objective == pytest.approx(own.objective, rel=1e-9), row.name
        assert row.meets_constraints == own.feasible, (row.name, own.fails)


MIRROR_SPECS = [
    pytest.param(TuneSpec(criterion="itae", tf=0.05, constraints=Constraints(
        max_overshoot_pct=2.0, max_sensitivity=1.8)), id="pid-itae-ov2-ms18"),
    pytest.param(TuneSpec(structure="pd", criterion="ise", tf=0.05, constraints=Constraints(
        max_overshoot_pct=5.0, max_control=4.0)), id="pd-ise-umax"),
    pytest.param(TuneSpec(structure="pi", criterion="iae", scenario="both", constraints=(
        Constraints(max_sensitivity=1.6, max_control=2.0))), id="pi-iae-both-umax"),
]


@pytest.mark.parametrize("spec", MIRROR_SPECS)
def test_mirror_plant_gives_the_mirror_result(spec) -> None:
    """k -> -k with gains -> -gains is the same loop: the reverse-acting plant gets the
    negated gains of the direct-acting one, the same objective and the same verdict.
    (The first spec is the repro: k = -3 got the SIMC-PID baseline at 2.73 x the optimum,
    because the exact-delay polish bounded Td = kd/kp from below for k < 0.)"""
    pos = tune(FOPTD(3.0, 5.0, 1.0), spec)
    neg = tune(FOPTD(-3.0, 5.0, 1.0), spec)
    assert pos.verified and neg.verified, (pos.notes, neg.notes)
    assert_verified_result(neg, spec)
    assert neg.objective_exact == pytest.approx(pos.objective_exact, rel=1e-6)
    for g in ("kp", "ki", "kd"):
        assert getattr(neg.pid, g) == pytest.approx(-getattr(pos.pid, g), rel=1e-6, abs=1e-12)
    rows_pos = {r.name: r for r in pos.baselines}
    for r in neg.baselines:
        assert r.pid.kp == pytest.approx(-rows_pos[r.name].pid.kp, rel=1e-12)
        assert r.verification.objective == pytest.approx(
            rows_pos[r.name].verification.objective, rel=1e-9)


# 300 s: the same check on a six-times longer record, 28 s of CPU: slow
@pytest.mark.parametrize("horizon", [50.0, pytest.param(300.0, marks=pytest.mark.slow)])
def test_a_long_horizon_keeps_the_optimum(horizon: float) -> None:
    """configs/paper.yaml with horizon 50 or 300 s returned simc-pid (ITAE 0.300) although
    the 10 s optimum is feasible there with 0.112 (the tail after it settles adds ~0)."""
    spec = replace(PAPER_SPEC, horizon=horizon)
    res = tune(PAPER, spec)
    chk = assert_verified_result(res, spec)
    opt10 = PAPER_SPEC.pid_from(2.6, 2.30926, 0.287816)     # README's 10 s optimum
    ref = exact_check(PAPER, opt10, spec)
    assert ref.feasible
    assert chk.objective <= ref.objective * (1 + 1e-4)


def test_max_control_counts_the_steady_state_the_response_tends_to() -> None:
    """max_control bounds |u| including its steady state (y_final/k - d): a P controller
    on a load step with k kp = 3 has |u| -> 0.75 after the horizon; with a 0.7 limit it is
    refused even where the horizon is too short for u to get there."""
    plant = FOPTD(1.0, 10.0, 1.0)
    pid = PID(kp=3.0)
    spec = TuneSpec(structure="p", criterion="ise", scenario="disturbance", horizon=2.5,
                    constraints=Constraints(max_control=0.7))
    sim = simulate(plant, pid, 2.5, scenario="disturbance")
    assert float(np.max(np.abs(sim.u))) < 0.7         # the horizon alone would accept it
    ver = verify(plant, pid, spec)
    assert not ver.feasible
    assert any("steady state" in v for v in ver.violations), ver.violations
    late = simulate(plant, pid, 400.0, scenario="disturbance")
    assert abs(late.u[-1]) == pytest.approx(0.75, rel=1e-6)


SETTLING_CASES = [
    pytest.param(FOPTD(-0.50508, 1.5958, 2.5762), TuneSpec(
        structure="p", criterion="ise", scenario="both", horizon=15.24, c=0.0,
        constraints=Constraints(max_overshoot_pct=10.0, max_sensitivity=1.6,
                                max_settling_time=8.186)), id="p-both",
        marks=pytest.mark.slow),                              # 12 s of CPU
    pytest.param(FOPTD(-0.17527, 0.011577, 0.087033), TuneSpec(
        structure="p", criterion="itae", scenario="disturbance", horizon=0.7362,
        constraints=Constraints(max_overshoot_pct=5.0, max_settling_time=0.1472)),
        id="p-disturbance", marks=pytest.mark.slow),         # 20 s of CPU
]


@pytest.mark.parametrize("plant, spec", SETTLING_CASES)
def test_a_feasible_controller_wins_over_unverified_under_settling_limits(plant, spec) -> None:
    """Fuzzing found UNVERIFIED answers where a P controller meets every constraint. This
    test first finds one itself (a scan of kp), then requires a verified answer at least
    as good."""
    kps = np.geomspace(1e-4, 5.0, 400) / plant.k      # k kp from 1e-4 to 5
    best = math.inf
    for kp in kps:
        chk = exact_check(plant, PID(kp=float(kp), b=spec.b, c=spec.c), spec)
        if chk.feasible:
            best = min(best, chk.objective)
    assert math.isfinite(best), "the scan found no feasible P controller"
    res = tune(plant, spec)
    chk = assert_verified_result(res, spec)
    assert chk.objective <= best * (1 + 1e-3)


def test_baseline_answers_respect_gain_bounds() -> None:
    """gain_bounds bound every answer, a baseline's too (kp 1.765 came back against an
    upper bound of 1.0)."""
    spec = TuneSpec(structure="pi", criterion="itae", horizon=10.0,
                    constraints=Constraints(max_overshoot_pct=5.0),
                    gain_bounds={"kp": (0.05, 1.0)})
    res = tune(PAPER, spec)
    assert 0.05 <= res.pid.kp <= 1.0 * (1 + 1e-9)
    assert_verified_result(res, spec)


@pytest.mark.parametrize("kwargs, field", [
    (dict(weights=(NAN, 1.0)), r"weights\[0\]"),
    (dict(weights=(-1.0, 2.0)), r"weights\[0\]"),
    (dict(weights=(0.0, 0.0)), "weights"),
    (dict(weights=(1.0,)), "weights"),
    (dict(b=-3.0), "b"),
    (dict(c=2.0), "c"),
    (dict(filter_n=-10.0), "filter_n"),
    (dict(tf=math.inf), "tf"),
    (dict(horizon="10"), "horizon"),
    (dict(horizon=NAN), "horizon"),
    (dict(gain_bounds={"kp": (NAN, 1.0)}), r"gain_bounds\.kp"),
    (dict(gain_bounds={"kp": (2.0, 1.0)}), r"gain_bounds\.kp"),
    (dict(gain_bounds={"kd": (0.0, 1.0)}, structure="pi"), "gain_bounds"),
    (dict(baselines=("zn-pade", "nope")), "baselines"),
    (dict(baselines="imc"), "baselines"),
    (dict(polish="yes"), "polish"),
    (dict(constraints={"max_overshoot_pct": 0}), "constraints"),
    # the rest of what the YAML refuses (the one table of optune.spec.FIELDS)
    (dict(tf=0.0), "tf: must be > 0, got 0.0$"),
    (dict(tf=-1.0, structure="pi"), "tf: must be > 0"),
    (dict(horizon=0.0), r"horizon: must be > 0 or null, got 0\.0$"),
    (dict(criterion="mse"), "criterion: must be one of ise, iae, itae, itse, got 'mse'$"),
    (dict(scenario="ramp"), "scenario: must be one of"),
    (dict(structure="pidd"), "structure: must be one of p, pi, pd, pid, got 'pidd'$"),
    (dict(pade_order=0), r"pade_order: must be an integer 1\.\.12 or 'auto', got 0$"),
    (dict(baselines=("imc", "imc")), r"baselines\[1\]: must not repeat a name"),
    (dict(n_steps=50), "n_steps: must be an integer >= 100, got 50$"),
])
def test_tune_spec_refuses_what_the_yaml_refuses(kwargs: dict, field: str) -> None:
    """One line naming the field, a ParameterError (nan weights used to give a nan
    objective, negative weights a 'VERIFIED' negative objective, a nan bound was
    ignored)."""
    with pytest.raises(ParameterError, match=rf"^{field}") as info:
        TuneSpec(**kwargs)
    assert type(info.value) is ParameterError and "\n" not in str(info.value)


def test_a_horizon_beyond_the_simulator_limits_is_refused_before_solving() -> None:
    """Horizon 1e6 s grew to 24 GB (killed by the kernel), 1e4 s ran for minutes: tune
    refuses both at once with one line naming the horizon and a horizon that works."""
    for H in (1e4, 1e6):
        spec = replace(PAPER_SPEC, horizon=H)
        with pytest.raises(ParameterError, match=r"^horizon: .*limit.*use a horizon <= "):
            tune(PAPER, spec, cache=opt_cache_that_must_not_build())


def opt_cache_that_must_not_build():
    """A solver cache whose use fails the test (the refusal comes before any NLP)."""
    class _Cache:
        def get(self, key):
            raise AssertionError("an NLP was built before the horizon was refused")
    return _Cache()


@pytest.mark.parametrize("structure", ["p", "pd"])
def test_b_zero_without_integral_action_is_refused_when_the_setpoint_counts(structure) -> None:
    """P/PD with b = 0: u = -kp y (+ derivative), so y never moves towards r and the
    setpoint step's overshoot and criterion are undefined (it came back UNVERIFIED with
    'overshoot nan'); a load-step-only spec is fine."""
    with pytest.raises(ParameterError, match=r"^b: must be > 0 for a P"):
        TuneSpec(structure=structure, b=0.0)
    with pytest.raises(ParameterError, match=r"^b: "):
        TuneSpec(structure=structure, b=0.0, scenario="disturbance",
                 constraints=Constraints(max_overshoot_pct=5.0))
    TuneSpec(structure=structure, b=0.0, scenario="disturbance")


# --------------------------------------------------------------------------- python-control
def test_tune_takes_a_python_control_plant_with_its_delay() -> None:
    """tune(k/(tau s + 1) as control.tf, delay=theta) is tune(FOPTD(k, tau, theta))."""
    spec = TuneSpec(structure="pi", criterion="iae", horizon=10.0)
    ref = tune(FOPTD(1.0, 1.0, 0.3), spec)
    res = tune(ct.tf([1.0], [1.0, 1.0]), spec, delay=0.3)
    assert res.verified and ref.verified
    assert res.pid == ref.pid
    assert res.plant == FOPTD(gain=1.0, time_constant=1.0, delay=0.3)


def test_tune_refuses_a_python_control_plant_without_a_delay_and_an_foptd_with_one() -> None:
    with pytest.raises(ParameterError, match=r"^delay: a python-control plant carries no dead"):
        tune(ct.tf([1.0], [1.0, 1.0]), structure="pi")
    with pytest.raises(ParameterError, match=r"^delay: only for a python-control plant"):
        tune(FOPTD(1.0, 1.0, 0.3), structure="pi", delay=0.3)
    # a first-order lag becomes an FOPTD, anything else a RationalPlant
    assert as_plant(ct.tf([2.0], [3.0, 1.0]), delay=0.3) == FOPTD(2.0, 3.0, 0.3)
    assert as_plant(ct.tf([1.0], [1.0, 2.0, 1.0]), delay=0.3) == RationalPlant(
        [1.0], [1.0, 2.0, 1.0], 0.3)
    with pytest.raises(ParameterError, match=r"^G: has an unstable pole at s = 1"):
        tune(ct.tf([1.0], [1.0, -1.0]), structure="pi", delay=0.3)
    with pytest.raises(ParameterError, match=r"^plant: must be an FOPTD"):
        tune("1/(s+1)", structure="pi", delay=0.3)
