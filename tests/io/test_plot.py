"""Tests of optune.io.plot: the figures draw the data they are given and compute nothing.

The data come from the analysis layer (:func:`optune.analysis.simulate`,
:func:`optune.analysis.loop_frequency_responses`); the figures are checked by the lines
they hold.
"""

from __future__ import annotations

import math
from dataclasses import replace

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.colors import to_hex  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import optune.analysis.frequency as frequency  # noqa: E402
import optune.analysis.simulation as simulation  # noqa: E402
import optune.io.plot as plot  # noqa: E402
from optune.analysis import (  # noqa: E402
    PlantSet,
    frequency_metrics,
    loop_frequency_responses,
    set_envelope,
    simulate,
)
from optune.io.plot import (  # noqa: E402
    bode_figure,
    envelope_figure,
    figure_bytes,
    nyquist_figure,
    sensitivity_figure,
    step_figure,
)
from optune.model.controller import PID  # noqa: E402
from optune.model.plants import FOPTD  # noqa: E402
from optune.spec import TuneSpec, Uncertainty  # noqa: E402

PLANT = FOPTD(k=1.0, tau=1.0, theta=0.3)
LOOPS = [("optimum", PID(kp=2.0, ki=2.5, kd=0.3, tf=0.02)), ("pi", PID(kp=0.6, ki=0.6))]
#: the optimum's margins as optune computes them (the figures are given them)
MARGINS = frequency_metrics(PLANT, LOOPS[0][1])
#: twelve controllers: one figure must keep them apart
TWELVE = [(f"c{i}", PID(kp=0.4 + 0.1 * i, ki=0.5 + 0.1 * i, kd=0.02 * i, tf=0.02))
          for i in range(12)]


@pytest.fixture(scope="module")
def loops():
    return loop_frequency_responses(PLANT, LOOPS)


@pytest.fixture(scope="module")
def twelve():
    return loop_frequency_responses(PLANT, TWELVE)


@pytest.fixture(scope="module")
def twelve_steps():
    return [(label, simulate(PLANT, pid, 5.0)) for label, pid in TWELVE]


@pytest.fixture(scope="module")
def curves():
    return [(label, simulate(PLANT, pid, 10.0)) for label, pid in LOOPS]


