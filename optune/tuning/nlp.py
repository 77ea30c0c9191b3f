"""The CasADi NLP: the Padé(n) closed loop discretised over the horizon, gains as unknowns.

Everything is built in *normalised* units so that one solver serves every plant:
time is measured in T_s = tau + theta, the plant gain is folded into the controller
(kp' = k kp, ki' = k ki T_s, kd' = k kd / T_s, tf' = tf / T_s), so the normalised plant
is e^(-theta' s)/(tau' s + 1) with tau' + theta' = 1. The plant (tau', theta'), the
step, the constraint bounds and the objective weights are NLP *parameters*; the
structure, the Padé order, the criterion and which constraints exist fix the graph.

Discretisation: the closed loop z' = A(p, x) z (input step folded in as a constant
state) is stepped with the L-stable 3rd-order Radau IIA map R(Z) = (I - 2Z/3 + Z^2/6)^-1
(I + Z/3) applied to 2^q substeps and squared back, so the stiff derivative filter
(tf' far below the step) is damped, not amplified. The first 2 theta' are covered by
fine steps theta'/20 (graded further near t = 0 where the filter kick happens; the
Padé model rings near t = theta'), the rest by equal steps. Integral criteria use the
trapezoid rule with the Hermite end correction (dy/dt = C A z is known), 4th order on
smooth stretches.

The closed loop and its characteristic polynomial are :mod:`optune.model.loop`'s, run
on CasADi SX (:data:`SX`); :func:`build` assembles the NLP from small builders in
CasADi's order: variables, grid, loop and responses, objective, constraints, solver.

Constraints: overshoot y_i <= 1 + OV at every node; Routh-Hurwitz first-column entries
of the Padé loop's characteristic polynomial >= delta (symbolic, any order); M_s from
the *exact* e^(-j w theta') on a frequency grid, |1 + L(j w_i)|^2 >= 1/M_s^2; |u_i| <=
u_max; settling |y_i - y_f| <= 2 % for t_i >= t_s; rise y_i >= 0.9 for t_i >= t_r
(sufficient for t_90 - t_10 <= t_r); derivative time kd/kp <= Td_max; on a biproper
plant (feedthrough D) the loop's high-frequency gain |(kp + kd/tf) D| <= FEEDTHROUGH_MAX
(:func:`loop_feedthrough`).

References
----------
.. [1] E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
       Springer, 1996, sec. IV.5 (Radau IIA, L-stability).
.. [2] J. A. E. Andersson et al., "CasADi: a software framework for nonlinear
       optimization and optimal control", Math. Prog. Comp. 11 (2019) 1-36.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from ..analysis.hermite import midpoint
from ..analysis.metrics import integrals
from ..errors import ParameterError, SolverError
from ..model.controller import Structure, feedback_polynomials
from ..model.loop import LoopMatrices, characteristic_coefficients, loop_matrices
from ..model.pade import pade_coefficients
from ..model.realisation import Realisation
from ..model.stability import hurwitz_margins
from ..spec import CONSTRAINTS, Constraints
from .feedthrough import FEEDTHROUGH_MAX, loop_feedthrough

__all__ = ["ABS_EPS", "BARRIER_TOL_FACTOR", "FEEDTHROUGH_MAX", "FINE_MIN", "FINE_PER_THETA",
           "GROWTH_BLOCKS", "KS_HIGH_GRID", "MARGIN_GRID", "MARGIN_LENS", "MS_GRID",
           "MUMPS_PIVOT_ORDER", "NLP_ROWS", "NLPRows", "PARAMS", "ROUTH_DELTA", "SX",
           "UNIFORM_SPAN", "WARM_MU_INIT", "BuiltNLP", "CasadiArithmetic", "NLPKey", "P", "build",
           "PlantSym", "char_poly_sym", "plant_param_count", "plant_param_values",
           "coarse_grid", "coarse_steps", "constraint_values", "fine_span", "grid_steps",
           "nlp_constraints",
           "loop_feedthrough", "loop_sym", "model_values", "needs_growth", "solver_options"]

#: Parameter vector layout of the NLP (h is the coarse step, g its growth: grid_steps).
PARAMS = ("tau", "theta", "h", "tf", "b", "c", "ov", "ms", "umax_r", "umax_d", "ts", "tr",
          "w_r", "w_d", "scale", "tdmax", "tdmin", "g", "pm_cos", "gm_inv", "dm", "mt", "ks")
P = {name: i for i, name in enumerate(PARAMS)}

#: Normalised frequency grid for the M_s constraint: w_i = g_i / theta' (rad per T_s).
MS_GRID = np.logspace(-2.0, np.log10(40.0), 160)
#: ... and for the margins (phase, gain, delay): three times denser, as their rows hold
#: at one crossing of the Nyquist curve (:func:`_phase_margin`).
MARGIN_GRID = np.logspace(-2.0, np.log10(40.0), 480)
#: ... and above it, for the envelope of |KS| (:func:`_control_sensitivity`): 3 decades.
KS_HIGH_GRID = np.logspace(np.log10(40.0), np.log10(4e4), 61)[1:]
#: Weight beta of the margins' lens terms (:func:`_phase_margin`, :func:`_gain_margin`).
MARGIN_LENS = 10.0

ROUTH_DELTA = 1e-6
#: IPOPT's initial barrier parameter for warm-started solves (default 0.1 for cold ones).
WARM_MU_INIT = 1e-4
#: IPOPT's barrier_tol_factor (its default is 10), measured in scripts/bench_tune.py.
BARRIER_TOL_FACTOR = 100.0
#: MUMPS fill-reducing ordering used by IPOPT: 0 = AMD (IPOPT's default 7 = automatic).
MUMPS_PIVOT_ORDER = 0
ABS_EPS = 1e-5


@dataclass(frozen=True)
class NLPKey:
    """What fixes the NLP graph (the solver cache key)."""

    structure: Structure
    order: int
    criterion: str
    scenarios: tuple[str, ...]          # trajectories simulated: "setpoint", "disturbance"
    objective_scenarios: tuple[str, ...]
    filter_mode: str                    # "tf" (tf' a parameter) or "n" (tf' = kd'/(N kp'))
    constraints: tuple[str, ...]        # subset of overshoot, ms, umax, settling, rise
    signed_error: bool                  # zero-overshoot setpoint: e >= 0, use e instead of |e|
    n_steps: int = 300
    substeps: int = 4                   # 2^q Radau substeps per step (q)
    tol: float = 1e-6                   # IPOPT tol (screening runs use a looser one)
    max_iter: int = 300                 # IPOPT iteration cap (screening runs use fewer)
    warm: bool = False                  # started near the optimum: small initial barrier
    hessian: str = "limited-memory"     # IPOPT Hessian: "limited-memory" or "exact"
    graded: bool = False                # growing coarse steps (a horizon beyond UNIFORM_SPAN)
    plant_form: tuple[Any, ...] = ()    # () the FOPTD; (n, integrating, feedthrough) else


@dataclass
class BuiltNLP:
    """A built solver plus functions to evaluate trajectories for reporting."""

    key: NLPKey
    solver: Any
    traj: ca.Function                   # (x, p) -> t, y_r, dy_r, u_r, y_d, dy_d, u_d (normalised)
    cons: ca.Function                   # (x, p) -> g
    g_names: list[str]
    g_lb: list[float]
    g_ub: list[float]
    nx: int
    build_time_s: float = 0.0


#: Fine steps per delay theta' in the first 2 theta' (kick, Padé ringing, delayed arrival).
FINE_PER_THETA = 20


#: Normalised span (time in T_s = tau + theta) that the coarse part covers with equal
#: steps; a longer horizon keeps that step and grows the second half of the steps
#: geometrically (see :func:`coarse_grid`). Every default horizon (at most 10 T_s) is
#: inside it.
UNIFORM_SPAN = 10.0
#: Blocks of growing steps in the second half of the coarse part (one Radau map each).
GROWTH_BLOCKS = 5


def _coarse_blocks(n_h: int) -> list[int]:
    """Steps per block of the coarse part's second half (the first half is uniform)."""
    n_g = n_h // 2
    base, extra = divmod(n_g, GROWTH_BLOCKS)
    return [base + (1 if j >= GROWTH_BLOCKS - extra else 0) for j in range(GROWTH_BLOCKS)]


