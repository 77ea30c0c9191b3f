"""Time responses: the exact-delay simulator (the reference) and the Padé-model simulation.

Exact delay
-----------
The plant is G0(s) e^(-theta s) with G0 any proper rational plant in its realisation
(:meth:`realisation`): x' = A x + B w(t), y = C x + D w, w(t) = v(t - theta), v = u + d
(the delay at the plant input; the FOPTD is x' = (-x + k w)/tau, y = x). The PID state
(integral I, filter F) is driven by y. On every delay interval [j theta, (j+1) theta]
the delayed input v(t - theta) is already known from the previous interval, so the
delay-free part z = [x, I, F] (n + 2 states) is integrated *exactly* (matrix
exponential of an augmented system) for a cubic Hermite interpolant of v built from u
and du/dt at the nodes of the previous interval; y and dy/dt at the nodes follow from
C z (and D w, D dw/dt for a feedthrough). The node pattern inside an interval is the
same for every interval and graded (geometrically refined) near its start, where the
derivative filter's fast mode (time constant tf, possibly far below the step) and the
plant's fast modes are excited; the matrix exponential makes stiff modes harmless. The
only approximation is the Hermite interpolation, O(h^4) on smooth stretches; jumps of v
fall on interval ends and are kept as left and right limits. :data:`ACCURACY` states
the accuracy of the default grid.

Grids
-----
The grid's time scales are the plant's (:func:`~optune.model.plants.time_scales`; the
FOPTD's tau): the default uniform step resolves the fastest one and theta, the graded
nodes the filter (or the fastest plant time scale, if a step the caller chose is
coarser). The FOPTD's grid is the one it has always had.
:meth:`~optune.model.plants.Plant.default_horizon` scales with the plant (integrating loops
are slow: tens of theta).

One delay interval is one matrix product: its start state and the delayed input's
Hermite data at its nodes map to the states at every node through dense interval
operators, O(n^2) memory for n nodes per interval. Up to :data:`DENSE_INTERVAL_NODES`
nodes (an FOPTD up to theta/tau = 31.9 at the default step; fewer for a plant with more
states, at the same memory) that is how the interval is marched. A longer interval (a
delay far above the fastest time scale: theta/tau = 50, or a fast lag beside a long
delay) is cut into blocks of :data:`BLOCK_STEPS` steps with the same nodes and one-step
maps, each block a short interval with dense operators of its own (shared by blocks with
the same steps: the uniform ones all share one set), chained through their start states:
the same piecewise-exact discretisation (the two agree to rounding,
tests/analysis/test_simulation.py), in O(n) memory.

Work limits
-----------
Every simulator checks its work first (:func:`~optune.analysis.budget.check_work`, the
limit :data:`~optune.analysis.budget.MAX_SAMPLES`; see :mod:`optune.analysis.budget`).

Unstable loops
--------------
A response that grows past the float range is not an error: from its first non-finite
sample on, y, dy and u (and sensitivities) are NaN, without numpy warnings;
:mod:`optune.analysis.metrics` reports such a response as unbounded (inf).

Neutral loops: an ideal derivative (tf = 0), or a feedthrough D != 0
--------------------------------------------------------------------
With u containing -kd dy/dt and dy/dt containing C B u(t - theta) (x' = A x + B w;
k u(t - theta)/tau for the FOPTD), the loop is a *neutral* delay equation,
u(t) = ... + rho u(t - theta) with rho = -kd C B (-kd k/tau). A setpoint step with
c != 0 puts an impulse kd c delta(t) in u; after the delay it makes x jump by B kd c (y
by C B kd c, k kd c/tau for the FOPTD) at t = theta, whose derivative is again an
impulse in u, so y jumps at every multiple of theta, each time by rho times the
previous jump. These are the "recurrent jumps" of the paper's Case 2 (Fig. 7): they
decay only geometrically (|rho| = 0.478 for the paper's Z-N PID) and never smooth out,
because a neutral loop has no smoothing. For
a plant of relative degree >= 2 (C B = 0) y does not jump: rho = 0, the first arrival
of the impulse kinks y (dy/dt and u jump) and the loop is retarded from then on. A
derivative filter (tf > 0) makes the loop retarded: u stays bounded and y continuous,
and the jumps vanish. With |rho| >= 1 the neutral loop is unstable for any gains.

A biproper plant (deg num = deg den, y = C x + D w with D != 0) makes the loop neutral
for any PID: u reads y, which reads w = u(t - theta) + d directly, so u(t) = ... + rho
u(t - theta) with rho = -(kp + kd/tf) D (the loop's high-frequency gain; |rho| < 1 is
necessary for stability). Jumps of u (the setpoint kick) recur at the multiples of
theta, scaled by rho each time, and y jumps with them (by D times the jump of w); there
are no impulses. An ideal derivative with D != 0 is refused (its u would contain the
derivative of the jumps of u).

References
----------
.. [1] J. K. Hale, S. M. Verduyn Lunel, *Introduction to Functional Differential
       Equations*, Springer, 1993 (neutral equations, ch. 9).
.. [2] L. F. Shampine, P. Gahinet, "Delay-differential-algebraic equations in control
       theory", Appl. Numer. Math. 56 (2006) 574-588.
"""

from __future__ import annotations

import functools
import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ..errors import ParameterError
from ..model.controller import PID
from ..model.loop import pade_loop
from ..model.plants import Plant, is_plant
from ..model.realisation import Realisation
from ..spec import RESPONSES
from . import hermite
from .budget import (
    DENSE_INTERVAL_NODES,
    MAX_SAMPLES,
    SimulationSize,
    check_work,
    dense_interval,
    lti_step,
    predict_work,
    simulation_size,
)
from .grid import (
    BLOCK_STEPS,
    GRADED_SPAN,
    PLANT_TYPES,
    check_horizon,
    check_step,
    default_step,
    graded_scale,
    interval_nodes,
    real_number,
    uniform_count,
)

__all__ = ["ACCURACY", "Response", "steady_state", "steady_input", "GRADED_SPAN", "MAX_SAMPLES",
    "DENSE_INTERVAL_NODES", "BLOCK_STEPS", "SimulationSize", "simulation_size", "check_work",
    "simulate", "Sensitivity", "simulate_sensitivity", "LTI_BLOCK", "LTI_GROWTH_MAX",
    "simulate_pade"]

#: Accuracy of the default grid, verified by tests/analysis/test_simulation.py: halving every
#: step changes each step metric by < 0.1 % (or < 1e-4 absolute where it is near 0).
ACCURACY = "halving the step changes every metric by < 0.1 % (1e-4 absolute near 0)"


@dataclass(frozen=True)
class Response:
    """A simulated closed-loop response on a (possibly non-uniform) time grid.

    Attributes
    ----------
    t : ndarray
        Times in seconds, non-decreasing, from 0 to the horizon. A time listed twice
        carries the left and then the right limit of a jump (of dy, or with an ideal
        derivative of y and u) at a multiple of the delay.
    y, dy : ndarray
        Output and its time derivative (right limits at jumps).
    u : ndarray
        Controller output (right limits; impulses are listed in ``impulses``).
    r, d : float
        Setpoint and load-disturbance step sizes (applied at t = 0).
    y_final : float
        Steady-state output of the closed loop (from its DC gain).
    scenario : str
        "setpoint" or "disturbance".
    model : str
        "exact-delay" or "pade-N".
    impulses : tuple of (time, weight)
        Dirac impulses in u (ideal derivative with c != 0 only).
    k : float
        The plant gain ``plant.k``: the steady-state gain G0(0) of a stable plant (a load
        step d moves y by k d in open loop; u tends to y_final/k - d); for an integrating
        plant the velocity gain lim s G0(s) in 1/s (a load step d makes y ramp at k d per
        second in open loop; u tends to -d). :func:`steady_input` gives u's final value
        for either.

    Notes
    -----
    An unstable loop's response that leaves the float range is NaN (y, dy and u) from
    its first non-finite sample on; the samples before it are exact.
    """

    t: np.ndarray
    y: np.ndarray
    dy: np.ndarray
    u: np.ndarray
    r: float
    d: float
    y_final: float
    scenario: str
    model: str
    impulses: tuple[tuple[float, float], ...] = field(default=())
    k: float = 1.0

    @property
    def e(self) -> np.ndarray:
        """Control error r - y."""
        return self.r - self.y

    def y_at(self, times: np.ndarray) -> np.ndarray:
        """Output at arbitrary ``times`` (s) by cubic Hermite interpolation (y and dy/dt).

        Times outside [0, horizon] are clipped. At a jump the right limit is returned.
        """
        t = self.t
        x = np.clip(np.asarray(times, dtype=float), t[0], t[-1])
        i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, t.size - 2)
        h = t[i + 1] - t[i]
        safe = np.where(h > 0, h, 1.0)
        s = np.where(h > 0, (x - t[i]) / safe, 0.0)
        return hermite.cubic(self.y[i], self.y[i + 1], h * self.dy[i], h * self.dy[i + 1], s)


