"""The CasADi NLP of the loop as deployed: a sampled, saturating PID on the ZOH plant (issue 21).

The controller's difference equations are :mod:`optune.model.discrete`'s (the algorithm
:func:`optune.analysis.deployed.simulate_deployed` runs: backward or tustin, setpoint
weights b, c, the output clipped to [lo, hi], anti-windup none, clamping or
back-calculation). The plant between samples is **exact**, not Padé: with
theta = m Ts + phi (0 <= phi < Ts) and a zero-order hold, the plant input is constant on
[t_k, t_k + phi) (w = v_k-m-1) and on [t_k + phi, t_k+1) (w = v_k-m), so

    x_k+1 = Phi x_k + Gamma1 v_k-m-1 + Gamma0 v_k-m

is the sampled plant with its delay discretised exactly (m + 1 shift states v_k-1 ..
v_k-m-1 of the past inputs; the shift register is the unrolled list of inputs, not a
state of the graph). The plant's matrices (Phi, Gamma0, Gamma1, e^(A phi), ...) are NLP
*parameters*, computed in numpy per (plant, Ts): one graph serves every plant of the
same order, delay samples m and horizon samples K.

Between samples the output is an exact function of the interval's start state:
y(t_s + tau) = C e^(A tau) x_s + (C int_0^tau e^(A s) ds B + D) w. The NLP evaluates it
at :data:`GAUSS_POINTS` Gauss-Legendre points of every interval (the part before and the
part after t_k + phi): the criterion (IAE, ISE, ITAE, ITSE of the continuous error) is
the Gauss rule on those points, and the overshoot constraint y <= (1 + OV) y_final holds
at every sample, at every change of the delayed input and at every Gauss point (the
between-sample peak of a ZOH loop is seen to the Gauss points' spacing; the exact stage
of :mod:`optune.tuning.deployed` checks the true continuous maximum).

Saturation: u = clip(v, lo, hi) is replaced by the smooth clip
v - s(v - hi) + s(lo - v), s(x) = (x + sqrt(x^2 + eps^2))/2 the smoothed max(x, 0) (exact
as eps -> 0; eps a parameter, lowered in a homotopy by the caller; an infinite end is
passed as a large finite one). Clamping's "integral not updated
when the output is saturated and e drives further into it" is the smooth gate
sigma(bi e (v - u)/eps_g) tanh(|v - u|_eps/eps), 1 where the discrete rule clamps, 0
where the output is not saturated.

Decision variables: the gains (kp, ki, kd of the structure; tf fixed or tf = kd/(N kp))
scaled by a parameter vector (the reference gains), then b, c (in [0, 1]) where tuned,
and the back-calculation gain ao = Ts/Tt (in (0, :data:`AO_MAX`]) where Tt is tuned
(linear in the graph; Tt = Ts/ao); Tt by rule is sqrt(kd/ki) (PID) or kp/ki (PI) in the
graph, a fixed Tt a parameter.

Stability of the sampled loop is *not* an NLP row (the spectral radius is not smooth,
a Jury table of order n + m + 3 is ill-conditioned): the objective is the integral of
the error over a horizon of many closed-loop time constants (an unstable or barely
damped response pays for its tail, ITAE most of all), every start is a stable loop, and
the exact stage refuses any candidate whose linear sampled loop has a pole on or outside
the unit circle (:func:`optune.analysis.deployed.sampled_loop`). M_s is a row per point
of a unit-circle grid: |1 + C_y(z) P_d(z)|^2 M_s^2 >= 1, P_d the exact ZOH equivalent of
the delayed plant (:func:`optune.analysis.deployed.zoh_frequency_response`), C_y(z) the
controller's feedback path (symbolic in the gains).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..analysis.deployed import delay_split, zoh_frequency_response, zoh_step
from ..errors import ParameterError, SolverError
from ..model.controller import Structure
from ..model.difference import difference_coefficients
from ..model.plants import Plant

__all__ = ["ABS_EPS", "AO_MAX", "GAUSS_POINTS", "MS_POINTS", "DeployedBuilt", "DeployedKey",
           "build_deployed", "deployed_key", "deployed_params", "ms_grid"]

#: Gauss-Legendre points per event interval (criterion and between-sample overshoot).
GAUSS_POINTS = 3
#: Unit-circle grid points of the M_s rows.
MS_POINTS = 160
#: Largest back-calculation gain Ts/Tt (beyond 1 the tracking overcorrects in one sample).
AO_MAX = 1.0
#: Smoothing of |e| (relative to the step size): sqrt(e^2 + eps^2) - eps.
ABS_EPS = 1e-7

_GX, _GW = np.polynomial.legendre.leggauss(GAUSS_POINTS)


@dataclass(frozen=True)
class DeployedKey:
    """What fixes the graph of the deployed NLP (a solver cache key)."""

    structure: Structure
    n: int                          # plant order
    m: int                          # whole delay samples
    frac: bool                      # phi > 0: two event intervals per sample
    feedthrough: bool
    integrating: bool
    K: int                          # samples over the horizon
    discretisation: str             # backward | tustin
    limited: bool
    anti_windup: str                # none | clamping | back_calculation
    filter_mode: str                # "tf" (a parameter) or "n" (tf = kd/(N kp))
    tune_b: bool
    tune_c: bool
    tune_tt: bool
    criterion: str
    scenarios: tuple[str, ...]      # simulated
    objective_scenarios: tuple[str, ...]
    overshoot: bool
    ms: bool
    signed_error: bool
    tt_rule: bool = False           # back-calculation with Tt by rule (symbolic in the gains)
    linear_overshoot: bool = True   # with limits: the overshoot rows of the unsaturated loop too
    tol: float = 1e-7
    max_iter: int = 200


#: Parameter layout after the plant's block (see :func:`deployed_params`).
_SCALARS = ("Ts", "phi", "tf", "b", "c", "ao", "lo", "hi", "eps", "ov", "ms", "r", "d", "w_r",
            "w_d", "scale", "k", "s_kp", "s_ki", "s_kd", "tdmax", "tdmin")


def _plant_len(key: DeployedKey) -> int:
    n, q = key.n, GAUSS_POINTS
    # Phi, G0, G1, Phi_a, G_a, C, D; per interval kind (a, b): E (q n), F (q), tau (q), wq (q)
    return 2 * n * n + 4 * n + 1 + 2 * (q * n + 3 * q)


def _n_params(key: DeployedKey) -> int:
    return _plant_len(key) + len(_SCALARS) + (4 * MS_POINTS if key.ms else 0)


def ms_grid(Ts: float) -> np.ndarray:
    """The M_s rows' frequencies w (rad/s): w Ts log-spaced on [1e-3 pi, pi]."""
    return np.geomspace(1e-3 * math.pi, math.pi, MS_POINTS) / Ts


