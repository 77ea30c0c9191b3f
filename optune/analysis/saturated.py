"""The continuous PID with output limits and anti-windup on the exact delayed plant (issue 21).

The loop (everything at rest before t = 0, the step in r or d applied at t = 0)::

    x' = A x + B w,   y = C x + D w,   w(t) = u(t - theta) + d(t - theta)
    F' = (c r - y - F)/tf
    v  = kp (b r - y) + I + (kd/tf) (c r - y - F)        (the unsaturated output)
    u  = clip(v, lo, hi)

with e = r - y and the anti-windup law on the integral term I (in units of u):

* ``none``: I' = ki e;
* ``back_calculation``: I' = ki e + (u - v)/Tt (tracking time Tt; by rule sqrt(Ti Td),
  Ti for a PI: :func:`~optune.model.discrete.tracking_time_rule`);
* ``clamping`` (conditional integration): I' = 0 while u != v and ki e drives v further
  into the limit (ki e (v - u) > 0), else I' = ki e. At the limit L this right-hand side
  is discontinuous: where the clamped loop would move v back inside (the rate
  g = d(v - I)/dt of the rest of v points inside) but the integrating one would push it
  out again (g + ki e points outside), the loop *slides* along the limit, v = u = L and
  I = L - (v - I) (Filippov's solution: what the sampled clamping tends to as Ts -> 0,
  where it chatters about the limit). It leaves the limit when g or g + ki e changes
  sign.

Without limits this is :func:`optune.simulate`'s loop (the same z = [x, I/ki, F]).

Method (event-driven, exact up to the delayed input's interpolation)
----------------------------------------------------------------------
Between switching events the loop is linear and, on a delay interval [j theta,
(j+1) theta], the plant's input w(t) is already known from the previous interval. As
in :func:`optune.simulate`, w is the cubic Hermite interpolant of u and du/dt at the
previous interval's nodes (the same node pattern: uniform plus graded near the
interval's start, :func:`~optune.analysis.simulation.simulate`'s grid), and the
delay-free part [x, I, F] together with w's polynomial, [w, w', w'', w'''] (the
augmented state zeta), is propagated *exactly*: zeta(tau) = e^(M tau) zeta(0) with the
mode's matrix M (linear; saturated integrating, back-calculating, clamped; sliding).
The switching events are located by Brent's method (1e-14 s) on the exact event
functions (v - L, ki e, g, g + ki e, linear in zeta) where one of them leaves its sign
between the checkpoints (six Gauss points and the end of every step); the step is cut
there and the new mode continues with the same polynomial. Each event's time, shifted
by theta, is a node of the next three intervals, so u's kinks fall on nodes and are
interpolated with their left and right derivatives. The only approximation is the
Hermite interpolation of w (O(h^4) on smooth stretches, the kinks on nodes): with the
limits out of reach the response is :func:`optune.simulate`'s to rounding (tests), and
quartering the step changes the metrics by < 1e-6 relative on the paper's cases.

Metrics of the continuous output, exact between events: the integrals by 6-point
Gauss-Legendre on every piece, the pieces cut at the zeros of e (located like the
events); the peak and undershoot at the exact zeros of dy/dt (Brent) and at the nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

from ..errors import ParameterError
from ..model.controller import PID
from ..model.discrete import RULE, Implementation, tracking_time_rule
from ..model.plants import Plant
from .grid import default_step, graded_scale, interval_nodes

__all__ = ["MAX_EVENTS", "MAX_STEPS", "MODES", "SaturatedRun", "run_saturated"]

#: The modes of the continuous limited loop (with the side: "_high" or "_low").
MODES: tuple[str, ...] = ("linear", "saturated", "clamped", "sliding")

#: Most switching events of one run (a loop that switches more is chattering: refused).
MAX_EVENTS = 20_000
#: Most steps of one run (each a few tens of microseconds: ~10 s at the limit).
MAX_STEPS = 200_000

_LIN, _SAT, _CLAMP, _SLIDE = MODES
_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)
#: Relative rounding tolerance of an event function's value.
_TOL = 1e-11
#: Events closer than this fraction of theta to a node (or to each other) are taken there.
_SNAP = 1e-10
#: Intervals after its own in which a switch's time (plus j theta) stays a node: the
#: delayed input has a kink there in the next interval, a jump of its second derivative
#: in the one after, of its third in the third; from then on it is smooth enough for the
#: cubic (keeping them all makes the nodes grow with the switches: a limit cycle's run
#: quadratic in its horizon).
_GENERATIONS = 3
#: Zero-length transitions at one time before the run is declared inconsistent.
_MAX_BOUNCES = 6


@dataclass(frozen=True)
class SaturatedRun:
    """The raw result of one run (:func:`run_saturated`).

    Attributes
    ----------
    t, y, dy, u, v : ndarray
        Dense output at the steps' ends and the events (a time listed twice carries the
        left and the right limit where dy, u or, with a feedthrough, y jumps).
    switches : tuple of (float, str)
        (time, mode entered) for the start (t = 0) and every switching event; a mode is
        "linear" or one of "saturated", "clamped", "sliding" with "_high"/"_low".
    integrals : dict
        ISE, IAE, ITAE, ITSE of e = r - y.
    extremes : ndarray
        (time, y) of every local extreme of y (dy/dt = 0) and every node, for the peak.
    Tt : float or None
        The tracking time used (back-calculation with integral action).
    """

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    u: np.ndarray
    v: np.ndarray
    switches: tuple[tuple[float, str], ...]
    integrals: dict[str, float]
    extremes: np.ndarray
    Tt: float | None


Mode = tuple[str, int]          # (kind, side): side +1 the high limit, -1 the low, 0 linear


def _name(mode: Mode) -> str:
    kind, side = mode
    return kind if side == 0 else f"{kind}_{'high' if side > 0 else 'low'}"


@dataclass(frozen=True)
class _Ops:
    """A piece [0, L]: checkpoints pts (0, six Gauss points, L), e^(M tau) at all but
    the first (7, N, N), the basis rows [y, dy, v, g] at all (8, 4, N), Gauss weights."""

    pts: np.ndarray
    E: np.ndarray
    P: np.ndarray
    w: np.ndarray


class _Loop:
    """The augmented linear system of every mode, its output rows and event functions.

    zeta = [x (n), I, F, s0, s1, s2, s3, 1]: s0..s3 are w, w', w'', w''' of the current
    step's cubic (s3 constant), the last entry the constant 1 (r, the limits, L/Tt).
    """

    def __init__(self, plant: Plant, pid: PID, lo: float, hi: float, aw: str,
                 Tt: float | None, r: float, d: float) -> None:
        A, B, C, D = plant.realisation().matrices()
        n = A.shape[0]
        self.n, self.N = n, n + 7
        self.iI, self.iF, self.i0, self.i1 = n, n + 1, n + 2, n + 6
        N, iI, iF, i0, i1 = self.N, self.iI, self.iF, self.i0, self.i1
        kp, ki, kd, tf, b, c = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
        kdt = kd / tf if kd != 0.0 else 0.0
        self.ki, self.r, self.d, self.lo, self.hi = ki, r, d, lo, hi
        self.aw = aw if ki != 0.0 else "none"
        self.Tt = Tt
        M0 = np.zeros((N, N))
        M0[:n, :n] = A
        M0[:n, i0] = B
        if kdt != 0.0:
            M0[iF, :n] = -C / tf
            M0[iF, i0] = -D / tf
            M0[iF, iF] = -1.0 / tf
            M0[iF, i1] = c * r / tf
        M0[i0, i0 + 1] = M0[i0 + 1, i0 + 2] = M0[i0 + 2, i0 + 3] = 1.0
        Y = np.zeros(N)
        Y[:n], Y[i0] = C, D
        DY = np.zeros(N)
        DY[:n], DY[i0], DY[i0 + 1] = C @ A, C @ B, D
        V = -(kp + kdt) * Y
        V[iI] += 1.0
        V[iF] -= kdt
        V[i1] += kp * b * r + kdt * c * r
        G = -(kp + kdt) * DY - kdt * M0[iF]
        one = np.zeros(N)
        one[i1] = 1.0
        self.Ilin = ki * (r * one - Y)
        self.M0, self.V, self.one = M0, V, one
        self.Vrest = V.copy()
        self.Vrest[iI] = 0.0
        #: basis rows: y, dy, v, g
        self.R = np.vstack([Y, DY, V, G])
        self._M: dict[Mode, np.ndarray] = {}
        self._ops: dict[tuple[Mode, float], _Ops] = {}
        self._ev: dict[Mode, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                   tuple[str, ...]]] = {}

    # ------------------------------------------------------------------ modes
    def limit(self, side: int) -> float:
        return self.hi if side > 0 else self.lo

    def matrix(self, mode: Mode) -> np.ndarray:
        M = self._M.get(mode)
        if M is None:
            kind, side = mode
            M = self.M0.copy()
            if kind in (_LIN, _SAT):
                M[self.iI] = self.Ilin
                if kind == _SAT and self.aw == "back_calculation":
                    assert self.Tt is not None      # back-calculation has a tracking time
                    M[self.iI] += (self.limit(side) * self.one - self.V) / self.Tt
            self._M[mode] = M
        return M

    def events(self, mode: Mode) -> tuple[np.ndarray, tuple[str, ...]]:
        """The mode's event functions as coefficients (5, k) on [y, dy, v, g, 1], each
        >= 0 inside the mode, and their names."""
        kind, s = mode
        ki, r = self.ki, self.r
        kie = np.array([-ki, 0.0, 0.0, 0.0, ki * r])          # ki e
        cols: list[list[float] | np.ndarray] = []
        names: list[str] = []
        if kind == _LIN:
            if math.isfinite(self.hi):
                cols.append([0.0, 0.0, -1.0, 0.0, self.hi])
                names.append("high")
            if math.isfinite(self.lo):
                cols.append([0.0, 0.0, 1.0, 0.0, -self.lo])
                names.append("low")
        else:
            L = self.limit(s)
            if kind != _SLIDE:
                cols.append([0.0, 0.0, s, 0.0, -s * L])          # s (v - L) >= 0
                names.append("back")
            if kind == _SAT and self.aw == "clamping":
                cols.append(-s * kie)                            # not driving further
                names.append("clamp")
            if kind == _CLAMP:
                cols.append(s * kie)                             # driving further
                names.append("unclamp")
            if kind == _SLIDE:
                cols.append([0.0, 0.0, 0.0, -s, 0.0])            # g points inside
                names.append("release")
                cols.append(s * (kie + np.array([0.0, 0.0, 0.0, 1.0, 0.0])))
                names.append("drop")
        coef = np.array(cols, dtype=float).T if cols else np.zeros((5, 0))
        return coef, tuple(names)

    def enter(self, side: int, b: np.ndarray) -> Mode:
        """The mode entered when v reaches the limit ``side`` from inside (basis values
        ``b`` = [y, dy, v, g] at the crossing)."""
        if self.aw != "clamping":
            return (_SAT, side)
        kie = self.ki * (self.r - b[0])
        if side * kie > 0.0:
            return (_CLAMP, side) if side * b[3] >= 0.0 else (_SLIDE, side)
        return (_SAT, side)

    def after(self, mode: Mode, event: str, b: np.ndarray) -> Mode:
        """The mode after ``event`` of ``mode`` (basis values ``b`` at the event)."""
        kind, side = mode
        if event == "high":
            return self.enter(1, b)
        if event == "low":
            return self.enter(-1, b)
        if event == "back":
            if kind == _CLAMP:           # v returns (g inside): slides if ki e pushes out
                kie = self.ki * (self.r - b[0])
                return (_LIN, 0) if side * (b[3] + kie) < 0.0 else (_SLIDE, side)
            return (_LIN, 0)
        if event == "clamp":
            return (_CLAMP, side)
        if event == "unclamp":
            return (_SAT, side)
        if event == "release":
            return (_CLAMP, side)
        if event == "drop":
            return (_LIN, 0)
        raise AssertionError(event)

    def classify(self, b: np.ndarray) -> Mode:
        """The mode of a state off the limits' boundary (t = 0, a jump of y)."""
        v = b[2]
        for side in (1, -1):
            L = self.limit(side)
            if math.isfinite(L) and side * (v - L) > 0.0:
                if self.aw == "clamping" and side * self.ki * (self.r - b[0]) > 0.0:
                    return (_CLAMP, side)
                return (_SAT, side)
        return (_LIN, 0)

    # ------------------------------------------------------------------ evaluation
    def basis(self, mode: Mode, Z: np.ndarray) -> np.ndarray:
        """[y, dy, v, g] of the states Z (..., N)."""
        out = Z @ self.R.T
        if mode[0] == _SLIDE:
            out[..., 2] = self.limit(mode[1])
        return out

    def slide_v(self, mode: Mode, B: np.ndarray) -> np.ndarray:
        """Basis values computed with the propagated (unfixed) I: v = L while sliding."""
        if mode[0] == _SLIDE:
            B[..., 2] = self.limit(mode[1])
        return B

    def fix(self, mode: Mode, z: np.ndarray) -> np.ndarray:
        """Sliding: the integral term is algebraic, I = L - (v - I)."""
        if mode[0] == _SLIDE:
            z = z.copy()
            z[self.iI] = self.limit(mode[1]) - self.Vrest @ z
        return z

    def u_du(self, mode: Mode, b: np.ndarray) -> tuple[float, float]:
        """u and du/dt from the basis values."""
        if mode[0] == _LIN:      # (clipped: v = L +- rounding at a switch)
            return (min(max(float(b[2]), self.lo), self.hi),
                    float(b[3] + self.ki * (self.r - b[0])))
        return self.limit(mode[1]), 0.0

    def ops(self, mode: Mode, L: float, cache: bool) -> _Ops:
        """The operators of a piece of length L in ``mode`` (cached for the regular
        steps)."""
        key = (mode, L)
        hit = self._ops.get(key) if cache else None
        if hit is not None:
            return hit
        taus = np.r_[0.5 * L * (1.0 + _GL_X), L]
        M = self.matrix(mode)
        # one call per point: scipy's batched expm is much slower on small matrices
        # where BLAS runs threaded
        E = np.stack([sla.expm(M * tau) for tau in taus])
        P = np.concatenate([self.R[None], np.einsum("kn,pnm->pkm", self.R, E)])
        out = _Ops(pts=np.r_[0.0, taus], E=E, P=P, w=0.5 * L * _GL_W)
        if cache:
            self._ops[key] = out
        return out

    def coefficients(self, mode: Mode
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
        """:meth:`events` split into the basis part (4, k) and the constant (k,), each
        with its absolute value (the rounding tolerance; cached)."""
        hit = self._ev.get(mode)
        if hit is None:
            coef, names = self.events(mode)
            a = np.abs(coef)
            hit = self._ev[mode] = (coef[:4].copy(), coef[4].copy(), a[:4].copy(),
                                    a[4] + 1e-300, names)
        return hit

    def at(self, mode: Mode, z: np.ndarray, tau: float) -> np.ndarray:
        """The state tau into the current piece."""
        return self.fix(mode, sla.expm(self.matrix(mode) * tau) @ z)


def _cubic(w0: float, dw0: float, w1: float, dw1: float, h: float) -> np.ndarray:
    """[w, w', w'', w'''] at the start of the Hermite cubic on [0, h]."""
    a2 = (3.0 * (w1 - w0) / h - 2.0 * dw0 - dw1) / h
    a3 = (2.0 * (w0 - w1) / h + dw0 + dw1) / (h * h)
    return np.array([w0, dw0, 2.0 * a2, 6.0 * a3])


class _Run:
    """One march: its pieces (recorded, then processed at once by :meth:`finish`) and
    its switches."""

    def __init__(self, loop: _Loop) -> None:
        self.loop = loop
        self.t0: list[float] = []
        self.ops: list[_Ops] = []
        self.vals: list[np.ndarray] = []
        self.modes: list[Mode] = []
        self.z: list[np.ndarray] = []
        self.switches: list[tuple[float, str]] = []

    def piece(self, mode: Mode, z: np.ndarray, t0: float, ops: _Ops, vals: np.ndarray
              ) -> None:
        """Record one piece: start time and state, operators, basis values ``vals`` at
        its checkpoints."""
        self.t0.append(t0)
        self.ops.append(ops)
        self.vals.append(vals)
        self.modes.append(mode)
        self.z.append(z)

    def finish(self) -> tuple[Any, ...]:
        """The dense output (every piece's start and end: t, y, dy, u, v), the
        integrals and the extremes' (t, y) (the pieces' ends and the zeros of dy/dt)."""
        lp = self.loop
        t0 = np.array(self.t0)
        V = np.stack(self.vals)                                     # (P, 8, 4)
        pts = np.stack([o.pts for o in self.ops])                   # (P, 8)
        w = np.stack([o.w for o in self.ops])                       # (P, 6)
        e = lp.r - V[:, 1:7, 0]
        ae = np.abs(e)
        tg = t0[:, None] + pts[:, 1:7]
        ints = {"ise": float(np.sum(w * e * e)), "iae": float(np.sum(w * ae)),
                "itae": float(np.sum(w * tg * ae)), "itse": float(np.sum(w * tg * e * e))}
        # u at the pieces' ends: clip(v) in the linear mode, else the limit
        lin = np.array([m[0] == _LIN for m in self.modes])
        lim = np.array([lp.limit(m[1]) if m[1] else 0.0 for m in self.modes])
        ends = V[:, [0, 7], :]                                      # (P, 2, 4)
        u = np.where(lin[:, None], np.clip(ends[:, :, 2], lp.lo, lp.hi), lim[:, None])
        t = np.stack([t0, t0 + pts[:, 7]], axis=1)
        ext_t, ext_y = [t.ravel()], [ends[:, :, 0].ravel()]
        dys = np.where(np.isfinite(V[:, :, 1]), V[:, :, 1], 0.0)
        for p, i in zip(*np.nonzero(dys[:, :-1] * dys[:, 1:] < 0.0), strict=True):
            mode, z = self.modes[p], self.z[p]

            def slope(tau: float, mode: Mode = mode, z: np.ndarray = z) -> float:
                return float(lp.R[1] @ lp.at(mode, z, tau))

            tau = brentq(slope, pts[p, i], pts[p, i + 1], xtol=1e-14, rtol=1e-15)
            ext_t.append(np.array([t0[p] + tau]))
            ext_y.append(np.array([float(lp.R[0] @ lp.at(mode, z, tau))]))
        ext = np.stack([np.concatenate(ext_t), np.concatenate(ext_y)], axis=1)
        return (t.ravel(), ends[:, :, 0].ravel(), ends[:, :, 1].ravel(), u.ravel(),
                ends[:, :, 2].ravel(), ints, ext)


def _first_root(f, a: float, fa: float, b: float) -> float:
    if fa <= 0.0:
        return a
    return brentq(f, a, b, xtol=1e-14, rtol=1e-15)


def _march_step(run: _Run, mode: Mode, z: np.ndarray, t0: float, h: float,
                regular: bool, interval_nodes: list[list[float]], off0: float, snap: float
                ) -> tuple[Mode, np.ndarray, np.ndarray]:
    """Propagate one step [t0, t0 + h] (the cubic in z), cutting it at the events and
    at the zeros of e; an event's offset (off0 + tau) is added to ``interval_nodes``
    with u's left and right values. Returns the mode, the state and the basis values at
    its end."""
    lp = run.loop
    tau0 = 0.0
    bounces = 0
    while h - tau0 > 1e-15 * max(1.0, h):
        L = h - tau0
        ops = lp.ops(mode, L, cache=regular and tau0 == 0.0)
        vals = lp.slide_v(mode, ops.P @ z)                         # (8, 4)
        c4, c1, a4, a1, names = lp.coefficients(mode)
        F = vals @ c4 + c1                                          # (8, k)
        bad = F < -_TOL * (np.abs(vals) @ a4 + a1)
        e = lp.r - vals[:, 0]
        if abs(e[0]) <= _TOL * (abs(lp.r) + abs(vals[0, 0])):
            e = e[1:]                         # a zero of e at the start: its sign is noise
        if (not bad.any() and not (e[:-1] * e[1:] < 0.0).any()) \
                or not np.isfinite(vals).all():      # the usual step (or a diverged loop)
            run.piece(mode, z, t0 + tau0, ops, vals)
            return mode, lp.fix(mode, ops.E[6] @ z), vals[7]
        pts = ops.pts
        best, which = math.inf, -1
        for q in np.nonzero(bad.any(axis=0))[0]:
            p = int(np.argmax(bad[:, q]))
            if p == 0:
                tau = 0.0
            else:
                c = np.append(c4[:, q], c1[q])

                def fq(tau: float, c=c, mode=mode, z=z) -> float:
                    bb = lp.slide_v(mode, lp.R @ lp.at(mode, z, tau))
                    return float(bb @ c[:4] + c[4])

                tau = _first_root(fq, float(pts[p - 1]), float(F[p - 1, q]), float(pts[p]))
            if tau < best:
                best, which = tau, int(q)
        # a zero of e cuts the piece (|e| is not smooth there)
        e = lp.r - vals[:, 0]
        tol_e = _TOL * (abs(lp.r) + np.abs(vals[:, 0]))
        sgn = np.where(np.abs(e) > tol_e, np.sign(e), 0.0)
        idx = np.nonzero(sgn)[0]
        cut_e = math.inf
        for i0, i1 in zip(idx[:-1], idx[1:], strict=True):
            if sgn[i0] != sgn[i1]:
                def fe(tau: float, mode=mode, z=z) -> float:
                    return lp.r - float(lp.R[0] @ lp.at(mode, z, tau))
                if pts[i1] <= best:
                    cut_e = brentq(fe, float(pts[i0]), float(pts[i1]), xtol=1e-14,
                                   rtol=1e-15)
                break
        if not snap < cut_e < L - snap:   # a zero of e (next to) an end: no cut needed
            cut_e = math.inf
        if best < snap:       # an event (next to) the piece's start: switch there
            best = 0.0
        elif best > L - snap:  # (next to) its end: taken at the next step's start
            best = math.inf
        cut = min(best, cut_e)
        if cut >= L:
            cut = math.inf
        if not math.isfinite(cut):
            run.piece(mode, z, t0 + tau0, ops, vals)
            return mode, lp.fix(mode, ops.E[6] @ z), vals[7]
        if cut > 0.0:
            ops_c = lp.ops(mode, cut, cache=False)
            run.piece(mode, z, t0 + tau0, ops_c, lp.slide_v(mode, ops_c.P @ z))
            z = lp.fix(mode, ops_c.E[6] @ z)
            bounces = 0
        else:
            bounces += 1
            if bounces > _MAX_BOUNCES:
                raise RuntimeError(f"saturated loop: no consistent mode at t = "
                                   f"{t0 + tau0:.15g} s (mode {_name(mode)})")
        tau0 += cut
        b = lp.basis(mode, z)
        if cut == best:                  # a switching event (else only a zero of e)
            u_l, du_l = lp.u_du(mode, b)
            mode = lp.after(mode, names[which], b)
            z = lp.fix(mode, z)
            b = lp.basis(mode, z)
            u_r, du_r = lp.u_du(mode, b)
            run.switches.append((t0 + tau0, _name(mode)))
            if len(run.switches) > MAX_EVENTS:
                raise ParameterError(f"output_limits: more than {MAX_EVENTS} switching "
                                     "events (the loop chatters on its limits)")
            if off0 + tau0 - interval_nodes[-1][0] < snap:    # on the last node
                interval_nodes[-1][2], interval_nodes[-1][4] = u_r, du_r
            else:
                interval_nodes.append([off0 + tau0, u_l, u_r, du_l, du_r, _GENERATIONS])
    return mode, z, lp.basis(mode, z)


def _consistent(lp: _Loop, mode: Mode, z: np.ndarray) -> Mode:
    """The mode at a step's start, re-checked where the state jumped (t = 0; y with a
    feedthrough at the multiples of theta)."""
    for _ in range(_MAX_BOUNCES):
        b = lp.basis(mode, z)
        coef, names = lp.events(mode)
        ext = np.r_[b, 1.0]
        F = ext @ coef
        tol = _TOL * (np.abs(ext) @ np.abs(coef) + 1e-300)
        bad = np.nonzero(F < -tol)[0]
        if bad.size == 0:
            return mode
        mode = lp.classify(b) if mode[0] == _LIN else lp.after(mode, names[int(bad[0])], b)
    return lp.classify(lp.basis(mode, z))


def run_saturated(plant: Plant, pid: PID, implementation: Implementation, horizon: float,
                  r: float, d: float, step: float | None = None) -> SaturatedRun:
    """The event-driven simulation of the continuous limited loop (module docstring).

    The arguments are checked by the caller
    (:func:`optune.analysis.deployed.simulate_deployed`) but for what only this loop
    needs.

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        With a delay theta > 0.
    pid : PID
        Gains and setpoint weights; a derivative needs its filter (tf > 0).
    implementation : Implementation
        Continuous: its ``output_limits`` (None = unbounded), ``anti_windup`` and
        ``tracking_time`` are used.
    horizon : float
        End time in s.
    r, d : float
        The setpoint and load steps at t = 0 (one of them 0).
    step : float, optional
        The target step of the grid (:func:`optune.simulate`'s default when None).

    Returns
    -------
    SaturatedRun

    Raises
    ------
    ParameterError
        A plant without a delay, an ideal derivative (tf = 0 with kd != 0), more than
        :data:`MAX_STEPS` steps, or a loop that switches more than :data:`MAX_EVENTS`
        times.
    """
    theta = float(plant.theta)
    if not theta > 0.0:
        raise ParameterError("plant: the continuous loop with output limits needs a delay "
                             "theta > 0 (give a sample_time for a delay-free plant)")
    if pid.kd != 0.0 and not pid.tf > 0.0:
        raise ParameterError("derivative_filter: the continuous loop with output limits "
                             "needs a derivative filter tf > 0 (an ideal derivative's "
                             "impulse cannot be clipped)")
    lo, hi = implementation.output_limits or (-math.inf, math.inf)
    aw = implementation.anti_windup
    Tt: float | None = None
    if aw == "back_calculation" and pid.ki != 0.0:
        tt = implementation.tracking_time
        Tt = tracking_time_rule(pid) if tt == RULE else float(tt)
    lp = _Loop(plant, pid, lo, hi, aw, Tt, r, d)
    h = default_step(plant, horizon, step)
    filt = pid.kd != 0.0
    base = interval_nodes(theta, graded_scale(plant, pid.tf if filt else None, h), h)
    steps = math.ceil(horizon / theta - 1e-12) * (base.size - 1)
    if steps > MAX_STEPS:
        raise ParameterError(f"horizon: {horizon:g} is {steps} steps of the continuous "
                             f"limited loop, above {MAX_STEPS}; give a shorter horizon "
                             "(or a longer step)")
    run = _Run(lp)
    snap = _SNAP * theta
    z = np.zeros(lp.N)
    z[lp.i1] = 1.0
    mode = lp.classify(lp.basis((_LIN, 0), z))
    run.switches.append((0.0, _name(mode)))
    prev: np.ndarray | None = None   # rows: offset, u_l, u_r, du_l, du_r, generations left
    j = 0
    i0 = lp.i0
    # (an unstable loop without limits may overflow: NaN from there on, below)
    with np.errstate(over="ignore", invalid="ignore"):
        while j * theta < horizon * (1.0 - 1e-12):
            t_j = j * theta
            if prev is None:
                offs, life = base, np.full(base.size, math.inf)
                W = np.zeros((offs.size, 4))
            else:
                # the base nodes always, a switch's time for _GENERATIONS more intervals
                keep = prev[:, 5] >= 1.0
                offs, life = prev[keep, 0], prev[keep, 5] - 1.0
                W = prev[keep, 1:5].copy()
                W[:, :2] += d
            nodes: list[list[float]] = []
            for i in range(offs.size - 1):
                a, bnd = float(offs[i]), float(offs[i + 1])
                if t_j + a >= horizon * (1.0 - 1e-12):
                    break
                hstep = bnd - a
                z = z.copy()
                z[i0:i0 + 4] = _cubic(W[i, 1], W[i, 3], W[i + 1, 0], W[i + 1, 2], hstep)
                if i == 0 or lp.R[0, i0] != 0.0:
                    mode2 = _consistent(lp, mode, z)
                    if mode2 != mode:
                        mode = mode2
                        z = lp.fix(mode, z)
                        if t_j + a > 0.0:
                            run.switches.append((t_j + a, _name(mode)))
                b = lp.basis(mode, z)
                u_r, du_r = lp.u_du(mode, b)
                if i == 0:
                    nodes.append([0.0, u_r, u_r, du_r, du_r, life[0]])
                else:
                    nodes[-1][2], nodes[-1][4] = u_r, du_r
                end = min(hstep, horizon - (t_j + a))
                regular = end == hstep
                mode, z, b = _march_step(run, mode, z, t_j + a, end, regular, nodes, a,
                                         snap)
                u_l, du_l = lp.u_du(mode, b)
                nodes.append([bnd, u_l, u_l, du_l, du_l, life[i + 1]])
            prev = np.array(nodes)
            j += 1
    with np.errstate(over="ignore", invalid="ignore"):
        t, y, dy, u, v, ints, ext = run.finish()
    # an unstable loop without limits may leave the float range: NaN from there on
    # (as optune.simulate's Response)
    gone = np.logical_or.accumulate(~(np.isfinite(y) & np.isfinite(dy) & np.isfinite(u)))
    y, dy, u, v = (np.where(gone, np.nan, a) for a in (y, dy, u, v))
    # drop exact repeats (a node listed as the end of one step and the start of the next
    # with the same values)
    keep = np.r_[True, (np.diff(t) != 0.0) | (np.diff(y) != 0.0) | (np.diff(dy) != 0.0)
                 | (np.diff(u) != 0.0)]
    t = np.maximum.accumulate(t[keep])
    return SaturatedRun(t=t, y=y[keep], dy=dy[keep], u=u[keep], v=v[keep],
                        switches=tuple(run.switches), integrals=ints,
                        extremes=ext, Tt=Tt)
