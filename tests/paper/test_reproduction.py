"""Reproduction of the paper (Enwerem & Okoro): every printed number against optune.

Tolerance policy. The paper prints 2-4 decimals. A number optune recomputes exactly
(Routh entries, Z-N settings, poles, ultimate point) must agree to half a unit of the
last printed digit (the paper rounded) - or one unit where the paper demonstrably
truncated (e.g. 1/1.8 = 0.5556 printed as 0.555). Simulated metrics come from MATLAB /
Simulink with a variable-step solver (default RelTol 1e-3), so they get one unit of the
last printed digit; where the paper's simulation used a different definition or model
(derivative filter, stepinfo's last-sample y_final), the test checks against that
definition and says so. Known, explained residuals are asserted as such (direction and
size), so a change in them is noticed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import control
import numpy as np
import pytest

from optune.model.controller import PID
from optune.model.plants import PAPER_PLANT
from optune.paper.reproduction import (
    HORIZON,
    FigureData,
    PaperReproduction,
    figure_data,
    format_report,
    pade_sensitivity_peak,
    plot_responses,
    reproduce,
)


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("paper")


@pytest.fixture(scope="module")
def rep(out_dir: Path) -> PaperReproduction:
    return reproduce(out_dir, figures=True)


def half(decimals: int) -> float:
    """Half a unit of the last printed digit (+ a hair for binary rounding)."""
    return 0.5 * 10.0**-decimals * (1 + 1e-9)


def unit(decimals: int) -> float:
    return 10.0**-decimals * (1 + 1e-9)


# --------------------------------------------------------------------------- Table 1, Routh
def test_routh_array_entries(rep: PaperReproduction) -> None:
    # 0.3 s^2 + (2.3 - 0.3K) s + (2 + 2K): rows s^2 [0.3, 2+2K], s^1 [2.3-0.3K], s^0 [2+2K]
    expected = [[(0.3, 0.0), (2.0, 2.0)], [(2.3, -0.3), (0.0, 0.0)], [(2.0, 2.0), (0.0, 0.0)]]
    for row, exp in zip(rep.routh, expected, strict=True):
        for (a, b), (ea, eb) in zip(row, exp, strict=True):
            assert (a, b) == pytest.approx((ea, eb), abs=1e-12)


def test_routh_interval_and_ku(rep: PaperReproduction) -> None:
    lo, hi = rep.routh_interval
    assert lo == pytest.approx(-1.0, abs=1e-12)
    assert hi == pytest.approx(23.0 / 3.0, rel=1e-12)       # 2.3/0.3
    assert round(hi, 2) == 7.67                              # the paper's k_u
    assert rep.interval_check[1] == pytest.approx(hi, rel=1e-9)  # frequency-domain route


def test_routh_tu_is_the_loop_oscillation_not_the_plot_reading(rep: PaperReproduction) -> None:
    w = math.sqrt((2 + 2 * 23 / 3) / 0.3)
    assert rep.routh_wu == pytest.approx(w, rel=1e-12)
    assert rep.routh_tu == pytest.approx(0.8266, abs=half(4))
    # the paper's 0.8219 s was read off a plot: 0.57 % short
    c = rep.comparison("Table 1", "T_u [s]")
    assert not c.agrees and c.rel_dev == pytest.approx(0.0057, abs=5e-4) and "plot" in c.note


# --------------------------------------------------------------------------- Table 3, eq. (8)
def test_table3_with_paper_tu(rep: PaperReproduction) -> None:
    z = rep.zn_case1_paper_tu
    assert z["p"].kp == pytest.approx(3.83, abs=half(2))
    assert z["pi"].kp == pytest.approx(3.45, abs=half(2))
    Kc, Ti, Td = z["pid"].ideal()
    assert (Kc, Ti, Td) == pytest.approx((4.6, 0.411, 0.103), abs=half(3))
    assert z["pid"].ki == pytest.approx(11.194, abs=half(3))
    assert z["pid"].kd == pytest.approx(0.473, abs=half(3))


def test_table3_pi_ti_is_inconsistent_with_table2(rep: PaperReproduction) -> None:
    # the paper prints 0.428 s; its own rule 0.83 T_u gives 0.682 s
    Ti = rep.zn_case1_paper_tu["pi"].ideal()[1]
    assert Ti == pytest.approx(0.83 * 0.8219, rel=1e-12)
    assert not rep.comparison("Table 3", "PI tau_i [s]").agrees


def test_table3_with_own_tu(rep: PaperReproduction) -> None:
    Kc, Ti, Td = rep.zn_case1_own_tu["pid"].ideal()
    assert (Ti, Td) == pytest.approx((0.5 * rep.routh_tu, 0.125 * rep.routh_tu), rel=1e-12)


def test_closed_loop_eq8(rep: PaperReproduction) -> None:
    # the paper prints 4 significant digits: half a unit of each printed digit
    num, den = rep.closed_loop_paper_tu
    printed_num = ((-0.1418, 4), (-0.4348, 4), (5.842, 3), (22.39, 2))
    printed_den = ((0.1582, 4), (1.865, 3), (7.842, 3), (22.39, 2))
    for got, (exp, d) in zip(num, printed_num, strict=True):
        assert got == pytest.approx(exp, abs=half(d))
    for got, (exp, d) in zip(den, printed_den, strict=True):
        assert got == pytest.approx(exp, abs=half(d))


def test_closed_loop_eq8_matches_the_state_space_loop(rep: PaperReproduction) -> None:
    # independent check: python-control's Padé and feedback give the same polynomials
    pid = rep.zn_case1_paper_tu["pid"]
    n, d = control.pade(0.3, 1)
    G = control.tf(n, d) * control.tf([1], [1, 1])
    C = control.tf([pid.kd, pid.kp, pid.ki], [1, 0])
    T = control.feedback(C * G, 1)
    num, den = (np.squeeze(x) for x in control.tfdata(T))
    scale = rep.closed_loop_paper_tu[1][0] / den[0]
    assert np.allclose(den * scale, rep.closed_loop_paper_tu[1], rtol=1e-9)
    assert np.allclose(num * scale, rep.closed_loop_paper_tu[0], rtol=1e-9)


# --------------------------------------------------------------------------- Case 2, Table 4
def test_exact_ultimate_point(rep: PaperReproduction) -> None:
    up = rep.ultimate
    assert up.wc == pytest.approx(5.8047, abs=half(4))
    assert up.ku == pytest.approx(5.8902, abs=half(4))
    assert up.tu == pytest.approx(1.0824, abs=half(4))
    # 15.40255 vs the paper's 15.4026: MATLAB's margin() is itself numerical -> one unit
    assert up.gm_db == pytest.approx(15.4026, abs=unit(4))


def test_table4(rep: PaperReproduction) -> None:
    z = rep.zn_case2
    assert z["p"].kp == pytest.approx(2.9451, abs=half(4))
    assert z["pi"].ideal()[:2] == pytest.approx((2.6506, 0.8984), abs=half(4))
    assert z["pid"].ideal() == pytest.approx((3.5341, 0.5412, 0.1353), abs=half(4))
    assert z["pid"].kd == pytest.approx(0.4782, abs=half(4))
    # Ki = 6.5301 is the paper's ratio of rounded values (6.53012); ours 6.52988
    assert z["pid"].ki == pytest.approx(6.5301, abs=3e-4)


# --------------------------------------------------------------------------- Table 5, phase
def test_poles_table(rep: PaperReproduction) -> None:
    for K, (re, im) in ((4.6, (-1.5333, 5.9146)), (5.0, (-1.3333, 6.1824))):
        p = rep.p_loop_poles[K]
        assert np.allclose(sorted(p.real), [re, re], atol=half(4))
        assert np.allclose(sorted(p.imag), [-im, im], atol=half(4))


def test_loop_is_not_minimum_phase(rep: PaperReproduction) -> None:
    # the paper claims minimum phase; the Padé numerator 2 - 0.3 s gives a zero at +6.67
    assert rep.minimum_phase is False
    assert np.allclose(rep.p_loop_zeros, [2 / 0.3], rtol=1e-9)
    rhp = rep.pid_loop_zeros[rep.pid_loop_zeros.real > 0]
    assert np.allclose(rhp, [2 / 0.3], rtol=1e-6)


def test_damping_ratios(rep: PaperReproduction) -> None:
    # "damping ratios of 0.473 (twice) and 1" are those of eq. (8)'s poles
    assert sorted(np.round(rep.pid_loop_damping, 3)) == [0.473, 0.473, 1.0]


# --------------------------------------------------------------------------- Table 6
def test_case1_matches_pade_loop_with_simulink_filter(rep: PaperReproduction) -> None:
    # Padé(1) loop with Simulink's PID-block filter N = 100 (tf = 0.01 s)
    m = rep.simulation("case1", "paper", "pade-1", 0.01).metrics
    assert m.settling_time == pytest.approx(1.83, abs=unit(2))
    assert 0.13 <= m.rise_time < 0.145    # Table 6 truncates to 0.13, Table 7 rounds to 0.14
    assert m.peak == pytest.approx(1.44, abs=half(2))
    assert m.overshoot_pct == pytest.approx(44.1, abs=half(1))
    assert m.ess == 0.0


def test_case1_ideal_derivative_differs_by_definition(rep: PaperReproduction) -> None:
    r = rep.simulation("case1", "paper", "pade-1", 0.0)
    assert r.metrics.settling_time == pytest.approx(1.853, abs=2e-3)  # not 1.83
    assert r.metrics.rise_time == pytest.approx(0.158, abs=2e-3)      # not 0.13/0.14
    # the y(0+) hypothesis: measuring from y(0+) = -0.90 makes it worse, not better
    assert r.y0_plus == pytest.approx(-0.8975, abs=5e-4)
    assert r.rise_time_from_y0 > 0.2
    c = rep.comparison("Table 6", "Case 1 t_r [s]", "paper gains, Padé(1) loop, tf = 0 s, rise")
    assert not c.agrees and "yinit = 0" in c.note


def test_case2_exact_delay(rep: PaperReproduction) -> None:
    for tf in (0.0, 0.01):
        m = rep.simulation("case2", "paper", "exact-delay", tf).metrics
        assert 0.12 <= m.rise_time < 0.13                      # paper truncates to 0.12
        assert m.ess == 0.0
        # known residual: the paper's peak 1.56 / 56.4 % sits 1-1.5 % higher (jumps of
        # the neutral loop vs Simulink's derivative and delay-buffer approximation)
        assert 1.53 < m.peak < 1.56
        assert 53.0 < m.overshoot_pct < 56.4
    m = rep.simulation("case2", "paper", "exact-delay", 0.01).metrics
    assert m.settling_time == pytest.approx(1.70, abs=half(2))
    assert rep.simulation("case2", "paper", "exact-delay", 0.0).metrics.settling_time == (
        pytest.approx(1.672, abs=2e-3))


# --------------------------------------------------------------------------- Table 7
def test_zn_row_matches_pade_model_not_exact_delay(rep: PaperReproduction) -> None:
    pade = rep.simulation("case1", "paper", "pade-1", 0.01).metrics
    exact = rep.simulation("case1", "paper", "exact-delay", 0.01).metrics
    # 44.08 %: one unit of the printed 0.1 % of Table 6 (solver tolerance), see module doc
    assert pade.overshoot_pct == pytest.approx(44.08, abs=0.1)
    assert exact.overshoot_pct > 90.0     # the real plant overshoots about 100 %


def test_imc_row_exact_delay_stepinfo_last_sample(rep: PaperReproduction) -> None:
    r = rep.simulation("imc", "paper", "exact-delay")
    # MATLAB stepinfo(y, t): y_final = y(10 s) = 0.9986 (the loop has not settled)
    si = r.stepinfo_last
    assert si.yfinal == pytest.approx(0.9986, abs=1e-4)
    assert si.settling_time == pytest.approx(5.99, abs=unit(2))
    assert si.rise_time == pytest.approx(3.22, abs=half(2))
    # about the true final value 1 the settling time is 6.08 s
    assert r.metrics.settling_time == pytest.approx(6.08, abs=0.01)
    assert r.metrics.overshoot_pct == 0.0
    assert r.metrics.peak == pytest.approx(0.999, abs=half(3))


@pytest.mark.parametrize("key, ts, tr, ov, pk", [
    ("simc-tight", 1.82, 0.57, 4.12, 1.04),
    ("simc-smooth", 1.64, 0.85, 0.07, 1.00),
])
def test_simc_rows_exact_delay_paper_gains(key, ts, tr, ov, pk, rep: PaperReproduction) -> None:
    m = rep.simulation(key, "paper", "exact-delay").metrics
    assert m.settling_time == pytest.approx(ts, abs=half(2))
    assert m.rise_time == pytest.approx(tr, abs=half(2))
    assert m.overshoot_pct == pytest.approx(ov, abs=unit(2))
    assert m.peak == pytest.approx(pk, abs=half(2))
    assert m.ess == 0.0


def test_simc_tight_overshoot_needs_the_rounded_gain(rep: PaperReproduction) -> None:
    # 1.67 gives 4.12 %; the unrounded 1/0.6 gives 4.05 %
    assert rep.simulation("simc-tight", "optune", "exact-delay").metrics.overshoot_pct == (
        pytest.approx(4.05, abs=0.01))


def test_simc_rows_do_not_match_the_pade_model(rep: PaperReproduction) -> None:
    m = rep.simulation("simc-tight", "paper", "pade-1").metrics
    assert abs(m.overshoot_pct - 4.12) > 0.5   # 3.1 % on the Padé model


# --------------------------------------------------------------------------- comparisons
def test_every_disagreement_is_explained(rep: PaperReproduction) -> None:
    bad = [c for c in rep.comparisons if not c.agrees and not c.note]
    assert bad == []


def test_comparison_arithmetic(rep: PaperReproduction) -> None:
    for c in rep.comparisons:
        assert c.abs_dev == pytest.approx(c.optune - c.paper)
        if c.paper:
            assert c.rel_dev == pytest.approx((c.optune - c.paper) / abs(c.paper))
    assert len(rep.comparisons) > 100


# --------------------------------------------------------------------------- baselines, M_s
def test_baselines_cover_every_rule(rep: PaperReproduction) -> None:
    names = [b.name for b in rep.baselines]
    assert names[:2] == ["zn-pade", "zn-exact"] and len(names) == 11
    simc = next(b for b in rep.baselines if b.name == "simc-tight")
    assert simc.ms_exact == pytest.approx(1.59, abs=0.01)   # Grimholt & Skogestad's value


def test_pade_sensitivity_peak_against_python_control() -> None:
    pid = PID(kp=1 / 0.6, ki=1 / 0.6)
    n, d = control.pade(0.3, 1)
    L = control.tf([pid.kp, pid.ki], [1, 0]) * control.tf(n, d) * control.tf([1], [1, 1])
    w = np.logspace(-3, 4, 200001)
    ms_ref = float(np.max(np.abs(1 / (1 + L(1j * w)))))
    assert pade_sensitivity_peak(PAPER_PLANT, pid, 1) == pytest.approx(ms_ref, rel=1e-6)


def test_pade_sensitivity_peak_unstable_is_inf() -> None:
    assert pade_sensitivity_peak(PAPER_PLANT, PID(kp=8.0), 1) == math.inf


# --------------------------------------------------------------------------- files
def test_paper_json(rep: PaperReproduction, out_dir: Path) -> None:
    path = out_dir / "paper.json"
    assert path in rep.files

    def no_constants(name: str) -> None:
        raise ValueError(f"non-JSON constant {name}")

    data = json.loads(path.read_text(encoding="utf-8"), parse_constant=no_constants)
    for key in ("routh_ku", "routh_tu", "exact_ku", "exact_tu", "exact_wc", "baselines"):
        assert key in data
    assert data["routh_ku"] == pytest.approx(23 / 3)
    assert data["exact_ku"] == pytest.approx(5.8902, abs=half(4))
    metric_keys = {"rise_time", "settling_time", "overshoot_pct", "peak", "ess", "ise", "iae",
                   "itae", "ms"}
    assert len(data["baselines"]) == 11
    for b in data["baselines"]:
        assert {"name", "kp", "ki", "kd", "tf", "metrics_exact", "metrics_pade"} <= set(b)
        assert set(b["metrics_exact"]) == metric_keys == set(b["metrics_pade"])
        assert isinstance(b["metrics_exact"]["ms"], float)


def test_figures_written(rep: PaperReproduction, out_dir: Path) -> None:
    names = {"oscillation_pade.png", "oscillation_exact.png", "pade_p_gains.png",
             "two_cases.png", "controllers.png"}
    for name in names:
        path = out_dir / name
        assert path in rep.files
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figure_data_and_plot_responses(rep: PaperReproduction,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The figures' data are computed first (the tables' responses reused); the plotting
    function only draws the responses it is given."""
    import matplotlib

    matplotlib.use("Agg")
    import optune.paper.reproduction as repro

    case1 = repro.simulate_pade(PAPER_PLANT, PID(kp=4.6, ki=11.194, kd=0.473), 1, HORIZON)
    responses = {(c, "paper", m, tf): case1
                 for c in ("case1", "case2", "imc", "simc-tight", "simc-smooth")
                 for m in ("pade-1", "exact-delay") for tf in (0.0, 0.01)}
    figs = figure_data(PAPER_PLANT, HORIZON, responses, ku_pade=rep.routh_ku,
                       ku_exact=rep.ultimate.ku)
    assert [f.name for f in figs] == ["oscillation_pade.png", "oscillation_exact.png",
                                      "pade_p_gains.png", "two_cases.png", "controllers.png"]
    assert all(isinstance(f, FigureData) for f in figs)
    assert [f.setpoint for f in figs] == [None, None, None, 1.0, 1.0]
    # the step responses of the tables are reused, not re-run
    assert all(resp is case1 for f in figs[3:] for _, resp, _ in f.curves)
    assert figs[0].curves[0][0] == f"K = k_u = {rep.routh_ku:.4g}"

    def refuse(*args, **kwargs):
        raise AssertionError("the plot simulated")

    monkeypatch.setattr(repro, "simulate", refuse)
    monkeypatch.setattr(repro, "simulate_pade", refuse)
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.subplots()
    two = figs[3]
    assert plot_responses(two.curves, title=two.title, setpoint=two.setpoint, ax=ax) is fig
    ys = [line.get_ydata() for line in ax.get_lines()]
    assert len(ys) == 4  # three curves and the setpoint line
    np.testing.assert_array_equal(ys[0], case1.y)


