"""Every number the paper prints beside optune's value (:class:`~.records.Comparison`),
with the variant that reproduces it and, where the two differ, why."""

from __future__ import annotations

from typing import Any

import numpy as np

from .records import PAPER_TU, SIMULINK_TF, Comparison, SimRow

__all__ = ["paper_comparisons"]


_T1 = "Table 1 (tab:routhcase1)"
_T3 = "Table 3 (tab:contparam)"
_E8 = "Eq. (8) (eq:evalcltf)"
_C2 = "Case 2 text (eqs. 9-11)"
_T4 = "Table 4 (tab:case2pid)"
_T5 = "Table 5 (tab:poles)"
_TXT = "Text, Sec. 3.2"
_T6 = "Table 6 (tab:perfcomp)"
_T7 = "Table 7 (tab:perfchar)"

_NOTE_TU = ("paper read T_u = 0.8219 s off a plot (Fig. 2); the Padé loop oscillates at "
            "w = sqrt((2 + 2 k_u)/0.3) = 7.601 rad/s, T_u = 0.8266 s")
_NOTE_PI_TI = ("not reproducible: the paper's Table 2 gives Ti = 0.83 T_u = 0.682 s "
               "(Table 4 does use 0.83 T_u)")
_NOTE_TF = ("the paper's Simulink PID block has a derivative filter N = 100 by default "
            "(tf = 0.01 s); an ideal derivative gives a different t_s/t_r")
_NOTE_Y0 = ("MATLAB stepinfo measures from yinit = 0 (the value before the step), not from "
            "y(0+) = {y0:.3f}: the y(0+) definition does not explain the paper")
_NOTE_C2 = ("peak sits on a jump of the neutral (ideal-derivative) loop; its size depends on "
            "Simulink's derivative approximation and transport-delay interpolation")
_NOTE_LAST = ("MATLAB stepinfo(y, t) takes y_final = the last sample y(10 s) = {yl:.4f} "
              "(the IMC loop has not settled by 10 s)")
_NOTE_SOLVER = ("within Simulink's default solver tolerance (RelTol 1e-3 on y ~ 1.44, i.e. "
                "+/- 0.1 % OV)")


