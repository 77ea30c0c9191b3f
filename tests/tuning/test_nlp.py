"""Tests of optune.tuning.nlp: the CasADi model of the Padé loop that IPOPT optimises.

The issue's requirement: "the model's objective and overshoot agree with a fine
simulation of the same Padé loop within 0.5 % and 0.05 percentage points".

Oracles (none of them is the NLP under test):

* :func:`optune.analysis.simulation.simulate_pade` on a fine uniform grid
  (matrix-exponential discretisation of the LTI Padé loop: exact at the nodes) +
  :func:`optune.analysis.metrics.step_metrics` (criteria by the Hermite trapezoid split
  at zero crossings, interpolated peak); the fine grid is itself checked by halving its
  step;
* numpy roots of :func:`optune.model.loop.characteristic_polynomial` and the eigenvalues of
  :func:`optune.model.loop.pade_loop`'s A for the Routh-Hurwitz constraints;
* :func:`optune.model.loop.pade_loop` (numeric, k = 1) for the symbolic loop matrices
  (:func:`optune.tuning.nlp.loop_sym`).

The NLP is built in normalised units (nlp module docstring): time in T_s = tau + theta,
kp' = k kp, ki' = k ki T_s, kd' = k kd / T_s. The gains x are computed here from that
statement; the parameter vector (which holds the grid step) comes from
:func:`optune.tuning.pipeline._param_vector`, the criterion scale from
:func:`optune.tuning.pipeline._criterion_scale` (both the tuner's own glue: if they were wrong the
comparison in plant units would fail).
"""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

import optune.tuning.nlp as nlp
from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate_pade
from optune.errors import ParameterError, SolverError
from optune.io.config import Constraints
from optune.model.controller import PID, Structure
from optune.model.loop import NUMPY, characteristic_polynomial, loop_matrices, pade_loop
from optune.model.plants import FOPTD
from optune.model.realisation import Realisation
from optune.model.stability import hurwitz_margins
from optune.rules.classic import baseline
from optune.spec import TuneSpec
from optune.tuning import scaling, solver

PAPER = FOPTD(1.0, 1.0, 0.3)
OBJ_RTOL = 0.005        # 0.5 %  (the issue)
OV_ATOL_PP = 0.05       # 0.05 percentage points (the issue)


def _xfail(reason: str):
    """A known library bug: the test must keep failing until it is fixed (strict)."""
    return pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason)


# --------------------------------------------------------------------------- helpers
def _built(key):
    """The NLP of ``key`` from the solver cache (tests/conftest.py bounds it)."""
    return solver.DEFAULT_CACHE.get(key)


def _x_of(plant: FOPTD, pid: PID, st: Structure) -> np.ndarray:
    """Normalised gains, from the nlp module docstring (independent of optimize._Scaling)."""
    Ts = plant.tau + plant.theta
    x = [plant.k * pid.kp]
    if st.has_i:
        x.append(plant.k * pid.ki * Ts)
    if st.has_d:
        x.append(plant.k * pid.kd / Ts)
    return np.array(x, dtype=float)


def _model(plant: FOPTD, pid: PID, spec: TuneSpec, order: int, n_steps: int | None = None):
    """Evaluate the NLP of ``spec`` at ``pid``: objective (plant units), overshoot (%)."""
    key = solver.nlp_key(spec, order, n_steps, graded=scaling.graded_grid(plant, spec))
    built = _built(key)
    sc = scaling.Scaling.of(plant)
    p = scaling.param_vector(plant, spec, sc, n_steps=key.n_steps)
    x = _x_of(plant, pid, spec.structure)
    s_r = scaling.criterion_scale(spec, sc.Ts, plant.k)[0]
    g, obj = built.cons(x, p)
    g = np.asarray(g, dtype=float).ravel()
    out = SimpleNamespace(key=key, built=built, p=p, x=x, Ts=sc.Ts, s_r=s_r,
                          objective=float(obj) * s_r, overshoot_pct=math.nan,
                          reported=math.nan)
    if hasattr(nlp, "model_values"):
        out.reported = float(nlp.model_values(built, x, p)[0]) * s_r
    idx = [i for i, n in enumerate(built.g_names) if n.startswith("overshoot")]
    if idx:
        # g = y - (1 + ov) y_final at the model's overshoot samples
        yf = _y_final(plant, pid)
        ov = spec.constraints.max_overshoot_pct / 100.0
        out.overshoot_pct = 100.0 * (float(np.max(g[idx])) / yf + ov)
    t = np.asarray(built.traj(x, p)[0], dtype=float).ravel()
    y = np.asarray(built.traj(x, p)[1], dtype=float).ravel()
    out.t, out.y_r = t * sc.Ts, y
    return out


