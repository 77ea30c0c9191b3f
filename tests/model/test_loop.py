"""Tests of optune.model.loop and optune.model.stability: the Padé closed loop (paper eqs. (6)-(9)),
its poles and zeros, the P-gain stability interval, the Routh array and Hurwitz test.

Oracles: the paper's printed numbers, hand-expanded polynomials, python-control
(``control.pade``, ``control.tf``, ``control.feedback``), numpy roots, textbook Routh arrays.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from optune.analysis.simulation import simulate_pade
from optune.errors import ParameterError
from optune.model.controller import PID
from optune.model.loop import (
    characteristic_polynomial,
    is_minimum_phase,
    loop_tf,
    loop_zeros,
    p_gain_stability_interval,
    pade_loop,
    routh_table_p_gain,
)
from optune.model.plants import FOPTD
from optune.model.stability import (
    hurwitz_margins,
    is_hurwitz,
    rhp_roots_by_routh,
    routh_array,
    routh_first_column,
    routh_rows,
)

PAPER = FOPTD(1.0, 1.0, 0.3)


def _xfail(reason: str):
    """A known library bug: the test must keep failing until it is fixed (strict)."""
    return pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason)


# --------------------------------------------------------------------------- paper eq. (9)
def test_closed_loop_tf_is_paper_eq9() -> None:
    """G_CL = (-0.1418 s^3 - 0.4348 s^2 + 5.842 s + 22.39)/(0.1582 s^3 + 1.865 s^2 + 7.842 s
    + 22.39) for Kp = 4.6, Ki = 11.194, Kd = 0.473 (ideal derivative, unity feedback).

    The paper prints 4 significant digits; its -0.4348 disagrees with its own gains in the
    3rd digit (0.473*2 - 4.6*0.3 = -0.434), hence rtol 2e-3 against the printed numbers and
    1e-10 against the hand expansion of (-0.3 s + 2)(Kd s^2 + Kp s + Ki)."""
    pid = PID(4.6, 11.194, 0.473)
    num, den = loop_tf(pade_loop(PAPER, pid, 1))
    num, den = num / num[-1], den / den[-1]
    paper_num = np.array([-0.1418, -0.4348, 5.842, 22.39]) / 22.39
    paper_den = np.array([0.1582, 1.865, 7.842, 22.39]) / 22.39
    assert np.allclose(num, paper_num, rtol=2e-3, atol=0)
    assert np.allclose(den, paper_den, rtol=2e-3, atol=0)
    hand_num = np.polymul([-0.3, 2.0], [0.473, 4.6, 11.194])
    hand_den = np.polyadd(np.polymul([1.0, 0.0], [0.3, 2.3, 2.0]), hand_num)
    assert np.allclose(num, hand_num / hand_num[-1], rtol=1e-10, atol=0)
    assert np.allclose(den, hand_den / hand_den[-1], rtol=1e-10, atol=0)


@pytest.mark.parametrize(
    "K, poles", [(4.6, (-1.5333, 5.9146)), (5.0, (-1.3333, 6.1824))]
)
def test_p_loop_poles_match_paper_table(K: float, poles: tuple[float, float]) -> None:
    p = pade_loop(PAPER, PID(K), 1).poles
    assert p.size == 2
    assert np.allclose(np.sort(p.real), [poles[0]] * 2, atol=5e-5)
    assert np.allclose(np.sort(p.imag), [-poles[1], poles[1]], atol=5e-5)


@pytest.mark.parametrize("K", [-0.5, 0.0, 4.6, 7.0, 9.0])
def test_characteristic_polynomial_is_paper_eq8(K: float) -> None:
    """0.3 s^2 + (2.3 - 0.3 K) s + (2 + 2 K), up to the leading coefficient."""
    cp = characteristic_polynomial(PAPER, PID(K), 1)
    assert np.allclose(cp / cp[0] * 0.3, [0.3, 2.3 - 0.3 * K, 2.0 + 2.0 * K], rtol=1e-13)
    assert np.allclose(np.sort_complex(np.roots(cp)), pade_loop(PAPER, PID(K), 1).poles,
                       rtol=1e-10)


def test_routh_table_of_the_p_loop_is_paper_table1() -> None:
    """Paper Table 1: s^2 | 0.3, 2 + 2K;  s^1 | 2.3 - 0.3K, 0;  s^0 | 2 + 2K, 0 (affine in K;
    optune's polynomial is monic, i.e. the paper's divided by 0.3)."""
    tab = routh_table_p_gain(PAPER, 1)
    paper = [[(0.3, 0.0), (2.0, 2.0)], [(2.3, -0.3), (0.0, 0.0)], [(2.0, 2.0), (0.0, 0.0)]]
    for row, prow in zip(tab, paper, strict=True):
        for (a, b), (pa, pb) in zip(row, prow, strict=True):
            assert a * 0.3 == pytest.approx(pa, abs=1e-12)
            assert b * 0.3 == pytest.approx(pb, abs=1e-12)


# --------------------------------------------------------------------------- stability interval
def test_p_gain_interval_order1_is_papers() -> None:
    lo, hi, w = p_gain_stability_interval(PAPER, 1)
    assert lo == pytest.approx(-1.0, abs=1e-9)
    assert hi == pytest.approx(23.0 / 3.0, rel=1e-9)  # the paper's 7.67
    assert round(hi, 2) == 7.67
    # the loop's own oscillation at K = k_u: w = sqrt((2 + 2 k_u)/0.3) (literature.md)
    assert w == pytest.approx(math.sqrt((2 + 2 * hi) / 0.3), rel=1e-9)


@pytest.mark.parametrize(
    "plant",
    [FOPTD(2.0, 3.0, 0.6), FOPTD(0.5, 10.0, 0.5), FOPTD(1.0, 1.0, 5.0), FOPTD(-2.0, 3.0, 0.6)],
)
def test_p_gain_interval_order1_vs_routh_by_hand(plant: FOPTD) -> None:
    """1/1 Padé P loop: (tau theta/2) s^2 + (tau + theta/2 - K k theta/2) s + (1 + K k)."""
    k, tau, th = plant.k, plant.tau, plant.theta
    bounds = sorted([-1.0 / k, (2 * tau + th) / (k * th)])
    lo, hi, w = p_gain_stability_interval(plant, 1)
    assert (lo, hi) == pytest.approx(tuple(bounds), rel=1e-9)
    if k > 0:
        assert w == pytest.approx(math.sqrt((1 + hi * k) / (tau * th / 2)), rel=1e-9)
    # just inside / outside the interval, the Padé loop is stable / unstable
    for K, ok in ((lo + 1e-3 * (hi - lo), True), (hi - 1e-3 * (hi - lo), True),
                  (hi + 1e-2 * abs(hi), False), (lo - 1e-2 * abs(lo), False)):
        assert pade_loop(plant, PID(K), 1).stable is ok


@pytest.mark.parametrize("order", [6, 8, 10, 12])
def test_p_gain_interval_approaches_exact_ultimate_gain(order: int, exact_ultimate_point) -> None:
    """Paper Case 2: exact k_u = 5.8902 at w_c = 5.8047 rad/s."""
    wc, ku = exact_ultimate_point(PAPER)
    assert ku == pytest.approx(5.8902, abs=5e-5) and wc == pytest.approx(5.8047, abs=5e-5)
    lo, hi, w = p_gain_stability_interval(PAPER, order)
    assert lo == pytest.approx(-1.0, abs=1e-9)
    assert hi == pytest.approx(ku, rel=1e-6)
    assert w == pytest.approx(wc, rel=1e-6)


def test_p_gain_interval_converges_monotonically_from_above(exact_ultimate_point) -> None:
    _, ku = exact_ultimate_point(PAPER)
    his = [p_gain_stability_interval(PAPER, n)[1] for n in range(1, 7)]
    errs = [h - ku for h in his]
    assert all(e > -1e-9 for e in errs)
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False))


def test_p_gain_interval_without_delay() -> None:
    lo, hi, w = p_gain_stability_interval(FOPTD(2.0, 1.0, 0.0), 3)
    assert lo == -0.5 and hi == math.inf and w == math.inf


# --------------------------------------------------------------------------- vs python-control
CONTROLLERS = {
    "P": PID(2.9451),
    "PI": PID(1.67, 1.67),
    "PID-ideal": PID(4.6, 11.194, 0.473),
    "PID-tf0.01": PID(3.5341, 6.5301, 0.4782, tf=0.01),
    "PID-weights": PID(3.5341, 6.5301, 0.4782, tf=0.05, b=0.5, c=0.0),
}


def _match(got: np.ndarray, ref: np.ndarray) -> float:
    """Largest relative distance from a root in ``got`` to the nearest one in ``ref``."""
    return float(max(np.min(np.abs(ref - g)) / abs(g) for g in got))


def _exact_char(plant: FOPTD, pid: PID, order: int):
    """Characteristic function s(tf s+1)(tau s+1) D(theta s) + k N(theta s) Cnum(s), with the
    published rational coefficients of D evaluated by Horner in x = theta s (accurate)."""
    from fractions import Fraction

    n = order
    a = [float(Fraction(math.factorial(2 * n - j) * math.factorial(n),
                        math.factorial(2 * n) * math.factorial(j) * math.factorial(n - j)))
         for j in range(n + 1)]
    cn, cd = pid.feedback_tf()

    def f(s: complex) -> complex:
        x = plant.theta * s
        D = np.polyval(a[::-1], x)
        N = np.polyval(a[::-1], -x)
        return (plant.tau * s + 1) * D * np.polyval(cd, s) + plant.k * N * np.polyval(cn, s)

    return f


def _newton_rel_step(f, p: complex) -> float:
    h = 1e-7 * abs(p)
    return abs(f(p) / ((f(p + h) - f(p - h)) / (2 * h))) / abs(p)


IDEAL_HIGH_ORDER = ("BUG: pade_loop with an ideal derivative at high Padé order: the "
                    "feedthrough term outer(Bp, Kw Cp) with the large modal B, C gives an "
                    "ill-conditioned A (cond 6e9 at n = 10): poles off by 2e-6 (n = 10) and "
                    "5e-4 (n = 12) relative")


@pytest.mark.parametrize(
    "order",
    [1, 3, 6, 8, 10, 12],
)
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_pade_loop_poles_match_python_control(order: int, name: str, ct_loop, request) -> None:
    if name == "PID-ideal" and order >= 10:
        request.applymarker(_xfail(IDEAL_HIGH_ORDER))
    pid = CONTROLLERS[name]
    plant = FOPTD(2.0, 3.0, 0.6) if name == "PID-weights" else PAPER
    ref = ct.poles(ct_loop(plant, pid, order).T)
    # the oracle's poles really are roots of the exact characteristic function
    f = _exact_char(plant, pid, order)
    assert max(_newton_rel_step(f, p) for p in ref) < 1e-12
    got = pade_loop(plant, pid, order).poles
    assert got.size == ref.size
    # a well-conditioned realisation: observed <= 2e-8 at n = 12 except the ideal-D case
    assert _match(got, ref) < 1e-7 and _match(ref, got) < 1e-7


@pytest.mark.parametrize("order", [1, 3, 6])
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
@pytest.mark.parametrize("scenario", ["setpoint", "disturbance"])
def test_pade_loop_step_response_matches_python_control(order, name, scenario, ct_loop) -> None:
    pid = CONTROLLERS[name]
    plant = FOPTD(2.0, 3.0, 0.6) if name == "PID-weights" else PAPER
    r = simulate_pade(plant, pid, order, 6.0, scenario=scenario)
    loop = ct_loop(plant, pid, order)
    sys = loop.Ryw if scenario == "setpoint" else loop.Gd
    y = ct.step_response(sys, T=r.t).outputs
    # python-control simulates a companion-form realisation: its own error vs the
    # residue formula below is ~6e-9 at order 6
    assert np.max(np.abs(y - r.y)) < (1e-9 if order <= 3 else 1e-7)


def _residue_step(sys, t: np.ndarray) -> np.ndarray:
    """Step response y(t) = T(0) + sum_i R_i/p_i e^(p_i t) from the poles p_i (numpy roots of
    python-control's closed-loop polynomial) and residues R_i = N(p_i)/D'(p_i)."""
    num = np.asarray(sys.num[0][0], dtype=float)
    den = np.asarray(sys.den[0][0], dtype=float)
    p = np.roots(den)
    y = np.full(t.shape, np.polyval(num, 0.0) / np.polyval(den, 0.0), dtype=complex)
    for i, pi in enumerate(p):
        Ri = np.polyval(num, pi) / (den[0] * np.prod(pi - np.delete(p, i)))
        y += Ri / pi * np.exp(pi * t)
    return y.real


#: The Padé simulation's accuracy (max |y error| on the paper plant, step 0.01 s) as the
#: method guarantees it: 1e-6, except a Padé(12) loop with a derivative (||A h|| ~ 1e4),
#: where e^(A h) loses more (measured after issue 24's Schur-form exponential: 2.7e-5
#: with an ideal derivative, 1.8e-6 with tf = 0.01; 3e-8 for the PI, 1e-7 or less at
#: n <= 10). A stated bound with a margin of 4 or more, never the last digits of one
#: machine's BLAS (issue 24: the PI at n = 12 missed 1e-6 by 4x before the fix).
def _pade_tolerance(name: str, order: int) -> float:
    return 1e-4 if order == 12 and name != "PI" else 1e-6


@pytest.mark.parametrize("order", [6, 10, 12])
@pytest.mark.parametrize("name", ["PI", "PID-ideal", "PID-tf0.01"])
def test_high_order_pade_simulation_vs_residue_reference(order, name, ct_loop) -> None:
    pid = CONTROLLERS[name]
    r = simulate_pade(PAPER, pid, order, 6.0, step=0.01)
    y = _residue_step(ct_loop(PAPER, pid, order).T, r.t[1:])
    assert np.max(np.abs(y - r.y[1:])) < _pade_tolerance(name, order)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_pade_loop_zeros_match_python_control(order: int, ct_loop) -> None:
    pid = PID(4.6, 11.194, 0.473)
    ref = ct.zeros(ct_loop(PAPER, pid, order).T)
    got = loop_zeros(pade_loop(PAPER, pid, order))
    assert got.size == ref.size
    assert _match(got, ref) < 1e-8 and _match(ref, got) < 1e-8


@pytest.mark.parametrize("pid", [PID(4.6, 11.194, 0.473), PID(4.6), PID(1.67, 1.67),
                                 PID(3.5341, 6.5301, 0.4782, tf=0.01)])
def test_order1_loop_has_the_rhp_zero_2_over_theta(pid: PID) -> None:
    """The 1/1 Padé numerator 1 - theta s/2 puts a zero at s = +2/theta = 6.667 in the
    closed loop: contrary to the paper's claim, the Padé loop is *not* minimum phase."""
    loop = pade_loop(PAPER, pid, 1)
    z = loop_zeros(loop)
    assert np.min(np.abs(z - 2.0 / 0.3)) < 1e-9
    assert loop.stable
    assert not is_minimum_phase(loop)


def test_minimum_phase_when_there_is_no_delay() -> None:
    loop = pade_loop(FOPTD(1.0, 1.0, 0.0), PID(2.0, 1.0, 0.1, tf=0.01), 1)
    assert loop.stable and is_minimum_phase(loop)


# --------------------------------------------------------------------------- loop structure
def test_loop_without_delay_has_no_pade_states_and_the_lti_poles() -> None:
    pid = PID(2.0, 3.0, 0.4)
    plant = FOPTD(1.5, 2.0, 0.0)
    loop = pade_loop(plant, pid, 5)
    assert loop.A.shape == (2, 2)  # plant lag + integrator
    # s (tau s + 1) + k (kd s^2 + kp s + ki)
    cp = np.polyadd(np.polymul([1, 0], [2.0, 1.0]), 1.5 * np.array([0.4, 2.0, 3.0]))
    assert np.allclose(np.sort_complex(np.roots(cp)), loop.poles, rtol=1e-12)


@pytest.mark.parametrize(
    "pid, nz", [(PID(1.0), 3), (PID(1.0, 1.0), 4), (PID(1.0, 1.0, 0.1), 4),
                (PID(1.0, 1.0, 0.1, tf=0.01), 5), (PID(1.0, 0.0, 0.1, tf=0.01), 4)]
)
def test_state_dimension(pid: PID, nz: int) -> None:
    loop = pade_loop(PAPER, pid, 2)
    assert loop.A.shape == (nz, nz) and loop.B.shape == (nz, 2)
    assert loop.C.shape == (2, nz) and loop.D.shape == (2, 2) and loop.order == 2


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_characteristic_polynomial_roots_are_the_loop_poles(order: int) -> None:
    pid = PID(3.5341, 6.5301, 0.4782, tf=0.01)
    cp = characteristic_polynomial(PAPER, pid, order)
    assert np.allclose(np.sort_complex(np.roots(cp)), pade_loop(PAPER, pid, order).poles,
                       rtol=1e-7)


def test_poles_are_sorted_and_stability_flag() -> None:
    loop = pade_loop(PAPER, PID(6.1), 8)  # above the exact k_u = 5.89: unstable
    p = loop.poles
    assert np.all(np.diff(p.real) >= 0)
    assert not loop.stable
    assert pade_loop(PAPER, PID(5.7), 8).stable


def test_singular_ideal_derivative_loop_is_rejected() -> None:
    # order 1: D_pade = -1, so 1 - (-kd k/tau)(-1) = 0 for kd = tau/k
    with pytest.raises(ParameterError, match=r"^kd: .*singular"):
        pade_loop(PAPER, PID(1.0, 1.0, 1.0), 1)


def test_bad_order_is_rejected() -> None:
    with pytest.raises(ParameterError, match=r"^pade_order: "):
        pade_loop(PAPER, PID(1.0), 0)


# --------------------------------------------------------------------------- Routh array
def test_routh_ogata_example() -> None:
    """Ogata, Modern Control Engineering, sec. 5-6: s^4 + 2s^3 + 3s^2 + 4s + 5.
    Array: 1 3 5 / 2 4 0 / 1 5 / -6 / 5: two sign changes, two RHP roots."""
    arr = routh_array([1, 2, 3, 4, 5])
    assert [r[:2] for r in arr] == [[1, 3], [2, 4], [1, 5], [-6, 0], [5, 0]]
    assert rhp_roots_by_routh([1, 2, 3, 4, 5]) == 2
    assert not is_hurwitz([1, 2, 3, 4, 5])


def test_routh_nise_example_6_1() -> None:
    """Nise, Control Systems Engineering, Example 6.1: s^3 + 10 s^2 + 31 s + 1030:
    first column 1, 10, -72, 1030 (Nise scales row 2 by 1/10: 1, 1, -72, 103)."""
    assert routh_first_column([1, 10, 31, 1030]) == pytest.approx([1, 10, -72, 1030])
    assert rhp_roots_by_routh([1, 10, 31, 1030]) == 2


def test_routh_zero_row_uses_auxiliary_polynomial() -> None:
    """Ogata sec. 5-6: s^5 + 2s^4 + 24s^3 + 48s^2 - 25s - 50; the s^3 row vanishes, the
    auxiliary polynomial 2s^4 + 48s^2 - 50 gives 8 96; column 1 2 8 24 112.7 -50 (one RHP
    root: the roots are +-1, +-5j, -2)."""
    arr = routh_array([1, 2, 24, 48, -25, -50])
    assert arr[2][:2] == [8, 96]
    assert [r[0] for r in arr] == pytest.approx([1, 2, 8, 24, 112.6667, -50], rel=1e-5)
    assert rhp_roots_by_routh([1, 2, 24, 48, -25, -50]) == 1


def test_routh_zero_pivot_epsilon_method() -> None:
    """Nise Example 6.2: s^5 + 2s^4 + 3s^3 + 6s^2 + 5s + 3: zero pivot, two RHP roots."""
    assert rhp_roots_by_routh([1, 2, 3, 6, 5, 3]) == 2
    assert not is_hurwitz([1, 2, 3, 6, 5, 3])


def test_hurwitz_margins_are_first_column_over_leading_coefficient() -> None:
    c = [2.0, 3.0, 4.0, 1.0]
    assert hurwitz_margins(c) == pytest.approx([x / 2.0 for x in routh_first_column(c)])
    # third order a3 s^3 + a2 s^2 + a1 s + a0: stable iff all > 0 and a2 a1 > a3 a0
    assert is_hurwitz(c) == (3 * 4 > 2 * 1)


def _random_polynomials(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n = int(rng.integers(1, 9))
        n_cplx = int(rng.integers(0, n // 2 + 1))
        re = rng.uniform(-3.0, 1.0, size=n - n_cplx)
        re = np.where(np.abs(re) < 0.05, -0.5, re)  # keep away from the axis
        im = rng.uniform(0.1, 5.0, size=n_cplx)
        roots = list(re[n_cplx:]) + [complex(a, b) for a, b in zip(re[:n_cplx], im, strict=True)]
        roots += [complex(a, -b) for a, b in zip(re[:n_cplx], im, strict=True)]
        coeffs = np.real(np.poly(roots)) * rng.uniform(0.2, 5.0)
        yield coeffs, np.asarray(roots)


@pytest.mark.parametrize("seed", range(5))
def test_is_hurwitz_and_rhp_count_agree_with_numpy_roots(seed: int) -> None:
    for coeffs, roots in _random_polynomials(seed, 60):
        assert is_hurwitz(list(coeffs)) == bool(np.all(roots.real < 0)), coeffs
        assert rhp_roots_by_routh(list(coeffs)) == int(np.sum(roots.real > 0)), coeffs


@pytest.mark.parametrize("seed", range(3))
def test_is_hurwitz_on_random_positive_coefficients(seed: int) -> None:
    """Positive coefficients: the necessary condition holds, stability is decided by Routh."""
    rng = np.random.default_rng(100 + seed)
    checked = 0
    for _ in range(300):
        c = rng.uniform(0.1, 3.0, size=int(rng.integers(3, 8)))
        r = np.roots(c)
        if np.min(np.abs(r.real)) < 1e-6:
            continue
        assert is_hurwitz(list(c)) == bool(np.all(r.real < 0)), c
        checked += 1
    assert checked > 250


@pytest.mark.parametrize(
    "coeffs", [[1.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0], [1.0, 0.0, 5.0, 0.0, 4.0]],
    ids=["s2+1", "(s+1)(s2+1)", "(s2+1)(s2+4)"],
)
def test_is_hurwitz_rejects_imaginary_axis_roots(coeffs) -> None:
    assert np.max(np.roots(coeffs).real) > -1e-9  # marginal: not Hurwitz
    assert not is_hurwitz(coeffs)


@pytest.mark.parametrize("coeffs, expected", [([1.0, 0.0], False), ([1.0, 0.0, 0.0], False),
                                              ([3.0], True), ([0.0, 1.0, 2.0], True),
                                              ([-1.0, -2.0], True), ([1.0, -2.0], False)])
def test_is_hurwitz_edge_cases(coeffs, expected) -> None:
    assert is_hurwitz(coeffs) is expected


# --------------------------------------------------------------------------- one recursion
@pytest.mark.parametrize("seed", range(3))
def test_routh_array_and_is_hurwitz_share_the_recursion(seed: int) -> None:
    """routh_rows is the one recursion: without singular rows it is routh_array, and
    is_hurwitz is 'every first-column entry of the normalised array > 0'."""
    rng = np.random.default_rng(200 + seed)
    for _ in range(200):
        c = list(rng.uniform(0.1, 3.0, size=int(rng.integers(1, 9))))
        rows = list(routh_rows(c))
        if any(r[0] == 0.0 for r in rows[:-1]):
            continue
        assert rows == routh_array(c)
        c_n = [x / c[0] for x in c]
        assert is_hurwitz(c) == all(r[0] > 0.0 for r in routh_rows(c_n))


def test_is_hurwitz_stops_at_a_zero_pivot_without_dividing_by_it() -> None:
    """s^4 + s^3 + s^2 + s + 2: the s^2 row starts with 0; strict: not Hurwitz (the
    epsilon method of routh_array then counts its two right-half-plane roots)."""
    c = [1.0, 1.0, 1.0, 1.0, 2.0]
    assert not is_hurwitz(c)
    assert rhp_roots_by_routh(c) == int(np.sum(np.roots(c).real > 0)) == 2


@pytest.mark.parametrize("pid", [PID(1.2), PID(1.2, 0.8), PID(1.2, 0.8, 0.2),
                                 PID(1.2, 0.8, 0.2, tf=0.02), PID(1.2, 0.0, 0.2, tf=0.02),
                                 PID(1.2, 0.0, 0.2)], ids=str)
@pytest.mark.parametrize("plant", [PAPER, FOPTD(2.0, 1.0, 0.0)], ids=["paper", "no-delay"])
def test_characteristic_polynomial_is_numpy_polymul_of_its_factors(plant, pid) -> None:
    """The one characteristic polynomial (characteristic_coefficients) against numpy's
    polynomial arithmetic on the factors: (tau s + 1) D C_den + k N C_num."""
    from optune.model.pade import pade_tf

    cn, cd = pid.feedback_tf()
    pn, pd = pade_tf(plant.theta, 3) if plant.theta > 0 else (np.ones(1), np.ones(1))
    ref = np.polyadd(np.polymul(np.polymul([plant.tau, 1.0], pd), cd),
                     np.polymul(plant.k * pn, cn))
    got = characteristic_polynomial(plant, pid, 3)
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=0)
    loop = pade_loop(plant, pid, 3)
    np.testing.assert_allclose(np.sort_complex(np.roots(got)), loop.poles, rtol=1e-8)
