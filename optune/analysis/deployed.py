"""The loop as deployed: a sampled, saturating PID on the exact delayed plant (issue 21).

The ground truth for a controller run as :class:`~optune.model.discrete.Implementation`
says (the algorithm: :mod:`optune.model.discrete`):

* :func:`simulate_deployed`: the exact hybrid simulation of one step response (a
  continuous controller with output limits and anti-windup: the event-driven simulation
  of :mod:`optune.analysis.saturated`, the same result and metrics);
* :func:`sampled_loop`: the linear sampled loop (no saturation) as a discrete-time
  state-space matrix, its poles and stability;
* :func:`sampled_sensitivity`: M_s = max over the unit circle of 1/|1 + L(e^{j w Ts})|;
* :func:`sampled_frequency_metrics`: M_s, M_t, the gain, phase and delay margins and
  ||KS||_inf of the sampled loop on the unit circle, as
  :func:`optune.analysis.frequency.frequency_metrics` gives them for the continuous one;
* :func:`zoh_frequency_response`: the exact ZOH equivalent of the delayed plant on the
  unit circle.

The hybrid simulation
---------------------
The plant is G0(s) e^(-theta s) in its realisation x' = A x + B w, y = C x + D w, with
w(t) = u(t - theta) + d(t - theta) (the load d at the plant input, before the delay, as
in :func:`optune.simulate`). The controller samples y at t_k = k Ts and holds u_k on
[t_k, t_k+1); everything is at rest before t = 0 and the step (in r or d) is applied at
t = 0, seen at k = 0. With theta = m Ts + phi (0 <= phi < Ts) the plant input w is
constant on [t_k, t_k + phi) (w = v_k-m-1, v = u + d) and on [t_k + phi, t_k+1)
(w = v_k-m): between these events the plant is propagated *exactly* (the matrix
exponential of [[A, B], [0, 0]], computed once per (plant, Ts, theta) and cached), so a
run is one pass over the samples plus numpy products over all intervals at once.

Between events y(t) is analytic; it is evaluated at nodes inside every interval (uniform,
at least 4 and up to 64 per interval, h <= T/4 with T the plant's fastest time scale,
plus geometrically graded nodes near the interval's start where a fast mode is
excited), with the exact dy/dt. The metrics are those of the continuous output between
samples too:

* the peak (overshoot) and the undershoot are the dense extremes refined to the exact
  local extremes (a root of the exact dy/dt by Brent's method, 1e-13 s) on the
  intervals of the top nodes;
* ISE, IAE, ITAE, ITSE are integrated with 6-point Gauss-Legendre on every node
  panel, the panels where e changes sign split at its exact zeros (Newton on the exact
  de/dt from the secant point, bisection as the safeguard, to rounding):
  exact to rounding for the analytic integrand (tests: 1e-10 against six times the
  nodes);
* rise and settling times come from :func:`optune.analysis.metrics.step_metrics` on the
  dense output (cubic Hermite with the exact dy/dt between nodes).

Sampled loop
------------
The linear loop (no saturation) is x_k+1 = Phi x_k + Gamma0 v_k-m + Gamma1 v_k-m-1,
Phi = e^(A Ts), Gamma0 = int_0^(Ts-phi) e^(A s) ds B, Gamma1 = e^(A (Ts-phi)) int_0^phi
e^(A s) ds B: the delay discretised exactly, the state augmented with the past inputs
v_k-1 .. v_k-p (p = m + 1 if phi > 0, else m), and the controller's states (the
integral if ki != 0; one filter state if kd != 0). Its poles inside the
unit circle is the stability of the sampled loop. The plant's pulse transfer function
is the modified z-transform P_d(z) = C (zI - Phi)^-1 (Gamma0 z^-m + Gamma1 z^-m-1) +
D z^-m-1 (phi > 0) or D z^-m (phi = 0).

References
----------
.. [1] K. J. Åström, B. Wittenmark, *Computer-Controlled Systems*, 3rd ed., Prentice
       Hall, 1997, sect. 2.3 (sampling a system with a time delay), ch. 7.
.. [2] G. F. Franklin, J. D. Powell, M. L. Workman, *Digital Control of Dynamic
       Systems*, 3rd ed., Addison-Wesley, 1998, sect. 4.3.4 (the modified z-transform).
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from operator import mul

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq, minimize_scalar

from ..errors import ParameterError
from ..model.controller import PID
from ..model.discrete import DiscretePID, Implementation, discretise
from ..model.plants import Plant, default_horizon, is_plant, time_scales
from ..spec import RESPONSES
from .frequency import FrequencyMetrics, LoopFrequencyResponse
from .metrics import Metrics, step_metrics
from .saturated import run_saturated
from .simulation import Response, steady_state

__all__ = ["GAUSS_POINTS", "MAX_NODES", "MAX_SAMPLES", "MIN_NODES", "DeployedResponse",
           "SampledLoop", "SampledSensitivity", "delay_split", "sampled_frequency_metrics",
           "sampled_loop", "sampled_loop_frequency_responses", "sampled_sensitivity",
           "simulate_deployed",
           "zoh_frequency_response", "zoh_step"]

#: Gauss-Legendre points per node panel (the integrals).
GAUSS_POINTS = 6
#: Bounds on the uniform nodes per event interval.
MIN_NODES, MAX_NODES = 4, 64
#: phi within this fraction of Ts of 0 or Ts is taken as 0 (theta a multiple of Ts).
_SNAP = 1e-9
#: Most samples of one run (the dense output and the Gauss points of 200 000 samples
#: take ~150 MB).
MAX_SAMPLES = 200_000

_GL_X, _GL_W = np.polynomial.legendre.leggauss(GAUSS_POINTS)


# ----------------------------------------------------------------------------- checks
def _real(value: object) -> float | None:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    return float(value)


def _checked(plant: Plant, pid: PID, implementation: Implementation) -> DiscretePID:
    if not is_plant(plant):
        raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, got "
                             f"{type(plant).__name__}")
    if not isinstance(implementation, Implementation) or not implementation.sampled:
        raise ParameterError("implementation: must be a sampled Implementation "
                             "(sample_time > 0 s)")
    dpid = discretise(pid, implementation)
    m, phi = delay_split(plant.theta, dpid.Ts)
    if m == 0 and phi == 0.0 and float(plant.realisation().D) != 0.0:
        raise ParameterError("plant: a biproper plant (feedthrough D != 0) without a delay "
                             "makes the sampled loop algebraic (y_k depends on u_k)")
    return dpid


def delay_split(theta: float, Ts: float) -> tuple[int, float]:
    """(m, phi) with theta = m Ts + phi, 0 <= phi < Ts (s); phi within 1e-9 Ts of 0 or
    of Ts snaps to a whole number of samples (float rounding: 0.3 = 3 x 0.1)."""
    q = theta / Ts
    m = math.floor(q)
    frac = q - m
    if frac < _SNAP:
        return m, 0.0
    if frac > 1.0 - _SNAP:
        return m + 1, 0.0
    return m, theta - m * Ts


# ----------------------------------------------------------------------------- propagators
def zoh_step(A: np.ndarray, B: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^(A tau), int_0^tau e^(A s) ds B): x' = A x + B w over tau with w held, by the
    augmented matrix exponential (the sampled loop here and the deployed NLP's plant)."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * tau
    M[:n, n] = B * tau
    E = sla.expm(M)
    return E[:n, :n], E[:n, n]


#: Largest condition number of A's eigenvector matrix for the modal evaluation of e^(A t).
_MODAL_COND = 1e6


class _Flow:
    """Exact output of x' = A x + B w, y = C x + D w for constant w, vectorised over the
    time tau into an interval: y = E(tau) x + F(tau) w, dy/dt = dE(tau) x + dF(tau) w.

    Modal (A = V diag(lam) V^-1, e^(lam tau) and (e^(lam tau) - 1)/lam by expm1) when
    V is well conditioned, else scipy's expm at every tau (a defective A: repeated
    poles)."""

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: float) -> None:
        self.A, self.B, self.C, self.D = A, B, C, D
        self.modal = False
        if A.shape[0]:
            lam, V = np.linalg.eig(A)
            if np.linalg.cond(V) < _MODAL_COND:
                Vi = np.linalg.inv(V)
                self.lam, self.CV, self.Vi, self.ViB = lam, C @ V, Vi, Vi @ B
                self.modal = True

    def ops(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        tau = np.asarray(tau, dtype=float)
        A, B, C, D = self.A, self.B, self.C, self.D
        if self.modal:
            z = self.lam[None, :] * tau[:, None]
            ez = np.exp(z)
            zero = z == 0.0
            phi1 = np.where(zero, 1.0, np.expm1(z) / np.where(zero, 1.0, z))
            E = ((self.CV[None, :] * ez) @ self.Vi).real
            F = ((self.CV[None, :] * phi1 * tau[:, None]) @ self.ViB).real + D
        else:
            E = np.zeros((tau.size, C.size))
            F = np.full(tau.size, D)
            for i, q in enumerate(tau):
                Phi, Gam = zoh_step(A, B, float(q))
                E[i] = C @ Phi
                F[i] += C @ Gam
        return E, F, E @ A, E @ B


@dataclass(frozen=True)
class _Segment:
    """Evaluation operators of one event interval of length L (constant plant input w):
    y(tau) = E x + F w, dy(tau) = dE x + dF w at the nodes ``tau`` and at the
    Gauss-Legendre points ``tg`` (weights ``wg``) of every node panel."""

    L: float
    tau: np.ndarray
    E: np.ndarray
    F: np.ndarray
    dE: np.ndarray
    dF: np.ndarray
    tg: np.ndarray
    wg: np.ndarray
    Eg: np.ndarray
    Fg: np.ndarray


def _nodes(L: float, fast: float) -> np.ndarray:
    n_u = int(min(MAX_NODES, max(MIN_NODES, math.ceil(4.0 * L / fast))))
    graded = fast * 2.0 ** np.arange(-3, 5)
    tau = np.union1d(np.linspace(0.0, L, n_u + 1), graded[graded < L * (1 - 1e-6)])
    # graded nodes that (nearly) coincide with uniform ones: one node
    return tau[np.r_[True, np.diff(tau) > 1e-6 * L]]


def _segment(flow: _Flow, L: float, fast: float) -> _Segment:
    tau = _nodes(L, fast)
    a, b = tau[:-1], tau[1:]
    tg = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * _GL_X[None, :]).ravel()
    wg = (0.5 * (b - a)[:, None] * _GL_W[None, :]).ravel()
    E, F, dE, dF = flow.ops(tau)
    Eg, Fg, _, _ = flow.ops(tg)
    return _Segment(L=L, tau=tau, E=E, F=F, dE=dE, dF=dF, tg=tg, wg=wg, Eg=Eg, Fg=Fg)


@dataclass(frozen=True)
class _Propagators:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    Ts: float
    m: int
    phi: float
    Phi: np.ndarray        # e^(A Ts)
    G0: np.ndarray         # input v_k-m over [t_k + phi, t_k+1)
    G1: np.ndarray         # input v_k-m-1 over [t_k, t_k + phi)
    Phi_a: np.ndarray      # e^(A phi)
    G_a: np.ndarray        # int_0^phi e^(A s) ds B
    fast: float
    flow: _Flow
    seg_a: _Segment | None
    seg_b: _Segment


@functools.lru_cache(maxsize=32)
def _propagators_of(key: tuple) -> _Propagators:
    n, Ts, theta, fast, D, *flat = key
    nums = np.array(flat, dtype=float)
    A = nums[:n * n].reshape(n, n)
    B, C = nums[n * n:n * n + n], nums[n * n + n:n * n + 2 * n]
    m, phi = delay_split(theta, Ts)
    flow = _Flow(A, B, C, D)
    Phi_b, G_b = zoh_step(A, B, Ts - phi)
    if phi > 0.0:
        Phi_a, G_a = zoh_step(A, B, phi)
        seg_a = _segment(flow, phi, fast)
    else:
        Phi_a, G_a = np.eye(n), np.zeros(n)
        seg_a = None
    return _Propagators(A=A, B=B, C=C, D=D, Ts=Ts, m=m, phi=phi, Phi=Phi_b @ Phi_a, G0=G_b,
                        G1=Phi_b @ G_a, Phi_a=Phi_a, G_a=G_a, fast=fast, flow=flow,
                        seg_a=seg_a, seg_b=_segment(flow, Ts - phi, fast))


@functools.lru_cache(maxsize=64)
def _plant_key(plant: Plant) -> tuple:
    A, B, C, D = plant.realisation().matrices()
    return (A.shape[0], float(D), *A.ravel().tolist(), *B.tolist(), *C.tolist())


def _propagators(plant: Plant, Ts: float) -> _Propagators:
    n, D, *nums = _plant_key(plant)
    return _propagators_of((n, float(Ts), float(plant.theta), float(time_scales(plant)[0]),
                            D, *nums))


# ----------------------------------------------------------------------------- result
@dataclass(frozen=True)
class DeployedResponse:
    """One step response of the deployed loop.

    Attributes
    ----------
    t, y, dy, u : ndarray
        The continuous output y(t), its exact derivative and the staircase u(t) at the
        dense nodes (s); an event time (a sample, a change of the delayed input) is
        listed twice, with the left and the right limit (of dy and u; of y too with a
        feedthrough).
    t_k, y_k, u_k, v_k : ndarray
        The samples: times k Ts, the measured y, the output u_k = clip(v) and the
        unsaturated v.
    r, d : float
        Setpoint and load step sizes (one of them 0).
    y_final : float
        The linear loop's final value (the DC gain; ZOH keeps it).
    scenario : str
        "setpoint" or "disturbance".
    metrics : Metrics
        Of the continuous output (module docstring).
    controller : DiscretePID or None
        The coefficients run (None for a continuous controller).
    k : float
        The plant's gain (``plant.k``).
    switches : tuple of (float, str)
        A continuous controller with limits: (time, mode entered) at t = 0 and at every
        switching event (:mod:`optune.analysis.saturated`); () for a sampled one. The
        samples ``t_k`` .. ``v_k`` of a continuous controller are empty.
    """

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    u: np.ndarray
    t_k: np.ndarray
    y_k: np.ndarray
    u_k: np.ndarray
    v_k: np.ndarray
    r: float
    d: float
    y_final: float
    scenario: str
    metrics: Metrics
    controller: DiscretePID | None
    k: float
    switches: tuple[tuple[float, str], ...] = ()

    @property
    def saturated(self) -> bool:
        """True if the output saturated at some sample (u_k != v_k; samples past an
        overflow, NaN, aside), or, continuous, if it left the linear mode."""
        if self.controller is None:
            return any(mode != "linear" for _, mode in self.switches)
        return bool(np.any((self.u_k != self.v_k) & np.isfinite(self.v_k)))

    def as_response(self) -> Response:
        """The dense output as a :class:`~optune.analysis.simulation.Response`
        (``model`` "sampled-exact", or "saturated-exact" for a continuous controller),
        for the metrics and plots that take one."""
        model = "sampled-exact" if self.controller is not None else "saturated-exact"
        return Response(t=self.t, y=self.y, dy=self.dy, u=self.u, r=self.r, d=self.d,
                        y_final=self.y_final, scenario=self.scenario, model=model, k=self.k)


# ----------------------------------------------------------------------------- the run
def _march(P: _Propagators, c: DiscretePID, K: int, r: float, d: float
           ) -> tuple[np.ndarray, ...]:
    """The samples: x_k, the mid-interval states, w on both parts, y_k, u_k, v_k."""
    n, m, phi = P.C.size, P.m, P.phi
    Phi, G0, G1, C, D = P.Phi, P.G0, P.G1, P.C, P.D
    pid = c.pid
    kp, b, cw = pid.kp, pid.b, pid.c
    bi, bt, ad, bd, ao, lo, hi = c.bi, c.bt, c.ad, c.bd, c.ao, c.lo, c.hi
    aw = c.anti_windup
    # plain floats: the loop is sequential (saturation), its matrices tiny
    Phi_l, G0_l, G1_l, C_l = Phi.tolist(), G0.tolist(), G1.tolist(), C.tolist()
    rows = list(zip(Phi_l, G1_l, G0_l, strict=True))
    xs: list[list[float]] = []
    nan = math.nan
    out_y, out_u, out_v, out_w1, out_w0 = ([nan] * K for _ in range(5))
    v = [0.0] * K                        # plant input before the delay, u + d
    x = [0.0] * n
    Ik = Dp = vDp = 0.0      # the integral I_k, D_k-1, v^D_k-1
    frac = phi > 0.0
    for k in range(K):
        w1 = v[k - m - 1] if frac and k - m - 1 >= 0 else 0.0
        w0 = v[k - m] if m > 0 and k - m >= 0 else 0.0
        yk = sum(map(mul, C_l, x)) + D * (w1 if frac else w0)
        if not math.isfinite(yk):         # an unstable loop left the float range
            break
        e = r - yk
        vD = cw * r - yk
        Dk = ad * Dp + bd * (vD - vDp)
        vv = kp * (b * r - yk) + Ik + bt * e + Dk
        u = min(max(vv, lo), hi)
        if aw == "back_calculation":
            Ik += bi * e + ao * (u - vv)
        elif aw != "clamping" or not (u != vv and bi * e * (vv - u) > 0.0):
            Ik += bi * e
        Dp, vDp = Dk, vD
        v[k] = u + d
        if m == 0:
            w0 = v[k]
        out_y[k], out_u[k], out_v[k], out_w1[k], out_w0[k] = yk, u, vv, w1, w0
        xs.append(x)
        x = [sum(map(mul, row, x)) + g1 * w1 + g0 * w0 for row, g1, g0 in rows]
    X = np.full((K + 1, n), np.nan)
    X[:len(xs)] = np.array(xs).reshape(len(xs), n)
    if len(xs) == K:
        X[K] = x
    Yk, Uk, Vk, W1, W0 = (np.array(a) for a in (out_y, out_u, out_v, out_w1, out_w0))
    Xmid = X[:K] @ P.Phi_a.T + W1[:, None] * P.G_a[None, :]
    return X, Xmid, W1, W0, Yk, Uk, Vk


def _eval_at(P: _Propagators, x: np.ndarray, w: float, tau: float) -> tuple[float, float]:
    """Exact (y, dy/dt) a time tau into an event interval that starts at state x."""
    E, F, dE, dF = P.flow.ops(np.array([tau]))
    return float(E[0] @ x + F[0] * w), float(dE[0] @ x + dF[0] * w)


@dataclass(frozen=True)
class _Pieces:
    """Event intervals in time order: start time, start state, input, operators."""

    t0: np.ndarray
    X: np.ndarray
    W: np.ndarray
    seg: tuple[_Segment, ...]     # per group
    group: np.ndarray             # which segment each interval uses


def _pieces(P: _Propagators, X: np.ndarray, Xmid: np.ndarray, W1: np.ndarray,
            W0: np.ndarray, K: int, horizon: float) -> _Pieces:
    """The event intervals of K samples in time order, the last one cut at the horizon:
    per sample [t_k, t_k + phi) (input w1, if phi > 0) and [t_k + phi, t_k+1) (w0)."""
    t_k = np.arange(K) * P.Ts
    if P.seg_a is not None:
        segs = [P.seg_a, P.seg_b]
        t0 = np.stack([t_k, t_k + P.phi], axis=1).ravel()
        Xs = np.stack([X[:K], Xmid], axis=1).reshape(2 * K, -1)
        Ws = np.stack([W1, W0], axis=1).ravel()
        G = np.tile([0, 1], K)
    else:
        segs = [P.seg_b]
        t0, Xs, Ws, G = t_k, X[:K], W0, np.zeros(K, dtype=int)
    keep = t0 < horizon * (1 - 1e-12)
    t0, Xs, Ws, G = t0[keep], Xs[keep], Ws[keep], G[keep].copy()
    cut = horizon - t0[-1]
    if cut < segs[G[-1]].L * (1 - 1e-12):
        segs.append(_segment(P.flow, cut, P.fast))
        G[-1] = len(segs) - 1
    return _Pieces(t0=t0, X=Xs, W=Ws, seg=tuple(segs), group=G)


def _dense(pc: _Pieces) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t, y, dy at the nodes of every interval in time order, with each node's interval
    index and offset."""
    ts, ys, dys, idx, offs = [], [], [], [], []
    order = np.arange(pc.t0.size)
    for g, s in enumerate(pc.seg):
        sel = order[pc.group == g]
        if sel.size == 0:
            continue
        X, W = pc.X[sel], pc.W[sel]
        ts.append(pc.t0[sel][:, None] + s.tau[None, :])
        ys.append(X @ s.E.T + W[:, None] * s.F[None, :])
        dys.append(X @ s.dE.T + W[:, None] * s.dF[None, :])
        idx.append(np.broadcast_to(sel[:, None], (sel.size, s.tau.size)))
        offs.append(np.broadcast_to(s.tau[None, :], (sel.size, s.tau.size)))
    # intervals have different node counts only by group: sort the flattened nodes by
    # (interval, offset), which is time order
    t = np.concatenate([a.ravel() for a in ts])
    y = np.concatenate([a.ravel() for a in ys])
    dy = np.concatenate([a.ravel() for a in dys])
    ii = np.concatenate([a.ravel() for a in idx])
    oo = np.concatenate([a.ravel() for a in offs])
    o = np.lexsort((oo, ii))
    t, ii = t[o], ii[o]
    # an interval's end node is the next one's start exactly (no rounding step back)
    ends = np.r_[ii[1:] != ii[:-1], True]
    nxt = ii[ends] + 1
    last = pc.t0[-1] + pc.seg[pc.group[-1]].L
    t[ends] = np.where(nxt < pc.t0.size, pc.t0[np.minimum(nxt, pc.t0.size - 1)], last)
    return t, y[o], dy[o], ii, oo[o]