def _check_types(plant: Plant, pid: PID) -> None:
    if not is_plant(plant):
        raise ParameterError(f"plant: must be {PLANT_TYPES}, got {type(plant).__name__}")
    if not isinstance(pid, PID):
        raise ParameterError(f"pid: must be a PID, got {type(pid).__name__}")
    if pid.kd != 0.0 and pid.tf == 0.0 and float(_plant_data(plant)[0].D) != 0.0:
        raise ParameterError("tf: an ideal derivative (tf = 0) needs a strictly proper "
                             "plant (deg num < deg den); give a filter tf > 0 or N")


def _size(size: object) -> float:
    """A finite, non-zero step size (0 would be the trivial zero response)."""
    x = real_number(size)
    if x is None or not math.isfinite(x) or x == 0.0:
        raise ParameterError(f"size: must be a finite non-zero number, got {size!r}")
    return x


def _check(horizon: float, scenario: str) -> None:
    if not (horizon > 0.0 and math.isfinite(horizon)):
        raise ParameterError(f"horizon: must be a finite number > 0 s, got {horizon!r}")
    if scenario not in RESPONSES:
        raise ParameterError(f"scenario: must be one of {', '.join(RESPONSES)}, got {scenario!r}")


def steady_state(plant: Plant, pid: PID, scenario: str, size: float = 1.0) -> float:
    """Final value of y for a step of ``size`` in r (setpoint) or d (disturbance).

    From the DC gain of the loop (the delay does not change it; the value assumes a
    stable loop):

    * with integral action y -> r and a load disturbance is rejected completely, for
      every plant;
    * P or PD on a stable plant (steady-state gain k = G0(0)): y = k kp b r/(1 + k kp)
      after a setpoint step, k d/(1 + k kp) after a load step (NaN if 1 + k kp = 0);
    * P or PD on an integrating plant: the integrator stops only when its input
      w = u + d is 0, so u -> -d, and u = kp (b r - y) (the derivative terms vanish)
      gives y = b r after a setpoint step and y = d/kp after a load step, whatever the
      velocity gain k (NaN for kp = 0: the loop is open).
    """
    k, kp = plant.k, pid.kp
    if pid.ki != 0.0:
        return size if scenario == "setpoint" else 0.0
    if plant.integrating:
        if kp == 0.0:
            return math.nan
        return pid.b * size if scenario == "setpoint" else size / kp
    den = 1.0 + k * kp
    if den == 0.0:
        return math.nan
    return (k * kp * pid.b * size if scenario == "setpoint" else k * size) / den


def steady_input(plant: Plant, pid: PID, scenario: str, size: float = 1.0) -> float:
    """Final value of u for a step of ``size`` in r (setpoint) or d (disturbance).

    A stable plant ends at y = k (u + d), so u = y_final/k - d (:func:`steady_state`);
    an integrating plant ends only where its input w = u + d is 0, so u = -d (0 after a
    setpoint step), whatever the gains (NaN for P-only control with kp = 0).
    """
    y_final = steady_state(plant, pid, scenario, size)
    d = size if scenario == "disturbance" else 0.0
    if plant.integrating:
        return -d if math.isfinite(y_final) else math.nan
    return y_final / plant.k - d


# ----------------------------------------------------------------------------- grids
# (the nodes themselves: optune.analysis.grid)
def _hermite_propagators(
    A: np.ndarray, Bw: np.ndarray, Br: np.ndarray, hs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact one-step maps for z' = A z + Bw w(t) + Br r with cubic w on each step.

    Returns Phi (M, nz, nz), Gam (M, nz, 4) acting on [w0, h w0', w1, h w1'] and
    gr (M, nz) for r = 1.
    """
    nz = A.shape[0]
    # Hermite data -> [c0, c1, 2 c2, 6 c3] of w(s) = c0 + c1 s + c2 s^2 + c3 s^3, s in [0, 1]
    H = np.array(
        [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-6.0, -4.0, 6.0, -2.0],
         [12.0, 6.0, -12.0, 6.0]]
    )
    uniq, inv = np.unique(np.round(hs, 15), return_inverse=True)
    # one batched matrix exponential for every distinct step length
    M = np.zeros((uniq.size, nz + 5, nz + 5))
    M[:, :nz, :nz] = A[None] * uniq[:, None, None]
    M[:, :nz, nz] = Bw[None] * uniq[:, None]
    M[:, nz, nz + 1] = 1.0
    M[:, nz + 1, nz + 2] = 1.0
    M[:, nz + 2, nz + 3] = 1.0
    M[:, :nz, nz + 4] = Br[None] * uniq[:, None]
    E = sla.expm(M)
    Phi_u = E[:, :nz, :nz]
    Gam_u = E[:, :nz, nz : nz + 4] @ H
    gr_u = E[:, :nz, nz + 4]
    return Phi_u[inv], Gam_u[inv], gr_u[inv]


def _interval_maps(Phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear maps of one interval: Z = T0 z0 + T1 q for z_{i+1} = Phi_i z_i + q_i.

    Returns T0 ((M+1) nz, nz) and T1 ((M+1) nz, M nz); :func:`_interval_operators` folds
    the Hermite input maps into T1, so that a whole interval is one matrix product.
    """
    M, nz, _ = Phi.shape
    T0 = np.zeros(((M + 1) * nz, nz))
    T1 = np.zeros(((M + 1) * nz, M * nz))
    T0[:nz] = np.eye(nz)
    for i in range(M):
        rows = slice((i + 1) * nz, (i + 2) * nz)
        prev = slice(i * nz, (i + 1) * nz)
        T0[rows] = Phi[i] @ T0[prev]
        T1[rows, : i * nz] = Phi[i] @ T1[prev, : i * nz]
        T1[rows, i * nz : (i + 1) * nz] = np.eye(nz)
    return T0, T1


# ----------------------------------------------------------------------------- exact delay
@dataclass(frozen=True)
class _DelayLoop:
    """The gain-independent part of the exact-delay loop on one plant and grid.

    z = [x (the plant's n states), I, F] obeys z' = A z + Bw w(t) + Br r with w(t) =
    v(t - theta); the gains enter only through u = Cu z + Dr r + Ew w, so A, Bw, Br and
    every operator here depend on the plant, (theta, tf, c) and the grid, never on kp,
    ki or kd.

    One interval maps its start state z (nz = n + 2,) and the Hermite data W = [w; dw]
    of the delayed input at its nodes (2 (M+1),) to the states at its M+1 nodes,
    Z = T0 z + TW W + tr r (stacked node by node), and their derivatives,
    Z' = DT0 z + DTW W + dtr r. The output y = C x + D w and dy/dt = C x' + D dw at the
    nodes are the rows Ymap [z; W] + ytr r and DYmap [z; W] + dytr r; ``jump`` = B/T is
    the jump of x per unit impulse in w (the ideal derivative's kick).
    """

    sig: np.ndarray       # node offsets in [0, theta]
    T0: np.ndarray        # ((M+1) nz, nz)
    TW: np.ndarray        # ((M+1) nz, 2 (M+1))
    tr: np.ndarray        # ((M+1) nz,)
    DT0: np.ndarray
    DTW: np.ndarray
    dtr: np.ndarray
    Ymap: np.ndarray      # (M+1, nz + 2 (M+1))
    ytr: np.ndarray       # (M+1,)
    DYmap: np.ndarray
    dytr: np.ndarray
    jump: np.ndarray      # (n,)
    #: :func:`_output_rows` of the gains' derivatives (fixed for the loop: a polish
    #: differentiates by the same gains at every evaluation), by their output map
    rows: dict[bytes, tuple[np.ndarray, ...]] = field(default_factory=dict, compare=False,
                                                      repr=False)

    @property
    def nz(self) -> int:
        """States of the delay-free part (plant + integral + filter)."""
        return self.T0.shape[1]

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.T0, self.TW, self.tr, self.DT0, self.DTW, self.dtr,
                                      self.Ymap, self.DYmap)) \
            + sum(a.nbytes for r in self.rows.values() for a in r)