def _y_final(plant: FOPTD, pid: PID) -> float:
    """Setpoint final value from the loop's DC gain (k kp b/(1 + k kp) without I)."""
    if pid.ki != 0.0:
        return 1.0
    return plant.k * pid.kp * pid.b / (1.0 + plant.k * pid.kp)


def _case(c):
    """A case tuple (or pytest.param) with its name as the test id."""
    if hasattr(c, "marks"):
        return pytest.param(*c.values, marks=c.marks, id=c.values[0])
    return pytest.param(*c, id=c[0])


def _fine_step(plant: FOPTD, H: float) -> float:
    return min(min(plant.tau, plant.theta) / 200.0, H / 20000.0)


def _fine(plant: FOPTD, pid: PID, spec: TuneSpec, order: int, step: float | None = None):
    """Objective (plant units, weighted for 'both') and setpoint metrics of a fine simulation."""
    H = spec.horizon_for(plant)
    step = _fine_step(plant, H) if step is None else step
    ws, wd = spec.weights if spec.scenario == "both" else (1.0, 1.0)
    J = 0.0
    for scen, w in (("setpoint", ws), ("disturbance", wd)):
        if scen in spec.scenarios:
            r = simulate_pade(plant, pid, order, H, scenario=scen, step=step)
            if (spec.constraints.max_overshoot_pct == 0.0 and scen == "setpoint"
                    and spec.criterion in ("iae", "itae")):
                # the NLP's signed error (zero-overshoot setpoint): int e or int t e
                e = r.r - r.y
                f = r.t * e if spec.criterion == "itae" else e
                J += w * float(np.trapezoid(f, r.t))
            else:
                J += w * step_metrics(r).criterion(spec.criterion)
    ms = step_metrics(simulate_pade(plant, pid, order, H, scenario="setpoint", step=step))
    return J, ms


def _spec(st, crit, scen="setpoint", H=10.0, tf=0.01, N=None, ov=5.0, weights=(0.5, 0.5)):
    st = Structure.parse(st)
    return TuneSpec(structure=st, criterion=crit, scenario=scen, horizon=H,
                        tf=(tf if st.has_d and N is None else None),
                        filter_n=(N if st.has_d else None), weights=weights,
                        constraints=Constraints(max_overshoot_pct=ov))


# gains used below (plant units)
NEAR_OPT = PID(kp=2.586, ki=2.3012, kd=0.28144, tf=0.01)        # ~ the paper optimum
OV5 = PID(kp=2.9, ki=2.8, kd=0.35, tf=0.01)                      # a few % overshoot
ZN_EXACT = PID(kp=3.5341, ki=6.5301, kd=0.4782, tf=0.01)         # paper Table 4 + filter
SIMC_TIGHT = PID(kp=1 / 0.6, ki=1 / 0.6)                         # tau/(k 2 theta), tau_I = tau
LAG = FOPTD(2.0, 10.0, 0.5)
DELAY_DOM = FOPTD(1.0, 1.0, 5.0)
REVERSE = FOPTD(-2.0, 3.0, 0.6)
VERY_LAG = FOPTD(1.0, 1.0, 0.01)