def paper_comparisons(rep: dict[str, Any], sims: dict[tuple, SimRow]) -> list[Comparison]:
    """The comparisons of :func:`~.reproduction.reproduce`: ``rep`` holds its computed
    pieces, ``sims`` its simulated rows by (controller, gains, model, tf)."""
    out: list[Comparison] = []

    def add(where, quantity, paper, dec, value, variant, note=""):
        out.append(Comparison(where, quantity, float(paper), int(dec), float(value), variant,
                              note))

    # --- Table 1, Routh
    T = rep["routh"]
    v = "Padé(1) P-loop, entries a + bK"
    add(_T1, "s^2 row, 1st entry", 0.3, 1, T[0][0][0], v)
    add(_T1, "s^2 row, 2nd entry a", 2, 0, T[0][1][0], v)
    add(_T1, "s^2 row, 2nd entry b", 2, 0, T[0][1][1], v)
    add(_T1, "s^1 row, a", 2.3, 1, T[1][0][0], v)
    add(_T1, "s^1 row, b", -0.3, 1, T[1][0][1], v)
    add(_T1, "s^0 row, a", 2, 0, T[2][0][0], v)
    add(_T1, "s^0 row, b", 2, 0, T[2][0][1], v)
    add(_T1, "K lower bound", -1, 0, rep["routh_interval"][0], "Routh first column")
    add(_T1, "K upper bound = k_u", 7.67, 2, rep["routh_interval"][1], "Routh first column")
    add(_T1, "k_u (loop check)", 7.67, 2, rep["interval_check"][1],
        "p_gain_stability_interval (Padé(1) frequency response)")
    add(_T1, "T_u [s]", PAPER_TU, 4, rep["routh_tu"], "2 pi/w_u of the Padé loop", _NOTE_TU)

    # --- Table 3, Case 1 settings
    for label, zn in (("paper T_u = 0.8219", rep["zn1_paper"]),
                      ("optune T_u = 0.8266", rep["zn1_own"])):
        note_tu = "" if label.startswith("paper") else _NOTE_TU
        Kc, _, _ = zn["p"].ideal()
        add(_T3, "P K_p", 3.83, 2, Kc, f"zn_pade, {label}")
        Kc, Ti, _ = zn["pi"].ideal()
        add(_T3, "PI K_p", 3.45, 2, Kc, f"zn_pade, {label}")
        add(_T3, "PI tau_i [s]", 0.428, 3, Ti, f"zn_pade, {label}", _NOTE_PI_TI)
        Kc, Ti, Td = zn["pid"].ideal()
        add(_T3, "PID K_p", 4.6, 1, Kc, f"zn_pade, {label}")
        add(_T3, "PID tau_i [s]", 0.411, 3, Ti, f"zn_pade, {label}", note_tu)
        add(_T3, "PID tau_d [s]", 0.103, 3, Td, f"zn_pade, {label}", note_tu)
        add(_T3, "PID K_i (text)", 11.194, 3, zn["pid"].ki, f"zn_pade, {label}", note_tu)
        add(_T3, "PID K_d (text)", 0.473, 3, zn["pid"].kd, f"zn_pade, {label}", note_tu)

    # --- eq. (8)
    num, den = rep["cl_paper"]
    v = "paper T_u gains (kp 4.6, ki 11.194, kd 0.4726), paper normalisation"
    printed_num = ((-0.1418, 4), (-0.4348, 4), (5.842, 3), (22.39, 2))
    printed_den = ((0.1582, 4), (1.865, 3), (7.842, 3), (22.39, 2))
    for i, (p, d) in enumerate(printed_num):
        add(_E8, f"num s^{3 - i}", p, d, num[i], v)
    for i, (p, d) in enumerate(printed_den):
        add(_E8, f"den s^{3 - i}", p, d, den[i], v)

    # --- Case 2 ultimate point and Table 4
    up = rep["ultimate"]
    v = "exact ultimate point (w theta + atan(w tau) = pi)"
    add(_C2, "gain margin [dB]", 15.4026, 4, up.gm_db, v)
    add(_C2, "w_c [rad/s]", 5.8047, 4, up.wc, v)
    add(_C2, "k_u", 5.8902, 4, up.ku, v)
    add(_C2, "T_u [s]", 1.0824, 4, up.tu, v)
    z2 = rep["zn2"]
    v = "zn_exact"
    add(_T4, "P K_p", 2.9451, 4, z2["p"].kp, v)
    Kc, Ti, _ = z2["pi"].ideal()
    add(_T4, "PI K_p", 2.6506, 4, Kc, v)
    add(_T4, "PI tau_i [s]", 0.8984, 4, Ti, v)
    Kc, Ti, Td = z2["pid"].ideal()
    add(_T4, "PID K_p", 3.5341, 4, Kc, v)
    add(_T4, "PID tau_i [s]", 0.5412, 4, Ti, v)
    add(_T4, "PID tau_d [s]", 0.1353, 4, Td, v)
    add(_T4, "PID K_i (text)", 6.5301, 4, z2["pid"].ki, v,
        "the paper divides its rounded values, 3.5341/0.5412 = 6.53012")
    add(_T4, "PID K_d (text)", 0.4782, 4, z2["pid"].kd, v)

    # --- Table 5, poles; damping ratios
    for K, (re, im) in ((4.6, (-1.5333, 5.9146)), (5.0, (-1.3333, 6.1824))):
        p = rep["p_poles"][K]
        top = p[np.argmax(p.imag)]
        add(_T5, f"K = {K:g}: Re pole", re, 4, top.real, "Padé(1) P-loop eigenvalues")
        add(_T5, f"K = {K:g}: Im pole", im, 4, top.imag, "Padé(1) P-loop eigenvalues")
    damp = rep["pid_damping"]
    poles = rep["pid_poles"]
    cplx = damp[np.abs(poles.imag) > 1e-9]
    real = damp[np.abs(poles.imag) <= 1e-9]
    v = "poles of eq. (8)"
    add(_TXT, "damping ratio, complex pair", 0.473, 3, float(cplx[0]), v,
        "the same digits as K_d = 0.473 by coincidence")
    add(_TXT, "damping ratio, real pole", 1, 0, float(real[0]), v)

    # --- Table 6, the two cases
    def var_of(gains: str, model: str, tf: float | None) -> str:
        mdl = "Padé(1) loop" if model == "pade-1" else "exact delay"
        return f"{gains} gains, {mdl}" + ("" if tf is None else f", tf = {tf:g} s")

    for key, (ts, tr, pk, ov) in (("case1", (1.83, 0.13, 1.44, 44.1)),
                                  ("case2", (1.70, 0.12, 1.56, 56.4))):
        model = "pade-1" if key == "case1" else "exact-delay"
        c = "Case 1" if key == "case1" else "Case 2"
        for tf in (SIMULINK_TF, 0.0):
            m = sims[(key, "paper", model, tf)].metrics
            var = var_of("paper", model, tf)
            if key == "case1":
                n_ts = n_tr = "" if tf == SIMULINK_TF else _NOTE_TF
                if tf == SIMULINK_TF:
                    n_tr = "the paper truncates (0.1355 -> 0.13; Table 7 prints 0.14)"
                n_pk = ""
            else:
                n_ts = "" if tf == SIMULINK_TF else "with tf = 0.01 s (Simulink default) 1.697"
                n_tr = "the paper truncates" if tf == SIMULINK_TF else ""
                n_pk = _NOTE_C2
            add(_T6, f"{c} t_s [s]", ts, 2, m.settling_time, var, n_ts)
            add(_T6, f"{c} t_r [s]", tr, 2, m.rise_time, var, n_tr)
            add(_T6, f"{c} peak", pk, 2, m.peak, var, n_pk)
            add(_T6, f"{c} % OV", ov, 1, m.overshoot_pct, var, n_pk)
            add(_T6, f"{c} e_ss", 0, 0, m.ess, var)
        if key == "case1":
            r0 = sims[(key, "paper", model, 0.0)]
            add(_T6, "Case 1 t_r [s]", tr, 2, r0.rise_time_from_y0,
                var_of("paper", model, 0.0) + ", rise measured from y(0+)",
                _NOTE_Y0.format(y0=r0.y0_plus))

    # --- Table 7, the four controllers
    rows7: dict[str, tuple[Any, ...]] = {
        "case1": ("Z-N/Padé", "pade-1", (4.600, 3), (11.194, 3), (0.473, 3),
                  (1.83, 2), (0.14, 2), (44.08, 2), (1.44, 2)),
        "imc": ("IMC-PI", "exact-delay", (0.555, 3), (0.555, 3), None,
                (5.99, 2), (3.22, 2), (0.00, 2), (0.999, 3)),
        "simc-tight": ("SIMC tight", "exact-delay", (1.67, 2), (1.67, 2), None,
                       (1.82, 2), (0.57, 2), (4.12, 2), (1.04, 2)),
        "simc-smooth": ("SIMC smooth", "exact-delay", (1.33, 2), (1.33, 2), None,
                        (1.64, 2), (0.85, 2), (0.07, 2), (1.00, 2)),
    }
    for key, (label, model, kp, ki, kd, ts7, tr7, ov7, pk7) in rows7.items():
        own = sims[(key, "optune", model, 0.0)].pid
        add(_T7, f"{label} K_p", kp[0], kp[1], own.kp, "optune rule",
            "the paper truncates 1/1.8 = 0.5556" if key == "imc" else "")
        add(_T7, f"{label} K_i", ki[0], ki[1], own.ki, "optune rule",
            _NOTE_TU if key == "case1" else "")
        if kd is not None:
            add(_T7, f"{label} K_d", kd[0], kd[1], own.kd, "optune rule", _NOTE_TU)
        variants: list[tuple[str, float | None]] = (
            [("paper", SIMULINK_TF), ("paper", 0.0)] if key == "case1"
            else [("paper", None), ("optune", None)])
        for gains, tf7 in variants:
            r = sims[(key, gains, model, tf7 or 0.0)]
            m = r.metrics
            var = var_of(gains, model, tf7)
            n_t = _NOTE_TF if (key == "case1" and tf7 == 0.0) else ""
            n_ov = ""
            if key == "case1":
                n_ov = _NOTE_SOLVER
            elif key == "simc-tight" and gains == "optune":
                n_ov = "1/0.6 = 1.6667 gives 4.05 %: the paper simulated its rounded 1.67"
            if key == "imc":
                n_t = "about the true final value 1; see the stepinfo(y, t) variant"
            add(_T7, f"{label} t_s [s]", ts7[0], ts7[1], m.settling_time, var, n_t)
            add(_T7, f"{label} t_r [s]", tr7[0], tr7[1], m.rise_time, var, n_t)
            if key == "imc":
                si = r.stepinfo_last
                add(_T7, f"{label} t_s [s]", ts7[0], ts7[1], si.settling_time,
                    var + ", stepinfo(y, t)", _NOTE_LAST.format(yl=si.yfinal))
                add(_T7, f"{label} t_r [s]", tr7[0], tr7[1], si.rise_time,
                    var + ", stepinfo(y, t)", _NOTE_LAST.format(yl=si.yfinal))
            add(_T7, f"{label} % OV", ov7[0], ov7[1], m.overshoot_pct, var, n_ov)
            add(_T7, f"{label} peak", pk7[0], pk7[1], m.peak, var)
            add(_T7, f"{label} e_ss", 0.0, 2, m.ess, var)
    return out