def grid_steps(n_steps: int, graded: bool = True) -> list[tuple[str, float]]:
    """The step pattern: (unit, index) with unit "theta" (theta'/FINE_PER_THETA times the
    index) or "h" (h g^index, index 0 for the uniform steps).

    The first 2 theta' are covered by fine steps (graded by halves near t = 0 for the
    derivative filter's kick), the rest of the horizon by ``n_steps - 2 FINE_PER_THETA``
    coarse steps: with a horizon of up to :data:`UNIFORM_SPAN` T_s all are equal, h =
    (H' - 2 theta')/(n_steps - 2 FINE_PER_THETA) and g = 1; beyond it the first half keeps
    the step of that span and the second half grows in :data:`GROWTH_BLOCKS` blocks (steps
    h g, h g^2, ...), so that a long horizon does not coarsen the transient (h and g are
    parameters: :func:`coarse_grid`). With ``graded`` False every coarse step is h (the
    graph of a horizon within :data:`UNIFORM_SPAN`: one Radau map fewer per block, a third
    of the evaluation time of a Padé(2) NLP; :func:`needs_growth` decides).
    """
    kick = [1 / 16] * 8 + [1 / 8] * 4 + [1 / 4] * 4 + [1 / 2] * 2   # = 3 fine steps
    fine = [("theta", f) for f in kick] + [("theta", 1.0)] * (2 * FINE_PER_THETA - 3)
    n_h = coarse_steps(n_steps)
    if n_h < 10:
        raise ParameterError(f"n_steps: must be >= {2 * FINE_PER_THETA + 10}, got {n_steps}")
    if not graded:
        return fine + [("h", 0.0)] * n_h
    blocks = _coarse_blocks(n_h)
    coarse = [("h", 0.0)] * (n_h - sum(blocks))
    for j, m in enumerate(blocks):
        coarse += [("h", float(j + 1))] * m
    return fine + coarse


def needs_growth(span: float) -> bool:
    """True if a normalised coarse ``span`` (H' - 2 theta') needs the growing steps."""
    return span > UNIFORM_SPAN


def coarse_grid(span: float, n_steps: int, graded: bool = True) -> tuple[float, float]:
    """The coarse step h and growth factor g covering a normalised ``span`` (H' - 2 theta').

    g = 1 (equal steps span/n_h) when ``span`` <= :data:`UNIFORM_SPAN` or the grid is not
    ``graded`` (the graph of :func:`grid_steps` without growing steps); otherwise h =
    UNIFORM_SPAN/n_h and g > 1 solves n_u h + h sum_j m_j g^j = span (n_u uniform steps,
    m_j steps in block j).
    """
    n_h = coarse_steps(n_steps)
    if not (graded and needs_growth(span)):
        return span / n_h, 1.0
    h = UNIFORM_SPAN / n_h
    blocks = _coarse_blocks(n_h)
    n_u = n_h - sum(blocks)
    target = (span - n_u * h) / h

    def covered(g: float) -> float:
        return sum(m * g ** (j + 1) for j, m in enumerate(blocks)) - target

    hi = 2.0
    while covered(hi) < 0.0:
        hi *= 2.0
    return h, float(brentq(covered, 1.0, hi, xtol=1e-14, rtol=1e-15))


#: Smallest normalised span of the fine part (theta' may be 0 or tiny).
FINE_MIN = 0.02