# id, plant, pid, spec, order
OBJECTIVE_CASES = [
    ("paper-ise-n2", PAPER, NEAR_OPT, _spec("pid", "ise"), 2),
    ("paper-iae-n2", PAPER, NEAR_OPT, _spec("pid", "iae"), 2),
    ("paper-itae-n6", PAPER, NEAR_OPT, _spec("pid", "itae"), 6),
    ("paper-itae-signed-n6", PAPER, NEAR_OPT, _spec("pid", "itae", ov=0.0), 6),
    ("paper-itse-n4", PAPER, OV5, _spec("pid", "itse"), 4),
    ("paper-zn-ise-n4", PAPER, ZN_EXACT, _spec("pid", "ise"), 4),
    ("tf0.001-ise-both-n4", PAPER, NEAR_OPT.with_tf(0.001),
     _spec("pid", "ise", "both", tf=0.001, weights=(0.3, 0.7)), 4),
    ("tf0.001-itae-dist-n4", PAPER, NEAR_OPT.with_tf(0.001),
     _spec("pid", "itae", "disturbance", tf=0.001), 4),
    ("tf0.001-itse-dist-n2", PAPER, NEAR_OPT.with_tf(0.001),
     _spec("pid", "itse", "disturbance", tf=0.001), 2),
    ("iae-both-n2", PAPER, NEAR_OPT, _spec("pid", "iae", "both"), 2),
    ("pi-iae-n1", PAPER, SIMC_TIGHT, _spec("pi", "iae"), 1),
    ("pi-itse-dist-n6", PAPER, SIMC_TIGHT, _spec("pi", "itse", "disturbance"), 6),
    ("p-ise-n2", PAPER, PID(kp=1.5), _spec("p", "ise"), 2),
    ("p-iae-dist-n2", PAPER, PID(kp=1.5), _spec("p", "iae", "disturbance"), 2),
    ("pd-ise-n2", PAPER, PID(kp=1.5, kd=0.2, tf=0.02), _spec("pd", "ise", tf=0.02), 2),
    ("filterN-ise-n2", PAPER, baseline("amigo", PAPER, "pid", filter_n=10),
     _spec("pid", "ise", N=10.0), 2),
    ("reverse-ise-both-n4", REVERSE, baseline("simc-pid", REVERSE, "pid", tf=0.01),
     _spec("pid", "ise", "both", H=20.0, weights=(0.3, 0.7)), 4),
    ("k100-ise-dist-n2", FOPTD(100.0, 1.0, 0.3),
     PID(kp=NEAR_OPT.kp / 100, ki=NEAR_OPT.ki / 100, kd=NEAR_OPT.kd / 100, tf=0.01),
     _spec("pid", "ise", "disturbance"), 2),
    ("lag-itae-n4", LAG, baseline("simc-pid", LAG, "pid", tf=0.01),
     _spec("pid", "itae", H=20.0), 4),
    ("lag-N-iae-n4", LAG, baseline("amigo", LAG, "pid", filter_n=10),
     _spec("pid", "iae", H=20.0, N=10.0), 4),
    ("delaydom-itae-n6", DELAY_DOM, baseline("simc-tight", DELAY_DOM, "pi"),
     _spec("pi", "itae", H=60.0), 6),
    # a horizon far beyond the transient (the coarse steps grow after UNIFORM_SPAN)
    ("paper-itae-H300-n2", PAPER, NEAR_OPT, _spec("pid", "itae", H=300.0), 2),
    ("paper-ise-H50-n2", PAPER, OV5, _spec("pid", "ise", H=50.0), 2),
    # theta/tau = 0.01: the smoothed |e| (sqrt(e^2 + eps^2)) once added eps H'^2/2 to
    # the ITAE, 1-20 % here; it is now sqrt(e^2 + eps^2) - eps
    ("verylag-itae-n2", VERY_LAG, baseline("simc-tight", VERY_LAG, "pi"),
     _spec("pi", "itae", H=None), 2),
    ("verylag-iae-n2", VERY_LAG, baseline("simc-tight", VERY_LAG, "pi"),
     _spec("pi", "iae", H=None), 2),
]


# --------------------------------------------------------------------------- objective
@pytest.mark.parametrize("case,plant,pid,spec,order",
                         [_case(c) for c in OBJECTIVE_CASES])
def test_model_objective_matches_fine_simulation(case, plant, pid, spec, order) -> None:
    """cons()[1] x criterion scale (what IPOPT minimises, in plant units) and, if the module
    has it, the reported model objective (model_values) agree with a fine simulation of
    the same Padé loop within 0.5 %."""
    m = _model(plant, pid, spec, order)
    J_ref, _ = _fine(plant, pid, spec, order)
    assert J_ref > 0
    assert m.objective == pytest.approx(J_ref, rel=OBJ_RTOL), (
        f"{case}: model {m.objective:.6g} vs fine {J_ref:.6g} "
        f"({100 * (m.objective / J_ref - 1):+.3f} %)")
    if math.isfinite(m.reported):
        assert m.reported == pytest.approx(J_ref, rel=OBJ_RTOL), (
            f"{case}: reported model objective {m.reported:.6g} vs fine {J_ref:.6g}")


@pytest.mark.parametrize("half", [False, True], ids=["full-grid", "coarse-grid"])
def test_model_objective_on_the_multistart_grid(half: bool) -> None:
    """The multi-start runs on a coarser grid (half the steps): also within 0.5 %."""
    spec = _spec("pid", "ise")
    n = spec.n_steps // 2 if half else spec.n_steps
    for pid in (NEAR_OPT, OV5, ZN_EXACT):
        m = _model(PAPER, pid, spec, 2, n_steps=max(n, 50))
        J_ref, _ = _fine(PAPER, pid, spec, 2)
        assert m.objective == pytest.approx(J_ref, rel=OBJ_RTOL)


