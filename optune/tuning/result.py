"""What the tuner returns: the result of :func:`optune.tuning.tune` and its parts."""

from __future__ import annotations

from dataclasses import dataclass

from ..analysis.metrics import Metrics
from ..analysis.robust import PlantSet, RobustVerification
from ..analysis.verification import Verification
from ..model.controller import PID
from ..model.plant import FOPTD
from ..rules.rows import BaselineRow
from ..spec import TuneSpec

__all__ = ["RobustBaseline", "RobustResult", "RobustRound", "SkippedStart", "StartOutcome",
           "TuneResult"]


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
    robust : RobustResult or None
        Robust tuning (a spec with a set of plants): the set, the checks, the design
        set, the rounds, the nominal optimum and the price of robustness
        (:class:`optune.tuning.robust.RobustResult`); ``verified`` is then the verdict
        on the whole set and ``objective_exact`` the robust objective.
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
    robust: RobustResult | None = None

    @property
    def ideal(self) -> tuple[float, float, float]:
        """(Kc, Ti, Td) of the result."""
        return self.pid.ideal()


@dataclass(frozen=True)
class RobustRound:
    """One round of the cutting-plane loop.

    Attributes
    ----------
    index : int
        1, 2, ...
    design_size : int
        Plants in the design set of this round's NLP.
    pid : PID
        The round's answer (after the exact polish).
    objective : float
        Its robust objective on the exact delay (over the plants checked).
    worst_excess : float
        The largest normalised constraint excess found by the checks (<= 0: all met).
    verified : bool
        The round's answer passed every check (grid, searches, design plants).
    added : tuple of (FOPTD, str)
        The plants this round added to the design set, with the quantity that chose them.
    status : str
        IPOPT's status of the round's best run.
    iterations : int
        IPOPT iterations of the round.
    wall_time_s : float
    """

    index: int
    design_size: int
    pid: PID
    objective: float
    worst_excess: float
    verified: bool
    added: tuple[tuple[FOPTD, str], ...]
    status: str
    iterations: int
    wall_time_s: float


@dataclass(frozen=True)
class RobustBaseline:
    """A rule checked on the set: ``verification`` is over the base plants only when the
    rule already fails there (``full`` False), else over the grid and the searches too."""

    name: str
    pid: PID
    verification: RobustVerification
    full: bool

    @property
    def robustly_feasible(self) -> bool:
        return self.full and self.verification.verified


@dataclass(frozen=True)
class RobustResult:
    """What robust tuning found, beside the answer in :class:`~optune.tuning.TuneResult`.

    Attributes
    ----------
    plants : PlantSet
        The box, the extra plants and the nominal plant.
    verification : RobustVerification
        The answer checked on the set (every plant checked and how).
    design : tuple of (FOPTD, str)
        The final design set with each plant's role (nominal, extra, vertex, centre, or
        the quantity that made it a cut).
    rounds : tuple of RobustRound
    horizon : float
        The horizon every plant was simulated over, seconds.
    nominal : TuneResult
        The nominal optimum (the nominal plant alone).
    nominal_on_set : RobustVerification
        The nominal optimum checked on the set.
    price : float
        The price of robustness: the nominal objective of the answer over the nominal
        objective of the nominal optimum, both on the exact delay.
    baselines : tuple of RobustBaseline
        The rules checked on the set.
    """

    plants: PlantSet
    verification: RobustVerification
    design: tuple[tuple[FOPTD, str], ...]
    rounds: tuple[RobustRound, ...]
    horizon: float
    nominal: TuneResult
    nominal_on_set: RobustVerification
    price: float
    baselines: tuple[RobustBaseline, ...]