def fine_span(theta: Any) -> Any:
    """Length of the fine part of the grid: 2 max(theta', FINE_MIN) (numeric or symbolic)."""
    if isinstance(theta, (int, float, np.floating)):
        return 2.0 * max(float(theta), FINE_MIN)
    return 2.0 * ca.fmax(theta, FINE_MIN)


def coarse_steps(n_steps: int) -> int:
    """Number of coarse steps after the fine part."""
    return n_steps - 2 * FINE_PER_THETA


class CasadiArithmetic:
    """:class:`optune.model.loop.Arithmetic` on CasADi SX matrices (the NLP's graph)."""

    def zeros(self, rows: int, cols: int) -> ca.SX:
        return ca.SX.zeros(rows, cols)

    def constant(self, values: np.ndarray) -> ca.DM:
        return ca.DM(values)

    def outer(self, col: Any, row: Any) -> ca.SX:
        return ca.mtimes(col, row)


SX = CasadiArithmetic()


def loop_sym(structure: Structure, order: int, tau, theta, kp, ki, kd, tf, b, c, *,
             plant: PlantSym | None = None) -> LoopMatrices:
    """Normalised Padé closed loop, symbolic: :func:`optune.model.loop.loop_matrices` in
    CasADi SX with a filtered derivative (tf > 0): the FOPTD e^(-theta s)/(tau s + 1)
    (k = 1), or ``plant``'s normalised realisation."""
    if plant is None:
        real = Realisation(A=np.array([[-1.0]]), B=np.array([1.0]), C=np.array([1.0]), D=0.0,
                           T=[tau])  # type: ignore[arg-type]  # T symbolic
    else:
        real = plant.realisation
    return loop_matrices(SX, order, real, theta, kp, ki, kd, tf, b, c,
                         integral=structure.has_i,
                         derivative="filter" if structure.has_d else "none")


def char_poly_sym(structure: Structure, order: int, tau, theta, kp, ki, kd, tf, *,
                  plant: PlantSym | None = None) -> list:
    """Characteristic polynomial (descending) of the normalised Padé loop, symbolic:
    :func:`optune.model.loop.characteristic_coefficients` with the FOPTD's [1]/[tau, 1]
    (or ``plant``'s normalised num/den) and the Padé polynomials D(theta s), N(theta s)
    as they stand (not scaled monic)."""
    if order == 0:  # no delay: no Padé factor
        D, N = [1.0], [1.0]
    else:
        num, den = pade_coefficients(order)
        # ascending in theta s -> descending in s
        D = [float(den[i]) * theta**i for i in range(order, -1, -1)]
        N = [float(num[i]) * theta**i for i in range(order, -1, -1)]
    c_num, c_den = feedback_polynomials(kp, ki, kd, tf, integral=structure.has_i,
                                        derivative="filter" if structure.has_d else "none")
    if plant is None:
        return characteristic_coefficients([1.0], [tau, 1.0], N, D, c_num, c_den)
    return characteristic_coefficients(plant.num, plant.den, N, D, c_num, c_den)


@dataclass(frozen=True)
class PlantSym:
    """A normalised plant other than the FOPTD in the NLP's parameters: its realisation
    (A, B/T folded, T = 1; C, D divided by the normalising gain) and num/den (descending,
    normalised so that num(0) = 1 and den's lowest non-zero coefficient is 1)."""

    realisation: Realisation
    num: list[Any]
    den: list[Any]


def plant_param_count(form: tuple[Any, ...]) -> int:
    """Parameters appended to :data:`PARAMS` for a plant form (0 for the FOPTD's ``()``):
    A (n n), B (n), C (n), D (1 with a feedthrough), num and den (n + 1 each)."""
    if not form:
        return 0
    n, _, feedthrough = form
    return n * n + 2 * n + int(feedthrough) + 2 * (n + 1)


def plant_param_values(form: tuple[Any, ...], real: Realisation, num: np.ndarray,
                       den: np.ndarray) -> np.ndarray:
    """The values of :func:`plant_param_count`'s parameters, in the order :func:`_plant_sym`
    reads them (``real`` with T = 1, ``num`` and ``den`` padded to n + 1)."""
    n, _, feedthrough = form
    A, B, C, D = real.matrices()
    pad = lambda c: np.concatenate([np.zeros(n + 1 - len(c)), c])  # noqa: E731
    parts = [A.ravel(), B, C] + ([np.array([D])] if feedthrough else []) + [pad(num), pad(den)]
    return np.concatenate(parts)


def _plant_sym(key: NLPKey, v: _Variables) -> PlantSym | None:
    """The symbolic normalised plant of ``key`` (None for the FOPTD graph)."""
    if not key.plant_form:
        return None
    n, _, feedthrough = key.plant_form
    i = len(PARAMS)
    p = v.p

    def take(m: int) -> list[Any]:
        nonlocal i
        out = [p[i + j] for j in range(m)]
        i += m
        return out

    A = take(n * n)
    B, C = take(n), take(n)
    D = take(1)[0] if feedthrough else 0.0
    num, den = take(n + 1), take(n + 1)
    real = Realisation(A=[A[r * n:(r + 1) * n] for r in range(n)],  # type: ignore[arg-type]
                       B=B, C=C, D=D, T=[1.0] * n)  # type: ignore[arg-type]
    return PlantSym(realisation=real, num=num, den=den)


def _poly_jw(c: list[Any], w: Any) -> tuple[Any, Any]:
    """Real and imaginary parts of the polynomial ``c`` (descending) at s = j w."""
    re, im = 0.0, 0.0
    deg = len(c) - 1
    for i, a in enumerate(c):
        q = deg - i
        wq = w ** q
        if q % 4 == 0:
            re = re + a * wq
        elif q % 4 == 1:
            im = im + a * wq
        elif q % 4 == 2:
            re = re - a * wq
        else:
            im = im - a * wq
    return re, im