def test_fine_reference_is_converged() -> None:
    """The oracle itself: halving the fine step changes the criterion by < 0.01 %."""
    spec = _spec("pid", "itae")
    H = spec.horizon_for(PAPER)
    h = _fine_step(PAPER, H)
    for pid in (NEAR_OPT, ZN_EXACT):
        a, ma = _fine(PAPER, pid, spec, 6, step=h)
        b, mb = _fine(PAPER, pid, spec, 6, step=h / 2)
        assert a == pytest.approx(b, rel=1e-4)
        assert ma.overshoot_pct == pytest.approx(mb.overshoot_pct, abs=1e-3)


def test_model_grid_covers_the_horizon() -> None:
    """The model's last node is the horizon (the objective is an integral up to H)."""
    for plant, H in ((PAPER, 10.0), (LAG, 20.0), (DELAY_DOM, 60.0), (PAPER, 300.0)):
        spec = _spec("pid", "ise", H=H)
        m = _model(plant, NEAR_OPT, spec, 2)
        assert m.t[0] == 0.0
        assert m.t[-1] == pytest.approx(H, rel=1e-9), f"model ends at {m.t[-1]} s, H = {H} s"


def test_model_output_matches_fine_simulation_at_the_nodes() -> None:
    """The Radau-IIA map is L-stable: with tf = 0.001 s (far below the step, a stiff
    filter) the model's y at its nodes equals the exact-discretisation y within 1e-4."""
    for tf, order in ((0.01, 2), (0.001, 2), (0.001, 6)):
        pid = NEAR_OPT.with_tf(tf)
        spec = _spec("pid", "ise", tf=tf)
        m = _model(PAPER, pid, spec, order)
        r = simulate_pade(PAPER, pid, order, 10.0, step=1e-4)
        y_ref = r.y_at(m.t)
        assert np.all(np.isfinite(m.y_r))
        assert np.max(np.abs(m.y_r - y_ref)) < 1e-4


# --------------------------------------------------------------------------- overshoot
PEAK_AT_2THETA = ("the peak of these responses falls just after 2 theta, where the fine "
                  "part of the grid ends; node + midpoint sampling with the coarse step "
                  "misses it by 0.09-0.23 pp")
OVERSHOOT_CASES = [
    ("near-opt-n2", PAPER, NEAR_OPT, _spec("pid", "ise"), 2),
    ("near-opt-n6", PAPER, NEAR_OPT, _spec("pid", "itae"), 6),
    ("ov5-n2", PAPER, OV5, _spec("pid", "ise"), 2),
    ("ov5-n4", PAPER, OV5, _spec("pid", "ise"), 4),
    ("zn-n1", PAPER, ZN_EXACT, _spec("pid", "ise"), 1),
    ("zn-n2", PAPER, ZN_EXACT, _spec("pid", "ise"), 2),
    ("simc-pi-n2", PAPER, SIMC_TIGHT, _spec("pi", "iae"), 2),
    pytest.param("simc-pi-n10", PAPER, SIMC_TIGHT, _spec("pi", "iae"), 10,
                 marks=pytest.mark.slow),
    ("p-n2", PAPER, PID(kp=1.5), _spec("p", "ise"), 2),
    ("tf0.001-n4", PAPER, OV5.with_tf(0.001), _spec("pid", "ise", tf=0.001), 4),
    ("lag-amigo-N-n4", LAG, baseline("amigo", LAG, "pid", filter_n=10),
     _spec("pid", "iae", H=20.0, N=10.0), 4),
    ("reverse-n4", REVERSE, baseline("simc-pid", REVERSE, "pid", tf=0.01),
     _spec("pid", "ise", H=20.0), 4),
    ("delaydom-n6", DELAY_DOM, baseline("simc-tight", DELAY_DOM, "pi"),
     _spec("pi", "ise", H=60.0), 6),
    pytest.param("ov5-n6", PAPER, OV5, _spec("pid", "ise"), 6, marks=_xfail(PEAK_AT_2THETA)),
    pytest.param("zn-n10", PAPER, ZN_EXACT, _spec("pid", "ise"), 10, marks=pytest.mark.slow),
]