@pytest.fixture
def no_computation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every simulation and frequency evaluation fail: the figures must not need one."""
    def refuse(*args, **kwargs):
        raise AssertionError("a figure computed data")

    for mod, names in ((frequency, ("loop_response", "frequency_grid",
                                    "common_frequency_grid", "loop_frequency_responses")),
                       (simulation, ("simulate", "simulate_pade"))):
        for name in names:
            monkeypatch.setattr(mod, name, refuse)


def test_the_plot_module_holds_no_computation() -> None:
    """Nothing to simulate or evaluate a loop with is even in the module's namespace
    (so the monkeypatching of :func:`no_computation` covers every route)."""
    for name in ("loop_response", "frequency_grid", "common_frequency_grid",
                 "loop_frequency_responses", "frequency_metrics", "simulate", "simulate_pade"):
        assert not hasattr(plot, name), name


def _labelled(ax) -> dict[str, object]:
    return {line.get_label(): line for line in ax.get_lines()}


def test_nyquist_draws_the_given_loops(loops, no_computation) -> None:
    fig = nyquist_figure(loops, ms_limit=1.4, ms_achieved=1.6)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    lines = _labelled(ax)
    for d in loops:
        x, y = lines[d.label].get_data()
        n = x.size        # a prefix of the loop's points (below the decimation limit)
        assert 10 < n <= d.w.size
        np.testing.assert_array_equal(x, d.L.real[:n])
        np.testing.assert_array_equal(y, d.L.imag[:n])
    assert any(k.startswith("M_s limit 1.4") for k in lines)
    assert any(k.startswith("achieved M_s = 1.600") for k in lines)


def test_nyquist_curves_end_after_the_first_turn(loops, no_computation) -> None:
    """The delay spirals are cut: each curve ends where |L| < min_gain or half a turn past
    -180°, but never before the point nearest -1 (the peak of |S|)."""
    (ax,) = nyquist_figure(loops).axes
    lines = _labelled(ax)
    for d in loops:
        n = lines[d.label].get_xdata().size
        assert n < d.w.size                                     # something was cut
        phase = np.degrees(np.unwrap(np.angle(d.L)))
        i_ms = int(np.argmax(np.abs(d.S)))
        assert n > i_ms                                         # the M_s point is drawn
        assert phase[n - 1] >= -180.0 - 360.0 * plot.NYQUIST_TURNS - 12.0 or n == i_ms + 2
        assert np.abs(d.L[n - 1]) >= 0.9 * plot.NYQUIST_MIN_GAIN or n == i_ms + 2
    legend = ax.get_legend()
    assert "curves end at |L| < 0.05" in legend.get_title().get_text()


def test_nyquist_mirror_is_dropped_or_labelled(loops, no_computation) -> None:
    (ax,) = nyquist_figure(loops).axes
    assert len(ax.get_lines()) == len(loops) + 3        # loops, -1 and the two axes lines
    assert not any(line.get_label().startswith("_child") and line.get_linestyle() == "--"
                   for line in ax.get_lines())
    (ax,) = nyquist_figure(loops, mirror=True).axes
    mirror = [t.get_text() for t in ax.get_legend().get_texts() if "ω < 0" in t.get_text()]
    assert mirror == ["optimum, ω < 0 (mirror image)"]


def test_nyquist_ms_circle_has_its_own_colour_and_the_legend_is_outside(twelve,
                                                                        no_computation
                                                                        ) -> None:
    fig = nyquist_figure(twelve, ms_limit=1.4)
    (ax,) = fig.axes
    lines = _labelled(ax)
    circle = next(v for k, v in lines.items() if k.startswith("M_s limit"))
    controller_colours = {to_hex(lines[label].get_color()) for label, _ in TWELVE}
    assert to_hex(circle.get_color()) == to_hex(plot.LIMIT_COLOR)
    assert to_hex(circle.get_color()) not in controller_colours
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    frame = ax.get_window_extent()
    assert legend.x0 >= frame.x1                      # right of the data, not on it


def test_twelve_controllers_are_twelve_distinct_styles(twelve, twelve_steps,
                                                       no_computation) -> None:
    for fig in (nyquist_figure(twelve), bode_figure(twelve), sensitivity_figure(twelve),
                step_figure(twelve_steps)):
        ax = fig.axes[0]
        lines = _labelled(ax)
        pairs = {(to_hex(lines[label].get_color()), lines[label].get_linestyle())
                 for label, _ in TWELVE}
        assert len(pairs) == 12
        assert to_hex(plot.LIMIT_COLOR) not in {c for c, _ in pairs}
    styles = {(plot.controller_style(i)["color"], plot.controller_style(i)["ls"])
              for i in range(48)}
    assert len(styles) == 48
    assert len({_pair(st) for st in plot.curve_styles([f"c{i}" for i in range(48)])}) == 48


def _margins_legend(ax_p):
    legend = ax_p.get_legend()
    return legend, [t.get_text() for t in legend.get_texts()]


def test_bode_is_the_loop_with_margins_marked(loops, no_computation) -> None:
    m = MARGINS
    fig = bode_figure(loops, margins=m)
    ax_m, ax_p = fig.axes
    assert ax_m.get_ylabel() == "magnitude [dB]" and ax_p.get_ylabel() == "phase [deg]"
    assert ax_p.get_xlabel() == "ω [rad/s]"
    for d in loops:
        x, y = _labelled(ax_m)[d.label].get_data()
        np.testing.assert_array_equal(x, d.w)
        np.testing.assert_allclose(y, 20 * np.log10(np.abs(d.L)), rtol=1e-15)
        x, y = _labelled(ax_p)[d.label].get_data()
        np.testing.assert_allclose(y, d.phase_deg, rtol=1e-15)
        assert y[0] == pytest.approx(-90.0, abs=2.0)     # the integrator at low ω
    legend, texts = _margins_legend(ax_p)
    assert legend.get_title().get_text() == "margins of optimum"
    gm = f"GM = {m.gain_margin_db:.3g} dB"
    pm = f"PM = {m.phase_margin:.3g}°"
    assert any(t.startswith(gm) and f"{m.w_pc:.3g} rad/s" in t for t in texts), texts
    assert any(t.startswith(pm) and f"{m.w_gc:.3g} rad/s" in t for t in texts), texts
    gm_bar = next(v for k, v in _labelled(ax_m).items() if k.startswith("GM ="))
    assert gm_bar.get_xdata()[0] == m.w_pc
    assert gm_bar.get_ydata() == pytest.approx([-m.gain_margin_db, 0.0])
    pm_bar = next(v for k, v in _labelled(ax_p).items() if k.startswith("PM ="))
    assert pm_bar.get_xdata()[0] == m.w_gc
    assert pm_bar.get_ydata() == pytest.approx([-180.0, -180.0 + m.phase_margin])
    # the marks sit on the curve: the phase at ω_gc is -180 + PM, |L(ω_pc)| is -GM dB
    d = loops[0]
    assert np.interp(m.w_gc, d.w, d.phase_deg) == pytest.approx(-180 + m.phase_margin,
                                                                abs=0.5)
    assert np.interp(m.w_pc, d.w, 20 * np.log10(np.abs(d.L))) == pytest.approx(
        -m.gain_margin_db, abs=0.05)
    assert ax_m.get_xlim()[0] <= m.w_gc < m.w_pc <= ax_m.get_xlim()[1]


def test_bode_margins_cover_no_curve(loops, twelve, no_computation) -> None:
    """Issue 24 (15): the GM/PM boxes sat on the curves near the crossovers. No text is
    drawn inside the axes; the values are a legend right of the phase axes, and the
    controllers' legend (right of the magnitude axes) lists the controllers only."""
    for data in (loops, twelve):
        fig = bode_figure(data, margins=MARGINS)
        fig.canvas.draw()
        ax_m, ax_p = fig.axes
        assert not ax_m.texts and not ax_p.texts
        for ax in (ax_m, ax_p):
            assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
        controllers = [t.get_text() for t in ax_m.get_legend().get_texts()]
        assert controllers == [d.label for d in data]


