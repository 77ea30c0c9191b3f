"""Plant models from measured data: a FOPTD, SOPTD or IPTD fitted to a step test, with
intervals that hold up on correlated, quantised residuals, and verdicts on what the data
identify.

Modules: ``response`` (the models' exact responses to a held input, fractional delay),
``data`` (the checks a step test must pass; repeated time stamps read as one sample;
the sampling interval),
``noise`` (the residuals' AR model and the sandwich covariance), ``stepfit`` (what
every fit shares: :class:`StepFit`, the grid, the least squares, the drift, what leaves
a model not identified), ``foptd`` (:func:`fit_foptd`, :class:`FOPTDFit`),
``soptd`` (:func:`fit_soptd`), ``iptd`` (:func:`fit_iptd`), ``models``
(:func:`fit_model` by name). Imports ``model`` and ``errors`` only (numpy, scipy); never
CasADi.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .data import (
        MIN_ROWS,
        Labels,
        SamplingInterval,
        StepData,
        check_step_data,
        noise_level,
        sampling_interval,
    )
    from .foptd import PARAMETERS, FOPTDFit, fit_foptd
    from .iptd import IPTDFit, fit_iptd
    from .models import MODEL_ROWS, MODELS, fit_model
    from .noise import NoiseModel, autocorrelation, fit_noise, sandwich_covariance
    from .response import (
        InputSteps,
        foptd_response,
        input_steps,
        integrator_response,
        lag_response,
        plant_response,
        second_order_response,
    )
    from .soptd import SOPTDFit, fit_soptd
    from .stepfit import StepFit

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = ["MIN_ROWS", "Labels", "StepData", "check_step_data", "noise_level",
           "SamplingInterval", "sampling_interval",
           "PARAMETERS", "FOPTDFit", "fit_foptd",
           "SOPTDFit", "fit_soptd", "IPTDFit", "fit_iptd", "StepFit",
           "MODELS", "MODEL_ROWS", "fit_model",
           "NoiseModel", "autocorrelation", "fit_noise", "sandwich_covariance",
           "InputSteps", "foptd_response", "input_steps", "lag_response",
           "integrator_response", "plant_response", "second_order_response"]
