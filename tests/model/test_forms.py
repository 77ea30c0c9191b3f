"""The industrial forms (optune.model.forms) against values computed by hand.

The paper optimum kp = 2.59819, ki = 2.30826 1/s, kd = 0.287016 s, tf = 0.01 s, by hand
(a pocket calculator, Åström & Hägglund, *Advanced PID Control*, sec. 3.4):

    Ti = kp/ki = 1.125605 s, Td = kd/kp = 0.1104677 s, N = Td/tf = 11.04677
    r = sqrt(1 - 4 Td/Ti) = sqrt(1 - 0.392562) = 0.779383
    Kc' = Kc (1 + r)/2 = 2.311585, Ti' = Ti (1 + r)/2 = 1.001441 s,
    Td' = Ti (1 - r)/2 = 0.1241640 s
    PB = 100/Kc = 38.48833 % (unit spans); spans 200 (output), 100 (input): 100/(2 Kc)
    = 19.24417 %; reset 60/Ti = 53.30465 repeats/min
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from optune.errors import ParameterError
from optune.model import PID, Forms, proportional_band, repeats_per_minute, time_in
from optune.spec import DisplayUnits

OPT = PID(kp=2.59819, ki=2.30826, kd=0.287016, tf=0.01)
REL = 2e-6


def test_ideal_and_filter_factor_by_hand() -> None:
    f = Forms.of(OPT)
    assert f.Kc == pytest.approx(2.59819, rel=REL)
    assert f.Ti == pytest.approx(1.125605, rel=REL)
    assert f.Td == pytest.approx(0.1104677, rel=REL)
    assert f.N == pytest.approx(11.04677, rel=REL)
    # N as optune's filter defines it: tf = kd/(N kp) (PID.tf_from_n) gives tf back
    assert PID.tf_from_n(OPT.kp, OPT.kd, f.N) == pytest.approx(OPT.tf, rel=1e-12)


def test_series_form_by_hand() -> None:
    f = Forms.of(OPT)
    assert f.series is not None and f.series_note == ""
    kc_s, ti_s, td_s = f.series
    assert kc_s == pytest.approx(2.311585, rel=REL)
    assert ti_s == pytest.approx(1.001441, rel=REL)
    assert td_s == pytest.approx(0.1241640, rel=REL)
    # the textbook's formulas, written out here independently of optune's
    Ti, Td = OPT.kp / OPT.ki, OPT.kd / OPT.kp
    r = math.sqrt(1.0 - 4.0 * Td / Ti)
    assert kc_s == pytest.approx(OPT.kp * (1 + r) / 2, rel=1e-12)
    assert ti_s == pytest.approx(Ti * (1 + r) / 2, rel=1e-12)
    assert td_s == pytest.approx(Ti * (1 - r) / 2, rel=1e-12)


@pytest.mark.parametrize("w", [0.01, 0.3, 1.0, 7.0, 100.0])
def test_series_equals_parallel_as_transfer_functions(w: float) -> None:
    # the unfiltered controller: Kc' (1 + 1/(Ti' s)) (1 + Td' s) == kp + ki/s + kd s
    kc_s, ti_s, td_s = Forms.of(OPT).series  # type: ignore[misc]
    s = 1j * w
    series = kc_s * (1 + 1 / (ti_s * s)) * (1 + td_s * s)
    parallel = OPT.kp + OPT.ki / s + OPT.kd * s
    assert series == pytest.approx(parallel, rel=1e-12)
    assert parallel == pytest.approx(complex(OPT.with_tf(0.0).frequency_response(
        np.array([w]))[0]), rel=1e-12)


def test_ideal_with_filter_equals_parallel() -> None:
    # Kc (1 + 1/(Ti s) + Td s/(Td/N s + 1)) == kp + ki/s + kd s/(tf s + 1), filter included
    f = Forms.of(OPT)
    for w in (0.1, 1.0, 10.0, 1000.0):
        s = 1j * w
        ideal = f.Kc * (1 + 1 / (f.Ti * s) + f.Td * s / (f.Td / f.N * s + 1))
        assert ideal == pytest.approx(complex(OPT.frequency_response(np.array([w]))[0]),
                                      rel=1e-12)


def test_proportional_band_and_reset_by_hand() -> None:
    f = Forms.of(OPT)
    assert f.pb_pct == pytest.approx(38.48833, rel=REL) and not f.spans
    assert f.repeats_per_min == pytest.approx(53.30465, rel=REL)
    g = Forms.of(OPT, output_span=200.0, input_span=100.0)
    assert g.pb_pct == pytest.approx(19.24417, rel=REL) and g.spans
    # a wider controller-output span means a smaller gain in span units: a wider band
    assert proportional_band(2.0, 1.0, 4.0) == pytest.approx(200.0)
    assert proportional_band(0.0) == math.inf
    assert repeats_per_minute(math.inf) == 0.0


def test_minutes_are_display_only() -> None:
    f = Forms.of(OPT, time_unit="min")
    d = f.as_dict()
    assert d["time_unit"] == "min"
    assert d["ideal"]["Ti"] == pytest.approx(1.125605 / 60, rel=REL)
    assert d["ideal"]["Td"] == pytest.approx(0.1104677 / 60, rel=REL)
    assert d["parallel"]["ki"] == pytest.approx(2.30826 * 60, rel=REL)   # 1/min
    assert d["parallel"]["kd"] == pytest.approx(0.287016 / 60, rel=REL)  # min
    assert d["series"]["Ti"] == pytest.approx(1.001441 / 60, rel=REL)
    # the band and the reset rate do not depend on the display unit
    assert d["reset_repeats_per_min"] == pytest.approx(53.30465, rel=REL)
    assert f.Ti == Forms.of(OPT).Ti                                      # kept in seconds
    assert time_in(120.0, "min") == 2.0


def test_no_series_form_for_complex_zeros() -> None:
    f = Forms.of(PID(kp=1.0, ki=1.0, kd=1.0))    # Ti = 1 s < 4 Td = 4 s
    assert f.series is None
    assert "no series" in f.series_note and "4 Td" in f.series_note
    assert f.as_dict()["series"] is None


def test_p_pi_and_zero_gain() -> None:
    pi = Forms.of(PID(kp=2.0, ki=1.0))
    assert pi.N is None and pi.series == (2.0, 2.0, 0.0)
    p = Forms.of(PID(kp=2.0))
    assert p.Ti == math.inf and p.repeats_per_min == 0.0
    zero = Forms.of(PID(kp=0.0, ki=1.0))
    assert zero.Kc is None and zero.pb_pct is None and zero.as_dict()["ideal"] is None


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(time_unit="d"), r"^units\.time: must be one of s, min, h, got 'd'$"),
    (dict(output_span=1.0), r"^plant\.units: needs both"),
    (dict(output_span=-1.0, input_span=1.0), r"^plant\.units\.output_span: must be"),
])
def test_forms_refuse_bad_units(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        Forms.of(OPT, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(time="hours"), r"^time_unit: must be one of s, min, h, got 'hours'$"),
    (dict(output_span=0, input_span=1), r"^units\.output_span: must be > 0 or null, got 0$"),
    (dict(input_span=1), r"^units\.output_span: required with input_span"),
])
def test_display_units_name_the_field(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        DisplayUnits(**kwargs)  # type: ignore[arg-type]
