"""The residuals' noise model and the parameter covariance it implies.

Residuals of measured data are coloured (drift, slow disturbances, a quantised sensor
that holds its value) and a covariance from the Jacobian alone, s² (JᵀJ)⁻¹, assumes
them white: its intervals are far too narrow. Here the residuals get an autoregressive
model AR(p), r_t = Σ φ_j r_(t-j) + e_t (Yule-Walker, p chosen by AIC up to
:data:`MAX_ORDER`), and the least-squares estimate gets the sandwich covariance

    Cov = (JᵀJ)⁻¹ Jᵀ Σ J (JᵀJ)⁻¹,     Σ = σ_e² A⁻¹ A⁻ᵀ,

with A the whitening filter a(z) = 1 - Σ φ_j z^-j. Jᵀ Σ J = σ_e² ‖A⁻ᵀ J‖² is one
backward pass of the AR filter over J: exact for the noise model, whatever the shape of
J's columns (a slow gain column and a delay column concentrated at the step alike).
White residuals select p = 0 and the sandwich is the usual s² (JᵀJ)⁻¹.

The noise model is estimated from residuals, which the fit has already robbed of their
slow part (y0 and k absorb it): the estimated correlation, hence the variance, comes out
low exactly when it matters (φ 0.86 for a true 0.9 over 300 samples: intervals 16 %
too narrow). :func:`calibrated_covariance` measures that bias on the fit itself: it
draws noise from the estimated model, projects it as the (linearised) fit does, estimates
the covariance from each series as from the data, and scales the covariance by the ratio
of the true variance to the mean estimate (a parametric-bootstrap bias correction of the
variance estimator; no refit is needed).

References
----------
.. [1] Seber, Wild, *Nonlinear Regression*, Wiley, 1989, sec. 6.2 (least squares with
   autocorrelated errors).
.. [2] Brockwell, Davis, *Time Series: Theory and Methods*, 2nd ed., Springer, 1991,
   sec. 8.1 (Yule-Walker), 9.3 (AIC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

__all__ = ["MAX_ORDER", "REPLICATES", "NoiseModel", "autocorrelation", "fit_noise",
           "gram_inverse", "sandwich_covariance", "calibrated_covariance"]

#: Highest AR order tried for the residuals.
MAX_ORDER = 8
#: Simulated residual series of the calibration (:func:`calibrated_covariance`).
REPLICATES = 100


@dataclass(frozen=True)
class NoiseModel:
    """An AR(p) model of the residuals.

    Parameters
    ----------
    ar : tuple of float
        φ_1 ... φ_p of r_t = Σ φ_j r_(t-j) + e_t (empty: white).
    sigma_e : float
        Standard deviation of the innovations e_t (output units), corrected for the
        fitted parameters' degrees of freedom.
    sigma : float
        Standard deviation of the residuals themselves (output units), corrected alike.
    """

    ar: tuple[float, ...]
    sigma_e: float
    sigma: float

    @property
    def order(self) -> int:
        """p."""
        return len(self.ar)

    @property
    def long_run_ratio(self) -> float:
        """Spectral density at zero frequency over the variance, σ_e²/(1 - Σφ)²/σ²: how
        many samples count as one independent one for a slow regressor (1 if white)."""
        if self.sigma == 0.0:
            return 1.0
        return float((self.sigma_e / (1.0 - sum(self.ar))) ** 2 / self.sigma**2)


def autocorrelation(r: np.ndarray, lag: int = 1) -> float:
    """Sample autocorrelation of ``r`` at ``lag`` (about its mean; 0 for constant r)."""
    r = np.asarray(r, dtype=float) - np.mean(r)
    c0 = float(r @ r)
    if c0 == 0.0 or lag >= r.size:
        return 0.0
    return float(r[lag:] @ r[:-lag] / c0)


def fit_noise(r: np.ndarray, n_params: int = 0, max_order: int = MAX_ORDER) -> NoiseModel:
    """The AR(p) noise model of residuals ``r`` (Yule-Walker; p by AIC).

    Parameters
    ----------
    r : array_like
        Residuals, in sample order.
    n_params : int
        Parameters fitted to obtain them: the variances are scaled by n/(n - n_params).
    max_order : int
        Highest order tried (at most n/10).

    Returns
    -------
    NoiseModel
    """
    r = np.asarray(r, dtype=float)
    n = r.size
    dof = n / max(n - n_params, 1)
    c = np.array([r[: n - j] @ r[j:] / n for j in range(min(max_order, n // 10) + 1)])
    if not c[0] > 0.0:
        return NoiseModel(ar=(), sigma_e=0.0, sigma=0.0)
    best: tuple[float, tuple[float, ...], float] = (float(n * np.log(c[0])), (), float(c[0]))
    # Levinson-Durbin: every order's Yule-Walker solution in one pass; from the biased
    # autocovariances each is stationary (|reflection| < 1) with a positive variance
    phi = np.zeros(0)
    s2 = float(c[0])
    for p in range(1, c.size):
        refl = (c[p] - phi @ c[p - 1 : 0 : -1]) / s2 if p > 1 else c[1] / s2
        if not abs(refl) < 1.0:
            break
        phi = np.r_[phi - refl * phi[::-1], refl]
        s2 *= 1.0 - refl * refl
        aic = n * np.log(s2) + 2.0 * p
        if aic < best[0]:
            best = (float(aic), tuple(float(v) for v in phi), s2)
    _, ar, s2 = best
    return NoiseModel(ar=ar, sigma_e=float(np.sqrt(s2 * dof)), sigma=float(np.sqrt(c[0] * dof)))


def gram_inverse(J: np.ndarray) -> np.ndarray:
    """(JᵀJ)⁻¹, the pseudo-inverse where singular, invariant to the columns' scales.

    The columns are scaled to unit norm first (D = diag(1/‖J_j‖): (JᵀJ)⁻¹ = D (DJᵀJD)⁻¹
    D): the pseudo-inverse's cut-off is relative to the largest singular value, so on
    the raw JᵀJ a parameter in small units (a time constant in ms beside a drift per
    ms: column norms 10¹⁰ apart, JᵀJ's 10²⁰) would lose its variance to round-off.
    Scaled, the cut-off acts on the columns' angles only: the same result in any unit.
    """
    norms = np.linalg.norm(J, axis=0)
    d = np.where(norms > 0.0, 1.0 / np.where(norms > 0.0, norms, 1.0), 1.0)
    Js = J * d
    return np.linalg.pinv(Js.T @ Js) * np.outer(d, d)


def sandwich_covariance(J: np.ndarray, noise: NoiseModel) -> np.ndarray:
    """(JᵀJ)⁻¹ Jᵀ Σ J (JᵀJ)⁻¹ for residuals with the covariance Σ of ``noise``.

    Parameters
    ----------
    J : ndarray, shape (n, p)
        The Jacobian of the model output at the estimate, rows in sample order.
    noise : NoiseModel
        The residuals' AR model.

    Returns
    -------
    ndarray, shape (p, p)
        The covariance of the estimate (the pseudo-inverse where JᵀJ is singular).
    """
    inv = gram_inverse(J)
    a = np.r_[1.0, -np.asarray(noise.ar, dtype=float)]
    Z = lfilter([1.0], a, J[::-1], axis=0)[::-1]   # A⁻ᵀ J: the AR filter run backwards
    meat = noise.sigma_e**2 * (Z.T @ Z)
    return inv @ meat @ inv


def calibrated_covariance(J: np.ndarray, noise: NoiseModel, *, replicates: int = REPLICATES,
                          seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The sandwich covariance corrected for the bias of the residual-based noise model.

    Parameters
    ----------
    J : ndarray, shape (n, p)
        The Jacobian of the model output at the estimate.
    noise : NoiseModel
        The AR model estimated from the fit's residuals.
    replicates : int
        Simulated noise series.
    seed : int
        Seed of the simulation (the result is reproducible).

    Returns
    -------
    (ndarray, ndarray)
        The corrected covariance (p, p) and the variance factors applied (p,): the
        variance under ``noise`` over the mean variance estimated from residuals.
    """
    cov = sandwich_covariance(J, noise)
    p = J.shape[1]
    if noise.sigma_e == 0.0 or replicates < 1:
        return cov, np.ones(p)
    n = J.shape[0]
    norms = np.linalg.norm(J, axis=0)
    Q, _ = np.linalg.qr(J / np.where(norms > 0.0, norms, 1.0))   # the span, any units
    a = np.r_[1.0, -np.asarray(noise.ar, dtype=float)]
    burn = 0 if noise.order == 0 else min(20 * n, int(50.0 / max(1.0 - sum(noise.ar), 0.01)))
    rng = np.random.default_rng(seed)
    E = rng.standard_normal((n + burn, replicates)) * noise.sigma_e
    X = lfilter([1.0], a, E, axis=0)[burn:]
    R = X - Q @ (Q.T @ X)        # what the linearised fit leaves of the noise
    inv = gram_inverse(J)
    estimated = np.zeros(p)
    for b in range(replicates):
        m = fit_noise(R[:, b], n_params=p)
        Z = lfilter([1.0], np.r_[1.0, -np.asarray(m.ar, dtype=float)], J[::-1], axis=0)[::-1]
        estimated += np.diag(inv @ (m.sigma_e**2 * (Z.T @ Z)) @ inv)
    estimated /= replicates
    var = np.diag(cov)
    factor = np.where(estimated > 0.0, var / np.where(estimated > 0.0, estimated, 1.0), 1.0)
    d = np.sqrt(factor)
    return cov * np.outer(d, d), factor
