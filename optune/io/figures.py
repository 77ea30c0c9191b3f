"""The figures of a run (``step``, ``nyquist``, ``bode``, ``sensitivity`` and a robust
run's ``envelope``), as file name -> bytes: the data computed here (exact-delay step
responses, the loops' frequency responses, the set's envelope), then drawn by
:mod:`optune.io.plot`. The caller chooses the matplotlib backend and writes the files."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from ..analysis import loop_frequency_responses, set_envelope, simulate
from ..analysis.deployed import (
    DeployedResponse,
    sampled_loop_frequency_responses,
    simulate_deployed,
)
from ..analysis.envelope import Envelope, Simulator
from ..analysis.frequency import FrequencyMetrics
from ..analysis.simulation import Response
from ..model.controller import PID
from ..model.discrete import Implementation
from ..model.plants import Plant
from ..spec import TuneSpec
from .plot import (
    bode_figure,
    envelope_figure,
    figure_bytes,
    nyquist_figure,
    sensitivity_figure,
    step_figure,
)
from .report import optimum_label
from .robust import QUANTITY_LABELS, worst_plant

if TYPE_CHECKING:   # the result type only: io does not run the tuner
    from ..tuning.result import TuneResult

__all__ = ["figure_files", "envelope_files", "robust_envelopes"]


def _run_deployed(spec: TuneSpec, impl: Implementation, plant: Plant, pid: PID, H: float,
                  scen: str) -> DeployedResponse:
    """The exact hybrid loop of ``pid`` run as ``impl``: the spec's step size where the
    output is limited (the loop is nonlinear), a unit step where it is linear."""
    size = spec.setpoint_step if scen == "setpoint" else spec.load_step
    return simulate_deployed(plant, pid, impl, H, scenario=scen,
                             size=size if impl.limited else 1.0)


def figure_files(plant: Plant, spec: TuneSpec, controllers: Sequence[tuple[str, PID]], *,
                 ms_achieved: float | None, svg: bool, say: Callable[[str], None],
                 optimum: bool = True, margins: FrequencyMetrics | None = None,
                 implementations: Sequence[Implementation] | None = None,
                 draw: bool = True
                 ) -> tuple[dict[str, bytes], list[tuple[str, Response]]]:
    """Figures (name -> bytes) and the exact-delay responses of ``controllers``.

    With ``implementations`` (one per controller: the controller as deployed) the
    responses are the exact hybrid loop's (:func:`optune.analysis.deployed.simulate_deployed`,
    u drawn as held, the actuator range shaded) and the frequency responses the sampled
    loop's on the unit circle. ``draw`` False: the responses only, no figure
    (``--no-figures``).

    Computes the data (the step responses by :func:`optune.simulate`, the loops' frequency
    responses by :func:`optune.analysis.loop_frequency_responses`), then draws it;
    ``margins`` (the first controller's FrequencyMetrics) are marked on ``bode.png``.
    """
    if not controllers:
        return {}, []
    H, tu = spec.horizon_for(plant), spec.time_unit
    deployed = implementations is not None
    where = "as deployed (exact hybrid loop)" if deployed else "on the exact delay"
    say(f"simulating {len(controllers)} controller(s) {where} for the figures")
    impls = list(implementations) if implementations is not None else []

    def run(i: int, pid: PID, scen: str) -> Any:   # Response or DeployedResponse (held u)
        if not deployed:
            return simulate(plant, pid, H, scenario=scen)
        return _run_deployed(spec, impls[i], plant, pid, H, scen)

    by_scenario = {scen: [(label, run(i, pid, scen))
                          for i, (label, pid) in enumerate(controllers)]
                   for scen in spec.scenarios}
    limits = spec.output_limits if deployed else None
    responses = [(label, r.as_response() if isinstance(r, DeployedResponse) else r)
                 for curves in by_scenario.values() for label, r in curves]
    if not draw:
        return {}, responses
    if len(by_scenario) == 1:
        (curves,) = by_scenario.values()
        step = step_figure(curves, emphasize_first=optimum, time_unit=tu, u_limits=limits,
                           where=where)
    else:
        from matplotlib.figure import Figure

        step = Figure(figsize=(12.0, 6.0), layout="constrained")
        grid = step.subplots(2, 2, sharex="col", gridspec_kw={"height_ratios": [3, 2]})
        for j, curves in enumerate(by_scenario.values()):
            step_figure(curves, axes=(grid[0, j], grid[1, j]), emphasize_first=optimum,
                        time_unit=tu, u_limits=limits, where=where)
    ms_limit = spec.constraints.max_sensitivity
    say("drawing the figures")
    loops = (sampled_loop_frequency_responses(
        plant, [(label, pid, impls[i]) for i, (label, pid) in enumerate(controllers)])
        if deployed else loop_frequency_responses(plant, controllers))
    figs = {"step": step,
            "nyquist": nyquist_figure(loops, ms_limit=ms_limit, ms_achieved=ms_achieved,
                                      emphasize_first=optimum),
            "bode": bode_figure(loops, margins=margins, emphasize_first=optimum,
                                time_unit=tu),
            "sensitivity": sensitivity_figure(
                loops, ms_limit=ms_limit, ks_limit=spec.constraints.max_control_sensitivity,
                mt_limit=spec.constraints.max_complementary_sensitivity,
                emphasize_first=optimum, time_unit=tu)}
    files: dict[str, bytes] = {}
    for fmt in ("png", "svg") if svg else ("png",):
        for name, fig in figs.items():
            files[f"{name}.{fmt}"] = figure_bytes(fig, fmt)
    return files, responses


def robust_envelopes(result: TuneResult, *, say: Callable[[str], None] = lambda _m: None
                     ) -> list[Envelope]:
    """The bands of step responses over the set of a robust run: the robust optimum's
    and the nominal optimum's (:func:`optune.analysis.set_envelope`), each with its worst
    plant of the checks; the data of ``envelope.png`` (and of ``optune app``'s plot)."""
    rr = result.robust
    if rr is None:
        raise ValueError("envelope_files: the result is not of a robust run")
    pset = rr.plants
    say(f"simulating the robust and the nominal optimum on {len(pset.grid_plants())} grid "
        "plants for the envelope")
    envs = []
    for label, res, rv in ((optimum_label(result), result, rr.verification),
                           ("nominal optimum", rr.nominal, rr.nominal_on_set)):
        check, why = worst_plant(rv)
        dep = res.deployed     # the controller as deployed: its exact hybrid loop
        envs.append(set_envelope(
            pset, res.pid, result.spec, label=label, worst=check.plant,
            worst_why=f"worst {QUANTITY_LABELS.get(why, why)}",
            simulator=None if dep is None else _deployed_simulator(result.spec,
                                                                   dep.implementation)))
    return envs


def _deployed_simulator(spec: TuneSpec, impl: Implementation) -> Simulator:
    """The envelope's per-plant run of the controller as ``impl`` (:func:`_run_deployed`)."""
    def run(p: Plant, pid: PID, h: float, scen: str) -> Response:
        return _run_deployed(spec, impl, p, pid, h, scen).as_response()

    return run


def envelope_files(result: TuneResult, *, svg: bool, say: Callable[[str], None]
                   ) -> dict[str, bytes]:
    """``envelope.png`` of a robust run: the band of step responses over the set for the
    robust optimum and the nominal optimum (:func:`robust_envelopes`, drawn by
    :func:`optune.io.plot.envelope_figure`)."""
    fig = envelope_figure(robust_envelopes(result, say=say),
                          time_unit=result.spec.time_unit)
    return {f"envelope.{fmt}": figure_bytes(fig, fmt)
            for fmt in (("png", "svg") if svg else ("png",))}
