"""What the tuner returns: the result of :func:`optune.tuning.tune` and its parts.

A :class:`TuneResult` shows itself briefly (``repr``: the verdict, the plant, the
structure, the gains and the objective), as the command line's text (:meth:`TuneResult.summary`)
and, in Jupyter, as the report (``_repr_markdown_``, ``_repr_html_``). The text and the
report are written by :mod:`optune.io.report`, a layer above this one; it registers its
renderers here when it is imported (:func:`register_renderers`; the first rendering
imports it by name, :data:`RENDERERS_MODULE`), so the tuning layer names no io module in
an import statement.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ..analysis.frequency import FrequencyMetrics
from ..analysis.metrics import Metrics
from ..analysis.robust import PlantSet, RobustVerification
from ..analysis.verification import Verification
from ..model.controller import PID, Structure
from ..model.discrete import DiscretePID, Implementation
from ..model.plants import Plant
from ..rules.rows import BaselineRow
from ..spec import TuneSpec

__all__ = ["RENDERERS_MODULE", "DeployedCheck", "DeployedResult", "DeployedRow",
           "RobustBaseline", "RobustResult", "RobustRound", "SkippedStart", "StartOutcome",
           "TuneResult", "register_renderers"]

#: The renderers :mod:`optune.io.report` registers (:func:`register_renderers`): ``text``
#: (result, title=, verbose=) -> str, ``markdown`` (result) -> str, ``html`` (markdown) -> str.
_RENDERERS: dict[str, Callable[..., str]] = {}


def register_renderers(*, text: Callable[..., str], markdown: Callable[..., str],
                       html: Callable[[str], str]) -> None:
    """Install the functions that render a :class:`TuneResult` as text, Markdown and HTML.

    Called once by :mod:`optune.io.report` at import (dependency inversion: the io layer
    sits above this one). A later call replaces the earlier renderers.

    Parameters
    ----------
    text : callable
        ``text(result, title=None, verbose=False) -> str``: the stdout text of
        ``optune tune`` (:func:`optune.io.report.summary_text`).
    markdown : callable
        ``markdown(result) -> str``: the report (:func:`optune.io.report.result_markdown`).
    html : callable
        ``html(markdown_text) -> str``: Markdown to an HTML fragment.
    """
    _RENDERERS.update(text=text, markdown=markdown, html=html)


#: The module that registers the renderers (imported by name on first use: the io layer
#: sits above this one, so no import statement names it).
RENDERERS_MODULE = "optune.io.report"


def _renderer(kind: str) -> Callable[..., str]:
    if kind not in _RENDERERS:
        importlib.import_module(RENDERERS_MODULE)   # registers them (register_renderers)
    try:
        return _RENDERERS[kind]
    except KeyError:
        raise RuntimeError(
            f"no {kind} renderer is registered for TuneResult: {RENDERERS_MODULE} did not "
            "register one") from None


def _g(x: float) -> str:
    """A number for a one-line repr: 6 significant digits."""
    return f"{x:.6g}"


def _pid_text(pid: PID, structure: Structure) -> str:
    """The gains of ``structure`` (kp, ki, kd, tf), 6 significant digits."""
    parts = [f"kp={_g(pid.kp)}"]
    if structure.has_i:
        parts.append(f"ki={_g(pid.ki)}")
    if structure.has_d:
        parts += [f"kd={_g(pid.kd)}", f"tf={_g(pid.tf)}"]
    return ", ".join(parts)


def _plant_text(plant: Plant) -> str:
    """``FOPTD(k=1, tau=1, theta=0.3)``; another plant by its class and parameters in
    the same style (``SOPTD(k=1, time_constants=(10, 2), theta=1)``,
    ``RationalPlant(num=(-0.5, 1), den=(2, 3, 1), theta=0.5)``)."""
    parts = []
    for key, value in plant.parameters().items():
        shown = (f"({', '.join(_g(v) for v in value)})" if isinstance(value, list)
                 else _g(value))
        parts.append(f"{key}={shown}")
    return f"{type(plant).__name__}({', '.join(parts)})"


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
class DeployedCheck:
    """One controller checked on the exact hybrid loop (:mod:`optune.tuning.deployed`).

    Attributes
    ----------
    pid, implementation : PID, Implementation
        What was run (tracking_time a number where back-calculation acts).
    objective : float
        The criterion at the full step sizes (weighted for "both").
    metrics : Metrics
        Of the full setpoint step if it is simulated, else of the full load step.
    metrics_disturbance : Metrics or None
        Of the full load step where it is simulated.
    frequency : FrequencyMetrics
        Of the sampled loop (:func:`optune.analysis.deployed.sampled_frequency_metrics`).
    sizes : tuple of (str, float, float, bool)
        (scenario, step size, overshoot % or nan for a load step, settled) per run.
    spectral_radius : float
        Of the linear sampled loop (< 1: stable).
    violations : tuple of str
        What failed, one sentence each; empty = verified.
    failed : tuple of str
        The constraint of each violation ("stable", "settled", a constraint key,
        "objective"), in the same order.
    measured : dict
        The worst value over the checked step sizes of each constraint given, by key.
    """

    pid: PID
    implementation: Implementation
    objective: float
    metrics: Metrics
    metrics_disturbance: Metrics | None
    frequency: FrequencyMetrics
    sizes: tuple[tuple[str, float, float, bool], ...]
    spectral_radius: float
    violations: tuple[str, ...]
    failed: tuple[str, ...] = ()
    measured: dict[str, float] = field(default_factory=dict, compare=False)

    @property
    def verified(self) -> bool:
        return not self.violations

    @property
    def ms(self) -> float:
        """M_s of the sampled loop."""
        return float(self.frequency.ms)

    @property
    def overshoot_pct(self) -> float:
        """The largest overshoot over the setpoint sizes checked (nan without one)."""
        ov = [o for s, _, o, _ in self.sizes if s == "setpoint"]
        return max(ov) if ov else math.nan

    def verification(self) -> Verification:
        """This check as a :class:`~optune.analysis.verification.Verification` (the
        figures every report shows), model ``exact-hybrid``."""
        return Verification(model="exact-hybrid", objective=self.objective,
                            metrics=self.metrics, metrics_disturbance=self.metrics_disturbance,
                            frequency=self.frequency, feasible=self.verified,
                            violations=self.violations, failed=self.failed,
                            measured=dict(self.measured))


@dataclass(frozen=True)
class DeployedRow:
    """A comparison row: a controller (a rule's, the continuous optimum) run as deployed
    with Tt by rule, checked the same way as the result."""

    name: str
    check: DeployedCheck


@dataclass(frozen=True)
class DeployedResult:
    """The outcome of :func:`optune.tuning.deployed.deploy`.

    Attributes
    ----------
    pid : PID
        The gains and setpoint weights (b, c as tuned or given).
    implementation : Implementation
        As deployed, tracking_time the tuned or rule value where back-calculation acts.
    controller : DiscretePID
        The discrete algorithm's coefficients (position and velocity form).
    check : DeployedCheck
        Its verification on the exact hybrid loop.
    verified : bool
        True only if ``check`` found no violation.
    rows : tuple of DeployedRow
        "continuous optimum as deployed" first, then every rule.
    continuous : TuneResult
        optune.tune's result on the same plant and constraints (continuous, unbounded).
    nlp : tuple of (str, str, int, float)
        Per IPOPT start: name, IPOPT status (of the last homotopy step), iterations,
        the penalised exact objective at its outcome (the criterion plus the l1 penalty
        of any overshoot or M_s excess, in the criterion's units).
    polished : bool
        True if the result comes from the exact stage (not an NLP outcome as it stood).
    wall_time_s : float
        Of the whole call, the continuous tune included.
    notes : tuple of str
    """

    pid: PID
    implementation: Implementation
    controller: DiscretePID
    check: DeployedCheck
    verified: bool
    rows: tuple[DeployedRow, ...]
    continuous: TuneResult
    nlp: tuple[tuple[str, str, int, float], ...]
    polished: bool
    wall_time_s: float
    notes: tuple[str, ...]

    @property
    def objective(self) -> float:
        return self.check.objective

    @property
    def metrics(self) -> Metrics:
        return self.check.metrics

    def row(self, name: str) -> DeployedRow:
        """The row ``name``."""
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(name)


@dataclass(frozen=True)
class TuneResult:
    """Everything :func:`tune` found. Check ``verified`` before trusting ``pid``.

    Attributes
    ----------
    plant : Plant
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
    deployed : DeployedResult or None
        The controller as deployed (a spec with a sample time, output limits or a
        setpoint weight to tune): ``pid``, ``verified``, ``objective_exact`` and
        ``verification`` are then those of the deployed controller on the exact hybrid
        loop, and ``deployed.continuous`` is the idealised problem's result.
    """

    plant: Plant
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
    deployed: DeployedResult | None = None

    @property
    def ideal(self) -> tuple[float, float, float]:
        """(Kc, Ti, Td) of the result."""
        return self.pid.ideal()

    def __repr__(self) -> str:
        """One line: verdict, plant, structure, gains, objective (not the dataclass dump:
        the fields hold every start, every baseline and their responses)."""
        verdict = "VERIFIED" if self.verified else "UNVERIFIED"
        if self.robust is not None:
            verdict += " (robust)"
        structure = Structure(self.spec.structure)
        return (f"TuneResult({verdict}, {_plant_text(self.plant)}, "
                f"{structure.name}: {_pid_text(self.pid, structure)}; "
                f"{self.spec.criterion.upper()} {_g(self.objective_exact)} on the exact delay)")

    def summary(self, *, title: str | None = None, verbose: bool = False) -> str:
        """The text ``optune tune`` prints for this result.

        Parameters
        ----------
        title : str, optional
            The first line's title (the command line uses the config's ``name``).
        verbose : bool
            Add the starts and the notes (``optune tune -v``).

        Returns
        -------
        str
            :func:`optune.io.report.summary_text` of the result, newline-terminated.

        Raises
        ------
        RuntimeError
            If no renderer is registered (:mod:`optune.io.report` was never imported;
            ``import optune`` imports it).
        """
        return _renderer("text")(self, title=title, verbose=verbose)

    def _repr_markdown_(self) -> str:
        """Jupyter: the report (``report.md`` without its file list)."""
        return _renderer("markdown")(self)

    def _repr_html_(self) -> str:
        """Jupyter: the report as an HTML fragment."""
        return _renderer("html")(self._repr_markdown_())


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
    added : tuple of (Plant, str)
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
    added: tuple[tuple[Plant, str], ...]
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

    def __repr__(self) -> str:
        where = "set" if self.full else "base plants"
        return (f"RobustBaseline({self.name!r}, {_pid_text(self.pid, Structure.PID)}; "
                f"checked on the {where}, robustly feasible: {self.robustly_feasible})")


@dataclass(frozen=True)
class RobustResult:
    """What robust tuning found, beside the answer in :class:`~optune.tuning.TuneResult`.

    Attributes
    ----------
    plants : PlantSet
        The box, the extra plants and the nominal plant.
    verification : RobustVerification
        The answer checked on the set (every plant checked and how).
    design : tuple of (Plant, str)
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
    design: tuple[tuple[Plant, str], ...]
    rounds: tuple[RobustRound, ...]
    horizon: float
    nominal: TuneResult
    nominal_on_set: RobustVerification
    price: float
    baselines: tuple[RobustBaseline, ...]

    def __repr__(self) -> str:
        """One line (the fields hold every plant checked and the nominal result)."""
        verdict = "VERIFIED" if self.verification.verified else "UNVERIFIED"
        return (f"RobustResult({verdict} on the set, {len(self.design)} design plants, "
                f"{len(self.rounds)} rounds, price of robustness {_g(self.price)})")
