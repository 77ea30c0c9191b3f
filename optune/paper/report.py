"""The reproduction as text (:func:`format_report`); nothing is printed."""

from __future__ import annotations

import math

import numpy as np

from .records import PAPER_CITATION, PAPER_TU, PaperReproduction

__all__ = ["format_report"]


def _f(x: float, nd: int = 4) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{nd}f}"


def _poly(c: np.ndarray) -> str:
    n = len(c) - 1
    terms = []
    for i, a in enumerate(c):
        p = n - i
        s = "" if p == 0 else ("s" if p == 1 else f"s^{p}")
        terms.append(f"{a:+.4f}{(' ' + s) if s else ''}")
    return " ".join(terms)


def format_report(rep: PaperReproduction) -> str:
    """The reproduction as text: each section, then every paper number with its deviation."""
    L: list[str] = []
    p = rep.plant
    L.append("Reproduction of Enwerem & Okoro, 'Optimal Controller Tuning Technique for a "
             "First-Order Process with Time Delay'")
    L.append(f"cite: {PAPER_CITATION}")
    L.append(f"plant G(s) = {p.k:g} e^(-{p.theta:g} s)/({p.tau:g} s + 1); simulations "
             f"{rep.horizon:g} s; tables/figures by LaTeX label and compiled number")
    L.append("")
    L.append("1. Routh array of the 1/1 Padé P-loop (Table 1), "
             "0.3 s^2 + (2.3 - 0.3K) s + (2 + 2K):")
    for name, row in zip(("s^2", "s^1", "s^0"), rep.routh, strict=True):
        L.append(f"   {name}: " + " | ".join(f"{a:.4g} {b:+.4g} K" for a, b in row))
    lo, hi = rep.routh_interval
    L.append(f"   stable for {lo:.4g} < K < {hi:.6g} (paper: -1 < K < 7.67); k_u = {hi:.6g}; "
             f"w_u = {rep.routh_wu:.4f} rad/s, T_u = {rep.routh_tu:.4f} s "
             f"(paper read {PAPER_TU} s off a plot)")
    L.append("")
    L.append("2. Case 1 Z-N settings (Table 3)      Kc       Ti [s]    Td [s]    ki       kd")
    for label, zn in (("paper T_u 0.8219", rep.zn_case1_paper_tu),
                      ("optune T_u 0.8266", rep.zn_case1_own_tu)):
        for s, pid in zn.items():
            Kc, Ti, Td = pid.ideal()
            L.append(f"   {label:18s} {s.upper():4s} {Kc:8.4f} {_f(Ti):>9s} {Td:9.4f} "
                     f"{pid.ki:8.4f} {pid.kd:8.4f}")
    L.append("   paper: P 3.83 | PI 3.45, 0.428 | PID 4.6, 0.411, 0.103 (ki 11.194, kd 0.473);"
             " PI Ti 0.428 contradicts 0.83 T_u = 0.682")
    L.append("   G_CL of eq. (8), paper's normalisation (den = s(s+1)(0.3s+2) + num):")
    for label, (num, den) in (("paper T_u", rep.closed_loop_paper_tu),
                              ("optune T_u", rep.closed_loop_own_tu)):
        L.append(f"     {label:10s} num {_poly(num)}")
        L.append(f"     {'':10s} den {_poly(den)}")
    L.append("     paper      num -0.1418 s^3 -0.4348 s^2 +5.842 s +22.39; "
             "den 0.1582 s^3 +1.865 s^2 +7.842 s +22.39")
    L.append("")
    up = rep.ultimate
    L.append(f"3. Case 2, exact ultimate point: GM = {up.gm_db:.4f} dB, w_c = {up.wc:.4f} rad/s, "
             f"k_u = {up.ku:.4f}, T_u = {up.tu:.4f} s (paper 15.4026, 5.8047, 5.8902, 1.0824)")
    for s, pid in rep.zn_case2.items():
        Kc, Ti, Td = pid.ideal()
        L.append(f"   Table 4 {s.upper():4s} Kc {Kc:.4f}  Ti {_f(Ti)}  Td {Td:.4f}  "
                 f"ki {pid.ki:.4f}  kd {pid.kd:.4f}")
    L.append("   paper: P 2.9451 | PI 2.6506, 0.8984 | PID 3.5341, 0.5412, 0.1353 "
             "(ki 6.5301, kd 0.4782)")
    L.append("")
    L.append("4. Poles of the Padé(1) P-loop (Table 5) and phase:")
    for K, poles in rep.p_loop_poles.items():
        L.append(f"   K = {K:g}: " + ", ".join(f"{z.real:.4f} {z.imag:+.4f}j" for z in poles))
    L.append("   paper: K = 4.6: -1.5333 +/- j5.9146; K = 5: -1.3333 +/- j6.1824")
    zs = ", ".join(f"{z.real:+.4f}" + (f"{z.imag:+.4f}j" if abs(z.imag) > 1e-9 else "")
                   for z in rep.p_loop_zeros)
    L.append(f"   zeros of the P-loop: {zs}  (= +2/theta from the Padé numerator 2 - theta s)")
    zs = ", ".join(f"{z.real:+.4f}" + (f"{z.imag:+.4f}j" if abs(z.imag) > 1e-9 else "")
                   for z in rep.pid_loop_zeros)
    L.append(f"   zeros of eq. (8) (PID loop): {zs}")
    L.append("   minimum phase: " + ("yes" if rep.minimum_phase else
             "NO - the paper's claim is false: a zero at +6.67 in the right half-plane"))
    L.append("   damping ratios of eq. (8) poles: "
             + ", ".join(f"{d:.4f}" for d in rep.pid_loop_damping)
             + " (paper: 0.473 twice and 1)")
    L.append("")
    L.append("5. Step responses (Tables 6 and 7); t_s 2 % band, t_r 10-90 % from y = 0, "
             "OV and peak of y; horizon 10 s")
    L.append("   controller   gains  model        tf     kp      ki      kd     "
             "t_s    t_r    OV%     peak   e_ss  | t_r(y0+) | stepinfo(y,t): t_s  t_r")
    for r in rep.simulations:
        m = r.metrics
        L.append(f"   {r.controller:12s} {r.gains:6s} {r.model:12s} {r.pid.tf:5.3f} "
                 f"{r.pid.kp:7.4f} {r.pid.ki:7.4f} {r.pid.kd:6.4f} "
                 f"{_f(m.settling_time, 3):>6s} {_f(m.rise_time, 3):>6s} "
                 f"{_f(m.overshoot_pct, 2):>6s} {_f(m.peak, 4):>7s} {_f(m.ess, 2):>5s}  | "
                 f"{_f(r.rise_time_from_y0, 3):>6s}   | "
                 f"{_f(r.stepinfo_last.settling_time, 3):>6s} "
                 f"{_f(r.stepinfo_last.rise_time, 3):>6s}")
    L.append("   paper Table 6: Case 1 1.83/0.13/1.44/44.1, Case 2 1.70/0.12/1.56/56.4 "
             "(t_s/t_r/peak/OV)")
    L.append("   paper Table 7: Z-N/Padé 1.83/0.14/44.08/1.44, IMC 5.99/3.22/0.00/0.999, "
             "SIMC tight 1.82/0.57/4.12/1.04, smooth 1.64/0.85/0.07/1.00 (t_s/t_r/OV/peak)")
    L.append("   The IMC/SIMC rows match the exact delay, the Z-N/Padé row the Padé model;")
    L.append("   on the exact delay the Z-N/Padé PID overshoots about 100 %.")
    L.append("")
    L.append("6. Every baseline rule (PID structure, ideal derivative) on both models")
    L.append("   name            kp       ki       kd     | exact: t_s    OV%    IAE    Ms   "
             "| Padé(1): t_s    OV%    IAE    Ms")
    for b in rep.baselines:
        e, q = b.metrics_exact, b.metrics_pade
        L.append(f"   {b.name:14s} {b.pid.kp:8.4f} {b.pid.ki:8.4f} {b.pid.kd:7.4f} | "
                 f"{_f(e.settling_time, 3):>7s} {_f(e.overshoot_pct, 2):>6s} "
                 f"{_f(e.iae, 3):>6s} {_f(b.ms_exact, 3):>5s} | "
                 f"{_f(q.settling_time, 3):>9s} {_f(q.overshoot_pct, 2):>6s} "
                 f"{_f(q.iae, 3):>6s} {_f(b.ms_pade, 3):>5s}")
    L.append("")
    n_ok = sum(c.agrees for c in rep.comparisons)
    L.append(f"7. Paper numbers vs optune ({n_ok} of {len(rep.comparisons)} agree within one "
             "unit of the last printed digit)")
    L.append("   ok? where                         quantity                      paper"
             "      optune     abs dev    rel dev   variant / note")
    for c in rep.comparisons:
        tag = " ok " if c.agrees else "DIFF"
        rel = "-" if math.isnan(c.rel_dev) else f"{100 * c.rel_dev:+.2f}%"
        L.append(f"   {tag} {c.where:29s} {c.quantity:28s} {c.paper:10.4f} {c.optune:10.4f} "
                 f"{c.abs_dev:+10.4f} {rel:>9s}   {c.variant}"
                 + (f" -- {c.note}" if c.note else ""))
    if rep.files:
        L.append("")
        L.append("Files: " + ", ".join(str(f) for f in rep.files))
    return "\n".join(L) + "\n"
