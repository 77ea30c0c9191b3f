"""What a controller does over a set of plants: the band of its step responses.

:func:`set_envelope` simulates a controller on every plant of the set's grid and base
plants on the exact delay and returns the band (pointwise min and max) of y(t) and u(t),
with the nominal plant's and a chosen worst plant's responses: the data of the envelope
figure (:func:`optune.io.plot.envelope_figure` draws it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..model.controller import PID
from ..model.plants import Plant
from ..spec import TuneSpec
from .robust import PlantSet
from .simulation import Response, simulate

__all__ = ["ENVELOPE_POINTS", "Envelope", "Simulator", "band_plants", "set_envelope"]

#: How a plant's loop is run: (plant, pid, horizon, scenario) -> Response; by default the
#: exact-delay simulator (:func:`optune.analysis.simulation.simulate`).
Simulator = Callable[[Plant, PID, float, str], Response]

#: Points of the common uniform time grid of an envelope.
ENVELOPE_POINTS = 2001


@dataclass(frozen=True)
class Envelope:
    """The band of a controller's exact-delay step responses over a set of plants.

    Attributes
    ----------
    label : str
        The controller's name.
    scenario : str
        "setpoint" or "disturbance".
    t : ndarray
        The common uniform time grid (seconds).
    y_lo, y_hi, u_lo, u_hi : ndarray
        Pointwise min and max of y and u over the band's plants (y by the simulator's
        Hermite interpolant, u linearly).
    plants : int
        Plants in the band (the grid and the base plants).
    nominal : Response
        The nominal plant's response.
    worst : Response or None
        The worst plant's response (None if none was given).
    worst_plant : Plant or None
    worst_why : str
        Why it is the worst (the quantity, e.g. ``max_overshoot_pct``).
    """

    label: str
    scenario: str
    t: np.ndarray
    y_lo: np.ndarray
    y_hi: np.ndarray
    u_lo: np.ndarray
    u_hi: np.ndarray
    plants: int
    nominal: Response
    worst: Response | None
    worst_plant: Plant | None
    worst_why: str

    @property
    def reference(self) -> float:
        """The setpoint (the line y should reach), 0 for a load step."""
        return float(self.nominal.r) if self.scenario == "setpoint" else 0.0


def _sampled(resp: Response, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(resp.y_at(t), dtype=float), np.interp(t, resp.t, resp.u)


def set_envelope(pset: PlantSet, pid: PID, spec: TuneSpec, *, label: str = "",
                 worst: Plant | None = None, worst_why: str = "",
                 n: int = ENVELOPE_POINTS, simulator: Simulator | None = None) -> Envelope:
    """Simulate ``pid`` on the grid and the base plants of ``pset`` (exact delay, or
    ``simulator``: e.g. the controller as deployed on the exact hybrid loop).

    Parameters
    ----------
    pset : PlantSet
    pid : PID
    spec : TuneSpec
        Its main scenario is simulated (the setpoint step unless the objective is the
        load-disturbance step alone), over the set's horizon.
    label : str
    worst : Plant, optional
        A plant to draw on its own (e.g. the binding plant of the checks).
    worst_why : str
    n : int
        Points of the common time grid.
    simulator : Simulator, optional
        How each plant's loop is run (default: :func:`~optune.analysis.simulation.simulate`).

    Returns
    -------
    Envelope
    """
    scenario = "disturbance" if spec.scenario == "disturbance" else "setpoint"
    run: Simulator = simulator or (lambda p, c, h, s: simulate(p, c, h, scenario=s))
    H = pset.horizon(spec)
    t = np.linspace(0.0, H, int(n))
    plants = band_plants(pset)
    ys, us = [], []
    nominal: Response | None = None
    for p in plants:
        resp = run(p, pid, H, scenario)
        if nominal is None:
            nominal = resp          # the first base plant is the nominal one
        y, u = _sampled(resp, t)
        ys.append(y)
        us.append(u)
    assert nominal is not None
    worst_resp = None if worst is None else run(worst, pid, H, scenario)
    if worst_resp is not None:
        y, u = _sampled(worst_resp, t)
        ys.append(y)
        us.append(u)
    Y, U = np.array(ys), np.array(us)
    with np.errstate(invalid="ignore"):
        y_lo, y_hi = np.nanmin(Y, axis=0), np.nanmax(Y, axis=0)
        u_lo, u_hi = np.nanmin(U, axis=0), np.nanmax(U, axis=0)
    return Envelope(label=label, scenario=scenario, t=t, y_lo=y_lo, y_hi=y_hi, u_lo=u_lo,
                    u_hi=u_hi, plants=len(plants), nominal=nominal, worst=worst_resp,
                    worst_plant=worst, worst_why=worst_why)


def band_plants(pset: PlantSet) -> tuple[Plant, ...]:
    """The plants of an envelope's band: the base plants (the nominal one first) and the
    grid, without repeats."""
    plants: list[Plant] = [p for p, _ in pset.base_plants()]
    return tuple(plants + [p for p in pset.grid_plants() if p not in plants])