def _radau_map(Aaug, h, q: int):
    n = Aaug.shape[0]
    Z = Aaug * (h / 2**q)
    eye = ca.SX.eye(n)
    R = ca.solve(eye - 2.0 * Z / 3.0 + ca.mtimes(Z, Z) / 6.0, eye + Z / 3.0)
    for _ in range(q):
        R = ca.mtimes(R, R)
    return R


def _simulate_sym(A, Bin, Cy, Cu, Du, step_sizes: list, q: int, Dy=0.0):
    """Unroll the discretised response to a unit step of one input; returns lists y, dy, u.

    ``step_sizes`` is a list of (key, symbolic size); one Radau map is built per key.
    ``Dy`` is y's feedthrough of the step (a biproper plant's; 0 otherwise).
    """
    nz = A.shape[0]
    Aaug = ca.SX.zeros(nz + 1, nz + 1)
    Aaug[:nz, :nz] = A
    Aaug[:nz, nz] = Bin
    maps = {}
    for k_, hs in step_sizes:
        if k_ not in maps:
            maps[k_] = _radau_map(Aaug, hs, q)
    z = ca.SX.zeros(nz + 1, 1)
    z[nz] = 1.0
    Cy_aug = ca.horzcat(Cy, ca.SX.zeros(1, 1) if isinstance(Dy, float) and Dy == 0.0
                        else ca.SX(Dy))
    Cu_aug = ca.horzcat(Cu, ca.SX(Du))
    CyA = ca.mtimes(Cy_aug, Aaug)
    ys, dys, us = [], [], []
    for i in range(len(step_sizes) + 1):
        if i > 0:
            z = ca.mtimes(maps[step_sizes[i - 1][0]], z)
        ys.append(ca.mtimes(Cy_aug, z))
        dys.append(ca.mtimes(CyA, z))
        us.append(ca.mtimes(Cu_aug, z))
    return ys, dys, us


def _integrand(criterion: str, t, e, de, signed: bool):
    """Integrand f and its time derivative f' for the Hermite-corrected trapezoid."""
    if criterion in ("ise", "itse"):
        f, df = e * e, 2 * e * de
    else:
        if signed:
            f, df = e, de
        else:
            # smoothed |e|, minus its value at e = 0: sqrt alone adds eps to the integrand
            # everywhere, eps H'^2/2 to an ITAE (the bias grows with the horizon)
            a = ca.sqrt(e * e + ABS_EPS**2)
            f, df = a - ABS_EPS, e * de / a
    if criterion in ("itae", "itse"):
        return t * f, f + t * df
    return f, df


def _integral(criterion: str, tt, es, des, signed: bool):
    total = 0
    fs = [_integrand(criterion, tt[i], es[i], des[i], signed) for i in range(len(tt))]
    for i in range(len(tt) - 1):
        hh = tt[i + 1] - tt[i]
        total = total + 0.5 * hh * (fs[i][0] + fs[i + 1][0]) + hh * hh / 12.0 * (
            fs[i][1] - fs[i + 1][1])
    return total


# ============================================================================ the builders
# build() assembles the NLP in CasADi's order: variables, grid, (loop, responses),
# objective, constraints, solver. The constraint builders append to g in the order IPOPT
# has always seen (per scenario: overshoot, max control, settling, rise; then derivative
# time, Routh, M_s): the order fixes the KKT matrix and with it IPOPT's iterates.


@dataclass(frozen=True)
class _Variables:
    """The unknowns x (normalised gains), the parameters p and the gains as expressions."""

    x: ca.SX
    p: ca.SX
    kp: Any
    ki: Any
    kd: Any
    tf: Any

    def __getitem__(self, name: str) -> Any:
        """The parameter ``name`` (a member of :data:`PARAMS`)."""
        return self.p[P[name]]


def _variables(key: NLPKey) -> _Variables:
    st = key.structure
    nx = 1 + int(st.has_i) + int(st.has_d)
    x = ca.SX.sym("x", nx)
    p = ca.SX.sym("p", len(PARAMS) + plant_param_count(key.plant_form))
    kp = x[0]
    ki = x[1] if st.has_i else 0.0
    kd = x[nx - 1] if st.has_d else 0.0
    tf: ca.SX | float
    if st.has_d:
        tf = p[P["tf"]] if key.filter_mode == "tf" else kd / (p[P["tf"]] * kp)
    else:
        tf = 1.0
    return _Variables(x=x, p=p, kp=kp, ki=ki, kd=kd, tf=tf)


@dataclass(frozen=True)
class _Grid:
    """The time grid: (Radau map key, symbolic size) per step, and the node times."""

    steps: list[tuple[Any, Any]]
    t: list[Any]


def _grid(key: NLPKey, v: _Variables) -> _Grid:
    dth = fine_span(v["theta"]) / (2 * FINE_PER_THETA)
    h, growth = v["h"], v["g"]
    steps = [((u, f), dth * f if u == "theta" else h if f == 0.0 else h * growth**f)
             for u, f in grid_steps(key.n_steps, key.graded)]
    t = [0.0]
    for _, hs in steps:
        t.append(t[-1] + hs)
    return _Grid(steps=steps, t=t)


@dataclass(frozen=True)
class _Response:
    """One simulated unit step (setpoint or load): y, dy/dt and u at the nodes, final y."""

    scenario: str
    y: list[Any]
    dy: list[Any]
    u: list[Any]
    y_final: Any


def _responses(key: NLPKey, v: _Variables, grid: _Grid, loop: LoopMatrices
               ) -> list[_Response]:
    st = key.structure
    out = []
    for scen in ("setpoint", "disturbance"):
        if scen not in key.scenarios:
            continue
        Bin = loop.Br if scen == "setpoint" else loop.Bd
        Du = loop.Dur if scen == "setpoint" else loop.Dud
        Dy = loop.Dyr if scen == "setpoint" else loop.Dyd
        ys, dys, us = _simulate_sym(loop.A, Bin, loop.Cy, loop.Cu, Du, grid.steps,
                                    key.substeps, Dy=Dy)
        # final value of y: r with integral action, else the P loop's offset (the
        # normalised plant has the gain 1; an integrating one ends where u = -d: y = b r
        # after a setpoint step, d/kp' after a load step)
        integrating = bool(key.plant_form) and key.plant_form[1]
        if scen == "setpoint":
            yfin = 1.0 if st.has_i else (v["b"] if integrating
                                         else v.kp * v["b"] / (1 + v.kp))
        else:
            yfin = 0.0 if st.has_i else (1.0 / v.kp if integrating else 1.0 / (1.0 + v.kp))
        out.append(_Response(scenario=scen, y=ys, dy=dys, u=us, y_final=yfin))
    return out


