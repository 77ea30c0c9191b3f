"""Candidates and the choice among them: every controller the tuner may return (IPOPT
outcomes, baselines, detuned baselines, polished points), the exact-delay polish of the
most promising, and the pick of the best verified one.

A candidate is verified with :func:`verify_candidate`: one whose exact-delay loop cannot
be evaluated (a neutral loop) fails as a candidate, it is never bad input. Under a
settling- or rise-time limit a candidate that fails only that limit is stepped back from
the jump (:func:`timed_backoff`) before the pick."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..analysis.verification import RELATIVE_TOL, Verification, verify
from ..errors import ParameterError
from ..model.controller import PID, Structure
from ..model.plants import Plant
from ..spec import CONSTRAINTS, TuneSpec
from .exact_polish import PolishResult, feedthrough_row, polish
from .feedthrough import FEEDTHROUGH_MAX
from .result import StartOutcome
from .scaling import Scaling, derivative_time_max, normalised_bounds

__all__ = ["POLISH_STARTS", "POLISH_DISTINCT", "EDGE_BISECTIONS", "DETUNE_FACTORS", "TIMED",
    "BACKOFF_STEPS", "BACKOFF_TRIES", "fails_only_timed", "timed_backoff",
    "clip_to_bounds", "baseline_candidates", "detuned_candidates", "distance", "group",
    "polish_candidate", "Candidate", "best_outcome", "select", "edge_search",
    "verify_candidate", "kd_zero_face"]

POLISH_STARTS = 2          # polish starts: the model's best point and/or the best feasible


POLISH_DISTINCT = 0.02     # polish starts differ from each other (and polished points) by this


EDGE_BISECTIONS = 8         # bisections towards the start after a polish that restored feasibility


DETUNE_FACTORS = tuple(0.8**j for j in range(1, 11))  # rules detuned when nothing verifies


#: Constraints timed by a crossing (t_s: the last exit from the band; t_r: 10 % and 90 %):
#: discontinuous in the gains where a peak touches the band edge or the threshold.
TIMED: tuple[str, ...] = tuple(c.key for c in CONSTRAINTS if c.timed)
#: Step sizes of :func:`timed_backoff` (relative gain change, or fraction of the way to a
#: reference), smallest first.
BACKOFF_STEPS = (1e-4, 1e-3, 1e-2, 1e-1)
#: Candidates failing only a timed constraint that :func:`select` tries to step back.
BACKOFF_TRIES = 2


def verify_candidate(plant: Plant, pid: PID, spec: TuneSpec
                     ) -> tuple[Verification | None, str]:
    """:func:`~optune.analysis.verification.verify` of a controller the tuner produced:
    (its verification, "") or, where the exact-delay loop cannot even be evaluated
    (``verify`` raises ParameterError: e.g. a biproper plant's neutral loop with
    |L(j inf)| >= 1), (None, the reason). Gains the tuner chose are never bad input:
    such a candidate fails."""
    try:
        return verify(plant, pid, spec), ""
    except ParameterError as exc:
        return None, str(exc)


def clip_to_bounds(spec: TuneSpec, pid: PID) -> PID:
    """``pid`` with each gain clipped into ``spec.gain_bounds`` (plant units)."""
    if not spec.gain_bounds:
        return pid
    g = {"kp": pid.kp, "ki": pid.ki, "kd": pid.kd}
    for n in spec.gain_names:
        if n in spec.gain_bounds:
            lo, hi = spec.gain_bounds[n]
            g[n] = min(max(g[n], lo), hi)
    return spec.pid_from(g["kp"], g["ki"], g["kd"])


def baseline_candidates(plant: Plant, spec: TuneSpec,
                         base_vers: Sequence[tuple[str, PID, Verification]]
                         ) -> list[Candidate]:
    """The baselines as answers the tuner may return.

    A rule whose gains leave ``spec.gain_bounds`` is not an admissible answer as it
    is: its gains clipped into the bounds are verified and take its place (named so).
    """
    out = []
    for name, pid, ver in base_vers:
        clipped = clip_to_bounds(spec, pid)
        if clipped != pid:
            ver_c, _ = verify_candidate(plant, clipped, spec)
            if ver_c is None:
                continue
            name, pid, ver = f"{name} clipped to gain_bounds", clipped, ver_c
        out.append(Candidate(f"baseline {name}", pid, ver.objective, ver.feasible,
                              "not an IPOPT result", 0, verification=ver))
    return out


def detuned_candidates(plant: Plant, spec: TuneSpec,
                        base_vers: Sequence[tuple[str, PID, Verification]]
                        ) -> list[Candidate]:
    """For each rule, its gains times the largest of :data:`DETUNE_FACTORS` that verifies
    (clipped into ``spec.gain_bounds``), as a candidate answer."""
    out = []
    for name, pid, _ in base_vers:
        for f in DETUNE_FACTORS:
            cand = clip_to_bounds(spec, spec.pid_from(f * pid.kp, f * pid.ki, f * pid.kd))
            ver, _ = verify_candidate(plant, cand, spec)
            if ver is not None and ver.feasible:
                out.append(Candidate(f"baseline {name} x{f:.3g}", cand, ver.objective, True,
                                      "not an IPOPT result", 0, verification=ver))
                break
    return out


def distance(a: PID, b: PID) -> float:
    """Largest relative difference of the gains (0 = same controller)."""
    out = 0.0
    for x, y in ((a.kp, b.kp), (a.ki, b.ki), (a.kd, b.kd)):
        scale = max(abs(x), abs(y), 1e-12)
        out = max(out, abs(x - y) / scale)
    return out


def group(name: str) -> str:
    return name.split("[", 1)[0]


def polish_candidate(plant: Plant, pid0: PID, spec: TuneSpec, J0: float) -> PolishResult | None:
    """:func:`optune.tuning.exact_polish.polish` with the tuner's gain bounds (plant units).

    A start without derivative action (kd = 0, a PI rule's) under tf = kd/(N kp) on a
    biproper plant is polished on that face, kd = 0, as a P or PI (:func:`kd_zero_face`)
    when its kp is above what kd > 0 allows: there |L(j inf)| is kp D, but (1 + N) kp D
    the moment kd leaves 0, so the face holds controllers no kd > 0 reaches.
    """
    sc = Scaling.of(plant)
    lo_n, hi_n = normalised_bounds(plant, spec, sc)
    st = spec.structure
    fac = np.array([1.0] + ([sc.Ts] if st.has_i else []) + ([1.0 / sc.Ts] if st.has_d else []))
    lower, upper = lo_n / (abs(sc.gain) * fac), hi_n / (abs(sc.gain) * fac)
    td_max = derivative_time_max(plant, sc)
    face = kd_zero_face(plant, pid0, spec)
    if face is None:
        return polish(plant, pid0, spec, J0, lower=lower, upper=upper, td_max=td_max,
                      relative_tol=RELATIVE_TOL)
    m = len(face.gain_names)
    pol = polish(plant, face.pid_from(pid0.kp, pid0.ki, 0.0), face, J0, lower=lower[:m],
                 upper=upper[:m], td_max=td_max, relative_tol=RELATIVE_TOL)
    if pol is None:
        return None
    return replace(pol, pid=spec.pid_from(pol.pid.kp, pol.pid.ki, 0.0),
                   message=f"{pol.message} (on the face kd = 0)")


def kd_zero_face(plant: Plant, pid0: PID, spec: TuneSpec) -> TuneSpec | None:
    """The spec as a P or PI (no filter) for a polish of ``pid0`` on the face kd = 0, or
    None where that face is not the one to polish on: it is only for tf = kd/(N kp) on a
    biproper plant, from kd = 0 (within ``spec.gain_bounds``) with a kp whose (1 + N) kp D
    (:func:`~optune.tuning.exact_polish.feedthrough_row`) exceeds
    :data:`~optune.tuning.nlp.FEEDTHROUGH_MAX`."""
    st = spec.structure
    if not (st.has_d and spec.tf is None and pid0.kd == 0.0):
        return None
    bounds = spec.gain_bounds or {}
    if "kd" in bounds and not bounds["kd"][0] <= 0.0 <= bounds["kd"][1]:
        return None
    row = feedthrough_row(plant, spec)
    if row is None or abs(row[0] * pid0.kp) <= FEEDTHROUGH_MAX:
        return None
    kept = {n: b for n, b in bounds.items() if n != "kd"}
    return replace(spec, structure=Structure.PI if st.has_i else Structure.P,
                   filter_n=None, gain_bounds=kept or None)


@dataclass(frozen=True)
class Candidate:
    """A controller the tuner may return: an IPOPT outcome, a baseline or a polish."""

    name: str
    pid: PID
    objective: float                 # on the exact delay
    feasible: bool                   # verified on the exact delay
    status: str
    iterations: int
    polished: bool = False
    verification: Verification | None = None

    @classmethod
    def of_outcome(cls, o: StartOutcome, ver: Verification | None) -> Candidate:
        return cls(o.name, o.pid, o.objective_exact, o.feasible_exact, o.status, o.iterations,
                   verification=ver)


def best_outcome(outs: Sequence[StartOutcome]) -> StartOutcome:
    """The best run of one order: converged and verified first, then verified, then any."""
    good = [o for o in outs if o.success and o.feasible_exact]
    cand = good or [o for o in outs if o.feasible_exact] or list(outs)
    return min(cand, key=lambda o: (not o.feasible_exact, o.objective_exact))


def select(plant: Plant, spec: TuneSpec, cands: Sequence[Candidate],
            model_best: StartOutcome, *, n_polish: int, first_only: bool,
            notes: list[str], done: list[PID]) -> Candidate | None:
    """The best verified candidate, after the exact-delay polish of the most promising.

    The Padé model can be exploited (derivative kicks, ringing), so the polish starts
    from the best few *exact-feasible* candidates, whichever produced them, and from the
    model's best point if that one fails the exact check but has a better objective
    (the polish can restore feasibility). A polish result replaces the incumbent only
    if it verifies and improves the objective. Returns None if nothing verifies.

    ``done`` holds the starts and results of earlier polishes (appended to here): a
    polish from within :data:`POLISH_DISTINCT` of one of them would end where that one
    did, so it is not run again.
    """
    feas = sorted((c for c in cands if c.feasible and math.isfinite(c.objective)),
                  key=lambda c: c.objective)
    best = feas[0] if feas else None
    if not spec.polish:
        return best

    def fresh(pid: PID, others: Sequence[PID]) -> bool:
        return all(distance(pid, q) > POLISH_DISTINCT for q in others)

    chosen: list[Candidate] = []
    for c in feas:
        if not c.polished and fresh(c.pid, [d.pid for d in chosen]) and fresh(c.pid, done):
            chosen.append(c)
        if len(chosen) == n_polish:
            break
    # the model's best point, if it misses the exact check narrowly, is usually the
    # closest to the exact optimum: the polish restores feasibility from there
    if not model_best.feasible_exact and fresh(model_best.pid, done) and (
            best is None or model_best.objective_exact < best.objective):
        chosen.insert(0, Candidate(model_best.name, model_best.pid,
                                    model_best.objective_exact, False, model_best.status,
                                    model_best.iterations))
        chosen = chosen[:POLISH_STARTS]
    timed = any(c.timed for c, _ in spec.constraints.given())
    # candidates that fail only a timed constraint, with the points to step back towards
    missed: list[tuple[Candidate, tuple[tuple[PID, str], ...]]] = [
        (c, ()) for c in cands if not c.feasible and c.verification is not None
        and fails_only_timed(c.verification)]
    for c in chosen:
        j0 = c.objective
        pol = polish_candidate(plant, c.pid, spec, max(j0, 1e-12) if math.isfinite(j0) else 1.0)
        done.append(c.pid)
        if pol is None:
            continue
        done.append(pol.pid)
        ver_p, why = verify_candidate(plant, pol.pid, spec)
        if ver_p is None:
            notes.append(f"exact-delay polish from {c.name}: its end point fails ({why})")
            continue
        ver = ver_p
        pid_p, how = pol.pid, f"{pol.iterations} SLSQP iterations, {pol.gradients}"
        if fails_only_timed(ver):
            # back along the polish's path, or by a small change of the gains
            missed.append((Candidate(c.name, pol.pid, ver.objective, False,
                                     f"{c.status}; polished on the exact delay ({pol.message}",
                                     c.iterations, polished=True, verification=ver),
                           ((c.pid, "the polish's start"),)))
        if ver.feasible and not c.feasible and timed:
            # the polish restored feasibility from an infeasible start; a settling or rise
            # time limit is discontinuous in the gains (a peak leaving the band makes t_s
            # jump), and the finite-difference polish may have gone far past the edge:
            # the best feasible point on the segment back to the start
            pid_e, ver_e, n_e = edge_search(plant, spec, pol.pid, ver, c.pid)
            if ver_e.objective < ver.objective:
                pid_p, ver, how = pid_e, ver_e, f"{how}, then {n_e} bisections to the edge"
        if ver.feasible and (best is None or ver.objective < best.objective * (1 - 1e-9)):
            notes.append(f"exact-delay polish from {c.name}: {j0:.6g} -> {ver.objective:.6g}"
                         f" ({how})")
            best = Candidate(c.name, pid_p, ver.objective, True,
                              f"{c.status}; polished on the exact delay ({pol.message})",
                              c.iterations, polished=True, verification=ver)
            if first_only:
                break
    if timed:
        best = _back_off(plant, spec, missed, best, notes)
    return best


def _back_off(plant: Plant, spec: TuneSpec,
              missed: Sequence[tuple[Candidate, tuple[tuple[PID, str], ...]]],
              best: Candidate | None, notes: list[str]) -> Candidate | None:
    """``best``, or the first of the best :data:`BACKOFF_TRIES` candidates that fail only
    a timed constraint (better than ``best``) that :func:`timed_backoff` turns into a
    verified controller better than ``best``."""
    pool = sorted((m for m in missed if math.isfinite(m[0].objective) and (
        best is None or m[0].objective < best.objective)), key=lambda m: m[0].objective)
    for c, refs in pool[:BACKOFF_TRIES]:
        assert c.verification is not None
        towards = refs + (((best.pid, best.name),) if best is not None else ())
        found = timed_backoff(plant, spec, c.pid, towards)
        if found is None:
            continue
        pid, ver, how = found
        if best is not None and not ver.objective < best.objective:
            continue
        notes.append(f"{c.name} failed only {' and '.join(sorted(set(c.verification.failed)))}"
                     f" ({'; '.join(c.verification.violations)}): {how} verifies, "
                     f"{c.objective:.6g} -> {ver.objective:.6g}")
        # the status keeps the polish's message (an open parenthesis when polished)
        step = f"stepped back from the {' and '.join(sorted(set(c.verification.failed)))} " \
               f"jump: {how}"
        status = (f"{c.status}; then {step})" if c.polished
                  else f"{c.status}; polished on the exact delay ({step})")
        return Candidate(c.name, pid, ver.objective, True, status, c.iterations,
                         polished=True, verification=ver)
    return best


def fails_only_timed(ver: Verification) -> bool:
    """True if ``ver`` fails, and only :data:`TIMED` constraints."""
    return bool(ver.failed) and all(f in TIMED for f in ver.failed)


def timed_backoff(plant: Plant, spec: TuneSpec, pid: PID,
                  towards: Sequence[tuple[PID, str]] = ()
                  ) -> tuple[PID, Verification, str] | None:
    """Step back from a settling- or rise-time discontinuity: the verified controller
    nearest ``pid`` on a few short rays, or None.

    A crossing time jumps where a peak of the response touches the band edge (t_s: a
    late peak 1e-6 outside the 2 % band moves t_s by a whole period) or a threshold
    (t_r), so an optimum pressed against such a limit may land just past the jump while
    a controller 1e-4 away meets it. The rays: all gains scaled by 1 - s and by 1 + s,
    and the segment towards each of ``towards`` ((PID, name): the polish's start, a
    verified candidate) s of the way, for s in :data:`BACKOFF_STEPS`; at the smallest s
    where any ray verifies, the best of those (lowest objective) is returned with its
    description. Gains are clipped into ``spec.gain_bounds``.
    """
    gains = ("kp", "ki", "kd")

    def ray(s: float) -> list[tuple[PID, str]]:
        out = [(spec.pid_from(*(f * getattr(pid, n) for n in gains)), f"gains x {f:.6g}")
               for f in (1.0 - s, 1.0 + s)]
        for q, name in towards:
            out.append((spec.pid_from(*((1 - s) * getattr(pid, n) + s * getattr(q, n)
                                         for n in gains)), f"{s:g} of the way to {name}"))
        return out

    for s in BACKOFF_STEPS:
        found = []
        for cand, how in ray(s):
            cand = clip_to_bounds(spec, cand)
            if cand == pid:
                continue
            ver, _ = verify_candidate(plant, cand, spec)
            if ver is not None and ver.feasible:
                found.append((cand, ver, how))
        if found:
            return min(found, key=lambda f: f[1].objective)
    return None


def edge_search(plant: Plant, spec: TuneSpec, feasible: PID, ver: Verification,
                 target: PID) -> tuple[PID, Verification, int]:
    """The best verified point found by :data:`EDGE_BISECTIONS` bisections of the segment
    from ``feasible`` (verified as ``ver``) towards the infeasible ``target``."""
    best, best_ver = feasible, ver
    lo, hi = 0.0, 1.0        # fraction of the way to the target: feasible, infeasible
    for _ in range(EDGE_BISECTIONS):
        t = 0.5 * (lo + hi)
        g = {n: (1 - t) * getattr(feasible, n) + t * getattr(target, n)
             for n in ("kp", "ki", "kd")}
        pid = spec.pid_from(g["kp"], g["ki"], g["kd"])
        v, _ = verify_candidate(plant, pid, spec)
        if v is None:
            hi = t
            continue
        if v.feasible:
            lo = t
            if v.objective < best_ver.objective:
                best, best_ver = pid, v
        else:
            hi = t
    return best, best_ver, EDGE_BISECTIONS