def test_bode_states_infinite_margins(loops, no_computation) -> None:
    m = replace(MARGINS, gain_margin=math.inf, phase_margin=math.inf)
    ax_m, ax_p = bode_figure(loops, margins=m).axes
    _, texts = _margins_legend(ax_p)
    assert "GM = ∞ (no phase crossover)" in texts and "PM = ∞ (no gain crossover)" in texts
    assert not ax_m.texts and not ax_p.texts
    assert bode_figure(loops).axes[1].get_legend() is None   # no margins given: no marks


def test_sensitivity_draws_the_given_loops(loops, no_computation) -> None:
    fig = sensitivity_figure(loops, ms_limit=1.4, ks_limit=20.0, mt_limit=1.25)
    ax_s, ax_t, ax_ks = fig.axes
    for ax, key in ((ax_s, "S"), (ax_t, "T"), (ax_ks, "KS")):
        lines = _labelled(ax)
        for d in loops:
            x, y = lines[d.label].get_data()
            np.testing.assert_array_equal(x, d.w)
            np.testing.assert_allclose(y, 20 * np.log10(np.abs(getattr(d, key))), rtol=1e-15)
    assert ax_s.get_xlim() == pytest.approx((0.01 / (PLANT.tau + PLANT.theta), loops[0].w[-1]))
    limit = [line for line in ax_s.get_lines() if line.get_label().startswith("M_s limit")]
    assert len(limit) == 1
    assert limit[0].get_ydata()[0] == pytest.approx(20 * math.log10(1.4))
    assert to_hex(limit[0].get_color()) == to_hex(plot.LIMIT_COLOR)
    assert to_hex(limit[0].get_color()) not in {to_hex(_labelled(ax_s)[d.label].get_color())
                                                for d in loops}
    assert not [line for line in sensitivity_figure(loops).axes[0].get_lines()
                if line.get_label().startswith("M_s limit")]
    ks = [line for line in ax_ks.get_lines() if line.get_label().startswith("‖KS‖∞ limit")]
    assert len(ks) == 1 and ks[0].get_ydata()[0] == pytest.approx(20 * math.log10(20.0))
    mt = [line for line in ax_t.get_lines() if line.get_label().startswith("M_t limit")]
    assert len(mt) == 1 and mt[0].get_ydata()[0] == pytest.approx(20 * math.log10(1.25))
    for ax, name in ((ax_t, "M_t limit 1.25"), (ax_ks, "‖KS‖∞ limit 20")):
        assert [t.get_text() for t in ax.get_legend().get_texts()] == [
            line.get_label() for line in ax.get_lines() if line.get_label().startswith(name)]
    # KS = C S: the controller's own frequency response times S
    for d in loops:
        np.testing.assert_allclose(d.KS, d.pid.frequency_response(d.w) * d.S, rtol=1e-13)


# --------------------------------------------------------------------------- styles
#: soptd.yaml's figure labels (issue 24, 15: imc and itae-lopez looked alike there)
SOPTD_LABELS = ["optimum", "zn-pade", "zn-exact", "imc (half rule)", "simc-tight (half rule)",
                "simc-smooth (half rule)", "simc-pid", "amigo (half rule)",
                "cohen-coon (half rule)", "tyreus-luyben", "itae-rovira (half rule)",
                "itae-lopez (half rule)"]


def _pair(style: dict) -> tuple[str, str]:
    return to_hex(style["color"]), style["ls"]