def deployed_key(plant: Plant, Ts: float, structure: Structure, horizon: float, *,
                 discretisation: str, limited: bool, anti_windup: str, filter_mode: str,
                 tune_b: bool, tune_c: bool, tune_tt: bool, criterion: str,
                 scenarios: tuple[str, ...], objective_scenarios: tuple[str, ...],
                 overshoot: bool, ms: bool, signed_error: bool, tt_rule: bool = False
                 ) -> DeployedKey:
    """The graph key of a deployed problem on ``plant`` sampled at ``Ts``.

    Raises
    ------
    ParameterError
        A biproper plant without delay (the sampled loop is algebraic).
    """
    A, _, _, D = plant.realisation().matrices()
    m, phi = delay_split(plant.theta, Ts)
    if m == 0 and phi == 0.0 and float(D) != 0.0:
        raise ParameterError("plant: a biproper plant (feedthrough D != 0) without a delay "
                             "makes the sampled loop algebraic (y_k depends on u_k)")
    K = max(1, math.ceil(horizon / Ts * (1.0 - 1e-12)))
    return DeployedKey(structure=structure, n=A.shape[0], m=m, frac=phi > 0.0,
                       feedthrough=float(D) != 0.0, integrating=plant.integrating, K=K,
                       discretisation=discretisation, limited=limited,
                       anti_windup=anti_windup if limited else "none",
                       filter_mode=filter_mode, tune_b=tune_b, tune_c=tune_c,
                       tune_tt=tune_tt and limited and anti_windup == "back_calculation",
                       criterion=criterion, scenarios=scenarios,
                       objective_scenarios=objective_scenarios, overshoot=overshoot, ms=ms,
                       signed_error=signed_error,
                       tt_rule=(tt_rule and not tune_tt and limited
                                and anti_windup == "back_calculation"))


