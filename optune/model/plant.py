"""First-order-plus-time-delay (FOPTD) plant model.

G(s) = k e^(-theta s) / (tau s + 1)

References
----------
.. [1] Seborg, Edgar, Mellichamp, Doyle, *Process Dynamics and Control*, 3rd ed., Wiley, 2010.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError, require_finite

__all__ = ["FOPTD", "default_horizon", "PAPER_PLANT", "BENCHMARK_PLANTS"]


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
