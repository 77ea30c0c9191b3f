"""Tests of optune.model.plants (the FOPTD): FOPTD validation, ratio, exact frequency response."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from optune.errors import OptuneError, ParameterError
from optune.model.plants import BENCHMARK_PLANTS, FOPTD, PAPER_PLANT

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize(
    "params, field",
    [
        (dict(k=NAN, tau=1.0, theta=0.3), "k"),
        (dict(k=INF, tau=1.0, theta=0.3), "k"),
        (dict(k=-INF, tau=1.0, theta=0.3), "k"),
        (dict(k=0.0, tau=1.0, theta=0.3), "k"),
        (dict(k=-0.0, tau=1.0, theta=0.3), "k"),
        (dict(k=1.0, tau=NAN, theta=0.3), "tau"),
        (dict(k=1.0, tau=INF, theta=0.3), "tau"),
        (dict(k=1.0, tau=0.0, theta=0.3), "tau"),
        (dict(k=1.0, tau=-1.0, theta=0.3), "tau"),
        (dict(k=1.0, tau=1.0, theta=NAN), "theta"),
        (dict(k=1.0, tau=1.0, theta=INF), "theta"),
        (dict(k=1.0, tau=1.0, theta=-0.1), "theta"),
        (dict(k=1.0, tau=1.0, theta=-1e-300), "theta"),
        (dict(k="one", tau=1.0, theta=0.3), "k"),
        (dict(k=1.0, tau=None, theta=0.3), "tau"),
    ],
)
def test_invalid_plant_is_rejected_naming_the_field(params: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=rf"^{field}: "):
        FOPTD(**params)


def test_parameter_error_is_a_value_error_and_an_optune_error() -> None:
    with pytest.raises(ValueError):
        FOPTD(1.0, -1.0, 0.3)
    with pytest.raises(OptuneError):
        FOPTD(1.0, 1.0, -0.3)


@pytest.mark.parametrize(
    "k, tau, theta", [(1, 1, 0), (-2.0, 3.0, 0.6), (1e-6, 1e3, 1e-3), (np.float64(2.5), 1, 4)]
)
def test_valid_plants_are_stored_as_floats(k, tau, theta) -> None:
    p = FOPTD(k, tau, theta)
    assert (p.k, p.tau, p.theta) == (float(k), float(tau), float(theta))
    assert all(type(v) is float for v in (p.k, p.tau, p.theta))
    assert p.ratio == pytest.approx(float(theta) / float(tau), rel=1e-15)


def test_plant_is_frozen_and_hashable() -> None:
    p = FOPTD(1.0, 2.0, 0.5)
    with pytest.raises(AttributeError):
        p.k = 2.0  # type: ignore[misc]
    assert p == FOPTD(1, 2, 0.5) and hash(p) == hash(FOPTD(1, 2, 0.5))


def test_paper_plant_is_the_papers_process() -> None:
    assert (PAPER_PLANT.k, PAPER_PLANT.tau, PAPER_PLANT.theta) == (1.0, 1.0, 0.3)


@pytest.mark.parametrize("name", sorted(BENCHMARK_PLANTS))
def test_benchmark_catalogue_spans_lag_to_delay_dominant(name: str) -> None:
    p = BENCHMARK_PLANTS[name]
    assert isinstance(p, FOPTD)
    ratios = sorted(q.ratio for q in BENCHMARK_PLANTS.values())
    assert ratios[0] <= 0.1 and ratios[-1] >= 5.0
    if name == "reverse-acting":
        assert p.k < 0


@pytest.mark.parametrize("plant", [PAPER_PLANT, FOPTD(-2.0, 3.0, 0.6), FOPTD(0.5, 10.0, 0.0)])
def test_frequency_response_is_the_exact_formula(plant: FOPTD) -> None:
    w = np.concatenate([[0.0], np.logspace(-3, 3, 61)])
    got = plant.frequency_response(w)
    for wi, gi in zip(w, got, strict=False):
        ref = plant.k * cmath.exp(-1j * wi * plant.theta) / (1j * wi * plant.tau + 1.0)
        assert abs(gi - ref) <= 1e-14 * max(1.0, abs(ref))
    # magnitude is the lag's only; the delay contributes the phase -w theta exactly
    assert np.allclose(np.abs(got), abs(plant.k) / np.sqrt(1 + (w * plant.tau) ** 2), rtol=1e-13)
    rot = got / np.sign(plant.k) * np.exp(1j * (w * plant.theta + np.arctan(w * plant.tau)))
    assert np.allclose(np.angle(rot), 0.0, atol=1e-10)


def test_frequency_response_scalar_and_dc_gain() -> None:
    p = FOPTD(-2.0, 3.0, 0.6)
    assert complex(p.frequency_response(0.0)) == -2.0
    assert np.shape(p.frequency_response(1.0)) == ()
    w_corner = 1.0 / p.tau  # |G| = |k|/sqrt(2) at the corner frequency
    assert abs(p.frequency_response(w_corner)) == pytest.approx(2.0 / math.sqrt(2.0), rel=1e-14)