def deployed_params(key: DeployedKey, plant: Plant, values: dict[str, float]) -> np.ndarray:
    """The parameter vector of ``key``'s NLP for ``plant`` and the scalar ``values``
    (every name of ``_SCALARS``; Ts the sample time)."""
    A, B, C, D = plant.realisation().matrices()
    A, B, C = np.asarray(A, float), np.asarray(B, float), np.asarray(C, float)
    Ts = float(values["Ts"])
    m, phi = delay_split(plant.theta, Ts)
    Phi_b, G_b = zoh_step(A, B, Ts - phi)
    Phi_a, G_a = zoh_step(A, B, phi) if phi > 0.0 else (np.eye(A.shape[0]),
                                                         np.zeros(A.shape[0]))
    parts = [(Phi_b @ Phi_a).ravel(), G_b, Phi_b @ G_a, Phi_a.ravel(), G_a, C, [float(D)]]
    for L in (phi, Ts - phi):
        tau = 0.5 * L * (1.0 + _GX)
        E, F = [], []
        for tq in tau:
            Pq, Gq = zoh_step(A, B, float(tq))
            E.append(C @ Pq)
            F.append(float(C @ Gq) + float(D))
        parts += [np.ravel(E) if E else np.zeros(0), F, tau, 0.5 * L * _GW]
    parts.append([float(values[s]) for s in _SCALARS])
    if key.ms:
        w = ms_grid(Ts)
        z = np.exp(1j * w * Ts)
        Pd = zoh_frequency_response(plant, Ts, w)
        parts += [z.real, z.imag, Pd.real, Pd.imag]
    p = np.concatenate([np.asarray(x, dtype=float).ravel() for x in parts])
    if p.size != _n_params(key):
        raise ParameterError(f"plant: its realisation (order {A.shape[0]}) does not fit the "
                             f"NLP's key (order {key.n})")
    return p


@dataclass
class DeployedBuilt:
    """A built deployed NLP: its solver and the functions to evaluate it."""

    key: DeployedKey
    solver: Any
    objective: ca.Function          # (x, p) -> J (unscaled)
    g_lb: list[float]
    g_ub: list[float]
    names: tuple[str, ...]          # the decision variables, in order
    build_time_s: float


class _Reader:
    def __init__(self, p: ca.SX) -> None:
        self.p, self.i = p, 0

    def take(self, n: int) -> list[Any]:
        out = [self.p[self.i + j] for j in range(n)]
        self.i += n
        return out


def _cmul(a: tuple[Any, Any], b: tuple[Any, Any]) -> tuple[Any, Any]:
    return a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]


def _cdiv(a: tuple[Any, Any], b: tuple[Any, Any]) -> tuple[Any, Any]:
    d = b[0] * b[0] + b[1] * b[1]
    return (a[0] * b[0] + a[1] * b[1]) / d, (a[1] * b[0] - a[0] * b[1]) / d


def _soft_relu(x: Any, eps: Any) -> Any:
    """(x + sqrt(x^2 + eps^2))/2: max(x, 0) smoothed (exact as eps -> 0)."""
    return 0.5 * (x + ca.sqrt(x * x + eps * eps))


def _smooth_abs(x: Any, eps: Any) -> Any:
    return ca.sqrt(x * x + eps * eps) - eps