def _interval_operators(A: np.ndarray, Bw: np.ndarray, Br: np.ndarray, hs: np.ndarray,
                        Gam: np.ndarray, gr: np.ndarray, T0: np.ndarray, T1: np.ndarray
                        ) -> tuple[np.ndarray, ...]:
    """TW, tr, DT0, DTW, dtr of :class:`_DelayLoop` from the one-step maps."""
    M = hs.size
    n1 = M + 1
    nz = A.shape[0]
    idx = np.arange(M)
    # q_m = Gam_m [w_m, h_m dw_m, w_{m+1}, h_m dw_{m+1}] as matrices acting on w and dw
    Gw = np.zeros((M, nz, n1))
    Gdw = np.zeros((M, nz, n1))
    Gw[idx, :, idx] = Gam[:, :, 0]
    Gw[idx, :, idx + 1] = Gam[:, :, 2]
    Gdw[idx, :, idx] = Gam[:, :, 1] * hs[:, None]
    Gdw[idx, :, idx + 1] = Gam[:, :, 3] * hs[:, None]
    TW = np.hstack([T1 @ Gw.reshape(nz * M, n1), T1 @ Gdw.reshape(nz * M, n1)])
    tr = T1 @ gr.ravel()

    def deriv(X: np.ndarray) -> np.ndarray:  # z' = A z at every node
        return np.einsum("ij,mjk->mik", A, X.reshape(n1, nz, -1)).reshape(nz * n1, -1)

    bw = np.zeros((n1, nz, 2 * n1))
    bw[np.arange(n1), :, np.arange(n1)] = Bw[None, :]
    DTW = deriv(TW) + bw.reshape(nz * n1, 2 * n1)
    dtr = deriv(tr[:, None])[:, 0] + np.tile(Br, n1)
    return TW, tr, deriv(T0), DTW, dtr


