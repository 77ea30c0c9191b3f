"""Warnings on results that verify (optune.tuning.advice): the setpoint kick, t_s = inf,
gains at a bound; and that tune() puts them in ``result.notes`` for Python users."""

from __future__ import annotations

import numpy as np
import pytest

from optune.analysis import verify
from optune.model import FOPTD, PID
from optune.spec import Constraints, TuneSpec
from optune.tuning import tune
from optune.tuning.advice import KICK_RATIO, WARNING, is_warning, result_warnings

PLANT = FOPTD(1.0, 1.0, 0.3)
SPEC = TuneSpec(criterion="itae", horizon=10.0, tf=0.01,
                constraints=Constraints(max_overshoot_pct=0.0))
#: the paper optimum: max |u| 31.3 after the setpoint step, 1 at steady state
OPT = PID(kp=2.59819, ki=2.30826, kd=0.287016, tf=0.01)


def _warnings(pid: PID, spec: TuneSpec = SPEC, **kw: object) -> list[str]:
    return result_warnings(PLANT, spec, pid, verify(PLANT, pid, spec), **kw)  # type: ignore[arg-type]


def test_setpoint_kick_suggests_derivative_on_measurement() -> None:
    (w,) = _warnings(OPT)
    assert is_warning(w) and w.startswith(WARNING)
    assert "setpoint kick" in w and "controller.setpoint_weights.c: 0" in w
    assert "31.3" in w and f"{KICK_RATIO:g} x" in w


def test_no_kick_warning_with_derivative_on_measurement() -> None:
    c0 = PID(kp=OPT.kp, ki=OPT.ki, kd=OPT.kd, tf=OPT.tf, c=0.0)   # max |u| = kp = 2.6
    assert _warnings(c0, TuneSpec(criterion="itae", horizon=10.0, tf=0.01, c=0.0)) == []


def test_no_kick_warning_for_a_disturbance_only_spec() -> None:
    spec = TuneSpec(criterion="iae", horizon=10.0, tf=0.01, scenario="disturbance")
    assert not any("kick" in w for w in _warnings(OPT, spec))


def test_never_settles_is_a_warning() -> None:
    slow = PID(kp=0.05, ki=0.02)          # reaches 2 % of the setpoint long after 10 s
    assert verify(PLANT, slow, SPEC).feasible    # VERIFIED keeps its meaning ...
    ws = _warnings(slow)
    assert any("t_s = inf" in w and "never settles" in w for w in ws)   # ... with a warning


#: The constraints that bound the gains, in the table's order: the frequency-domain figures
#: (the loop gain's peaks and margins) and the limit on |u| (written out here, not read
#: from the table).
GAIN_LIMITS = ("max_sensitivity", "max_control", "min_phase_margin", "min_gain_margin",
               "min_delay_margin", "max_complementary_sensitivity", "max_control_sensitivity")


def test_gain_at_a_bound_is_a_warning() -> None:
    ws = _warnings(OPT, at_bound=["kp", "kd"])
    (w,) = [w for w in ws if w.startswith(f"{WARNING}kp, kd at the upper gain bound")]
    # it names every constraint that bounds the gains, none given
    assert w.endswith("without a limit that bounds the gains (constraints: "
                      + ", ".join(GAIN_LIMITS) + ")")
    # a given one is named as given; a limit that does not bound the gains (the overshoot,
    # t_s) is never named
    spec = TuneSpec(criterion="itae", horizon=10.0, tf=0.01,
                    constraints=Constraints(max_overshoot_pct=0.0, min_phase_margin=30.0,
                                            max_settling_time=9.0))
    (w,) = [w for w in _warnings(OPT, spec, at_bound=["kp"]) if "upper gain bound" in w]
    rest = [k for k in GAIN_LIMITS if k != "min_phase_margin"]
    assert w.endswith(f"(constraints: {', '.join(rest)}); the given min_phase_margin did not "
                      "bound them")
    assert "overshoot" not in w and "settling" not in w


@pytest.fixture(scope="module")
def paper_result():  # type: ignore[no-untyped-def]
    return tune(PLANT, SPEC)


def test_tune_carries_the_warnings_in_its_notes(paper_result) -> None:  # type: ignore[no-untyped-def]
    assert paper_result.verified
    kicks = [n for n in paper_result.notes if is_warning(n) and "setpoint kick" in n]
    assert len(kicks) == 1


def test_tune_at_the_gain_bound_warns() -> None:
    spec = TuneSpec(criterion="itae", horizon=10.0, tf=0.01, gain_bounds={"kp": (0.05, 1.0)},
                    constraints=Constraints(max_overshoot_pct=0.0))
    result = tune(PLANT, spec)
    assert result.pid.kp == pytest.approx(1.0, rel=0.02)
    assert any(is_warning(n) and "kp" in n and "upper gain bound" in n for n in result.notes)


def test_an_integrating_plant_with_integral_action_and_b_1_is_warned_about_overshoot() -> None:
    """With G ~ k/s and a PI, the setpoint error integrates to kp (1 - b)/ki (final-value
    theorem): checked here on the exact simulation, then the warning for b = 1."""
    from optune.analysis.simulation import simulate
    from optune.model.plants import IPTD

    plant = IPTD(0.5, 1.0)
    for b in (1.0, 0.5):
        pid = PID(0.5, 0.05, b=b)
        r = simulate(plant, pid, 400.0)
        assert float(np.trapezoid(r.r - r.y, r.t)) == pytest.approx(0.5 * (1 - b) / 0.05,
                                                                    abs=2e-3)
    spec = TuneSpec(structure="pi", constraints=Constraints(max_overshoot_pct=0.0))
    pid = PID(0.5, 0.05)
    notes = result_warnings(plant, spec, pid, verify(plant, pid, spec))
    assert any("integrates to kp (1 - b)/ki = 0" in n for n in notes)
    spec_b = TuneSpec(structure="pi", b=0.5, constraints=Constraints(max_overshoot_pct=0.0))
    pid_b = PID(0.5, 0.05, b=0.5)
    assert not any("integrates" in n for n in result_warnings(plant, spec_b, pid_b,
                                                               verify(plant, pid_b, spec_b)))