def build_deployed(key: DeployedKey, *, ipopt_options: dict[str, Any] | None = None
                   ) -> DeployedBuilt:
    """Build the deployed NLP and its IPOPT solver (module docstring).

    Raises
    ------
    SolverError
        If CasADi cannot create the solver.
    """
    t0 = time.perf_counter()
    st = key.structure
    n, q, m, K = key.n, GAUSS_POINTS, key.m, key.K
    names = ["kp"] + (["ki"] if st.has_i else []) + (["kd"] if st.has_d else [])
    names += (["b"] if key.tune_b else []) + (["c"] if key.tune_c else [])
    names += ["ao"] if key.tune_tt else []
    x = ca.SX.sym("x", len(names))
    p = ca.SX.sym("p", _n_params(key))
    rd = _Reader(p)
    Phi = rd.take(n * n)
    G0, G1 = rd.take(n), rd.take(n)
    Phi_a, G_a = rd.take(n * n), rd.take(n)
    C = rd.take(n)
    D = rd.take(1)[0]
    kinds = []
    for _ in range(2):
        E = rd.take(q * n)
        kinds.append((E, rd.take(q), rd.take(q), rd.take(q)))
    sc = dict(zip(_SCALARS, rd.take(len(_SCALARS)), strict=True))
    xs = dict(zip(names, [x[i] for i in range(len(names))], strict=True))
    kp = xs["kp"] * sc["s_kp"]
    ki = xs["ki"] * sc["s_ki"] if st.has_i else 0.0
    kd = xs["kd"] * sc["s_kd"] if st.has_d else 0.0
    b = xs.get("b", sc["b"])
    cw = xs.get("c", sc["c"])
    Ts = sc["Ts"]
    ao: Any = 0.0
    if key.anti_windup == "back_calculation" and st.has_i:
        if key.tune_tt:
            ao = xs["ao"]
        elif key.tt_rule:    # Tt = sqrt(Ti Td) = sqrt(kd/ki) for a PID, Ti = kp/ki for a PI
            ao = Ts / (ca.sqrt(kd / ki) if st.has_d else kp / ki)
        else:
            ao = sc["ao"]
    tf = (sc["tf"] if key.filter_mode == "tf" else kd / (sc["tf"] * kp)) if st.has_d else 1.0
    bi, bt, ad, bd = difference_coefficients(ki, kd, tf, Ts, key.discretisation,
                                             derivative=st.has_d)
    lo, hi, eps = sc["lo"], sc["hi"], sc["eps"]

    def mv(M: list[Any], v: list[Any]) -> list[Any]:
        return [sum(M[i * n + j] * v[j] for j in range(n)) for i in range(n)]

    def dot(a: list[Any], v: list[Any]) -> Any:
        return sum(a[j] * v[j] for j in range(n))

    f_total: Any = 0.0
    g: list[Any] = []
    lbg: list[float] = []
    ubg: list[float] = []
    runs = [(scen, key.limited) for scen in key.scenarios]
    if key.limited and key.overshoot and key.linear_overshoot:
        # the unsaturated loop (every small enough step): its overshoot rows only
        runs.append(("setpoint", False))
    for ri, (scen, sat) in enumerate(runs):
        linear_run = ri >= len(key.scenarios)
        r = sc["r"] if scen == "setpoint" else 0.0
        d = sc["d"] if scen == "disturbance" else 0.0
        if st.has_i:
            yfin = r
        elif key.integrating:
            yfin = b * r if scen == "setpoint" else d / kp
        else:
            yfin = (sc["k"] * kp * b * r / (1.0 + sc["k"] * kp) if scen == "setpoint"
                    else sc["k"] * d / (1.0 + sc["k"] * kp))
        ref = r if scen == "setpoint" else 0.0
        signed = key.signed_error and scen == "setpoint"
        size = sc["r"] if scen == "setpoint" else sc["d"] * ca.fabs(sc["k"])
        aeps = ABS_EPS * size
        ov_rows = key.overshoot and scen == "setpoint"
        xk: list[Any] = [0.0] * n
        v: list[Any] = []
        Ik: Any = 0.0
        Dp: Any = 0.0
        vDp: Any = 0.0
        J: Any = 0.0

        def crit(e: Any, t: Any, signed=signed, aeps=aeps) -> Any:
            if key.criterion in ("ise", "itse"):
                f = e * e
            else:
                f = e if signed else _smooth_abs(e, aeps)
            return t * f if key.criterion in ("itae", "itse") else f

        def over(y: Any, yfin=yfin) -> None:
            g.append((y - (1.0 + sc["ov"]) * yfin) / sc["r"])
            lbg.append(-ca.inf)
            ubg.append(0.0)

        for k in range(K):
            w1 = v[k - m - 1] if key.frac and k - m - 1 >= 0 else 0.0
            w0 = v[k - m] if m > 0 and k - m >= 0 else 0.0
            yk = dot(C, xk) + D * (w1 if key.frac else w0) if key.feedthrough else dot(C, xk)
            e = r - yk
            vD = cw * r - yk
            Dk = ad * Dp + bd * (vD - vDp)
            vv = kp * (b * r - yk) + Ik + bt * e + Dk
            if sat:
                u = vv - _soft_relu(vv - hi, eps) + _soft_relu(lo - vv, eps)
            else:
                u = vv
            inc = bi * e
            if not sat:
                Ik = Ik + inc
            elif key.anti_windup == "back_calculation":
                Ik = Ik + inc + ao * (u - vv)
            elif key.anti_windup == "clamping":
                o = vv - u
                zc = inc * o
                gate = (0.5 * (1.0 + ca.tanh(zc / (eps * ca.fabs(bi) * size + 1e-12)))
                        * ca.tanh(_smooth_abs(o, eps) / eps))
                Ik = Ik + inc * (1.0 - gate)
            else:
                Ik = Ik + inc
            Dp, vDp = Dk, vD
            v.append(u + d)
            if m == 0:
                w0 = v[k]
            if ov_rows and k > 0:
                over(yk)
            tk = k * Ts
            # the event intervals of this sample: [t_k, t_k + phi) with w1, then w0
            segs = []
            if key.frac:
                segs.append((0, xk, w1))
                xm = [a + ga * w1 for a, ga in zip(mv(Phi_a, xk), G_a, strict=True)]
                segs.append((1, xm, w0))
            else:
                segs.append((1, xk, w0))
            for kind, xs_, w in segs:
                E, F, tau, wq = kinds[kind]
                for j in range(q):
                    yq = sum(E[j * n + i] * xs_[i] for i in range(n)) + F[j] * w
                    tq = tk + tau[j] + (sc["phi"] if kind == 1 and key.frac else 0.0)
                    J = J + wq[j] * crit(ref - yq, tq)
                    if ov_rows:
                        over(yq)
                if kind == 1 and key.frac and ov_rows:
                    # the change of the delayed input t_k + phi: an event node
                    over(dot(C, xs_) + (D * w if key.feedthrough else 0.0))
            xk = [a + g1 * w1 + g0 * w0
                  for a, g1, g0 in zip(mv(Phi, xk), G1, G0, strict=True)]
        if scen in key.objective_scenarios and not linear_run:
            wgt = sc["w_r"] if scen == "setpoint" else sc["w_d"]
            f_total = f_total + wgt * J
    if st.has_d:
        # Td = kd/kp <= Td_max (and >= Td_min with tf = kd/(N kp)): as the Padé NLP, the
        # bound that stops a filter from turning the D term into a slow lead-lag
        sgn = ca.sign(sc["k"])
        g.append(sgn * (kd - sc["tdmax"] * kp))
        lbg.append(-ca.inf)
        ubg.append(0.0)
        if key.filter_mode == "n":
            g.append(sgn * (kd - sc["tdmin"] * kp))
            lbg.append(0.0)
            ubg.append(ca.inf)
    if key.ms:
        zre, zim, pre, pim = (rd.take(MS_POINTS) for _ in range(4))
        for i in range(MS_POINTS):
            z = (zre[i], zim[i])
            cz: tuple[Any, Any] = (kp, 0.0)
            zm1 = (z[0] - 1.0, z[1])
            if st.has_i:
                num = (bt * (z[0] + 1.0), bt * z[1]) if key.discretisation == "tustin" \
                    else (bi, 0.0)
                it = _cdiv(num, zm1)
                cz = (cz[0] + it[0], cz[1] + it[1])
            if st.has_d:
                dt = _cdiv((bd * zm1[0], bd * zm1[1]), (z[0] - ad, z[1]))
                cz = (cz[0] + dt[0], cz[1] + dt[1])
            lre, lim = _cmul(cz, (pre[i], pim[i]))
            g.append(((1.0 + lre) ** 2 + lim ** 2) * sc["ms"] ** 2)
            lbg.append(1.0)
            ubg.append(ca.inf)
    if isinstance(f_total, float):
        raise ParameterError("objective_scenarios: none is simulated")
    gvec = ca.vertcat(*g) if g else ca.SX.zeros(0, 1)
    opts: dict[str, Any] = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": key.max_iter, "ipopt.tol": key.tol,
            "ipopt.acceptable_tol": 100 * key.tol, "ipopt.mu_strategy": "adaptive",
            "ipopt.hessian_approximation": "limited-memory",
            "error_on_fail": False, "show_eval_warnings": False}
    if ipopt_options:
        opts.update(ipopt_options)
    try:
        solver = ca.nlpsol("optune_deployed", "ipopt",
                           {"x": x, "p": p, "f": f_total / sc["scale"], "g": gvec}, opts)
    except RuntimeError as exc:
        raise SolverError(f"IPOPT: the deployed solver could not be created: {exc}",
                          status="nlpsol_failed") from exc
    objective = ca.Function("objective", [x, p], [f_total])
    return DeployedBuilt(key=key, solver=solver, objective=objective,
                         g_lb=[float(a) for a in lbg], g_ub=[float(a) for a in ubg],
                         names=tuple(names), build_time_s=time.perf_counter() - t0)

