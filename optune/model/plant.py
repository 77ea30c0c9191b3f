"""First-order-plus-time-delay (FOPTD) plant model.

G(s) = k e^(-theta s) / (tau s + 1)

References
----------
.. [1] Seborg, Edgar, Mellichamp, Doyle, *Process Dynamics and Control*, 3rd ed., Wiley, 2010.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import ParameterError, require_finite

__all__ = ["FOPTD", "PlantBox", "default_horizon", "PAPER_PLANT", "BENCHMARK_PLANTS"]


@dataclass(frozen=True)
class FOPTD:
    """A first-order-plus-time-delay process k e^(-theta s)/(tau s + 1).

    Parameters
    ----------
    k : float
        Steady-state gain (non-zero; negative means reverse acting).
    tau : float
        Time constant in seconds, > 0.
    theta : float
        Dead time in seconds, >= 0.

    Raises
    ------
    ParameterError
        If a value is not finite, ``k == 0``, ``tau <= 0`` or ``theta < 0``.
    """

    k: float
    tau: float
    theta: float

    def __post_init__(self) -> None:
        k = require_finite("k", self.k)
        tau = require_finite("tau", self.tau)
        theta = require_finite("theta", self.theta)
        if k == 0.0:
            raise ParameterError("k: must be non-zero (negative = reverse acting), got 0")
        if not tau > 0.0:
            raise ParameterError(f"tau: must be > 0 s, got {self.tau!r}")
        if not theta >= 0.0:
            raise ParameterError(f"theta: must be >= 0 s, got {self.theta!r}")
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "theta", theta)

    @property
    def ratio(self) -> float:
        """Delay-to-time-constant ratio theta/tau (dimensionless)."""
        return self.theta / self.tau

    def frequency_response(self, w: object) -> object:
        """Exact complex response G(jw) = k e^(-j w theta)/(j w tau + 1), w in rad/s."""
        import numpy as np

        jw = 1j * np.asarray(w, dtype=float)
        return self.k * np.exp(-jw * self.theta) / (self.tau * jw + 1.0)


#: The plant parameters a box spans, in FOPTD's attribute names.
AXES: tuple[str, ...] = ("k", "tau", "theta")


@dataclass(frozen=True)
class PlantBox:
    """A box of FOPTD plants: k, tau, theta each in a closed interval around a nominal plant.

    Parameters
    ----------
    nominal : FOPTD
        The plant the box is built around (inside it).
    k, tau, theta : (float, float)
        (lo, hi) of each parameter (lo = hi: not uncertain); seconds for tau and theta.

    Raises
    ------
    ParameterError
        If an interval is reversed, does not contain the nominal value, spans k = 0, or
        leaves tau > 0 / theta >= 0.

    Notes
    -----
    Overshoot, M_s and the criteria are not monotone in (k, tau, theta): the vertices of
    a box do not bound its interior. :meth:`grid` and :meth:`at` serve the searches of
    its interior (:mod:`optune.analysis.robust`).
    """

    nominal: FOPTD
    k: tuple[float, float]
    tau: tuple[float, float]
    theta: tuple[float, float]

    def __post_init__(self) -> None:
        for name in AXES:
            lo, hi = (require_finite(f"{name} interval", v) for v in getattr(self, name))
            if not lo <= hi:
                raise ParameterError(f"{name}: interval must have lo <= hi, got [{lo}, {hi}]")
            x = getattr(self.nominal, name)
            if not lo <= x <= hi:
                raise ParameterError(
                    f"{name}: interval [{lo:g}, {hi:g}] must contain the nominal {x:g}")
            object.__setattr__(self, name, (lo, hi))
        if self.k[0] <= 0.0 <= self.k[1]:
            raise ParameterError(f"k: interval [{self.k[0]:g}, {self.k[1]:g}] must not "
                                 "contain 0 (the loop would change sign)")
        if not self.tau[0] > 0.0:
            raise ParameterError(f"tau: interval must stay > 0 s, got lo = {self.tau[0]:g}")
        if not self.theta[0] >= 0.0:
            raise ParameterError(f"theta: interval must stay >= 0 s, got lo = {self.theta[0]:g}")

    @property
    def axes(self) -> tuple[str, ...]:
        """The uncertain parameters (lo < hi), in the order k, tau, theta."""
        return tuple(a for a in AXES if getattr(self, a)[0] < getattr(self, a)[1])

    def at(self, u: Sequence[float]) -> FOPTD:
        """The plant at unit coordinates ``u`` (one in [0, 1] per uncertain axis)."""
        values = {a: getattr(self.nominal, a) for a in AXES}
        for a, ua in zip(self.axes, u, strict=True):
            lo, hi = getattr(self, a)
            values[a] = lo + min(max(float(ua), 0.0), 1.0) * (hi - lo)
        return FOPTD(k=values["k"], tau=values["tau"], theta=values["theta"])

    def unit(self, plant: FOPTD) -> tuple[float, ...]:
        """The unit coordinates of ``plant`` (inverse of :meth:`at`)."""
        out = []
        for a in self.axes:
            lo, hi = getattr(self, a)
            out.append((getattr(plant, a) - lo) / (hi - lo))
        return tuple(out)

    def vertices(self) -> tuple[FOPTD, ...]:
        """The 2^n corners (n uncertain parameters)."""
        return tuple(self.at(u) for u in itertools.product((0.0, 1.0), repeat=len(self.axes)))

    def centre(self) -> FOPTD:
        """The plant at the middle of every interval (the nominal one if it is centred)."""
        return self.at([0.5] * len(self.axes))

    def grid(self, n: int) -> tuple[FOPTD, ...]:
        """The n^m plants of a regular grid with ``n`` points per uncertain axis (the
        vertices included)."""
        if isinstance(n, bool) or not isinstance(n, int) or n < 2:
            raise ParameterError(f"n: must be an integer >= 2, got {n!r}")
        ticks = [i / (n - 1) for i in range(n)]
        return tuple(self.at(u) for u in itertools.product(ticks, repeat=len(self.axes)))


def default_horizon(plant: FOPTD) -> float:
    """A horizon (s) long enough for reasonable PID loops to settle: 10 (theta + tau) capped.

    Uses 8 theta + 4 tau, at least 10 theta.
    """
    return float(max(8.0 * plant.theta + 4.0 * plant.tau, 10.0 * plant.theta, 1e-6))


#: The paper's plant, G(s) = e^(-0.3 s)/(s + 1) (Enwerem & Okoro).
PAPER_PLANT = FOPTD(k=1.0, tau=1.0, theta=0.3)

#: A catalogue of benchmark plants spanning lag-dominant to delay-dominant.
BENCHMARK_PLANTS: dict[str, FOPTD] = {
    "paper": PAPER_PLANT,
    "lag-dominant": FOPTD(k=1.0, tau=10.0, theta=0.5),
    "balanced": FOPTD(k=1.0, tau=1.0, theta=1.0),
    "delay-dominant": FOPTD(k=1.0, tau=1.0, theta=5.0),
    "reverse-acting": FOPTD(k=-2.0, tau=3.0, theta=0.6),
}