def test_figure_titles_are_words_not_latex_labels(rep: PaperReproduction) -> None:
    """The titles name the paper's figure by its number; the LaTeX label is kept apart."""
    import optune.paper.reproduction as repro

    case1 = repro.simulate_pade(PAPER_PLANT, PID(kp=4.6, ki=11.194, kd=0.473), 1, HORIZON)
    responses = {(c, "paper", m, tf): case1
                 for c in ("case1", "case2", "imc", "simc-tight", "simc-smooth")
                 for m in ("pade-1", "exact-delay") for tf in (0.0, 0.01)}
    figs = figure_data(PAPER_PLANT, HORIZON, responses, ku_pade=rep.routh_ku,
                       ku_exact=rep.ultimate.ku)
    for f in figs:
        assert "fig:" not in f.title and "(paper Fig. " in f.title, f.title
    assert [f.label for f in figs] == ["fig:constamp", "fig:constampnq", "fig:piddiffgain",
                                       "fig:twocases", "fig:imcvssimc"]
    assert [f.title.rsplit("Fig. ", 1)[1] for f in figs] == ["2)", "4)", "5)", "6)", "7)"]


def test_no_files_without_out_dir(tmp_path: Path) -> None:
    rep = reproduce(None, figures=True)
    assert rep.files == ()


def test_format_report(rep: PaperReproduction, capsys: pytest.CaptureFixture[str]) -> None:
    text = format_report(rep)
    assert capsys.readouterr().out == ""          # library code never prints
    for needle in ("Routh", "7.6667", "0.8219", "5.8902", "minimum phase: NO", "+6.6667",
                   "Table 7 (tab:perfchar)", "DIFF", "paper.json"):
        assert needle in text
    assert len(text.splitlines()) > 100


def test_report_and_json_cite_the_paper(rep: PaperReproduction) -> None:
    from optune.paper import PAPER_CITATION

    assert "Enwerem" in PAPER_CITATION and "Okoro" in PAPER_CITATION
    assert "Optimal Controller Tuning Technique for a First-Order Process with Time Delay" \
        in PAPER_CITATION
    assert f"cite: {PAPER_CITATION}" in format_report(rep).splitlines()[:3]
    assert rep.as_dict()["citation"] == PAPER_CITATION