def _trajectories(grid: _Grid, responses: list[_Response]) -> list[Any]:
    """Outputs of :attr:`BuiltNLP.traj`: t, then y, dy, u of each scenario (zeros if it is
    not simulated)."""
    out = [ca.vertcat(*grid.t)]
    by_name = {r.scenario: r for r in responses}
    for scen in ("setpoint", "disturbance"):
        r = by_name.get(scen)
        if r is None:
            out += [ca.SX.zeros(len(grid.t), 1)] * 3
        else:
            out += [ca.vertcat(*r.y), ca.vertcat(*r.dy), ca.vertcat(*r.u)]
    return out


def _objective(key: NLPKey, v: _Variables, grid: _Grid, responses: list[_Response]) -> Any:
    """The weighted criterion of the objective's scenarios (unscaled)."""
    obj = 0
    for r in responses:
        if r.scenario not in key.objective_scenarios:
            continue
        ref = 1.0 if r.scenario == "setpoint" else 0.0
        es = [ref - y for y in r.y]
        des = [-d for d in r.dy]
        w = v["w_r"] if r.scenario == "setpoint" else v["w_d"]
        signed = key.signed_error and r.scenario == "setpoint"
        obj = obj + w * _integral(key.criterion, grid.t, es, des, signed)
    if isinstance(obj, (int, float)):
        raise ParameterError(
            f"objective_scenarios: none of {list(key.objective_scenarios)} is simulated "
            f"(scenarios {list(key.scenarios)})")
    return obj


@dataclass
class _Constraints:
    """g with its names and bounds, in the order the builders add them."""

    g: list[Any] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    lb: list[float] = field(default_factory=list)
    ub: list[float] = field(default_factory=list)

    def add(self, expr: Any, name: str, lo: float, hi: float) -> None:
        self.g.append(expr)
        self.names.append(name)
        self.lb.append(lo)
        self.ub.append(hi)


def _overshoot(g: _Constraints, key: NLPKey, v: _Variables, grid: _Grid, r: _Response
               ) -> None:
    """y <= (1 + OV) y_final at every node and at the Hermite midpoint of every step (the
    peak falls between nodes; the midpoint cuts the sampling error of the max ~16-fold);
    on the setpoint step."""
    if r.scenario != "setpoint":
        return
    ys, dys, tt = r.y, r.dy, grid.t
    for i, y in enumerate(ys):
        g.add(y - (1.0 + v["ov"]) * r.y_final, f"overshoot[{i}]", -ca.inf, 0.0)
        if i + 1 < len(ys):
            hh = tt[i + 1] - tt[i]
            # the cubic's midpoint needs its slopes only as h (y0' - y1')
            ymid = midpoint(y, ys[i + 1], hh * (dys[i] - dys[i + 1]), 0.0)
            g.add(ymid - (1.0 + v["ov"]) * r.y_final, f"overshoot[{i}+1/2]", -ca.inf, 0.0)


def _max_control(g: _Constraints, key: NLPKey, v: _Variables, grid: _Grid, r: _Response
                 ) -> None:
    """|u| <= u_max of the scenario at every node."""
    um = v["umax_r"] if r.scenario == "setpoint" else v["umax_d"]
    for i, u in enumerate(r.u):
        g.add(u / um, f"max_control[{r.scenario},{i}]", -1.0, 1.0)


def _settling(g: _Constraints, key: NLPKey, v: _Variables, grid: _Grid, r: _Response
              ) -> None:
    """|y - y_final| <= the verification's band for t >= t_s: 2 % of |y_final| after a
    setpoint step (y_final = kp' b/(1 + kp') without integral action), 2 % of |k d| (1
    here, k being folded into the gains) after a load step; on the main response (the
    setpoint step, or the load step if it is the only one)."""
    if r.scenario != "setpoint" and "setpoint" in key.scenarios:
        return
    band = 0.02 * (ca.fabs(r.y_final) if r.scenario == "setpoint" else 1.0)
    for i, y in enumerate(r.y):
        # active only after t_s: the gate switches with the parameter t_s, not with x
        gate = ca.if_else(grid.t[i] >= v["ts"], 1.0, 0.0)
        g.add(gate * (y - r.y_final) / band, f"settling_time[{i}]", -1.0, 1.0)


def _rise(g: _Constraints, key: NLPKey, v: _Variables, grid: _Grid, r: _Response) -> None:
    """y >= 0.9 y_final for t >= t_r (sufficient for t_90 - t_10 <= t_r); on the setpoint
    step."""
    if r.scenario != "setpoint":
        return
    for i, y in enumerate(r.y):
        gate = ca.if_else(grid.t[i] >= v["tr"], 1.0, 0.0)
        g.add(gate * (0.9 * r.y_final - y), f"rise_time[{i}]", -ca.inf, 0.0)


