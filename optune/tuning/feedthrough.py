"""The loop's high-frequency gain |L(j inf)| of a biproper plant and its bound.

A plant with feedthrough (G0(inf) = D != 0) and a PID make L(j inf) = (kp + kd/tf) D; the
tuner keeps |L(j inf)| <= :data:`FEEDTHROUGH_MAX` (M_s >= 1/(1 - |L(j inf)|)): the NLP's
row (:mod:`optune.tuning.nlp`), the exact polish's, the selection's and the advice's. No
CasADi here: the value is numeric or symbolic alike.
"""

from __future__ import annotations

from typing import Any

__all__ = ["FEEDTHROUGH_MAX", "loop_feedthrough"]

#: Largest |L(j inf)| = |(kp + kd/tf) D| allowed on a biproper plant (feedthrough D != 0):
#: with a delay the loop is neutral, unstable for any gains once |L(j inf)| >= 1 (and
#: M_s >= 1/(1 - |L(j inf)|)), which no Padé model sees (its e^(-s theta) tends to
#: (-1)^n, so an even order's Routh test passes for L(j inf) >= 1).
FEEDTHROUGH_MAX = 0.95


def loop_feedthrough(kp: Any, kd: Any, tf: Any, D: Any, *, has_d: bool,
                     filter_mode: str) -> Any:
    """The loop's high-frequency gain L(j inf) = (kp + kd/tf) D (numeric or symbolic).

    ``D`` is the plant's feedthrough G0(inf). With ``filter_mode`` "n" (tf = kd/(N kp),
    ``tf`` standing for N) kd/tf = N kp for every kd > 0, so the value is (1 + N) kp D:
    the limit as kd leaves 0, where it jumps from kp D (:meth:`TuneSpec.pid_from` drops
    the filter at kd = 0). Without a derivative it is kp D. Linear in (kp, kd).
    """
    if not has_d:
        return kp * D
    if filter_mode == "n":
        return (1.0 + tf) * kp * D
    return (kp + kd / tf) * D