@pytest.mark.parametrize("case,plant,pid,spec,order",
                         [_case(c) for c in OVERSHOOT_CASES])
def test_model_overshoot_matches_fine_simulation(case, plant, pid, spec, order) -> None:
    """The overshoot the NLP constrains (its largest sampled y over y_final) agrees with the
    interpolated peak of a fine simulation of the same Padé loop within 0.05 pp."""
    m = _model(plant, pid, spec, order)
    _, ms = _fine(plant, pid, spec, order)
    model_ov = max(m.overshoot_pct, 0.0)       # step_metrics reports max(0, .)
    assert model_ov == pytest.approx(ms.overshoot_pct, abs=OV_ATOL_PP), (
        f"{case}: model {model_ov:.4f} % vs fine {ms.overshoot_pct:.4f} % "
        f"(peak at {ms.peak_time:.4g} s)")


# --------------------------------------------------------------------------- Routh-Hurwitz
def _sym_margins(st: Structure, order: int) -> ca.Function:
    s = ca.SX.sym("s", 6)
    tau, theta, kp, ki, kd, tf = (s[i] for i in range(6))
    cp = nlp.char_poly_sym(st, order, tau, theta, kp, ki if st.has_i else 0.0,
                           kd if st.has_d else 0.0, tf if st.has_d else 1.0)
    return ca.Function("m", [s], [ca.vertcat(*cp), ca.vertcat(*hurwitz_margins(cp))])


@pytest.mark.parametrize("order", [1, 2, 3, 5, 8])
@pytest.mark.parametrize("st", list(Structure), ids=lambda s: s.value)
def test_symbolic_routh_margins_match_numeric_roots(st: Structure, order: int) -> None:
    """Random normalised plants and gains: the symbolic characteristic polynomial is the
    numeric one (up to a factor), and 'all Hurwitz margins > 0' <=> every root of
    loop.characteristic_polynomial (and every eigenvalue of pade_loop's A) has Re < 0."""
    rng = np.random.default_rng(1000 * order + list(Structure).index(st))
    f = _sym_margins(st, order)
    verdicts = []
    for _ in range(60):
        tau = rng.uniform(0.05, 0.95)
        theta = 1.0 - tau
        kp = 10 ** rng.uniform(-1.5, 1.5)
        ki = 10 ** rng.uniform(-1.5, 1.7) if st.has_i else 0.0
        kd = 10 ** rng.uniform(-2.5, 0.5) if st.has_d else 0.0
        tf = 10 ** rng.uniform(-3, -0.7) if st.has_d else 0.0
        plant, pid = FOPTD(1.0, tau, theta), PID(kp=kp, ki=ki, kd=kd, tf=tf)
        cp_sym, margins = (np.asarray(v, dtype=float).ravel()
                           for v in f([tau, theta, kp, ki, kd, tf if st.has_d else 1.0]))
        cp_num = characteristic_polynomial(plant, pid, order)
        assert cp_sym.size == cp_num.size
        np.testing.assert_allclose(cp_sym / cp_sym[0], cp_num / cp_num[0], rtol=1e-8,
                                   atol=1e-10 * np.max(np.abs(cp_num / cp_num[0])))
        roots = np.roots(cp_num)
        eig = np.linalg.eigvals(pade_loop(plant, pid, order).A)
        stable_eig = bool(np.all(eig.real < 0))
        # skip samples on the stability boundary (either oracle could go either way)
        rel = np.min(np.abs(eig.real)) / max(1.0, np.max(np.abs(eig)))
        if rel < 1e-6 or np.min(np.abs(margins)) < 1e-9:
            continue
        assert bool(np.all(roots.real < 0)) == stable_eig
        assert bool(np.all(margins > 0)) == stable_eig, (
            f"tau'={tau:.4g} kp'={kp:.4g} ki'={ki:.4g} kd'={kd:.4g} tf'={tf:.4g}: "
            f"margins {margins}, max Re(eig) {eig.real.max():.3g}")
        verdicts.append(stable_eig)
    assert len(verdicts) >= 40
    # both verdicts occur: the test discriminates (a P loop is unstable for large kp only)
    assert 0 < sum(verdicts) < len(verdicts)