def _derivative_time(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """Td = kd/kp <= Td_max (keeps the derivative a derivative: with tf = kd/(N kp) an
    unbounded kd turns the D term into a slow lead-lag); with tf = kd/(N kp), which goes
    to 0 with kd, also Td >= Td_min (a finite filter pole)."""
    if not key.structure.has_d:
        return
    g.add(v.kd - v["tdmax"] * v.kp, "derivative_time", -ca.inf, 0.0)
    if key.filter_mode == "n":
        g.add(v.kd - v["tdmin"] * v.kp, "derivative_time_min", 0.0, ca.inf)


def _routh(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """Routh-Hurwitz margins of the Padé loop's characteristic polynomial >= delta."""
    cp = char_poly_sym(key.structure, key.order, v["tau"], v["theta"], v.kp, v.ki, v.kd, v.tf,
                       plant=_plant_sym(key, v))
    for i, m in enumerate(hurwitz_margins(cp)):
        g.add(m, f"routh[{i}]", ROUTH_DELTA, ca.inf)


def _loop_jw(key: NLPKey, v: _Variables, gi: float) -> tuple[Any, Any, Any, Any, Any]:
    """w = g_i/theta' (:data:`MS_GRID`'s point ``gi``) and C(jw), L(jw) there as real and
    imaginary parts (cre, cim, lre, lim), L with the *exact* e^(-j w theta')."""
    st = key.structure
    kp, ki, kd, tf, tau, theta = v.kp, v.ki, v.kd, v.tf, v["tau"], v["theta"]
    plant = _plant_sym(key, v)
    wv = gi / ca.fmax(theta, FINE_MIN)
    cre, cim = kp, 0.0
    if st.has_i:
        cim = cim - ki / wv
    if st.has_d:
        # kd jw/(tf jw + 1) = kd w (w tf + j)/(1 + w^2 tf^2)
        den = 1.0 + (wv * tf) ** 2
        cre = cre + kd * wv * wv * tf / den
        cim = cim + kd * wv / den
    gre0, gim0 = ca.cos(wv * theta), -ca.sin(wv * theta)
    if plant is None:
        # G = e^{-j g}/(1 + j w tau)
        dd = 1.0 + (wv * tau) ** 2
        # (a + jb)/(1 + jc) = (a + jb)(1 - jc)/(1 + c^2)
        c_ = wv * tau
        gre = (gre0 + gim0 * c_) / dd
        gim = (gim0 - gre0 * c_) / dd
    else:
        # G = e^{-j w theta} num(jw)/den(jw)
        nre, nim = _poly_jw(plant.num, wv)
        dre, dim = _poly_jw(plant.den, wv)
        dd = dre * dre + dim * dim
        rre, rim = (nre * dre + nim * dim) / dd, (nim * dre - nre * dim) / dd
        gre = gre0 * rre - gim0 * rim
        gim = gre0 * rim + gim0 * rre
    lre = cre * gre - cim * gim
    lim = cre * gim + cim * gre
    return wv, cre, cim, lre, lim


def _max_sensitivity(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """|1 + L(j w_i)|^2 M_s^2 >= 1 on :data:`MS_GRID`, L with the *exact* e^(-j w theta')."""
    for gi in MS_GRID:
        _, _, _, lre, lim = _loop_jw(key, v, gi)
        g.add(((1.0 + lre) ** 2 + lim**2) * v["ms"] ** 2, f"max_sensitivity[{gi:.4g}]",
              1.0, ca.inf)


def _complementary_sensitivity(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """|1 + L(j w_i)|^2 - |L(j w_i)|^2/M_t^2 >= 0 on :data:`MS_GRID` (|T| <= M_t)."""
    for gi in MS_GRID:
        _, _, _, lre, lim = _loop_jw(key, v, gi)
        g.add(((1.0 + lre) ** 2 + lim**2) - (lre**2 + lim**2) / v["mt"] ** 2,
              f"max_complementary_sensitivity[{gi:.4g}]", 0.0, ca.inf)


def _control_sensitivity(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """|1 + L|^2 - |C'|^2/m'^2 >= 0 on :data:`MS_GRID` (|K S| <= m, m' = m |k| as C' = k C
    in the normalised gains); above it, where the delay turns L round the origin ever
    faster, its envelope: |KS| <= |C|/(1 - |L|) = m' iff |C'| (1 + m' |G0|) <= m', on
    :data:`KS_HIGH_GRID` (sparse: the envelope does not oscillate; on each turn L passes
    the negative real axis, where |KS| touches it); and the limit |C'(j inf)| = kp' +
    kd'/tf' <= m'."""
    for gi in MS_GRID:
        _, cre, cim, lre, lim = _loop_jw(key, v, gi)
        g.add(((1.0 + lre) ** 2 + lim**2) - (cre**2 + cim**2) / v["ks"] ** 2,
              f"max_control_sensitivity[{gi:.4g}]", 0.0, ca.inf)
    plant = _plant_sym(key, v)
    for gi in KS_HIGH_GRID:
        wv, cre, cim, _, _ = _loop_jw(key, v, gi)
        if plant is None:
            g0 = 1.0 / ca.sqrt(1.0 + (wv * v["tau"]) ** 2)
        else:
            nre, nim = _poly_jw(plant.num, wv)
            dre, dim = _poly_jw(plant.den, wv)
            g0 = ca.sqrt((nre**2 + nim**2) / (dre**2 + dim**2))
        g.add((cre**2 + cim**2) * (1.0 + v["ks"] * g0) ** 2 / v["ks"] ** 2,
              f"max_control_sensitivity[{gi:.4g}, envelope]", -ca.inf, 1.0)
    # C(j inf) = kp + kd/tf: (1 + N) kp for tf = kd/(N kp) (no 0/0 at kd = 0)
    c_inf = loop_feedthrough(v.kp, v.kd, v["tf"] if key.filter_mode == "n" else v.tf, 1.0,
                             has_d=key.structure.has_d, filter_mode=key.filter_mode)
    g.add(c_inf / v["ks"], "max_control_sensitivity[inf]", -ca.inf, 1.0)


def _phase_margin(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """PM >= phi on :data:`MARGIN_GRID`: Re L + cos phi + beta (|L|^2 - 1)^2 >= 0.

    On the unit circle, where the phase margins are read, the row is Re L >= -cos phi,
    i.e. the angle of -L at least phi (L = -e^(-j PM) there); off it, the lens term
    beta (|L|^2 - 1)^2 (:data:`MARGIN_LENS`) frees the curve, so that the row holds at
    every grid point and is smooth in the gains (no crossover to locate). Every gain
    crossover is covered, so the smallest margin counts. The grid resolves a crossing
    to ~0.6 % in |L| (the lens then costs < 0.2 deg); the exact verification and polish
    (:mod:`optune.tuning.exact_polish`, on the exact crossovers) finish the job.
    """
    _margin_rows(g, key, v, "min_phase_margin", lambda wv: v["pm_cos"])


def _delay_margin(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """DM >= tau_d: at a gain crossover w_c the phase margin must be >= w_c tau_d (rad), the
    phase margin rows of :func:`_phase_margin` with phi = min(w tau_d, pi) at each grid
    frequency."""
    _margin_rows(g, key, v, "min_delay_margin", lambda wv: ca.cos(ca.fmin(wv * v["dm"], ca.pi)))


def _margin_rows(g: _Constraints, key: NLPKey, v: _Variables, name: str,
                 cos_phi: Any) -> None:
    for gi in MARGIN_GRID:
        wv, _, _, lre, lim = _loop_jw(key, v, gi)
        lens = MARGIN_LENS * (lre**2 + lim**2 - 1.0) ** 2
        g.add(lre + cos_phi(wv) + lens, f"{name}[{gi:.4g}]", 0.0, ca.inf)


def _gain_margin(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """GM >= g_m on :data:`MARGIN_GRID`: Re L + 1/g_m + beta (Im L)^2 + max(|L|^2 - 4, 0)^2
    >= 0.

    On the negative real axis (a phase crossover) the row is Re L >= -1/g_m; off it the
    lens beta (Im L)^2 frees the curve, and far outside the unit circle (|L| > 2, the
    low frequencies of a PI on an integrating plant, where L nears the negative axis
    without crossing it) the last term does; both are C^1 in the gains."""
    for gi in MARGIN_GRID:
        _, _, _, lre, lim = _loop_jw(key, v, gi)
        far = ca.fmax(lre**2 + lim**2 - 4.0, 0.0) ** 2
        g.add(lre + v["gm_inv"] + MARGIN_LENS * lim**2 + far, f"min_gain_margin[{gi:.4g}]",
              0.0, ca.inf)


def _feedthrough(g: _Constraints, key: NLPKey, v: _Variables) -> None:
    """|L(j inf)| <= :data:`FEEDTHROUGH_MAX` of a biproper plant (after every other row,
    so the graph of a strictly proper plant is unchanged)."""
    plant = _plant_sym(key, v)
    if plant is None or not key.plant_form[2]:
        return
    tf_or_n = v["tf"] if key.filter_mode == "n" else v.tf
    rho = loop_feedthrough(v.kp, v.kd, tf_or_n, plant.realisation.D,
                           has_d=key.structure.has_d, filter_mode=key.filter_mode)
    g.add(rho, "feedthrough", -FEEDTHROUGH_MAX, FEEDTHROUGH_MAX)


@dataclass(frozen=True)
class NLPRows:
    """The NLP rows of one constraint of :data:`~optune.spec.CONSTRAINTS`.

    Attributes
    ----------
    name : str
        Its word in :attr:`NLPKey.constraints`.
    stage : {"response", "loop"}
        ``response``: built for each simulated response (``build(g, key, v, grid, r)``,
        which skips the responses it is not measured on); ``loop``: built once, after
        the Routh rows (``build(g, key, v)``).
    build : callable
        Appends the rows.
    values : callable
        ``values(limit, Ts, gain)`` -> the NLP parameters of the limit (normalised: times
        in T_s = tau + theta, the plant gain folded in); ``limit`` None: the neutral
        values of an absent constraint.
    """

    name: str
    stage: str
    build: Callable[..., None]
    values: Callable[[float | None, float, float], dict[str, float]]


def _or(limit: float | None, default: float) -> float:
    return default if limit is None else limit


#: The NLP rows of each constraint (by key). Built in table order within each stage: per
#: response overshoot, max control, settling, rise; then (after the derivative-time and
#: Routh rows) M_s: the order IPOPT has always seen, which fixes its iterates.
NLP_ROWS: Mapping[str, NLPRows] = MappingProxyType({
    "max_overshoot_pct": NLPRows("overshoot", "response", _overshoot,
                                 lambda lim, Ts, k: {"ov": _or(lim, 0.0) / 100.0}),
    "max_sensitivity": NLPRows("ms", "loop", _max_sensitivity,
                               lambda lim, Ts, k: {"ms": _or(lim, 1.0)}),
    "max_control": NLPRows("umax", "response", _max_control,
                           lambda lim, Ts, k: {"umax_r": _or(lim, 1.0) * abs(k),
                                               "umax_d": _or(lim, 1.0)}),
    "max_settling_time": NLPRows("settling", "response", _settling,
                                 lambda lim, Ts, k: {"ts": 1e9 if lim is None else lim / Ts}),
    "max_rise_time": NLPRows("rise", "response", _rise,
                             lambda lim, Ts, k: {"tr": 1e9 if lim is None else lim / Ts}),
    "min_phase_margin": NLPRows(
        "pm", "loop", _phase_margin,
        lambda lim, Ts, k: {"pm_cos": 0.0 if lim is None else math.cos(math.radians(lim))}),
    "min_gain_margin": NLPRows("gm", "loop", _gain_margin,
                               lambda lim, Ts, k: {"gm_inv": 0.0 if lim is None else 1.0 / lim}),
    "min_delay_margin": NLPRows("dm", "loop", _delay_margin,
                                lambda lim, Ts, k: {"dm": 0.0 if lim is None else lim / Ts}),
    "max_complementary_sensitivity": NLPRows("mt", "loop", _complementary_sensitivity,
                                             lambda lim, Ts, k: {"mt": _or(lim, 1.0)}),
    "max_control_sensitivity": NLPRows(
        "ks", "loop", _control_sensitivity,
        lambda lim, Ts, k: {"ks": 1.0 if lim is None else lim * abs(k)}),
})


def nlp_constraints(constraints: Constraints) -> tuple[str, ...]:
    """The words of :attr:`NLPKey.constraints` for ``constraints`` (table order)."""
    return tuple(NLP_ROWS[c.key].name for c, _ in constraints.given())


def constraint_values(constraints: Constraints, Ts: float, gain: float) -> dict[str, float]:
    """The NLP parameters of every constraint (neutral values for an absent one)."""
    out: dict[str, float] = {}
    for c in CONSTRAINTS:
        out.update(NLP_ROWS[c.key].values(constraints.limit(c.key), Ts, gain))
    return out


def _constraints(key: NLPKey, v: _Variables, grid: _Grid, responses: list[_Response]
                 ) -> _Constraints:
    g = _Constraints()
    rows = [NLP_ROWS[c.key] for c in CONSTRAINTS if NLP_ROWS[c.key].name in key.constraints]
    for r in responses:
        for row in rows:
            if row.stage == "response":
                row.build(g, key, v, grid, r)
    _derivative_time(g, key, v)
    _routh(g, key, v)
    for row in rows:
        if row.stage == "loop":
            row.build(g, key, v)
    _feedthrough(g, key, v)
    return g


def solver_options(key: NLPKey, extra: dict[str, Any] | None) -> dict[str, Any]:
    """The IPOPT options of ``key``'s solver (``extra`` added last)."""
    opts = {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
        "ipopt.max_iter": key.max_iter, "ipopt.tol": key.tol, "ipopt.acceptable_tol": 100 * key.tol,
        "ipopt.mu_strategy": "monotone", "ipopt.hessian_approximation": key.hessian,
        # solve each barrier subproblem to 100 mu instead of 10 mu: a third fewer
        # iterations on these problems; the final tolerance is unchanged
        "ipopt.barrier_tol_factor": BARRIER_TOL_FACTOR,
        # MUMPS with the AMD ordering instead of its automatic choice: the same
        # iterations, 10 to 18 % less time per solve here (scripts/bench_tune.py)
        "ipopt.mumps_pivot_order": MUMPS_PIVOT_ORDER,
        "error_on_fail": False, "show_eval_warnings": False,
    }
    if key.warm:
        # a start from a neighbouring optimum (higher Padé order, next study point):
        # a small initial barrier parameter saves up to half of IPOPT's iterations
        # there (not always); from the rules' starts it costs iterations
        opts["ipopt.mu_init"] = WARM_MU_INIT
    if extra:
        opts.update(extra)
    return opts


def _solver(key: NLPKey, v: _Variables, f: Any, gvec: Any,
            ipopt_options: dict[str, Any] | None) -> Any:
    """The IPOPT solver of the NLP.

    Raises
    ------
    SolverError
        If CasADi cannot create it (e.g. an option IPOPT does not know).
    """
    try:
        return ca.nlpsol("optune", "ipopt", {"x": v.x, "p": v.p, "f": f, "g": gvec},
                         solver_options(key, ipopt_options))
    except RuntimeError as exc:
        raise SolverError(f"IPOPT: the solver could not be created: {exc}",
                          status="nlpsol_failed") from exc


def build(key: NLPKey, *, ipopt_options: dict[str, Any] | None = None) -> BuiltNLP:
    """Build the NLP and its IPOPT solver for ``key`` (a few hundred ms).

    Raises
    ------
    ParameterError
        If ``key`` has too few steps or no objective scenario that it simulates.
    SolverError
        If CasADi cannot create the IPOPT solver.
    """
    t0 = time.perf_counter()
    v = _variables(key)
    grid = _grid(key, v)
    loop = loop_sym(key.structure, key.order, v["tau"], v["theta"], v.kp, v.ki, v.kd, v.tf,
                    v["b"], v["c"], plant=_plant_sym(key, v))
    responses = _responses(key, v, grid, loop)
    obj = _objective(key, v, grid, responses)
    g = _constraints(key, v, grid, responses)
    gvec = ca.vertcat(*g.g)
    solver = _solver(key, v, obj / v["scale"], gvec, ipopt_options)
    traj = ca.Function("traj", [v.x, v.p], _trajectories(grid, responses))
    cons = ca.Function("cons", [v.x, v.p], [gvec, obj])
    return BuiltNLP(key=key, solver=solver, traj=traj, cons=cons, g_names=g.names,
                    g_lb=g.lb, g_ub=g.ub, nx=v.x.shape[0],
                    build_time_s=time.perf_counter() - t0)


def model_values(built: BuiltNLP, x: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """The model's objective with the exact |e| (normalised, weighted as in the NLP) and
    the model's largest y of the setpoint response (nodes and Hermite midpoints).

    The NLP itself minimises a smoothed |e| (sqrt(e^2 + eps^2)); this is the value to
    report and to compare with a fine simulation of the same Padé loop.
    """
    out = [np.asarray(v, dtype=float).ravel() for v in built.traj(x, p)]
    t = out[0]
    key = built.key
    total = 0.0
    ymax = float("nan")
    for j, scen in enumerate(("setpoint", "disturbance")):
        y, dy = out[1 + 3 * j], out[2 + 3 * j]
        if scen not in key.scenarios:
            continue
        r = 1.0 if scen == "setpoint" else 0.0
        if scen in key.objective_scenarios:
            w = p[P["w_r"]] if scen == "setpoint" else p[P["w_d"]]
            total += float(w) * integrals(t, r - y, -dy)[key.criterion]
        if scen == "setpoint":
            h = np.diff(t)
            mid = midpoint(y[:-1], y[1:], h * (dy[:-1] - dy[1:]), 0.0)
            ymax = float(max(np.max(y), np.max(mid)))
    return total, ymax