def _output_maps(C: np.ndarray, T0: np.ndarray, TW: np.ndarray, tr: np.ndarray, n1: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """C x at the nodes of an interval as a map of s = [z; w; dw] (n1 rows) and its r
    column; with (DT0, DTW, dtr) in place of (T0, TW, tr), C x'. (:func:`_feedthrough`
    adds the D w and D dw of a biproper plant.)"""
    nz = T0.shape[1]
    n = C.size
    X = np.hstack([T0, TW]).reshape(n1, nz, -1)
    unit = np.nonzero(C)[0]
    if unit.size == 1 and C[unit[0]] == 1.0:
        j = int(unit[0])      # y = x_j: the rows themselves (the FOPTD's y = x, bit for bit)
        Y, ytr = X[:, j, :].copy(), tr[j::nz].copy()
    else:
        Y = np.tensordot(C, X[:, :n, :], axes=([0], [1]))
        ytr = tr.reshape(n1, nz)[:, :n] @ C
    return Y, ytr


def _feedthrough(Y: np.ndarray, D: float, col: int) -> np.ndarray:
    """Y with D added on the w (col = nz) or dw (col = nz + n1) entries of each node."""
    if D != 0.0:
        n1 = Y.shape[0]
        Y = Y.copy()
        Y[np.arange(n1), col + np.arange(n1)] += D
    return Y


def _grid_operators(A: np.ndarray, Bw: np.ndarray, Br: np.ndarray, C: np.ndarray, D: float,
                    sig: np.ndarray, hs: np.ndarray, n: int) -> _DelayLoop:
    """The dense operators of :class:`_DelayLoop` on the nodes ``sig`` (steps ``hs``) for
    z' = A z + Bw w + Br r, y = C x + D w (x the first ``n`` states)."""
    nz = A.shape[0]
    Phi, Gam, gr = _hermite_propagators(A, Bw, Br, hs)
    T0, T1 = _interval_maps(Phi)
    TW, tr, DT0, DTW, dtr = _interval_operators(A, Bw, Br, hs, Gam, gr, T0, T1)
    n1 = sig.size
    Ymap, ytr = _output_maps(C, T0, TW, tr, n1)
    DYmap, dytr = _output_maps(C, DT0, DTW, dtr, n1)
    return _DelayLoop(sig=sig, T0=T0, TW=TW, tr=tr, DT0=DT0, DTW=DTW, dtr=dtr,
                      Ymap=_feedthrough(Ymap, D, nz), ytr=ytr,
                      DYmap=_feedthrough(DYmap, D, nz + n1), dytr=dytr, jump=Bw[:n].copy())


#: Blocks the blocked march handles in one matrix product (its temporaries, ~100 bytes
#: per node and column, stay below ~30 MB however long the interval).
_CHUNK_BLOCKS = 1024


@dataclass(frozen=True)
class _BlockedLoop:
    """A long delay interval as a chain of blocks of :data:`BLOCK_STEPS` steps.

    The interval's nodes and the one-step maps are those of :class:`_DelayLoop`, but the
    interval is cut into blocks; each block is a short interval with dense operators of
    its own (a :class:`_DelayLoop` on its nodes, mapping its start state and the delayed
    input's Hermite data at its nodes to its nodes' states and outputs). Blocks with the
    same steps share one set of operators: the graded start of the interval gives a few
    distinct blocks, the uniform rest one. Within an interval the delayed input is
    known (the previous interval's u), so a march computes every block's response to
    it at once and chains only the blocks' start states (an nz x nz map per block):
    memory O(nodes) instead of O(nodes^2), the same piecewise-exact discretisation.

    The uniform steps share one propagator, of the uniform step theta/m (``np.linspace``
    gives them with errors of a few ulp of theta).
    """

    sig: np.ndarray                 # node offsets in [0, theta] (the interval's)
    parts: tuple[_DelayLoop, ...]   # operators of each distinct block
    kind: np.ndarray                # (blocks,) index into parts
    start: np.ndarray               # (blocks,) node index where each block starts
    jump: np.ndarray                # (n,)

    @property
    def nz(self) -> int:
        """States of the delay-free part (plant + integral + filter)."""
        return self.parts[0].nz

    @property
    def nbytes(self) -> int:
        return sum(p.nbytes for p in self.parts)


def _step_classes(hs: np.ndarray, uniform: float, theta: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Class of each step and each class's length: the uniform steps of
    :func:`interval_nodes` (``np.linspace`` gives them with rounding errors of a few ulp of
    theta) are one class of length ``uniform``; every other step is its own length."""
    is_u = np.abs(hs - uniform) <= 16.0 * np.finfo(float).eps * theta
    rest, inv = np.unique(hs[~is_u], return_inverse=True)
    ids = np.full(hs.size, rest.size, dtype=np.intp)
    ids[~is_u] = inv
    return ids, np.append(rest, uniform)


def _blocked_operators(A: np.ndarray, Bw: np.ndarray, Br: np.ndarray, C: np.ndarray, D: float,
                       sig: np.ndarray, n: int, uniform: float) -> _BlockedLoop:
    """:class:`_BlockedLoop` on the interval's nodes ``sig`` (uniform step ``uniform``)."""
    ids, rep = _step_classes(np.diff(sig), uniform, float(sig[-1]))
    parts: list[_DelayLoop] = []
    seen: dict[bytes, int] = {}
    kind, start = [], []
    for a in range(0, ids.size, BLOCK_STEPS):
        blk = ids[a:a + BLOCK_STEPS]
        p = seen.get(blk.tobytes())
        if p is None:
            p = seen[blk.tobytes()] = len(parts)
            hs = rep[blk]
            parts.append(_grid_operators(A, Bw, Br, C, D, np.concatenate([[0.0], np.cumsum(hs)]),
                                         hs, n))
        kind.append(p)
        start.append(a)
    return _BlockedLoop(sig=sig, parts=tuple(parts), kind=np.array(kind, dtype=np.intp),
                        start=np.array(start, dtype=np.intp), jump=Bw[:n].copy())


_LOOP_CACHE: OrderedDict[tuple[float, ...], _DelayLoop | _BlockedLoop] = OrderedDict()
_LOOP_CACHE_USED = 0    # bytes held by _LOOP_CACHE
#: The cache holds the propagators of the last few plants/grids, at most this many bytes
#: (a delay-dominant plant has hundreds of nodes per interval: TW alone is then MBs).
_LOOP_CACHE_BYTES = 64 * 2**20


@functools.lru_cache(maxsize=64)
def _plant_data(plant: Plant) -> tuple[Realisation, tuple[float, ...]]:
    """The plant's realisation and its numbers as a cache key (plants are frozen values;
    a tuner simulates one plant many times)."""
    real = plant.realisation()
    return real, (float(real.D), *real.A.ravel().tolist(), *real.B.tolist(),
                  *real.C.tolist(), *real.T.tolist())


def _loop_matrices(real: Realisation, tf: float, c: float, filt: bool
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A, Bw, Br of the delay-free part z' = A z + Bw w + Br r, z = [x, I, F]."""
    A_, B_, C_, T_ = real.A, real.B, real.C, real.T
    D_ = float(real.D)
    n = real.order
    nz = n + 2
    iI, iF = n, n + 1
    # z = [x, I, F]: x' = (A x + B w)/T, I' = r - y, F' = (c r - y - F)/tf, y = C x + D w
    A = np.zeros((nz, nz))
    Bw = np.zeros(nz)
    Br = np.zeros(nz)
    A[:n, :n] = A_ / T_[:, None]
    Bw[:n] = B_ / T_
    Br[iI] = 1.0
    A[iI, :n] = -C_
    if D_ != 0.0:
        Bw[iI] = -D_
    if filt:
        A[iF, :n] = -C_ / tf
        A[iF, iF] = -1.0 / tf
        Br[iF] = c / tf
        if D_ != 0.0:
            Bw[iF] = -D_ / tf
    else:
        A[iF, iF] = -1.0  # unused state, kept for a fixed shape
    return A, Bw, Br


def _delay_loop(plant: Plant, theta: float, tf: float, c: float, filt: bool, step: float
                ) -> _DelayLoop | _BlockedLoop:
    """Propagators of the delay-free part (cached: a tuner evaluates one plant many times):
    dense interval operators (:class:`_DelayLoop`) up to :data:`DENSE_INTERVAL_NODES`
    nodes per delay interval (fewer for a plant with more states, :func:`dense_interval`), blocks
    of :data:`BLOCK_STEPS` steps (:class:`_BlockedLoop`) beyond."""
    real, numbers_ = _plant_data(plant)
    key = (theta, tf if filt else -1.0, c if filt else 0.0, step, *numbers_)
    hit = _LOOP_CACHE.get(key)
    if hit is not None:
        _LOOP_CACHE.move_to_end(key)       # least recently used first out
        return hit
    C_, D_, n = real.C, float(real.D), real.order
    nz = n + 2
    A, Bw, Br = _loop_matrices(real, tf, c, filt)
    fast = graded_scale(plant, tf if filt else None, step)
    sig = interval_nodes(theta, fast, step)
    if dense_interval(sig.size, nz):
        out: _DelayLoop | _BlockedLoop = _grid_operators(A, Bw, Br, C_, D_, sig, np.diff(sig),
                                                         n)
    else:
        out = _blocked_operators(A, Bw, Br, C_, D_, sig, n, theta / uniform_count(theta, step))
    global _LOOP_CACHE_USED
    _LOOP_CACHE[key] = out
    _LOOP_CACHE_USED += out.nbytes
    while len(_LOOP_CACHE) > 1 and _LOOP_CACHE_USED > _LOOP_CACHE_BYTES:
        _LOOP_CACHE_USED -= _LOOP_CACHE.popitem(last=False)[1].nbytes
    return out


@dataclass(frozen=True, eq=False)
class _FilterSlopes:
    """d/d(tf) of the operators of a dense :class:`_DelayLoop` on its own (fixed) nodes:
    the same fields, each the derivative of the loop's at fixed start state, input data
    and r (``T0`` ((M+1) nz, nz), ``TW``, ``tr``, ``DT0``, ``DTW``, ``dtr``, ``Ymap``,
    ``ytr``, ``DYmap``, ``dytr``; the feedthrough D w does not move with tf)."""

    sig: np.ndarray
    T0: np.ndarray
    TW: np.ndarray
    tr: np.ndarray
    DT0: np.ndarray
    DTW: np.ndarray
    dtr: np.ndarray
    Ymap: np.ndarray
    ytr: np.ndarray
    DYmap: np.ndarray
    dytr: np.ndarray

    @property
    def nz(self) -> int:
        """States of the delay-free part (plant + integral + filter)."""
        return self.T0.shape[1]

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.T0, self.TW, self.tr, self.DT0, self.DTW, self.dtr,
                                      self.Ymap, self.DYmap))


def _filter_slopes(plant: Plant, L: _DelayLoop, theta: float, tf: float, c: float,
                   step: float) -> _FilterSlopes:
    """:class:`_FilterSlopes` of the dense loop ``L`` (cached beside it).

    The forward sensitivity zeta = dz/d(tf) of z' = A z + Bw w + Br r obeys
    zeta' = A zeta + A_tf z + Bw_tf w + Br_tf r (only the filter row F' = (c r - y - F)/tf
    depends on tf), so the augmented system [z; zeta] with [[A, 0], [A_tf, A]], marched
    by the same exact Hermite discretisation on the same nodes, gives the derivative of
    every operator of the discretised interval (the zeta rows of its operators)."""
    real, numbers_ = _plant_data(plant)
    key = (-math.inf, theta, tf, c, step, *numbers_)
    hit = _LOOP_CACHE.get(key)
    if isinstance(hit, _FilterSlopes):
        _LOOP_CACHE.move_to_end(key)
        return hit
    n = real.order
    nz = n + 2
    iF = n + 1
    C_, D_ = real.C, float(real.D)
    A, Bw, Br = _loop_matrices(real, tf, c, True)
    A2 = np.zeros((2 * nz, 2 * nz))
    A2[:nz, :nz] = A2[nz:, nz:] = A
    A2[nz + iF, :n] = C_ / tf**2             # d(-C/tf)/d tf
    A2[nz + iF, iF] = 1.0 / tf**2            # d(-1/tf)/d tf
    Bw2 = np.concatenate([Bw, np.zeros(nz)])
    Br2 = np.concatenate([Br, np.zeros(nz)])
    Br2[nz + iF] = -c / tf**2
    if D_ != 0.0:
        Bw2[nz + iF] = D_ / tf**2
    hs = np.diff(L.sig)
    n1 = L.sig.size
    Phi, Gam, gr = _hermite_propagators(A2, Bw2, Br2, hs)
    T0, T1 = _interval_maps(Phi)
    TW, tr, DT0, DTW, dtr = _interval_operators(A2, Bw2, Br2, hs, Gam, gr, T0, T1)

    def lower(X: np.ndarray, cols: slice | None = None) -> np.ndarray:
        """The zeta rows of every node (and, for T0, the z0 columns)."""
        Xn = X.reshape(n1, 2 * nz, -1)[:, nz:, :]
        if cols is not None:
            Xn = Xn[:, :, cols]
        return np.ascontiguousarray(Xn).reshape(n1 * nz, -1)

    z0 = slice(0, nz)
    dT0, dTW, dtr_ = lower(T0, z0), lower(TW), lower(tr[:, None])[:, 0]
    dDT0, dDTW, ddtr = lower(DT0, z0), lower(DTW), lower(dtr[:, None])[:, 0]
    Ymap, ytr = _output_maps(C_, dT0, dTW, dtr_, n1)
    DYmap, dytr = _output_maps(C_, dDT0, dDTW, ddtr, n1)
    out = _FilterSlopes(sig=L.sig, T0=dT0, TW=dTW, tr=dtr_, DT0=dDT0, DTW=dDTW, dtr=ddtr, Ymap=Ymap,
                        ytr=ytr, DYmap=DYmap, dytr=dytr)
    global _LOOP_CACHE_USED
    _LOOP_CACHE[key] = out  # type: ignore[assignment]
    _LOOP_CACHE_USED += out.nbytes
    while len(_LOOP_CACHE) > 1 and _LOOP_CACHE_USED > _LOOP_CACHE_BYTES:
        _LOOP_CACHE_USED -= _LOOP_CACHE.popitem(last=False)[1].nbytes
    return out


def _output_map(real: Realisation, pid: PID, filt: bool) -> tuple[np.ndarray, float, float]:
    """u = Cu z + Dr r + Ew w for the PID on z = [x, I, F] (Ew != 0 for an ideal
    derivative, -kd dy/dt = -kd C (A x + B w)/T, or a feedthrough D, y = C x + D w)."""
    kp, ki, kd, tf, b, c = pid.kp, pid.ki, pid.kd, pid.tf, pid.b, pid.c
    n = real.order
    C, D = real.C, float(real.D)
    Cu = np.zeros(n + 2)
    Cu[:n] = -kp * C
    Cu[n] = ki
    Dr = kp * b
    Ew = 0.0 if D == 0.0 else -kp * D
    if filt:
        Cu[:n] += -kd / tf * C
        Cu[n + 1] += -kd / tf
        Dr += kd * c / tf
        if D != 0.0:
            Ew += -kd / tf * D
    elif kd != 0.0:
        # (refused for D != 0 by _check_types); the FOPTD's kd/tau and -kd k/tau
        A, B, T = real.A, real.B, real.T
        for i in range(n):
            if C[i] == 0.0:
                continue
            for j in range(n):
                if A[i, j] != 0.0:
                    Cu[j] += -kd * C[i] * A[i, j] / T[i]
            if B[i] != 0.0:
                Ew += -kd * C[i] * B[i] / T[i]
    return Cu, Dr, Ew


def _output_rows(L: _DelayLoop | _FilterSlopes, cu: np.ndarray, dr: float, ew: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """u and du/dt at the nodes of an interval as maps of s = [z; W]: (U, ur, DU, dur)."""
    n1 = L.sig.size
    nz = L.nz
    dim = nz + 2 * n1

    def contract(X: np.ndarray) -> np.ndarray:  # cu . (nz-vector of each node)
        return np.tensordot(cu, X.reshape(n1, nz, -1), axes=([0], [1]))

    U = np.empty((n1, dim))
    U[:, :nz], U[:, nz:] = contract(L.T0), contract(L.TW)
    U[:, nz:nz + n1] += ew * np.eye(n1)
    DU = np.empty((n1, dim))
    DU[:, :nz], DU[:, nz:] = contract(L.DT0), contract(L.DTW)
    DU[:, nz + n1:] += ew * np.eye(n1)
    return U, contract(L.tr[:, None])[:, 0] + dr, DU, contract(L.dtr[:, None])[:, 0]


#: The sensitivity rows a dense loop keeps (:attr:`_DelayLoop.rows`), at most this many
#: bytes per gain: small and medium intervals, where rebuilding them is most of a
#: sensitivity run's cost beyond the march itself.
_ROWS_KEPT_BYTES = 8 * 2**20


def _gain_rows(L: _DelayLoop, cu: np.ndarray, dr: float, ew: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_output_rows` of a gain's derivative (cu, dr, ew), kept on ``L`` while it
    is small (the same numbers: computed once per loop, not once per run)."""
    key = np.concatenate([cu, [dr, ew]]).tobytes()
    hit = L.rows.get(key)
    if hit is not None:
        return hit  # type: ignore[return-value]
    out = _output_rows(L, cu, dr, ew)
    size = sum(a.nbytes for a in out)
    if size <= _ROWS_KEPT_BYTES:
        global _LOOP_CACHE_USED
        L.rows[key] = out
        if any(v is L for v in _LOOP_CACHE.values()):
            _LOOP_CACHE_USED += size
    return out


def _kicks(imp: float, rho: float, n_int: int, theta: float
           ) -> tuple[list[float], list[tuple[float, float]]]:
    """An ideal derivative's impulses: the weight arriving at the start of each delay
    interval (x jumps by B/T times it; 0 on the first) and u's impulses (time, weight).

    The impulse ``imp`` in v at (j-1) theta arrives at j theta: x jumps by B/T imp (y by
    C B/T imp) and u gets rho imp, rho the neutral coefficient of u(t) = ... + rho w(t)
    (0 for a relative degree >= 2)."""
    arrive = [0.0] * n_int
    impulses = [(0.0, imp)] if imp != 0.0 else []
    for j in range(1, n_int):
        if imp == 0.0:
            break
        arrive[j] = imp
        imp = rho * imp
        if abs(imp) > 1e-300:
            impulses.append((j * theta, imp))
    return arrive, impulses


def _march(L: _DelayLoop, n_int: int, theta: float, Cu: np.ndarray, Dr: float, Ew: float,
           r0: float, d0: float, dCu: np.ndarray | None = None, dDr: np.ndarray | None = None,
           dEw: np.ndarray | None = None, imp: float = 0.0, fs: _FilterSlopes | None = None):
    """Step the loop interval by interval; column 0 is the response, columns 1.. its
    derivatives with respect to the gains (``dCu`` (ng, nz), ``dDr``, ``dEw`` (ng,):
    derivatives of the output map; valid without impulses, i.e. a filtered or no
    derivative; dEw != 0 for a feedthrough D). With ``fs`` (the operators' slopes in
    tf) the last column is the derivative with respect to tf: its output-map row in
    ``dCu`` and, on every row of the recursion and of the outputs, the operators' own
    motion (fs times the response's state).

    The state of an interval is s = [z; w; dw]: the delay-free states at its start and
    the delayed input's Hermite data at its nodes (the previous interval's u and du/dt).
    For given gains one matrix S maps it to the next interval's, s+ = S s + c; y, dy/dt
    and u at every node follow from the stacked states in three matrix products.

    Returns t, Y, DY, U (columns as described) and the impulse list.
    """
    n1 = L.sig.size
    nz = L.nz
    n = nz - 2
    dim = nz + 2 * n1
    U, ur, DU, dur = _output_rows(L, Cu, Dr, Ew)
    S = np.empty((dim, dim))
    S[:nz, :nz], S[:nz, nz:] = L.T0[-nz:], L.TW[-nz:]
    S[nz:nz + n1], S[nz + n1:] = U, DU
    c = np.concatenate([L.tr[-nz:] * r0, ur * r0 + d0, dur * r0])
    ng = 0 if dCu is None else dCu.shape[0]
    nc = 1 + ng
    if ng:
        # d s+/d g_i = S ds/dg_i + R_i s + rc_i: R_i acts only on the w, dw rows
        dEw = np.zeros(ng) if dEw is None else dEw
        assert dCu is not None and dDr is not None  # ng > 0: the gains' derivatives given
        rows = [_gain_rows(L, dCu[i], float(dDr[i]), float(dEw[i])) for i in range(ng)]
        R = np.concatenate([np.vstack([Ui, DUi]) for Ui, _, DUi, _ in rows])  # (ng 2n1, dim)
        rc = np.stack([np.concatenate([uri, duri]) * r0 for _, uri, _, duri in rows], axis=1)
    if fs is not None:
        # d s+/d tf gains (dS/dtf) s + dc/dtf on every row: the interval maps move with tf
        Ut, urt, DUt, durt = _output_rows(fs, Cu, 0.0, 0.0)
        Rt = np.vstack([np.hstack([fs.T0[-nz:], fs.TW[-nz:]]), Ut, DUt])
        rct = np.concatenate([fs.tr[-nz:] * r0, urt * r0, durt * r0])
    states = np.empty((n_int, dim, nc))
    s = np.zeros((dim, nc))
    arrive, impulses = _kicks(imp, Ew, n_int, theta)
    for j in range(n_int):
        if arrive[j] != 0.0:
            s[:n, 0] += L.jump * arrive[j]
        states[j] = s
        new = S @ s
        new[:, 0] += c
        if ng:
            new[nz:, 1:] += (R @ s[:, 0]).reshape(ng, 2 * n1).T + rc
        if fs is not None:
            new[:, -1] += Rt @ s[:, 0] + rct
        s = new
    # outputs at every node of every interval from the interval's start state
    X = states.transpose(1, 0, 2).reshape(dim, n_int * nc)

    def nodes(Mx: np.ndarray) -> np.ndarray:  # (n1, n_int nc) -> (n_int n1, nc)
        return (Mx @ X).reshape(n1, n_int, nc).transpose(1, 0, 2).reshape(n_int * n1, nc)

    Y, DY, Uo = nodes(L.Ymap), nodes(L.DYmap), nodes(U)
    Y[:, 0] += np.tile(L.ytr, n_int) * r0
    DY[:, 0] += np.tile(L.dytr, n_int) * r0
    Uo[:, 0] += np.tile(ur, n_int) * r0
    if ng:
        v = states[:, :, 0].T                           # (dim, n_int)
        for i, (Ui, uri, _, _) in enumerate(rows):
            Uo[:, 1 + i] += (Ui @ v).T.ravel() + np.tile(uri * r0, n_int)
        if fs is not None:
            Y[:, -1] += (fs.Ymap @ v).T.ravel() + np.tile(fs.ytr, n_int) * r0
            DY[:, -1] += (fs.DYmap @ v).T.ravel() + np.tile(fs.dytr, n_int) * r0
            Uo[:, -1] += (Ut @ v).T.ravel() + np.tile(urt * r0, n_int)
    return _node_times(L.sig, n_int, theta), Y, DY, Uo, impulses


def _node_times(sig: np.ndarray, n_int: int, theta: float) -> np.ndarray:
    """The times of every node of ``n_int`` delay intervals with node offsets ``sig``."""
    t = np.arange(n_int)[:, None] * theta + sig[None, :]
    t[:, 0] = np.arange(n_int) * theta        # joints exactly equal to the next start
    t[:, -1] = (np.arange(n_int) + 1) * theta
    # j theta + sigma can lose one ulp against (j+1) theta: keep t non-decreasing
    return np.maximum.accumulate(t.ravel())


def _march_blocked(L: _BlockedLoop, n_int: int, theta: float, Cu: np.ndarray, Dr: float,
                   Ew: float, r0: float, d0: float, dCu: np.ndarray | None = None,
                   dDr: np.ndarray | None = None, dEw: np.ndarray | None = None,
                   imp: float = 0.0):
    """:func:`_march` on a :class:`_BlockedLoop`: the same recursion, block by block.

    On each interval the delayed input's Hermite data W = [w; dw] at the nodes is known
    (the previous interval's u and du/dt, plus d). Each block's end state is its
    operators' T0 (nz x nz) times its start state plus a known term from its share of W,
    so the blocks' start states follow in one short chain; then u, du/dt, y and dy/dt at
    every node of every block with the same operators come from one matrix product.
    """
    n1 = L.sig.size
    nz = L.nz
    n = nz - 2
    ng = 0 if dCu is None else dCu.shape[0]
    nc = 1 + ng
    dEw = np.zeros(ng) if dEw is None else dEw
    nb = L.kind.size
    groups = []
    for p, P in enumerate(L.parts):
        m1 = P.sig.size
        U, ur, DU, dur = _output_rows(P, Cu, Dr, Ew)
        out = np.vstack([U, DU, P.Ymap, P.DYmap])                # (4 m1, nz + 2 m1)
        out_r = np.concatenate([ur, dur, P.ytr, P.dytr]) * r0
        R = rc = None
        if ng:
            assert dCu is not None and dDr is not None  # the gains' derivatives given
            rows = [_output_rows(P, dCu[i], float(dDr[i]), float(dEw[i])) for i in range(ng)]
            R = np.concatenate([np.vstack([Ui, DUi]) for Ui, _, DUi, _ in rows])
            rc = np.stack([np.concatenate([uri, duri]) * r0 for _, uri, _, duri in rows],
                          axis=1)                                 # (2 m1, ng)
        # the blocks of p, in chunks (bounded temporaries on a very long interval)
        kp = np.nonzero(L.kind == p)[0]
        for ks in np.split(kp, range(_CHUNK_BLOCKS, kp.size, _CHUNK_BLOCKS)):
            nodes = L.start[ks][None, :] + np.arange(m1)[:, None]    # (m1, blocks)
            groups.append((ks, nodes, out, out_r, R, rc, P.TW[-nz:], P.tr[-nz:] * r0))
    T0e = np.stack([P.T0[-nz:] for P in L.parts])
    Y = np.empty((n_int, n1, nc))
    DY = np.empty((n_int, n1, nc))
    Uo = np.empty((n_int, n1, nc))
    z = np.zeros((nz, nc))
    w = np.zeros((n1, nc))
    dw = np.zeros((n1, nc))
    E = np.empty((nb, nz, nc))
    zs = np.empty((nb + 1, nz, nc))
    arrive, impulses = _kicks(imp, Ew, n_int, theta)
    for j in range(n_int):
        if arrive[j] != 0.0:
            z[:n, 0] += L.jump * arrive[j]
        for ks, nodes, _, _, _, _, TWe, tre in groups:
            W = np.concatenate([w[nodes], dw[nodes]])             # (2 m1, blocks, nc)
            e = (TWe @ W.reshape(W.shape[0], -1)).reshape(nz, ks.size, nc)
            e[:, :, 0] += tre[:, None]
            E[ks] = e.transpose(1, 0, 2)
        zs[0] = z
        for k in range(nb):
            zs[k + 1] = T0e[L.kind[k]] @ zs[k] + E[k]
        z = zs[nb].copy()
        du = np.empty((n1, nc))
        for ks, nodes, out, out_r, R, rc, _, _ in groups:
            m1 = nodes.shape[0]
            S = np.concatenate([zs[ks].transpose(1, 0, 2), w[nodes], dw[nodes]])  # [z; W]
            res = (out @ S.reshape(S.shape[0], -1)).reshape(4, m1, ks.size, nc)
            res[:, :, :, 0] += out_r.reshape(4, m1)[:, :, None]
            if ng:
                assert R is not None and rc is not None  # built for ng > 0 above
                res[:2, :, :, 1:] += (R @ S[:, :, 0]).reshape(ng, 2, m1, ks.size
                                                           ).transpose(1, 2, 3, 0) \
                    + rc.reshape(2, m1, 1, ng)
            # a block's end node is the next block's start: each block writes its nodes
            # but the last; the interval's last block writes that too
            for dst, o in ((Uo[j], res[0]), (du, res[1]), (Y[j], res[2]), (DY[j], res[3])):
                dst[nodes[:-1]] = o[:-1]
                if ks[-1] == nb - 1:
                    dst[n1 - 1] = o[-1, -1]
        w = Uo[j].copy()
        w[:, 0] += d0
        dw = du
    return (_node_times(L.sig, n_int, theta), Y.reshape(n_int * n1, nc),
            DY.reshape(n_int * n1, nc), Uo.reshape(n_int * n1, nc), impulses)


def simulate(
    plant: Plant,
    pid: PID,
    horizon: float | None = None,
    *,
    scenario: str = "setpoint",
    size: float = 1.0,
    step: float | None = None,
) -> Response:
    """Simulate the loop with the *exact* delay e^(-theta s) (the reference simulator).

    Parameters
    ----------
    plant : FOPTD, SOPTD, IPTD or RationalPlant
        Any plant G0(s) e^(-theta s) (its :meth:`realisation`).
    pid : PID
        Setpoint weights b, c act on the setpoint step; the disturbance enters at the
        plant input (before the delay). An ideal derivative (tf = 0) needs a strictly
        proper plant.
    horizon : float, optional
        End time in seconds, a finite real number > 0 (default :func:`default_horizon`).
    scenario : {"setpoint", "disturbance"}
        Unit (times ``size``) step in r or in the load disturbance d at t = 0.
    size : float
        Step size, finite and non-zero (negative flips the response; 0 is refused: its
        response is identically zero and its relative metrics undefined).
    step : float, optional
        Target uniform step in seconds, finite > 0 (default min(theta, T)/30 with T the
        plant's fastest time scale, tau for the FOPTD, at most max(horizon, theta)/400);
        the grid is refined further near each multiple of theta. Halve it to check
        convergence.

    Returns
    -------
    Response

    Raises
    ------
    ParameterError
        If an argument is not allowed (plant/pid type, horizon, scenario, size, step, an
        ideal derivative on a biproper plant), or if the simulation would exceed the work
        limits (:func:`check_work`).

    Notes
    -----
    See the module docstring for the method, its accuracy and the neutral cases (tf = 0,
    or a feedthrough D != 0).
    """
    _check_types(plant, pid)
    horizon = check_horizon(plant, horizon)
    _check(horizon, scenario)
    size, step = _size(size), check_step(step)
    theta = plant.theta
    r0 = size if scenario == "setpoint" else 0.0
    d0 = size if scenario == "disturbance" else 0.0
    y_final = steady_state(plant, pid, scenario, size)
    if theta == 0.0:
        return _simulate_lti(plant, pid, horizon, scenario, size, step, y_final)
    filt = pid.kd != 0.0 and pid.tf > 0.0
    predict_work(plant, pid, horizon, step, 0, None, check=True)
    t, Y, DY, U, impulses = _exact_run(plant, pid, horizon, r0, d0, step, filt)
    return Response(t=t, y=Y[:, 0], dy=DY[:, 0], u=U[:, 0], r=r0, d=d0, y_final=y_final,
                    scenario=scenario, model="exact-delay", impulses=tuple(impulses),
                    k=plant.k)


def _exact_run(plant: Plant, pid: PID, horizon: float, r0: float, d0: float,
               step: float | None, filt: bool, dCu: np.ndarray | None = None,
               dDr: np.ndarray | None = None, dEw: np.ndarray | None = None,
               with_tf: bool = False):
    """The exact-delay march of :func:`simulate` and :func:`simulate_sensitivity`, cut at
    the horizon: t, Y, DY, U (column 0 the response, then the sensitivities; with
    ``with_tf`` the last one is d/d(tf), its output-map row the last of ``dCu``) and the
    impulse list (an ideal derivative's kick; empty with a filter)."""
    theta = plant.theta
    real = _plant_data(plant)[0]
    step = default_step(plant, horizon, step)
    L = _delay_loop(plant, theta, pid.tf, pid.c, filt, step)
    fs = None
    if with_tf:
        if not isinstance(L, _DelayLoop) or not dense_interval(L.sig.size, 2 * L.nz):
            raise ParameterError(
                f"tf: its sensitivity needs a delay interval of at most the dense march's "
                f"size for twice the states ({L.sig.size} nodes of {L.nz} states here)")
        fs = _filter_slopes(plant, L, theta, pid.tf, pid.c, step)
    Cu, Dr, Ew = _output_map(real, pid, filt)
    imp = pid.kd * pid.c * r0 if (not filt and pid.kd != 0.0) else 0.0
    n_int = math.ceil(horizon / theta - 1e-12)
    # an unstable loop may leave the float range: that is expected here, and the
    # samples from there on are marked NaN (see Response)
    with np.errstate(over="ignore", invalid="ignore"):
        march = _march if isinstance(L, _DelayLoop) else _march_blocked
        # (the march is chosen by the type of L, which mypy does not pair)
        extra = {"fs": fs} if fs is not None else {}
        t, Y, DY, U, impulses = march(L, n_int, theta, Cu, Dr, Ew, r0, d0,  # type: ignore[arg-type]
                                      dCu=dCu, dDr=dDr, dEw=dEw, imp=imp, **extra)
        # interval joints appear twice: the left limit (end of interval j) then the right
        # limit (start of interval j+1); dy (and, for tf = 0, y and u) jump there.
        t, Y, DY, U = _cut(t, Y, DY, U, horizon)
    _mark_diverged(Y, DY, U)
    return t, Y, DY, U, impulses


def _mark_diverged(*arrays: np.ndarray) -> None:
    """In place: NaN in every column of ``arrays`` (same shape, 1-D or 2-D) from its first
    non-finite entry on (an unstable response that overflowed the float range)."""
    bad = ~np.isfinite(arrays[0])
    for a in arrays[1:]:
        bad |= ~np.isfinite(a)
    if bad.any():
        bad = np.logical_or.accumulate(bad, axis=0)
        for a in arrays:
            a[bad] = np.nan


@dataclass(frozen=True)
class Sensitivity:
    """Derivatives of an exact-delay response with respect to the gains.

    Attributes
    ----------
    gains : tuple of str
        The gains differentiated, in column order (a subset of "kp", "ki", "kd").
    dy, ddy, du : ndarray
        (len(t), len(gains)) derivatives of y, dy/dt and u at the response's nodes.
    dy_final : ndarray
        (len(gains),) derivatives of the steady-state output.
    """

    gains: tuple[str, ...]
    dy: np.ndarray
    ddy: np.ndarray
    du: np.ndarray
    dy_final: np.ndarray


def simulate_sensitivity(
    plant: Plant,
    pid: PID,
    gains: tuple[str, ...],
    horizon: float | None = None,
    *,
    scenario: str = "setpoint",
    size: float = 1.0,
    step: float | None = None,
    filter_n: float | None = None,
) -> tuple[Response, Sensitivity]:
    """:func:`simulate` plus the exact derivatives of y, dy/dt and u with respect to ``gains``.

    The gains enter the loop only through the controller's output map, so the
    derivatives obey the same interval recursion as the response (forward
    sensitivities, one extra column per gain, the same propagators): they are the exact
    derivatives of the discretised response, at about the cost of one more simulation.
    ``tf`` is held fixed; a derivative needs tf > 0 (a filtered derivative) and a delay.
    Any plant class (a feedthrough D adds the gains' share of the direct path u -> y -> u
    to the recursion).

    ``"tf"`` among ``gains`` asks for the derivative with respect to the filter time
    itself (kp, ki, kd fixed). tf also moves the loop's matrix (the filter's pole -1/tf),
    so its column is the forward sensitivity of the augmented system [z; dz/dtf] (twice
    the states, :func:`_filter_slopes`) on the nodes of the given tf: the exact
    derivative of the discretised response on that (fixed) grid, at the cost of about
    three simulations (the grid's graded nodes scale with tf; a finite difference in tf
    also sees them move, unless the step is below tf). ``filter_n`` = N (tf = kd/(N kp),
    the pid's tf) makes the kp and kd columns total derivatives along that filter, by
    the chain rule: d/dkp + (dtf/dkp) d/dtf with dtf/dkp = -tf/kp, d/dkd + (tf/kd) d/dtf.
    Either needs a dense delay interval for twice the states
    (:func:`~optune.analysis.budget.dense_interval`).

    Raises
    ------
    ParameterError
        For theta = 0, an ideal derivative (tf = 0 with kd in ``gains`` or kd != 0), an
        unknown gain name, an argument :func:`simulate` refuses, or a simulation above
        the work limits (:func:`check_work` with ``n_gains=len(gains)``); with ``"tf"`` or
        ``filter_n``: no filter (tf = 0), kd = 0 or a pid whose tf is not kd/(N kp) (for
        ``filter_n``), a delay interval too long for the dense march.
    """
    _check_types(plant, pid)
    horizon = check_horizon(plant, horizon)
    _check(horizon, scenario)
    size, step = _size(size), check_step(step)
    bad = [g for g in gains if g not in ("kp", "ki", "kd", "tf")]
    if bad or len(set(gains)) != len(gains):
        raise ParameterError(f"gains: must be distinct names among kp, ki, kd, tf, got "
                             f"{gains!r}")
    if plant.theta == 0.0:
        raise ParameterError("plant: sensitivities need a delay theta > 0")
    filt = pid.tf > 0.0
    if not filt and (pid.kd != 0.0 or "kd" in gains):
        raise ParameterError("pid: sensitivities need a filtered derivative (tf > 0)")
    if "tf" in gains or filter_n is not None:
        return _sensitivity_with_tf(plant, pid, tuple(gains), horizon, scenario, size, step,
                                    filter_n)
    k = plant.k
    r0 = size if scenario == "setpoint" else 0.0
    d0 = size if scenario == "disturbance" else 0.0
    real = _plant_data(plant)[0]
    nz = real.order + 2
    C, D = real.C, float(real.D)
    # derivatives of (Cu, Dr, Ew) of _output_map with respect to each gain
    rows = {"kp": (np.concatenate([-C, [0.0, 0.0]]), pid.b, -D),
            "ki": (np.concatenate([np.zeros(real.order), [1.0, 0.0]]), 0.0, 0.0),
            "kd": ((np.concatenate([-C, [0.0, -1.0]]) / pid.tf, pid.c / pid.tf,
                    -D / pid.tf) if filt else (np.zeros(nz), 0.0, 0.0))}
    dCu = np.array([rows[g][0] for g in gains]).reshape(len(gains), nz)
    dDr = np.array([rows[g][1] for g in gains], dtype=float)
    dEw = np.array([rows[g][2] for g in gains], dtype=float)
    predict_work(plant, pid, horizon, step, len(gains), None, check=True)
    t, Y, DY, U, _ = _exact_run(plant, pid, horizon, r0, d0, step, filt, dCu, dDr, dEw)
    y_final = steady_state(plant, pid, scenario, size)
    dyf = _final_slopes(plant, pid, gains, scenario, size)
    resp = Response(t=t, y=Y[:, 0], dy=DY[:, 0], u=U[:, 0], r=r0, d=d0, y_final=y_final,
                    scenario=scenario, model="exact-delay", k=k)
    return resp, Sensitivity(gains=tuple(gains), dy=Y[:, 1:], ddy=DY[:, 1:], du=U[:, 1:],
                             dy_final=dyf)


def _final_slopes(plant: Plant, pid: PID, gains: tuple[str, ...], scenario: str,
                  size: float) -> np.ndarray:
    """d y_final/d(gain) of :func:`steady_state` (only kp moves it, without integral
    action; tf never)."""
    k = plant.k
    dyf = np.zeros(len(gains))
    if pid.ki == 0.0 and "kp" in gains:
        if plant.integrating:   # y_final = b r (independent of kp) or d/kp
            dyf[gains.index("kp")] = 0.0 if scenario == "setpoint" else -size / pid.kp**2
        else:
            den = 1.0 + k * pid.kp
            dyf[gains.index("kp")] = (k * pid.b * size / den**2 if scenario == "setpoint"
                                      else -k * k * size / den**2)
    return dyf


def _sensitivity_with_tf(plant: Plant, pid: PID, gains: tuple[str, ...], horizon: float,
                         scenario: str, size: float, step: float | None,
                         filter_n: float | None) -> tuple[Response, Sensitivity]:
    """:func:`simulate_sensitivity` with a tf column (``"tf"`` in ``gains``, or the chain
    rule of ``filter_n``); arguments checked by the caller."""
    kp, kd, tf = pid.kp, pid.kd, pid.tf
    if not (tf > 0.0 and kd != 0.0):
        raise ParameterError(f"pid: a sensitivity in tf needs a filtered derivative (tf > 0, "
                             f"kd != 0), got kd = {kd:g}, tf = {tf:g}")
    if filter_n is not None:
        N = real_number(filter_n)
        if N is None or not (math.isfinite(N) and N > 0.0) or kp == 0.0 \
                or not math.isclose(tf, kd / (N * kp), rel_tol=1e-12):
            raise ParameterError(f"filter_n: must be N > 0 with the pid's tf = kd/(N kp), got "
                                 f"N = {filter_n!r}, tf = {tf:g}, kd/kp = {kd / kp if kp else 0:g}")
    base = tuple(g for g in gains if g != "tf")
    real = _plant_data(plant)[0]
    nz = real.order + 2
    C, D = real.C, float(real.D)
    r0 = size if scenario == "setpoint" else 0.0
    d0 = size if scenario == "disturbance" else 0.0
    # rows of the gains (as simulate_sensitivity's), then tf's: d(Cu, Dr, Ew)/d(tf) of
    # the filtered derivative's -kd/tf (C x + F), kd c/tf r and -kd/tf D w
    rows = {"kp": (np.concatenate([-C, [0.0, 0.0]]), pid.b, -D),
            "ki": (np.concatenate([np.zeros(real.order), [1.0, 0.0]]), 0.0, 0.0),
            "kd": (np.concatenate([-C, [0.0, -1.0]]) / tf, pid.c / tf, -D / tf),
            "tf": (np.concatenate([C, [0.0, 1.0]]) * (kd / tf**2), -kd * pid.c / tf**2,
                   kd * D / tf**2)}
    cols = (*base, "tf")
    dCu = np.array([rows[g][0] for g in cols]).reshape(len(cols), nz)
    dDr = np.array([rows[g][1] for g in cols], dtype=float)
    dEw = np.array([rows[g][2] for g in cols], dtype=float)
    predict_work(plant, pid, horizon, step, len(cols), None, check=True)
    t, Y, DY, U, _ = _exact_run(plant, pid, horizon, r0, d0, step, True, dCu, dDr, dEw,
                                with_tf=True)
    dy, ddy, du = Y[:, 1:], DY[:, 1:], U[:, 1:]
    dyf = _final_slopes(plant, pid, cols, scenario, size)
    if filter_n is not None:
        # total derivatives along tf = kd/(N kp): the tf column times dtf/dkp, dtf/dkd
        slope = {"kp": -tf / kp, "kd": tf / kd}
        for i, g in enumerate(base):
            if g in slope:
                dy[:, i] = dy[:, i] + slope[g] * dy[:, -1]
                ddy[:, i] = ddy[:, i] + slope[g] * ddy[:, -1]
                du[:, i] = du[:, i] + slope[g] * du[:, -1]
    keep = [cols.index(g) for g in gains]
    resp = Response(t=t, y=Y[:, 0], dy=DY[:, 0], u=U[:, 0], r=r0, d=d0,
                    y_final=steady_state(plant, pid, scenario, size), scenario=scenario,
                    model="exact-delay", k=plant.k)
    return resp, Sensitivity(gains=tuple(gains), dy=dy[:, keep], ddy=ddy[:, keep],
                             du=du[:, keep], dy_final=dyf[keep])


def _cut(t: np.ndarray, y: np.ndarray, dy: np.ndarray, u: np.ndarray, horizon: float):
    """Truncate at the horizon, adding an end node by Hermite (y) / linear (u) interpolation.

    ``y``, ``dy`` and ``u`` may carry trailing columns (sensitivities).
    """
    n = int(np.searchsorted(t, horizon, side="right"))
    if n >= t.size or abs(t[n - 1] - horizon) <= 1e-12 * max(1.0, horizon):
        return t[:n], y[:n], dy[:n], u[:n]
    a, b = n - 1, n
    h = t[b] - t[a]
    s = (horizon - t[a]) / h
    ye = hermite.cubic(y[a], y[b], h * dy[a], h * dy[b], s)
    dye = dy[a] + s * (dy[b] - dy[a])
    ue = u[a] + s * (u[b] - u[a])
    return (np.append(t[:n], horizon), np.concatenate([y[:n], [ye]]),
            np.concatenate([dy[:n], [dye]]), np.concatenate([u[:n], [ue]]))


#: Steps per block of the blocked LTI recursion, and the largest ||Phi^j||_F (j <= block)
#: for which it is used (see :func:`_lti_response`).
LTI_BLOCK = 32
LTI_GROWTH_MAX = 100.0


def _expm_schur(M: np.ndarray) -> np.ndarray:
    """e^M of a real matrix through its complex Schur form, M = Q T Q^H.

    Q is unitary, so the similarity amplifies no error, and scipy's expm of the
    triangular T recomputes its diagonal and first superdiagonal exactly (Al-Mohy &
    Higham 2009). On the strongly non-normal loop matrices of high Padé orders this is
    far more accurate than expm(M) itself (issue 24: e^(A h) of the Padé(12) loop with
    a PI, ||A h|| ~ 440: element errors 4e-9 -> 2e-9 and y 4.2e-6 -> 5e-8 against a
    50-digit mpmath reference; with tf = 0.01 y 3e-4 -> 1.6e-6).
    """
    T, Q = sla.schur(M.astype(complex), output="complex")
    return (Q @ sla.expm(T) @ Q.conj().T).real


def _lti_response(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact step response (constant input vector B) of z' = A z + B, z(0) = 0 on a uniform t.

    Returns the states Z (len(t), nz) and their derivatives.

    With Phi = e^(A h) and g the step's input term, z_(i+1) = Phi z_i + g. Step by step
    that is a Python loop; in blocks of m = :data:`LTI_BLOCK` steps it is
    z_(bm+j) = z_j + Phi^j z_(bm) (z_j the first block's response from rest), one
    matrix product per block. The blocks are used only where the powers show little
    transient growth (max ||Phi^j||_F <= :data:`LTI_GROWTH_MAX`): there they agree
    with the step-by-step recursion to about 1e-13 (tests/analysis/test_simulation.py); a
    strongly non-normal Phi (high Padé orders, unstable loops) would amplify rounding
    in the powers (1e-2 lost on a Padé(12) loop), so it is stepped one step at a time.
    """
    nz = A.shape[0]
    h = t[1] - t[0]
    M = np.zeros((nz + 1, nz + 1))
    M[:nz, :nz] = A * h
    M[:nz, nz] = B * h
    E = _expm_schur(M)
    Phi, g = E[:nz, :nz], E[:nz, nz]
    n = t.size
    Z = np.zeros((n, nz))
    m = min(LTI_BLOCK, n - 1)
    powers = np.empty((m + 1, nz, nz))
    powers[0] = np.eye(nz)
    for j in range(1, m + 1):
        powers[j] = Phi @ powers[j - 1]
    blocked = m >= 2 and float(np.sqrt(np.max(np.sum(powers**2, axis=(1, 2))))) \
        <= LTI_GROWTH_MAX
    z = np.zeros(nz)
    for i in range(1, (m + 1) if blocked else n):
        z = Phi @ z + g
        Z[i] = z
    if blocked:
        first, z_m, phi_m = Z[:m].copy(), Z[m].copy(), powers[m]
        for i0 in range(m, n, m):
            k = min(m, n - i0)
            zb = Z[i0]
            Z[i0:i0 + k] = first[:k] + powers[:k] @ zb
            if i0 + m < n:
                Z[i0 + m] = z_m + phi_m @ zb
    return Z, Z @ A.T + B


def _simulate_lti(plant, pid, horizon, scenario, size, step, y_final) -> Response:
    """theta = 0: the loop is LTI; exact discretisation on a uniform grid."""
    loop = pade_loop(plant, pid, 1)
    return _loop_response(loop, horizon, scenario, size, step, y_final, "exact-delay",
                          plant, pid)


def _loop_response(loop, horizon, scenario, size, step, y_final, model, plant, pid) -> Response:
    """The LTI ``loop`` on a uniform grid (:func:`lti_step`), checked against the limits."""
    j = 0 if scenario == "setpoint" else 1
    predict_work(plant, pid, horizon, step, 0, 1, A=loop.A, check=True)
    step = lti_step(plant, pid, loop.A, horizon, step)
    n = max(int(math.ceil(horizon / step)), 10)
    t = np.linspace(0.0, horizon, n + 1)
    Bv = loop.B[:, j] * size
    with np.errstate(over="ignore", invalid="ignore"):  # unstable loops: see Response
        Z, dZ = _lti_response(loop.A, Bv, loop.C, loop.D, t)
        y = Z @ loop.C[0] + loop.D[0, j] * size
        dy = dZ @ loop.C[0]
        u = Z @ loop.C[1] + loop.D[1, j] * size
    _mark_diverged(y, dy, u)
    r0 = size if scenario == "setpoint" else 0.0
    d0 = size if scenario == "disturbance" else 0.0
    impulses: tuple[tuple[float, float], ...] = ()
    if pid.kd != 0.0 and pid.tf == 0.0 and pid.c != 0.0 and scenario == "setpoint":
        impulses = ((0.0, pid.kd * pid.c * size),)
    return Response(t=t, y=y, dy=dy, u=u, r=r0, d=d0, y_final=y_final, scenario=scenario,
                    model=model, impulses=impulses, k=plant.k)


def simulate_pade(
    plant: Plant,
    pid: PID,
    order: int = 1,
    horizon: float | None = None,
    *,
    scenario: str = "setpoint",
    size: float = 1.0,
    step: float | None = None,
) -> Response:
    """Simulate the Padé(order) loop (an LTI system) exactly on a uniform grid.

    This is the *model* the paper (Case 1) and the tuner use, not the real plant.
    Arguments as :func:`simulate`; ``order`` is 1..12.

    The default step resolves min(T, theta)/30 (T the plant's fastest time scale) and a
    derivative filter tf down to T/3000, and down to horizon/(MAX_SAMPLES - 1) at most:
    a filter faster than that on a long horizon is not resolved further (the samples
    are still those of the exact discretisation; the kick's peak is the sample at
    t = 0), so the default grid is refused only when the plant's time scales alone need
    more than :data:`MAX_SAMPLES` samples.

    Raises
    ------
    ParameterError
        If an argument is not allowed, or if the grid would have more than
        :data:`MAX_SAMPLES` samples (:func:`check_work` with ``pade_order=order``).
    """
    _check_types(plant, pid)
    horizon = check_horizon(plant, horizon)
    _check(horizon, scenario)
    size, step = _size(size), check_step(step)
    loop = pade_loop(plant, pid, order)
    y_final = steady_state(plant, pid, scenario, size)
    model = f"pade-{order}" if plant.theta > 0 else "exact-delay"
    return _loop_response(loop, horizon, scenario, size, step, y_final, model, plant, pid)