# --------------------------------------------------------------------------- loop matrices
@pytest.mark.parametrize("order", [1, 2, 4, 7])
@pytest.mark.parametrize("st", list(Structure), ids=lambda s: s.value)
def test_symbolic_loop_matrices_equal_pade_loop(st: Structure, order: int) -> None:
    """loop_sym evaluated numerically = pade_loop (k = 1): A, both input columns,
    y and u rows and the setpoint feedthrough of u."""
    s = ca.SX.sym("s", 8)
    tau, theta, kp, ki, kd, tf, b, c = (s[i] for i in range(8))
    m = nlp.loop_sym(st, order, tau, theta, kp, ki if st.has_i else 0.0,
                     kd if st.has_d else 0.0, tf if st.has_d else 1.0, b, c)
    A, Br, Bd, Cy, Cu, Dur = m.A, m.Br, m.Bd, m.Cy, m.Cu, m.Dur
    f = ca.Function("lm", [s], [A, Br, Bd, Cy, Cu, ca.SX(Dur) if not isinstance(Dur, ca.SX)
                                else Dur])
    rng = np.random.default_rng(7 * order + list(Structure).index(st))
    for _ in range(5):
        tau_, b_, c_ = rng.uniform(0.05, 0.95), rng.uniform(0, 1), rng.uniform(0, 1)
        kp_ = 10 ** rng.uniform(-1, 1)
        ki_ = 10 ** rng.uniform(-1, 1) if st.has_i else 0.0
        kd_ = 10 ** rng.uniform(-2, 0) if st.has_d else 0.0
        tf_ = 10 ** rng.uniform(-3, -1) if st.has_d else 0.0
        vals = [np.asarray(v, dtype=float) for v in
                f([tau_, 1 - tau_, kp_, ki_, kd_, tf_ if st.has_d else 1.0, b_, c_])]
        loop = pade_loop(FOPTD(1.0, tau_, 1 - tau_), PID(kp_, ki_, kd_, tf_, b_, c_), order)
        np.testing.assert_allclose(vals[0], loop.A, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vals[1].ravel(), loop.B[:, 0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vals[2].ravel(), loop.B[:, 1], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vals[3].ravel(), loop.C[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vals[4].ravel(), loop.C[1], rtol=1e-12, atol=1e-12)
        assert float(vals[5].ravel()[0]) == pytest.approx(loop.D[1, 0], rel=1e-12, abs=1e-12)




# --------------------------------------------------------------------------- one assembly
@pytest.mark.parametrize("order", [0, 1, 3, 8])
@pytest.mark.parametrize("derivative", ["none", "filter"])
@pytest.mark.parametrize("integral", [False, True])
def test_symbolic_and_numeric_assembly_agree_bit_for_bit(order: int, derivative: str,
                                                         integral: bool) -> None:
    """loop_matrices written once: in CasADi SX (the NLP's arithmetic, any k) evaluated on
    random numbers it gives the numpy assembly's matrices exactly (same operations, same
    order), and pade_loop's."""
    s = ca.SX.sym("s", 9)

    def lag(k, tau):  # the FOPTD's realisation x' = (-x + k w)/tau, y = x
        return Realisation(A=np.array([[-1.0]]), B=[k], C=np.array([1.0]), D=0.0, T=[tau])

    sym = loop_matrices(nlp.SX, order, lag(s[0], s[1]), *(s[i] for i in range(2, 9)),
                        integral=integral, derivative=derivative)
    f = ca.Function("lm", [s], [sym.A, sym.Br, sym.Bd, sym.Cy, sym.Cu, sym.Dur, sym.Dud])
    rng = np.random.default_rng(100 * order + 10 * integral + (derivative == "filter"))
    for _ in range(5):
        k, tau, theta = rng.choice([-2.0, 0.5, 3.0]), 10 ** rng.uniform(-1, 1), \
            10 ** rng.uniform(-1, 1)
        kp, ki, kd = 10 ** rng.uniform(-1, 1), 10 ** rng.uniform(-1, 1), 10 ** rng.uniform(-2, 0)
        tf, b, c = 10 ** rng.uniform(-3, -1), rng.uniform(0, 1), rng.uniform(0, 1)
        vals = [k, tau, theta, kp, ki, kd, tf, b, c]
        got = [np.asarray(v, dtype=float) for v in f(vals)]
        num = loop_matrices(NUMPY, order, lag(k, tau), *vals[2:], integral=integral,
                            derivative=derivative)
        assert num.Jr is None
        for name, g, n in zip(sym._fields[:7], got, num[:7], strict=True):
            np.testing.assert_array_equal(g.reshape(np.shape(n)), n, err_msg=name)
        if order:
            pid = PID(kp, ki if integral else 0.0, kd if derivative != "none" else 0.0,
                      tf, b, c)
            loop = pade_loop(FOPTD(k, tau, theta), pid, order)
            np.testing.assert_array_equal(num.A, loop.A)
            np.testing.assert_array_equal(np.hstack([num.Br, num.Bd]), loop.B)


@pytest.mark.parametrize("order", [1, 2, 4, 6])
@pytest.mark.parametrize("st", list(Structure), ids=lambda s: s.value)
def test_the_characteristic_polynomial_has_the_loop_poles_as_roots(st: Structure,
                                                                   order: int) -> None:
    """The one characteristic polynomial, symbolic (the NLP's char_poly_sym evaluated by
    CasADi) and numeric (loop.characteristic_polynomial): its roots are the eigenvalues
    of pade_loop(...).A (numpy oracle)."""
    f = _sym_margins(st, order)
    rng = np.random.default_rng(31 * order + list(Structure).index(st))
    for _ in range(10):
        tau = rng.uniform(0.1, 0.9)
        kp = 10 ** rng.uniform(-1, 0.5)
        ki = 10 ** rng.uniform(-1, 0.5) if st.has_i else 0.0
        kd = 10 ** rng.uniform(-2, -0.5) if st.has_d else 0.0
        tf = 10 ** rng.uniform(-2, -1) if st.has_d else 0.0
        plant, pid = FOPTD(1.0, tau, 1.0 - tau), PID(kp=kp, ki=ki, kd=kd, tf=tf)
        cp_sym = np.asarray(f([tau, 1.0 - tau, kp, ki, kd, tf if st.has_d else 1.0])[0],
                            dtype=float).ravel()
        eig = np.sort_complex(np.linalg.eigvals(pade_loop(plant, pid, order).A))
        scale = max(1.0, float(np.max(np.abs(eig))))
        for cp in (cp_sym, characteristic_polynomial(plant, pid, order)):
            roots = np.sort_complex(np.roots(cp))
            assert roots.size == eig.size
            # each eigenvalue has a root next to it (and the counts agree)
            d = np.abs(roots[:, None] - eig[None, :])
            assert np.max(np.min(d, axis=0)) < 1e-6 * scale, (roots, eig)
            assert np.max(np.min(d, axis=1)) < 1e-6 * scale, (roots, eig)


# --------------------------------------------------------------------------- SolverError
SMALL_KEY = nlp.NLPKey(structure=Structure.PI, order=1, criterion="iae",
                       scenarios=("setpoint",), objective_scenarios=("setpoint",),
                       filter_mode="tf", constraints=(), signed_error=False, n_steps=60)


def _small_problem():
    plant = FOPTD(1.0, 1.0, 0.3)
    spec = TuneSpec(structure="pi", criterion="iae", n_steps=100)
    sc = scaling.Scaling.of(plant)
    lo, hi = scaling.normalised_bounds(plant, spec, sc)
    p = scaling.param_vector(plant, spec, sc, n_steps=SMALL_KEY.n_steps)
    return _built(SMALL_KEY), p, lo, hi


def test_solver_error_when_casadi_cannot_create_the_solver() -> None:
    with pytest.raises(SolverError, match="could not be created") as info:
        nlp.build(SMALL_KEY, ipopt_options={"ipopt.no_such_option": 1})
    assert info.value.status == "nlpsol_failed"


def test_solver_error_when_ipopt_ends_on_non_finite_gains() -> None:
    """A NaN start: IPOPT stops at once (Invalid_Number_Detected) on a NaN x, which the
    tuner could neither verify nor start from; an ordinary status is returned as is."""
    built, p, lo, hi = _small_problem()
    with pytest.raises(SolverError, match="non-finite") as info:
        solver.solve(built, np.array([np.nan, 1.0]), p, lo, hi)
    assert info.value.status == "Invalid_Number_Detected"
    x, status, ok, _, _ = solver.solve(built, np.array([1.0, 1.0]), p, lo, hi)
    assert np.all(np.isfinite(x)) and isinstance(status, str) and isinstance(ok, bool)


def test_solver_error_when_the_solve_raises_in_casadi() -> None:
    built, p, lo, hi = _small_problem()

    def broken(**kwargs):
        raise RuntimeError("MUMPS: out of memory")

    fake = SimpleNamespace(solver=broken, g_lb=built.g_lb, g_ub=built.g_ub)
    with pytest.raises(SolverError, match="MUMPS") as info:
        solver.solve(fake, np.array([1.0, 1.0]), p, lo, hi)
    assert info.value.status == "casadi_error"


def test_a_failed_exact_hessian_continuation_leaves_the_first_run() -> None:
    """solve_start: the limited-memory run stalls, its exact-Hessian continuation raises
    SolverError: the first run's x and status stand (not continued)."""
    x1 = np.array([0.7, 0.4])

    class Stats:
        def __init__(self, x, status):
            self.x, self.status = x, status
            self.solver = self

        def __call__(self, **kwargs):
            return {"x": self.x}

        def stats(self):
            return {"return_status": self.status, "success": False, "iter_count": 3}

    first = Stats(x1, "Maximum_Iterations_Exceeded")
    first.key, first.g_lb, first.g_ub = SMALL_KEY, [], []
    cont = Stats(np.array([np.nan, 0.0]), "Invalid_Number_Detected")
    cont.g_lb, cont.g_ub = [], []
    cache = SimpleNamespace(get=lambda key: cont)
    x, status, ok, iters, _, stalled = solver.solve_start(first, cache, x1, np.zeros(3),
                                                          x1 * 0, x1 * 9)
    np.testing.assert_array_equal(x, x1)
    assert (status, ok, iters, stalled) == ("Maximum_Iterations_Exceeded", False, 3, None)


def test_build_refuses_an_objective_without_a_simulated_scenario() -> None:
    with pytest.raises(ParameterError, match=r"^objective_scenarios: "):
        nlp.build(replace(SMALL_KEY, objective_scenarios=("disturbance",)))
    with pytest.raises(ParameterError, match=r"^n_steps: must be >= 50"):
        nlp.grid_steps(49)


@pytest.mark.parametrize("n_steps", [150, 300])
def test_coarse_grid_is_uniform_up_to_its_span_and_grows_beyond(n_steps: int) -> None:
    """Up to UNIFORM_SPAN the coarse steps are equal (g = 1: every default horizon, so
    their grids are unchanged); beyond it the first half keeps the step of that span,
    the steps never shrink, and they add up to the span (continuous at the switch)."""
    n_h = nlp.coarse_steps(n_steps)
    pattern = [f for u, f in nlp.grid_steps(n_steps, graded=True) if u == "h"]
    assert len(pattern) == n_h
    for span in (0.5 * nlp.UNIFORM_SPAN, nlp.UNIFORM_SPAN, 1.0001 * nlp.UNIFORM_SPAN, 40.0, 230.0):
        h, g = nlp.coarse_grid(span, n_steps)
        steps = np.array([h * g**f for f in pattern])
        assert steps.sum() == pytest.approx(span, rel=1e-9)
        assert np.all(np.diff(steps) >= 0.0)
        if span <= nlp.UNIFORM_SPAN:
            assert g == 1.0 and h == pytest.approx(span / n_h, rel=1e-15)
        else:
            assert g > 1.0 and h == pytest.approx(nlp.UNIFORM_SPAN / n_h, rel=1e-15)
            # the transient keeps equal steps over (about) half the uniform span
            assert np.sum(steps[steps == steps[0]]) >= 0.45 * nlp.UNIFORM_SPAN
    h1, g1 = nlp.coarse_grid(1.0001 * nlp.UNIFORM_SPAN, n_steps)
    assert g1 == pytest.approx(1.0, abs=1e-3)


def test_solver_cache_trims_the_least_recently_used_and_a_rebuild_solves_the_same() -> None:
    """SolverCache.trim keeps the most recently used NLPs; an NLP dropped and built again
    gives the same IPOPT answer bit for bit (a cache bound changes no number)."""
    _, p, lo, hi = _small_problem()
    other = replace(SMALL_KEY, n_steps=SMALL_KEY.n_steps + 10)
    cache = solver.SolverCache()
    first = cache.get(SMALL_KEY)
    x1 = solver.solve(first, np.array([1.0, 1.0]), p, lo, hi)[0]
    cache.get(other)
    assert cache.get(SMALL_KEY) is first and len(cache) == 2
    assert cache.trim(1) == 1           # SMALL_KEY was used last: it stays
    assert len(cache) == 1 and cache.get(SMALL_KEY) is first
    assert cache.trim(1) == 0
    assert cache.clear() == 1 and len(cache) == 0
    again = cache.get(SMALL_KEY)
    assert again is not first
    np.testing.assert_array_equal(solver.solve(again, np.array([1.0, 1.0]), p, lo, hi)[0], x1)
    with pytest.raises(ValueError, match="keep"):
        cache.trim(-1)