def test_every_rule_has_its_own_colour_and_style() -> None:
    from optune.spec import BASELINE_NAMES

    pairs = [plot.rule_style(name) for name in BASELINE_NAMES]
    assert None not in pairs
    colours = [to_hex(c) for c, _ in pairs]
    assert len(set(colours)) == len(BASELINE_NAMES)         # 11 rules, 11 colours
    reserved = {to_hex(c) for c in (plot.PALETTE[0], plot.LIMIT_COLOR, plot.REFERENCE_COLOR)}
    assert not reserved & set(colours)                        # none is the optimum's
    assert set(plot.RULE_STYLES) == set(BASELINE_NAMES)


def test_a_rule_keeps_its_style_in_every_figure() -> None:
    """The style follows the rule's name, not its place in the list."""
    full = plot.curve_styles(SOPTD_LABELS)
    imc, lopez = full[3], full[11]
    assert imc["color"] != lopez["color"] and imc["ls"] != lopez["ls"]
    assert len({_pair(st) for st in full}) == len(SOPTD_LABELS)
    for labels in (["optimum", "imc", "itae-lopez"], ["itae-lopez", "imc"],
                   ["robust optimum", "amigo", "imc (half rule)", "itae-lopez"]):
        styles = dict(zip(labels, plot.curve_styles(labels, emphasize_first=False),
                          strict=True))
        assert _pair(styles[next(x for x in labels if x.startswith("imc"))]) == _pair(imc)
        assert _pair(styles["itae-lopez"]) == _pair(lopez)
    # the optimum (any label that is not a rule) is blue and solid, and thick when first
    opt = plot.curve_styles(["optimum", "zn-pade"])[0]
    assert _pair(opt) == (to_hex(plot.PALETTE[0]), "-") and opt["lw"] > full[1]["lw"]


def test_labels_that_are_not_rules_stay_apart_from_the_rules(no_computation) -> None:
    labels = ["mine", "yours", "zn-pade", "imc", "theirs"]
    styles = plot.curve_styles(labels)
    assert len({_pair(st) for st in styles}) == len(labels)


def test_the_soptd_step_figure_draws_imc_and_itae_lopez_apart(no_computation) -> None:
    resp = simulate(PLANT, LOOPS[1][1], 5.0)
    fig = step_figure([(label, resp) for label in SOPTD_LABELS])
    lines = _labelled(fig.axes[0])
    imc, lopez = lines["imc (half rule)"], lines["itae-lopez (half rule)"]
    assert (to_hex(imc.get_color()), imc.get_linestyle()) != (
        to_hex(lopez.get_color()), lopez.get_linestyle())
    assert to_hex(imc.get_color()) != to_hex(lopez.get_color())
    assert imc.get_linestyle() != lopez.get_linestyle()


def test_a_clipped_u_axis_names_whose_kick_it_clips(no_computation) -> None:
    """Issue 24 (15): "kicks up to |u| = ..." named no controller; the largest kick here is
    the second curve's (an ideal-ish derivative), which the title must name."""
    calm = ("calm", simulate(PLANT, PID(kp=1.0, ki=1.0), 5.0))
    kick = ("kicker", simulate(PLANT, PID(kp=1.0, ki=1.0, kd=0.5, tf=0.005), 5.0))
    peak = float(np.max(np.abs(kick[1].u)))
    assert peak > 8 * float(np.max(np.abs(calm[1].u)))      # a kick the axis clips
    fig = step_figure([calm, kick])
    ax_u = fig.axes[1]
    assert ax_u.get_ylim()[1] < peak
    title = ax_u.get_title(loc="right")
    assert title == f"u axis clipped: kicker kicks to |u| = {peak:.3g}"
    assert ax_u.get_ylabel() == "control u (clipped)"


def test_step_draws_the_given_responses(curves, no_computation) -> None:
    fig = step_figure(curves)
    ax_y, ax_u = fig.axes
    for label, resp in curves:
        np.testing.assert_array_equal(_labelled(ax_y)[label].get_ydata(), resp.y)
        np.testing.assert_array_equal(_labelled(ax_u)[label].get_ydata(), resp.u)


def test_figures_draw_on_given_axes(loops, curves) -> None:
    fig = Figure()
    grid = fig.subplots(2, 3)
    assert step_figure(curves, axes=(grid[0, 0], grid[1, 0])) is fig
    assert nyquist_figure(loops, ax=grid[0, 1]) is fig
    assert bode_figure(loops, axes=(grid[0, 2], grid[1, 2])) is fig
    assert len(fig.axes) == 6
    fig = Figure()
    grid = fig.subplots(2, 1)
    assert sensitivity_figure(loops, axes=(grid[0], grid[1])) is fig