def _errors(P: _Propagators, X: np.ndarray, W: np.ndarray, tau: np.ndarray, r: float
            ) -> tuple[np.ndarray, np.ndarray]:
    """e = r - y and de/dt at times tau into intervals starting at the rows of X (input W)."""
    E, F, dE, dF = P.flow.ops(tau)
    return (r - (np.einsum("ij,ij->i", E, X) + F * W),
            -(np.einsum("ij,ij->i", dE, X) + dF * W))


def _roots(P: _Propagators, X: np.ndarray, W: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           flo: np.ndarray, r: float, iterations: int = 10) -> np.ndarray:
    """The zeros of e in the brackets (lo, hi) (e(lo) = flo, a sign change in each): Newton
    on the exact de/dt from the secant point, bisection where a step leaves the bracket,
    all brackets at once (quadratic: converged to rounding in a few steps)."""
    fhi = _errors(P, X, W, hi, r)[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(fhi != flo, lo - flo * (hi - lo) / (fhi - flo), 0.5 * (lo + hi))
        for _ in range(iterations):
            f, df = _errors(P, X, W, tau, r)
            exact = f == 0.0
            left = (np.sign(f) == np.sign(flo)) & ~exact
            lo = np.where(left | exact, tau, lo)
            flo = np.where(left, f, flo)
            hi = np.where(left, hi, tau)
            step = tau - f / df
            ok = (step > lo) & (step < hi)
            new = np.where(exact, tau, np.where(ok, step, 0.5 * (lo + hi)))
            done = np.all(np.abs(new - tau) <= 1e-15 * (1.0 + np.abs(tau)))
            tau = new
            if done:
                break
    return tau


def _split_panels(P: _Propagators, pc: _Pieces, r: float, cp: np.ndarray, ca: np.ndarray,
                  cb: np.ndarray) -> tuple[float, float]:
    """IAE and ITAE on the panels [ca, cb] of intervals cp where e changes sign: each
    split at its zeros (bracketed by the panel's ends and Gauss points), Gauss-Legendre
    on every part."""
    p = GAUSS_POINTS
    nc = cp.size
    Xc, Wc, t0c = pc.X[cp], pc.W[cp], pc.t0[cp]
    half = 0.5 * (cb - ca)
    pts = np.concatenate([ca[:, None], (ca + half)[:, None] + half[:, None] * _GL_X[None, :],
                          cb[:, None]], axis=1)
    vals = _errors(P, np.repeat(Xc, p + 2, axis=0), np.repeat(Wc, p + 2), pts.ravel(),
                   r)[0].reshape(nc, p + 2)
    ci, cj = np.nonzero(vals[:, :-1] * vals[:, 1:] < 0.0)
    roots = _roots(P, Xc[ci], Wc[ci], pts[ci, cj], pts[ci, cj + 1], vals[ci, cj], r)
    ids = np.concatenate([np.arange(nc), np.arange(nc), ci])
    cut = np.concatenate([ca, cb, roots])
    o = np.lexsort((cut, ids))
    ids, cut = ids[o], cut[o]
    same = ids[1:] == ids[:-1]
    q0, q1, qid = cut[:-1][same], cut[1:][same], ids[:-1][same]
    h = 0.5 * (q1 - q0)
    xs = ((q0 + h)[:, None] + h[:, None] * _GL_X[None, :]).ravel()
    ws = (h[:, None] * _GL_W[None, :]).ravel()
    rows = np.repeat(qid, p)
    ae = np.abs(_errors(P, Xc[rows], Wc[rows], xs, r)[0])
    return float(np.sum(ws * ae)), float(np.sum(ws * (t0c[rows] + xs) * ae))


def _integrals(P: _Propagators, pc: _Pieces, r: float) -> dict[str, float]:
    """ISE, IAE, ITAE, ITSE of e = r - y(t) (module docstring)."""
    ise = iae = itae = itse = 0.0
    order = np.arange(pc.t0.size)
    crossings: list[tuple[int, float, float]] = []
    p = GAUSS_POINTS
    for g, s in enumerate(pc.seg):
        sel = order[pc.group == g]
        if sel.size == 0:
            continue
        X, W, t0 = pc.X[sel], pc.W[sel], pc.t0[sel]
        e = r - (X @ s.Eg.T + W[:, None] * s.Fg[None, :])          # (M, panels p)
        en = r - (X @ s.E.T + W[:, None] * s.F[None, :])           # (M, panels + 1)
        t = t0[:, None] + s.tg[None, :]
        wg = s.wg[None, :]
        ise += float(np.sum(wg * e * e))
        itse += float(np.sum(wg * t * e * e))
        npan = s.tau.size - 1
        E3 = e.reshape(sel.size, npan, p)
        # a panel with a sign change among its ends and Gauss points is split at the roots
        lo = np.minimum(np.minimum(en[:, :-1], en[:, 1:]), E3.min(axis=2))
        hi = np.maximum(np.maximum(en[:, :-1], en[:, 1:]), E3.max(axis=2))
        mixed = (lo < 0.0) & (hi > 0.0)
        a3 = np.abs(E3)
        w3 = s.wg.reshape(npan, p)[None]
        t3 = t.reshape(sel.size, npan, p)
        ok = ~mixed[:, :, None]
        iae += float(np.sum(np.where(ok, w3 * a3, 0.0)))
        itae += float(np.sum(np.where(ok, w3 * t3 * a3, 0.0)))
        for i, j in zip(*np.nonzero(mixed), strict=True):
            crossings.append((int(sel[i]), float(s.tau[j]), float(s.tau[j + 1])))
    if crossings:
        cp = np.array([c[0] for c in crossings])
        ca = np.array([c[1] for c in crossings])
        cb = np.array([c[2] for c in crossings])
        iae_c, itae_c = _split_panels(P, pc, r, cp, ca, cb)
        iae += iae_c
        itae += itae_c
    return {"ise": ise, "iae": iae, "itae": itae, "itse": itse}


def _refined_peak(P: _Propagators, pc: _Pieces, t: np.ndarray, y: np.ndarray,
                  dy: np.ndarray, piece: np.ndarray, off: np.ndarray, sg: float
                  ) -> tuple[float, float]:
    """max of sg y(t) (value of sg y, time): the top nodes' exact local maxima."""
    ys, dys = sg * y, sg * dy
    best = (float(np.max(ys)), float(t[int(np.argmax(ys))]))
    for j in np.argsort(ys)[-6:]:
        for i0, i1 in ((j - 1, j), (j, j + 1)):
            if i0 < 0 or i1 >= t.size or piece[i0] != piece[i1]:
                continue
            if not (dys[i0] > 0.0 > dys[i1]):
                continue
            q = int(piece[i0])
            x, w = pc.X[q], float(pc.W[q])

            def slope(tau: float, x=x, w=w) -> float:
                return sg * _eval_at(P, x, w, tau)[1]

            tau = brentq(slope, float(off[i0]), float(off[i1]), xtol=1e-13, rtol=1e-15)
            val = sg * _eval_at(P, x, w, tau)[0]
            if val > best[0]:
                best = (val, float(pc.t0[q] + tau))
    return best


def _run_args(plant: Plant, horizon: float | None, scenario: str, size: float
              ) -> tuple[float, float]:
    """The checked horizon (default :func:`default_horizon`) and step size."""
    if horizon is None:
        horizon = default_horizon(plant)
    h = _real(horizon)
    if h is None or not (h > 0.0 and math.isfinite(h)):
        raise ParameterError(f"horizon: must be a finite number > 0 s, got {horizon!r}")
    if scenario not in RESPONSES:
        raise ParameterError(f"scenario: must be one of {', '.join(RESPONSES)}, got "
                             f"{scenario!r}")
    sz = _real(size)
    if sz is None or not math.isfinite(sz) or sz == 0.0:
        raise ParameterError(f"size: must be a finite non-zero number, got {size!r}")
    return h, sz


def _simulate_continuous(plant: Plant, pid: PID, implementation: Implementation,
                         horizon: float | None, scenario: str, size: float,
                         step: float | None) -> DeployedResponse:
    """simulate_deployed for a continuous controller (:mod:`optune.analysis.saturated`)."""
    if not is_plant(plant):
        raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, got "
                             f"{type(plant).__name__}")
    if not isinstance(pid, PID):
        raise ParameterError(f"pid: must be a PID, got {type(pid).__name__}")
    h, sz = _run_args(plant, horizon, scenario, size)
    if step is not None:
        st = _real(step)
        if st is None or not (st > 0.0 and math.isfinite(st)):
            raise ParameterError(f"step: must be a finite number > 0 s, got {step!r}")
    r = sz if scenario == "setpoint" else 0.0
    d = sz if scenario == "disturbance" else 0.0
    run = run_saturated(plant, pid, implementation, h, r, d, step)
    y_final = steady_state(plant, pid, scenario, sz)
    resp = Response(t=run.t, y=run.y, dy=run.dy, u=run.u, r=r, d=d, y_final=y_final,
                    scenario=scenario, model="saturated-exact", k=plant.k)
    met = step_metrics(resp, integrating=plant.integrating)
    if np.all(np.isfinite(run.y)):
        changes: dict[str, float] = dict(run.integrals)
        te, ye = run.extremes[:, 0], run.extremes[:, 1]
        if scenario == "setpoint" and math.isfinite(y_final) and y_final != 0.0:
            sg = math.copysign(1.0, y_final)
            i = int(np.argmax(sg * ye))
            pk = float(sg * ye[i])
            low = float(np.max(-sg * ye))
            changes.update(overshoot_pct=max(0.0, 100.0 * (pk - abs(y_final)) / abs(y_final)),
                           undershoot_pct=max(0.0, 100.0 * low / abs(y_final)),
                           peak=max(abs(pk), met.peak), peak_time=float(te[i]))
        else:
            i = int(np.argmax(np.abs(ye)))
            changes.update(peak=float(abs(ye[i])), peak_time=float(te[i]))
        met = replace(met, **changes)
    empty = np.zeros(0)
    return DeployedResponse(t=run.t, y=run.y, dy=run.dy, u=run.u, t_k=empty, y_k=empty,
                            u_k=empty, v_k=empty, r=r, d=d, y_final=y_final,
                            scenario=scenario, metrics=met, controller=None, k=plant.k,
                            switches=run.switches)


