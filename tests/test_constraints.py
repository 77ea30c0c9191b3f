"""The constraint table (issue 20): every row of :data:`optune.spec.CONSTRAINTS` has each
layer's piece - a measure and an excess (analysis), NLP rows (tuning/nlp.py), polish rows
(tuning/exact_polish.py), a label (reports), a YAML key, ``--set`` and a sweep axis, and a
bad-value test here. A constraint added to the table without one of them fails a test of
this file; one of these tables naming a key the table does not have fails too.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from optune.analysis.frequency import frequency_metrics
from optune.analysis.metrics import step_metrics
from optune.analysis.simulation import simulate, steady_input
from optune.analysis.verification import (
    EXCESS_FAILED,
    MEASURES,
    LoopFigures,
    excess,
    measure,
    verify,
)
from optune.cli import main
from optune.errors import ParameterError
from optune.io.robust import QUANTITY_LABELS
from optune.model.controller import PID, Structure
from optune.model.plants import FOPTD
from optune.spec import CONSTRAINT, CONSTRAINT_KEYS, CONSTRAINTS, FIELD, Constraints, TuneSpec
from optune.study.schema import SWEEPABLE_FIELDS
from optune.tuning import exact_polish, nlp
from optune.tuning.solver import nlp_key

PLANT = FOPTD(k=1.0, tau=1.0, theta=0.3)
PID0 = PID(kp=2.0, ki=2.5, kd=0.1, tf=0.01)   # 11.9 % overshoot, M_s 1.63, M_t 1.11

#: Per key: limits the table's rule refuses, each with what the message must say.
BAD_VALUES: dict[str, list[object]] = {
    "max_overshoot_pct": [-1.0, math.nan, "five"],
    "max_sensitivity": [1.0, 0.5, math.inf],
    "max_control": [0.0, -2.0, True],
    "max_settling_time": [0.0, -1.0, [1.0]],
    "max_rise_time": [0.0, -0.5, math.nan],
    "min_phase_margin": [0.0, 90.0, -30.0],
    "min_gain_margin": [1.0, 0.5, math.nan],
    "min_delay_margin": [0.0, -0.1, math.inf],
    "max_complementary_sensitivity": [1.0, 0.9, "1.3"],
    "max_control_sensitivity": [0.0, -1.0, math.nan],
}
#: Per key: a limit the table allows (for the rows and the measures' tests).
GOOD_VALUE: dict[str, float] = {
    "max_overshoot_pct": 5.0, "max_sensitivity": 1.6, "max_control": 20.0,
    "max_settling_time": 4.0, "max_rise_time": 2.0, "min_phase_margin": 45.0,
    "min_gain_margin": 2.0, "min_delay_margin": 0.1, "max_complementary_sensitivity": 1.3,
    "max_control_sensitivity": 20.0,
}


def test_every_table_row_has_every_piece() -> None:
    """A key of the table has a measure, NLP rows, polish rows, a report label, a YAML
    field, a sweep axis, a bad-value test and a good value; no piece names a key the
    table does not have."""
    keys = set(CONSTRAINT_KEYS)
    assert len(keys) == len(CONSTRAINTS)
    for name, table in (("MEASURES", MEASURES), ("NLP_ROWS", nlp.NLP_ROWS),
                        ("POLISH_ROWS", exact_polish.POLISH_ROWS),
                        ("BAD_VALUES", BAD_VALUES), ("GOOD_VALUE", GOOD_VALUE)):
        assert set(table) == keys, (name, keys ^ set(table))
    assert keys <= set(QUANTITY_LABELS)
    for c in CONSTRAINTS:
        assert c.label and c.symbol
        assert FIELD[c.key].path == c.path == f"constraints.{c.key}"
        assert FIELD[c.key].rule == c.rule
        assert c.path in SWEEPABLE_FIELDS
    names = [nlp.NLP_ROWS[k].name for k in CONSTRAINT_KEYS]
    assert len(set(names)) == len(names)
    assert tuple(f.name for f in dataclasses.fields(Constraints)) == CONSTRAINT_KEYS


@pytest.mark.parametrize("key", CONSTRAINT_KEYS)
@pytest.mark.parametrize("i", range(3))
def test_a_bad_limit_is_refused_naming_the_field(key: str, i: int) -> None:
    bad = BAD_VALUES[key][i]
    with pytest.raises(ParameterError, match=rf"^constraints\.{key}: must be"):
        Constraints(**{key: bad})


@pytest.mark.parametrize("key", CONSTRAINT_KEYS)
def test_a_bad_limit_in_yaml_exits_2_naming_the_yaml_path(
        key: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = BAD_VALUES[key][0]
    shown = "nan" if isinstance(bad, float) and math.isnan(bad) else bad
    cfg = tmp_path / "c.yaml"
    cfg.write_text("plant: {gain: 1, time_constant: 1, delay: 0.3}\n"
                   f"constraints: {{{key}: {shown}}}\n", encoding="utf-8")
    code = main(["validate", str(cfg)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith(f"optune: error: constraints.{key}: must be {CONSTRAINT[key].rule}")
    # and through --set, onto a config without it
    cfg.write_text("plant: {gain: 1, time_constant: 1, delay: 0.3}\n", encoding="utf-8")
    code = main(["validate", str(cfg), "--set", f"constraints.{key}={shown}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and f"constraints.{key}: must be" in err[0]


@pytest.mark.parametrize("key", CONSTRAINT_KEYS)
def test_a_good_limit_reads_from_yaml_and_set(key: str, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "c.yaml"
    cfg.write_text("plant: {gain: 1, time_constant: 1, delay: 0.3}\n", encoding="utf-8")
    code = main(["validate", str(cfg), "--set", f"constraints.{key}={GOOD_VALUE[key]}"])
    out = capsys.readouterr().out
    assert code == 0
    text = CONSTRAINT[key].text(GOOD_VALUE[key])
    assert text in " ".join(out.split())


def _figures(spec: TuneSpec) -> LoopFigures:
    H = spec.horizon_for(PLANT)
    sp = step_metrics(simulate(PLANT, PID0, H, scenario="setpoint"))
    dist = step_metrics(simulate(PLANT, PID0, H, scenario="disturbance"))
    return LoopFigures(PLANT, PID0, spec, sp, dist, frequency_metrics(PLANT, PID0))


def test_the_measures_are_the_figures_they_name() -> None:
    """Each measure against the metric it reads (computed here from the simulator and the
    frequency response directly)."""
    spec = TuneSpec(structure=Structure.PID, tf=0.01, scenario="both", horizon=10.0)
    f = _figures(spec)
    assert f.setpoint is not None and f.disturbance is not None
    expected = {
        "max_overshoot_pct": f.setpoint.overshoot_pct,
        "max_sensitivity": f.frequency.ms,
        "max_control": max(f.setpoint.max_u, f.disturbance.max_u,
                           abs(steady_input(PLANT, PID0, "setpoint")),
                           abs(steady_input(PLANT, PID0, "disturbance"))),
        "max_settling_time": f.setpoint.settling_time,
        "max_rise_time": f.setpoint.rise_time,
        "min_phase_margin": f.frequency.phase_margin,
        "min_gain_margin": f.frequency.gain_margin,
        "min_delay_margin": f.frequency.delay_margin,
        "max_complementary_sensitivity": f.frequency.mt,
        "max_control_sensitivity": f.frequency.ks,
    }
    for key in CONSTRAINT_KEYS:
        value = measure(key, f)
        assert value is not None and math.isfinite(value), key
        if key in expected:
            assert value == pytest.approx(expected[key], rel=1e-12), key


@pytest.mark.parametrize("key", CONSTRAINT_KEYS)
def test_excess_is_zero_at_the_tolerance_edge_and_signed(key: str) -> None:
    c = CONSTRAINT[key]
    lim = GOOD_VALUE[key]
    if not c.relative:
        edge = lim + c.tolerance
    else:
        edge = lim * (1.0 + c.tolerance) if c.sense == "<=" else lim * (1.0 - c.tolerance)
    assert abs(excess(key, edge, lim)) < 1e-12
    worse, better = (1.1, 0.9) if c.sense == "<=" else (0.9, 1.1)
    assert excess(key, lim * worse + (1.0 if lim == 0 else 0.0), lim) > 0.0
    assert excess(key, lim * better, lim) < 0.0
    assert excess(key, math.nan, lim) == EXCESS_FAILED
    bad_inf = math.inf if c.sense == "<=" else -math.inf
    assert excess(key, bad_inf, lim) == EXCESS_FAILED


@pytest.mark.parametrize("key", CONSTRAINT_KEYS)
def test_verify_judges_each_key_by_its_excess(key: str) -> None:
    """A limit just above the measured value is met, one well inside it is not, and the
    violation names the key."""
    base = TuneSpec(structure=Structure.PID, tf=0.01, horizon=10.0)
    value = measure(key, _figures(base))
    assert value is not None
    c = CONSTRAINT[key]
    loose = value * (1.05 if c.sense == "<=" else 0.95) + (0.5 if c.unit == "%" else 0.0)
    floor = 1.0 if c.rule == "> 1" else 0.0
    tight = value - 0.5 * (value - floor) if c.sense == "<=" else value * 1.25
    for limit, ok in ((loose, True), (tight, False)):
        try:
            cons = Constraints(**{key: limit})
        except ParameterError:
            continue    # outside the rule (e.g. a zero overshoot made tighter)
        ver = verify(PLANT, PID0, dataclasses.replace(base, constraints=cons))
        assert (key not in ver.failed) == ok, (key, limit, ver.violations)
        assert ok or limit < value or c.sense == ">="
        assert ver.measured[key] == pytest.approx(value, rel=1e-12)
        if not ok:
            assert any(v.startswith(f"{key}: ") for v in ver.violations)


@pytest.mark.parametrize("key", CONSTRAINT_KEYS)
def test_each_key_adds_its_nlp_rows(key: str) -> None:
    """The NLP of a spec with the constraint has rows the one without it lacks (their
    parameters set from the limit)."""
    spec0 = TuneSpec(structure=Structure.PID, tf=0.01, horizon=10.0, n_steps=120)
    spec = dataclasses.replace(spec0, constraints=Constraints(**{key: GOOD_VALUE[key]}))
    k0, k1 = nlp_key(spec0, 2), nlp_key(spec, 2)
    assert k1.constraints == (nlp.NLP_ROWS[key].name,) and k0.constraints == ()
    b0, b1 = nlp.build(k0), nlp.build(k1)
    assert len(b1.g_names) > len(b0.g_names)
    values = nlp.NLP_ROWS[key].values(GOOD_VALUE[key], 1.3, 1.0)
    neutral = nlp.NLP_ROWS[key].values(None, 1.3, 1.0)
    assert set(values) == set(neutral) and set(values) <= set(nlp.PARAMS)
    assert values != neutral


@pytest.mark.parametrize("key", CONSTRAINT_KEYS)
def test_each_key_has_polish_rows(key: str) -> None:
    """The polish's rows of the constraint: finite, one or more, and with an exact
    Jacobian of matching shape where the row has one."""
    spec = TuneSpec(structure=Structure.PID, tf=0.01, horizon=10.0, scenario="both",
                    constraints=Constraints(**{key: GOOD_VALUE[key]}))
    w = np.geomspace(nlp.MS_GRID[0], nlp.MS_GRID[-1], 400) / PLANT.theta
    rows = exact_polish.POLISH_ROWS[key]
    fd = exact_polish._fd_terms(PLANT, PID0, spec, 10.0, w, 1e-3)[1]
    assert fd.size >= 1 and np.all(np.isfinite(fd))
    assert exact_polish.exact_gradients_available(PLANT, spec) == rows.exact
    if rows.exact:
        _, _, g, G = exact_polish._exact_terms(PLANT, PID0, spec, 10.0, w, 1e-3)
        assert g.size >= 1 and G.shape == (g.size, 3)
        assert np.all(np.isfinite(G))


@pytest.mark.parametrize("key", [c.key for c in CONSTRAINTS
                                 if c.scope == "frequency" and c.key != "max_sensitivity"])
def test_the_exact_polish_jacobian_of_the_frequency_rows(key: str) -> None:
    """The exact polish's Jacobian of each frequency row (the margins by the implicit
    function theorem at their crossover, M_t and ||KS|| on the grid) against central
    differences of the rows themselves."""
    spec = TuneSpec(structure=Structure.PID, tf=0.01, horizon=10.0,
                    constraints=Constraints(**{key: GOOD_VALUE[key]}))
    w = np.geomspace(nlp.MS_GRID[0], nlp.MS_GRID[-1], 1600) / PLANT.theta
    rows = exact_polish.POLISH_ROWS[key].rows
    x = np.array([PID0.kp, PID0.ki, PID0.kd])

    def loop(v: np.ndarray, exact: bool = True):
        pid = PID(kp=v[0], ki=v[1], kd=v[2], tf=PID0.tf)
        lp = exact_polish._Loop(PLANT, pid, spec, {}, w, 1e-3)
        blocks = rows(lp, GOOD_VALUE[key], exact)
        return np.concatenate([b[0] for b in blocks]), (
            np.concatenate([b[1] for b in blocks]) if exact else None)

    g, G = loop(x)
    g_all = loop(x, exact=False)[0]
    for i in range(3):
        h = 1e-6 * max(abs(x[i]), 1.0)
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        if key.startswith("min_"):
            fd = (loop(xp)[0] - loop(xm)[0]) / (2 * h)
            assert G[:, i] == pytest.approx(fd, rel=1e-4, abs=1e-8), (key, i)
        else:
            # the rows of the grid points chosen at x (the smallest), and the limit row
            fd_all = (loop(xp, exact=False)[0] - loop(xm, exact=False)[0]) / (2 * h)
            picked = [int(np.argmin(np.abs(g_all - gj))) for gj in g]
            assert G[:, i] == pytest.approx(fd_all[picked], rel=1e-4, abs=1e-7), (key, i)