@pytest.mark.filterwarnings("ignore:No artists with labels found")
def test_figures_of_no_controller(no_computation) -> None:
    assert isinstance(nyquist_figure([]), Figure)
    assert isinstance(bode_figure([]), Figure)
    assert isinstance(sensitivity_figure([]), Figure)


def test_figure_bytes(loops) -> None:
    fig = bode_figure(loops)
    assert figure_bytes(fig)[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in figure_bytes(fig, "svg")[:1000]


@pytest.fixture(scope="module")
def envelopes():
    spec = TuneSpec(structure="pid", tf=0.02, horizon=10.0,
                    uncertainty=Uncertainty(gain=0.1, delay=0.1))
    pset = PlantSet.of(PLANT, spec)
    worst = FOPTD(1.1, 1.0, 0.33)
    return [set_envelope(pset, pid, spec, label=label, worst=worst, worst_why="worst overshoot",
                         n=401) for label, pid in LOOPS]


def test_envelope_draws_the_band_nominal_and_worst_plant(envelopes, no_computation) -> None:
    fig = envelope_figure(envelopes, title="box")
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 4                       # y and u, one column per controller
    y_opt, y_pi = axes[0], axes[1]
    assert "optimum" in y_opt.get_title() and "pi" in y_pi.get_title()
    for ax, env in ((y_opt, envelopes[0]), (y_pi, envelopes[1])):
        lines = _labelled(ax)
        assert np.array_equal(lines["nominal plant"].get_ydata(), env.nominal.y)
        worst = next(v for k, v in lines.items() if k.startswith("worst plant"))
        assert "k = 1.1" in worst.get_label() and "worst overshoot" in worst.get_label()
        assert np.array_equal(worst.get_ydata(), env.worst.y)
        band = ax.collections[0]                 # the fill between y_lo and y_hi
        verts = band.get_paths()[0].vertices
        assert verts[:, 1].max() == pytest.approx(float(np.max(env.y_hi)))
        assert "band over 25 plants" in band.get_label()
    # the columns share the y scale, so that the bands compare
    assert y_opt.get_ylim() == y_pi.get_ylim()


# --------------------------------------------------------------------------- other plants
def test_frequency_axes_start_below_any_plants_slowest_corner() -> None:
    """The ω axis starts two decades below 1/(τ_slow + θ): the SOPTD's larger lag, the
    delay standing in for the pure integrator's missing lag."""
    from optune.model.plants import IPTD, SOPTD

    for plant, corner in ((SOPTD(1.0, (10.0, 2.0), delay=1.0), 1.0 / (10.0 + 1.0)),
                          (IPTD(0.2, 2.0), 1.0 / (2.0 + 2.0))):
        data = loop_frequency_responses(plant, [("pi", PID(0.5, 0.05))])
        for fig in (bode_figure(data), sensitivity_figure(data)):
            assert fig.axes[0].get_xlim()[0] == pytest.approx(0.01 * corner, rel=1e-12)


def test_envelope_names_a_worst_plant_of_any_class(envelopes, no_computation) -> None:
    from optune.model.plants import SOPTD

    p = SOPTD(1.0, (10.0, 2.0), delay=1.0)
    env = replace(envelopes[0], worst_plant=p)
    lines = _labelled(envelope_figure([env]).get_axes()[0])
    label = next(k for k in lines if k.startswith("worst plant"))
    # by the fields of its class, as a box names them (issue 25)
    assert label == ("worst plant (k = 1, time_constants.0 = 10, time_constants.1 = 2, "
                     "θ = 1, worst overshoot)")


def test_envelope_columns_name_their_own_kick(envelopes, no_computation) -> None:
    """The u axes of the columns share a clipped scale; each says whose kick it clips (its
    own controller's, with that controller's own largest |u|), or that the scale is the
    other column's (issue 24, 15: both said the larger column's kick)."""
    axes = envelope_figure(envelopes).get_axes()
    u_opt, u_pi = axes[2], axes[3]
    own = float(np.max(np.abs(np.concatenate([envelopes[0].u_lo, envelopes[0].u_hi]))))
    assert u_opt.get_ylim()[1] < own
    assert u_opt.get_title(loc="right") == f"u axis clipped: optimum kicks to |u| = {own:.3g}"
    pi_peak = float(np.max(np.abs(np.concatenate([envelopes[1].u_lo, envelopes[1].u_hi]))))
    assert pi_peak < u_pi.get_ylim()[1]
    assert u_pi.get_title(loc="right") == "u axis clipped to the columns' common scale"