def simulate_deployed(
    plant: Plant,
    pid: PID,
    implementation: Implementation,
    horizon: float | None = None,
    *,
    scenario: str = "setpoint",
    size: float = 1.0,
    step: float | None = None,
) -> DeployedResponse:
    """The exact hybrid simulation of the loop as deployed (module docstring); a
    continuous controller with output limits by :mod:`optune.analysis.saturated`.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        Any plant G0(s) e^(-theta s); theta need not be a multiple of Ts.
    pid : PID
        Gains and setpoint weights b, c.
    implementation : Implementation
        Sampled (``sample_time``), with its discretisation, limits and anti-windup; or
        continuous (``sample_time`` None) with its limits and anti-windup (without limits
        it is :func:`optune.simulate`'s loop).
    horizon : float, optional
        End time in s (default :meth:`~optune.model.plants.Plant.default_horizon`).
    scenario : {"setpoint", "disturbance"}
        A step of ``size`` in r, or in the load d at the plant input, at t = 0.
    size : float
        The step size (setpoint_step in output units, load_step in input units),
        finite, non-zero; with limits the response is not proportional to it.
    step : float, optional
        Continuous controller only: the target step of the grid of the delayed input's
        interpolation (as :func:`optune.simulate`'s; halve it to check convergence).

    Returns
    -------
    DeployedResponse

    Raises
    ------
    ParameterError
        A plant, PID or implementation not allowed (continuous; a biproper plant without
        delay), a horizon not finite > 0, an unknown scenario, a size 0 or not finite,
        or more than :data:`MAX_SAMPLES` samples; a ``step`` for a sampled controller;
        for a continuous one, what :func:`~optune.analysis.saturated.run_saturated`
        refuses.
    """
    if isinstance(implementation, Implementation) and not implementation.sampled:
        return _simulate_continuous(plant, pid, implementation, horizon, scenario, size,
                                    step)
    if step is not None:
        raise ParameterError("step: only for a continuous controller (sample_time null); "
                             "the sampled loop is exact between its events")
    c = _checked(plant, pid, implementation)
    h, sz = _run_args(plant, horizon, scenario, size)
    Ts = c.Ts
    K = max(1, math.ceil(h / Ts * (1.0 - 1e-12)))
    if K > MAX_SAMPLES:
        raise ParameterError(f"sample_time: the horizon {h:g} / {Ts:g} is {K} samples, above "
                             f"{MAX_SAMPLES}; give a shorter horizon or a longer sample time")
    r = sz if scenario == "setpoint" else 0.0
    d = sz if scenario == "disturbance" else 0.0
    P = _propagators(plant, Ts)
    X, Xmid, W1, W0, Yk, Uk, Vk = _march(P, c, K, r, d)
    pc = _pieces(P, X, Xmid, W1, W0, K, h)
    t, y, dy, piece, off = _dense(pc)
    # every node carries its sample interval's u_k: an interval's end node is the left
    # limit at the next sample
    u = Uk[piece // 2 if P.phi > 0.0 else piece]
    y_final = steady_state(plant, pid, scenario, sz)
    resp = Response(t=t, y=y, dy=dy, u=u, r=r, d=d, y_final=y_final, scenario=scenario,
                    model="sampled-exact", k=plant.k)
    met = step_metrics(resp, integrating=plant.integrating)
    if np.all(np.isfinite(y)):
        ints = _integrals(P, pc, r)
        changes = dict(ints)
        if scenario == "setpoint" and math.isfinite(y_final) and y_final != 0.0:
            sg = math.copysign(1.0, y_final)
            pk, pkt = _refined_peak(P, pc, t, y, dy, piece, off, sg)
            low, _ = _refined_peak(P, pc, t, y, dy, piece, off, -sg)   # -min of sg y
            changes.update(overshoot_pct=max(0.0, 100.0 * (pk - abs(y_final)) / abs(y_final)),
                           undershoot_pct=max(0.0, 100.0 * low / abs(y_final)),
                           peak=max(abs(pk), met.peak), peak_time=pkt)
        else:
            i = int(np.argmax(np.abs(y)))
            sg = math.copysign(1.0, y[i]) if y[i] != 0.0 else 1.0
            pk, pkt = _refined_peak(P, pc, t, y, dy, piece, off, sg)
            changes.update(peak=abs(pk), peak_time=pkt)
        met = replace(met, **changes)
    return DeployedResponse(t=t, y=y, dy=dy, u=u, t_k=np.arange(K) * Ts, y_k=Yk, u_k=Uk,
                            v_k=Vk, r=r, d=d, y_final=y_final, scenario=scenario, metrics=met,
                            controller=c, k=plant.k)


# ----------------------------------------------------------------------------- linear loop
@dataclass(frozen=True)
class SampledLoop:
    """The linear sampled loop (no saturation), z_k+1 = A z_k.

    Attributes
    ----------
    A : ndarray
        The closed-loop matrix; the state is [x, v_k-1 .. v_k-p, I, s] with s_k =
        ad D_k-1 - bd v^D_k-1 the filter's one state (the controller's states only
        where its action is present: a minimal realisation).
    m, phi : int, float
        theta = m Ts + phi.
    poles : ndarray
        Eigenvalues of A.
    """

    A: np.ndarray
    m: int
    phi: float
    poles: np.ndarray

    @property
    def spectral_radius(self) -> float:
        """max |pole|."""
        return float(np.max(np.abs(self.poles))) if self.poles.size else 0.0

    @property
    def stable(self) -> bool:
        """True if every pole is inside the unit circle."""
        return self.spectral_radius < 1.0


def sampled_loop(plant: Plant, pid: PID, implementation: Implementation) -> SampledLoop:
    """The linear sampled loop's matrix and poles (module docstring).

    Raises
    ------
    ParameterError
        As :func:`simulate_deployed` for the plant, PID and implementation.
    """
    c = _checked(plant, pid, implementation)
    P = _propagators(plant, c.Ts)
    n, m, phi = P.C.size, P.m, P.phi
    p = m + (1 if phi > 0.0 else 0)
    has_i, has_d = pid.ki != 0.0, pid.kd != 0.0
    iI = n + p
    iD = iI + (1 if has_i else 0)
    nz = iD + (1 if has_d else 0)

    def unit(i: int) -> np.ndarray:
        z = np.zeros(nz)
        z[i] = 1.0
        return z

    def past(j: int) -> np.ndarray:       # v_k-j, j >= 1
        return unit(n + j - 1)

    Hy = np.zeros(nz)
    Hy[:n] = P.C
    if P.D != 0.0:
        Hy += P.D * past(m + 1 if phi > 0.0 else m)
    # the filter's one state s_k = ad D_k-1 - bd v^D_k-1 (D_k = s_k + bd v^D_k):
    # s_k+1 = ad s_k + bd (ad - 1) v^D_k; with r = 0, v^D_k = -y_k and
    # u_k = v = -(kp + bt + bd) y_k + I_k + s_k
    Hu = -(pid.kp + c.bt + c.bd) * Hy
    if has_i:
        Hu = Hu + unit(iI)
    if has_d:
        Hu = Hu + unit(iD)
    A = np.zeros((nz, nz))
    A[:n, :n] = P.Phi
    A[:n] += np.outer(P.G0, Hu if m == 0 else past(m))
    if phi > 0.0:
        A[:n] += np.outer(P.G1, past(m + 1))
    if p:
        A[n] = Hu
        for j in range(1, p):
            A[n + j] = past(j)
    if has_i:
        A[iI] = unit(iI) - c.bi * Hy
    if has_d:
        A[iD] = c.ad * unit(iD) - c.bd * (c.ad - 1.0) * Hy
    return SampledLoop(A=A, m=m, phi=phi, poles=np.linalg.eigvals(A))


def _pulse_at(P: _Propagators, z: np.ndarray) -> np.ndarray:
    """P_d(z) at the points z (1-D)."""
    n = P.C.size
    M = z[:, None, None] * np.eye(n)[None] - P.Phi[None]
    rhs = (P.G0[None, :] * z[:, None] ** (-P.m) + P.G1[None, :] * z[:, None] ** (-P.m - 1))
    x = np.linalg.solve(M, rhs[..., None])[..., 0] if n else np.zeros((z.size, 0))
    feed = z ** (-(P.m + 1) if P.phi > 0.0 else -P.m)
    return x @ P.C + P.D * feed


def zoh_frequency_response(plant: Plant, Ts: float, w: np.ndarray) -> np.ndarray:
    """P_d(e^(j w Ts)): the exact ZOH equivalent of the delayed plant (modified
    z-transform for the fractional delay; module docstring), w in rad/s.

    Raises
    ------
    ParameterError
        If ``plant`` is not a plant class or Ts is not a finite number > 0.
    """
    if not is_plant(plant):
        raise ParameterError(f"plant: must be an FOPTD, SOPTD, IPTD or RationalPlant, got "
                             f"{type(plant).__name__}")
    ts = _real(Ts)
    if ts is None or not (ts > 0.0 and math.isfinite(ts)):
        raise ParameterError(f"sample_time: must be a finite number > 0 s, got {Ts!r}")
    w = np.asarray(w, dtype=float)
    z = np.exp(1j * np.atleast_1d(w).ravel() * ts)
    return _pulse_at(_propagators(plant, ts), z).reshape(w.shape)


@dataclass(frozen=True)
class SampledSensitivity:
    """M_s of the sampled loop: max |S(e^(j w Ts))|, S = 1/(1 + C_y P_d).

    Attributes
    ----------
    ms : float
        The peak (inf if 1 + L vanishes on the circle).
    w_ms : float
        Its frequency in rad/s, in (0, pi/Ts].
    """

    ms: float
    w_ms: float


# ----------------------------------------------------------------------------- unit circle
#: A figure of the loop on the circle from (C_y, P_d) at the same points.
_CircleFun = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class _Circle:
    """The sampled loop on the unit circle: C_y(z) and P_d(z) at z = e^(j q), q = w Ts."""

    Ts: float
    m: int
    num: np.ndarray
    den: np.ndarray
    P: _Propagators

    def parts(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C_y, P_d) at the points q = w Ts (rad, 1-D)."""
        z = np.exp(1j * q)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return np.polyval(self.num, z) / np.polyval(self.den, z), _pulse_at(self.P, z)

    def loop(self, q: np.ndarray) -> np.ndarray:
        """L = C_y P_d at q."""
        C, Pd = self.parts(q)
        return C * Pd

    def scalar(self, fun: _CircleFun) -> Callable[[float], float]:
        """q -> fun(C_y, P_d) at one point, as a float (for the root and peak searches)."""
        def f(q: float) -> float:
            C, Pd = self.parts(np.array([q]))
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                return float(fun(C, Pd)[0])
        return f


def _circle(plant: Plant, c: DiscretePID) -> _Circle:
    m, _ = delay_split(plant.theta, c.Ts)
    num, den = c.feedback_tf()
    return _Circle(Ts=c.Ts, m=m, num=num, den=den, P=_propagators(plant, c.Ts))


def _circle_grid(m: int, points: int | None) -> np.ndarray:
    """The grid of w Ts in (0, pi]: ``points`` (default 400 (m + 2): the delay's phase
    m w Ts turns by less than pi/400 a step) evenly spaced, pi/points to pi."""
    if points is None:
        npts = 400 * (m + 2)
    elif isinstance(points, (bool, np.bool_)) or not isinstance(points, numbers.Integral) \
            or points < 3:
        raise ParameterError(f"points: must be an integer >= 3, got {points!r}")
    else:
        npts = int(points)
    return np.linspace(math.pi / npts, math.pi, npts)


def _circle_peak(fun: Callable[[float], float], grid: np.ndarray, val: np.ndarray
                 ) -> tuple[float, float]:
    """(max, q) of the scalar ``fun`` sampled as ``val`` on ``grid``: the three largest
    samples each refined between their neighbours (bounded Brent, 1e-12 in q), never
    below the largest sample."""
    npts = grid.size
    best_i = int(np.argmax(val))
    best = (float(val[best_i]), float(grid[best_i]))
    for i in np.argsort(val)[-3:]:
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, npts - 1)]
        if hi <= lo:
            continue
        res = minimize_scalar(lambda q: -fun(q), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        if -res.fun > best[0]:
            best = (float(-res.fun), float(res.x))
    return best


def _abs_s(C: np.ndarray, Pd: np.ndarray) -> np.ndarray:
    return np.abs(1.0 / (1.0 + C * Pd))


def _abs_t(C: np.ndarray, Pd: np.ndarray) -> np.ndarray:
    L = C * Pd
    return np.abs(L) / np.abs(1.0 + L)


def _abs_ks(C: np.ndarray, Pd: np.ndarray) -> np.ndarray:
    return np.abs(C) / np.abs(1.0 + C * Pd)


def sampled_sensitivity(plant: Plant, pid: PID, implementation: Implementation,
                        *, points: int | None = None) -> SampledSensitivity:
    """M_s of the sampled loop: a grid of w Ts in (0, pi] (``points``, default
    400 (m + 2)), the top local maxima refined (bounded Brent, 1e-12 w Ts).

    A robustness margin of a stable loop (:func:`sampled_loop`); the number is computed
    for an unstable one too. The M_s of :func:`sampled_frequency_metrics` (same grid,
    same refinement) for a stable loop.

    Raises
    ------
    ParameterError
        As :func:`simulate_deployed`; ``points`` not an integer >= 3.
    """
    c = _checked(plant, pid, implementation)
    circ = _circle(plant, c)
    grid = _circle_grid(circ.m, points)
    C, Pd = circ.parts(grid)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        val = _abs_s(C, Pd)
    ms, q = _circle_peak(circ.scalar(_abs_s), grid, val)
    return SampledSensitivity(ms=ms if math.isfinite(ms) else math.inf, w_ms=q / c.Ts)


#: Tolerance of the crossing frequencies' root searches, relative (in w Ts).
_CROSS_XTOL = 1e-14


def _root(fun: Callable[[float], float], a: float, b: float) -> float:
    """Brent's root of ``fun`` on [a, b] (to 1e-14 b), whose grid samples changed
    sign there; if the scalar values do not (a sample within rounding of the root), the
    end nearer to it."""
    fa, fb = fun(a), fun(b)
    if fa == 0.0 or fb == 0.0 or (fa > 0.0) == (fb > 0.0):
        return a if abs(fa) <= abs(fb) else b
    return float(brentq(fun, a, b, xtol=_CROSS_XTOL * b))


def _low_gain_crossing(circ: _Circle, q1: float, integrating: bool) -> float | None:
    """A gain crossover (|L| = 1) below the grid's first point q1, or None: with an
    integrator in the loop |L| -> inf as w -> 0, so |L(q1)| < 1 has one below, found by
    decades down from q1 (to 1e-12 q1) and Brent; without one |L(z = 1)| is finite and
    a crossing lies in (0, q1) where |L| - 1 changes sign from 0 to q1."""
    mag = circ.scalar(lambda C, Pd: np.abs(C * Pd) - 1.0)
    f1 = mag(q1)
    if integrating:
        if not f1 < 0.0:
            return None
        hi = q1
        for _ in range(12):
            lo = hi / 10.0
            if mag(lo) > 0.0:
                return _root(mag, lo, hi)
            hi = lo
        return None
    f0 = mag(0.0)
    if not (math.isfinite(f0) and math.isfinite(f1)) or (f0 > 0.0) == (f1 > 0.0) \
            or f0 == 0.0 or f1 == 0.0:
        return None
    return _root(mag, 0.0, q1)


def sampled_frequency_metrics(plant: Plant, pid: PID, implementation: Implementation,
                              *, points: int | None = None) -> FrequencyMetrics:
    """M_s, M_t, gain, phase and delay margins and ||KS||_inf of the sampled loop.

    The loop is L(e^(j w Ts)) = C_y(e^(j w Ts)) P_d(e^(j w Ts)), C_y the feedback path of
    the discrete algorithm (:meth:`~optune.model.discrete.DiscretePID.feedback_tf`), P_d
    the exact ZOH equivalent of the delayed plant (:func:`zoh_frequency_response`,
    theta need not be a multiple of Ts), without saturation (the linear loop). The
    figures are those of :class:`~optune.analysis.frequency.FrequencyMetrics`, over the
    whole unit circle, w in (0, pi/Ts] (rad/s; the circle's other half is the mirror
    image), on the grid of :func:`sampled_sensitivity` (``points``, default
    400 (m + 2) in w Ts):

    * ``ms``, ``mt``, ``ks``: max |S|, |T| = |L|/|1 + L| and |C_y S| (measurement
      noise at the samples to u_k), the three largest samples of each refined between
      their neighbours (bounded Brent, 1e-12 in w Ts); ``ms`` is
      :func:`sampled_sensitivity`'s to the last bit. ``mt`` >= 1 with an integrator in
      the loop (integral action or an integrating plant: T(1) = 1, the limit w -> 0).
    * ``gain_margin``: the smallest 1/|L| over the phase crossovers, where Im L changes
      sign between two grid points with Re L < 0 (Brent to 1e-14 in w Ts), and at the
      Nyquist frequency w = pi/Ts, where L(-1) is real: L(-1) < 0 is a crossover (the
      curve touches the negative real axis there and turns back; a gain 1/|L(-1)|
      puts a closed-loop pole at z = -1).
    * ``phase_margin``, ``delay_margin``: at the gain crossovers (|L| = 1: sign changes
      of |L| - 1 on the grid, and one below its first point, see
      :func:`_low_gain_crossing`), the smallest phase margin (degrees, in [-180, 180)),
      and the smallest PM/w_gc (0 where PM <= 0) with its crossover ``w_dm``.
      The delay margin is in seconds, a continuous-time figure (not a number of
      samples): the loop L(e^(j w Ts)) e^(-j w dT) keeps its stability for every extra
      delay dT below it. An extra delay of whole samples (dT = n Ts, e.g. a computation
      delay) multiplies P_d by z^-n, which is e^(-j w dT) on the circle, so the sampled
      loop with n more delay samples is stable for n Ts < ``delay_margin``. A
      fractional extra delay changes P_d by more than that factor (the modified
      z-transform of the longer delay differs by its aliased terms): for a longer plant
      delay the figure is then close to, not exactly, the admissible extra delay
      (measured: the paper loop at Ts = 0.05 s has 0.4456 s, its plant loses stability
      at an extra 0.4461 s; at Ts = 0.1 s 0.4226 s and 0.4281 s).
    * ``stable``: the linear sampled loop's poles inside the unit circle
      (:func:`sampled_loop`, its spectral radius < 1); ``encirclements`` is the number
      of its poles on or outside the circle (what the Nyquist count gives for the
      continuous loop). An unstable loop has ``ms`` and ``ks`` inf (as
      :func:`~optune.analysis.frequency.frequency_metrics`); the other figures are
      computed.

    As Ts -> 0 the figures tend to those of the continuous loop
    (:func:`~optune.analysis.frequency.frequency_metrics`): the ZOH costs about w Ts/2
    of phase, so the error is O(Ts).

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
    pid : PID
        Gains (b, c do not enter the feedback loop).
    implementation : Implementation
        Sampled (``sample_time``), its discretisation; limits and anti-windup do not enter
        the linear loop.
    points : int, optional
        Grid points in w Ts over (0, pi] (>= 3).

    Returns
    -------
    FrequencyMetrics
        Frequencies in rad/s (inf: none for ``w_ks`` of an unstable loop; nan where no
        crossover exists).

    Raises
    ------
    ParameterError
        As :func:`simulate_deployed` for the plant, PID and implementation; ``points``
        not an integer >= 3.
    """
    c = _checked(plant, pid, implementation)
    Ts = c.Ts
    circ = _circle(plant, c)
    lin = sampled_loop(plant, pid, implementation)
    stable = lin.stable
    enc = int(np.sum(np.abs(lin.poles) >= 1.0))
    grid = _circle_grid(circ.m, points)
    C, Pd = circ.parts(grid)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        L = C * Pd
        S, T, KS = _abs_s(C, Pd), _abs_t(C, Pd), _abs_ks(C, Pd)
    ms, q_ms = _circle_peak(circ.scalar(_abs_s), grid, S)
    mt, _ = _circle_peak(circ.scalar(_abs_t), grid, T)
    integrating = pid.ki != 0.0 or plant.integrating
    if integrating:
        mt = max(mt, 1.0)
    if stable:
        ks, q_ks = _circle_peak(circ.scalar(_abs_ks), grid, KS)
        w_ks = q_ks / Ts
    else:
        ms, ks, w_ks = math.inf, math.inf, math.inf
    if not math.isfinite(ms):
        ms = math.inf
    # phase crossovers: Im L changes sign with Re L < 0 (the last point, pi, apart)
    im_l = circ.scalar(lambda C, Pd: (C * Pd).imag)
    gm, w_pc = math.inf, math.nan
    im = L.imag[:-1]
    for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        if L.real[i] >= 0.0 and L.real[i + 1] >= 0.0:
            continue
        q = _root(im_l, float(grid[i]), float(grid[i + 1]))
        Lc = complex(circ.loop(np.array([q]))[0])
        if Lc.real < 0.0 and 1.0 / abs(Lc) < gm:
            gm, w_pc = 1.0 / abs(Lc), q / Ts
    Lnyq = complex(circ.loop(np.array([math.pi]))[0]).real
    if Lnyq < 0.0 and 1.0 / abs(Lnyq) < gm:
        gm, w_pc = 1.0 / abs(Lnyq), math.pi / Ts
    # gain crossovers
    mag_l = circ.scalar(lambda C, Pd: np.abs(C * Pd) - 1.0)
    mag = np.abs(L) - 1.0
    cross = [_root(mag_l, float(grid[i]), float(grid[i + 1]))
             for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]]
    low = _low_gain_crossing(circ, float(grid[0]), integrating)
    if low is not None:
        cross.insert(0, low)
    pm, w_gc, dm, w_dm = math.inf, math.nan, math.inf, math.nan
    for q in cross:
        Lc = complex(circ.loop(np.array([q]))[0])
        pmi = math.degrees(math.atan2(Lc.imag, Lc.real)) + 180.0
        pmi = (pmi + 180.0) % 360.0 - 180.0
        w = q / Ts
        if pmi < pm:
            pm, w_gc = pmi, w
        dmi = math.radians(pmi) / w if pmi > 0.0 else 0.0
        if dmi < dm:
            dm, w_dm = dmi, w
    return FrequencyMetrics(ms=ms, w_ms=q_ms / Ts, mt=mt, gain_margin=gm, w_pc=w_pc,
                            phase_margin=pm, w_gc=w_gc, delay_margin=dm, stable=stable,
                            encirclements=enc, ks=ks, w_ks=w_ks, w_dm=w_dm)


def sampled_loop_frequency_responses(
        plant: Plant, loops: Sequence[tuple[str, PID, Implementation]], *,
        points: int = 2000) -> tuple[LoopFrequencyResponse, ...]:
    """L, S, T and KS of sampled loops on the unit circle, w in (0, pi/Ts] rad/s (the
    sampled counterpart of :func:`~optune.analysis.frequency.loop_frequency_responses`;
    every loop on one log-spaced grid up to the smallest Nyquist frequency).

    L(e^(j w Ts)) = C_y(e^(j w Ts)) P_d(e^(j w Ts)), C_y the feedback path of the discrete
    algorithm, P_d the exact ZOH equivalent of the delayed plant
    (:func:`zoh_frequency_response`).

    Raises
    ------
    ParameterError
        A continuous implementation, or as :func:`simulate_deployed`.
    """
    ctrls = [(label, _checked(plant, pid, impl), pid) for label, pid, impl in loops]
    if not ctrls:
        return ()
    w_top = min(math.pi / c.Ts for _, c, _ in ctrls)
    scale = plant.time_scales()
    w_low = 1e-3 / max(max(scale) if scale else 1.0, plant.theta, 1e-12)
    w = np.geomspace(min(w_low, 1e-3 * w_top), w_top, points)
    w.setflags(write=False)
    out = []
    for label, c, pid in ctrls:
        C = c.frequency_response(w)
        L = C * zoh_frequency_response(plant, c.Ts, w)
        with np.errstate(divide="ignore", invalid="ignore"):
            S = 1.0 / (1.0 + L)
            T = L / (1.0 + L)
            KS = C * S
        for a in (L, S, T, KS):
            a.setflags(write=False)
        out.append(LoopFrequencyResponse(label=str(label), plant=plant, pid=pid, w=w, L=L,
                                         S=S, T=T, KS=KS))
    return tuple(out)
