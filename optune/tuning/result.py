"""What the tuner returns: the result of :func:`optune.tuning.tune` and its parts."""

from __future__ import annotations

from dataclasses import dataclass

from ..analysis.metrics import Metrics
from ..analysis.verification import Verification
from ..model.controller import PID
from ..model.plant import FOPTD
from ..rules.rows import BaselineRow
from ..spec import TuneSpec

__all__ = ["StartOutcome", "SkippedStart", "TuneResult"]


@dataclass(frozen=True)
class StartOutcome:
    """One IPOPT run from one warm start.

    ``start_scale`` < 1 means the start's (normalised) gains were scaled down by that
    factor to begin inside the model's constraints (an aggressive rule such as Z-N
    otherwise costs IPOPT a hundred iterations of feasibility restoration).
    """

    name: str
    start: PID
    start_scale: float
    pade_order: int
    status: str
    success: bool
    iterations: int
    wall_time_s: float
    pid: PID
    objective_model: float
    objective_exact: float
    feasible_exact: bool
    violations: tuple[str, ...]


@dataclass(frozen=True)
class SkippedStart:
    """A start that got no IPOPT run: the hill-valley test (:mod:`optune.tuning.multistart`)
    placed it, after scaling into the model's feasible set (``start_scale``), in the
    basin of the optimum that the run from ``basin_of`` found on the Padé(``pade_order``)
    model."""

    name: str
    start: PID
    start_scale: float
    pade_order: int
    basin_of: str


@dataclass(frozen=True)
class TuneResult:
    """Everything :func:`tune` found. Check ``verified`` before trusting ``pid``.

    Attributes
    ----------
    plant : FOPTD
    spec : TuneSpec
    pid : PID
        The best controller found (verified if ``verified``).
    verified : bool
        True only if the controller meets every constraint on the exact delay.
    success : bool
        ``verified`` and at least one IPOPT run converged (statuses of every run are in
        ``starts``; the polish's SLSQP message is in ``status``).
    status : str
        The IPOPT return status of the winning start (or "polished: <scipy message>").
    objective_model, objective_exact : float
        The criterion on the Padé(n) model and on the exact delay.
    verification : Verification
    metrics_pade : Metrics
        Metrics on the Padé(n) model (fine simulation of the same LTI loop).
    pade_order : int
    warm_start : str
        Name of the start that won.
    iterations : int
        IPOPT iterations of the winning run.
    wall_time_s : float
        Total time of :func:`tune`, seconds.
    starts : tuple of StartOutcome
        Every IPOPT run.
    baselines : tuple of BaselineRow
    polished : bool
        True if the exact-delay polish improved the IPOPT solution.
    notes : tuple of str
        What happened along the way (order raised, margins tightened, ...).
    skipped : tuple of SkippedStart
        Starts of the multi-start that got no IPOPT run, with the run whose basin
        they share.
    """

    plant: FOPTD
    spec: TuneSpec
    pid: PID
    verified: bool
    success: bool
    status: str
    objective_model: float
    objective_exact: float
    verification: Verification
    metrics_pade: Metrics
    pade_order: int
    warm_start: str
    iterations: int
    wall_time_s: float
    starts: tuple[StartOutcome, ...]
    baselines: tuple[BaselineRow, ...]
    polished: bool
    notes: tuple[str, ...]
    skipped: tuple[SkippedStart, ...] = ()

    @property
    def ideal(self) -> tuple[float, float, float]:
        """(Kc, Ti, Td) of the result."""
        return self.pid.ideal()
