"""The industrial forms of a PID: what a DCS or PLC faceplate asks for.

One place for every conversion from optune's parallel gains (:class:`~optune.model.PID`:
``kp + ki/s + kd s/(tf s + 1)``) to the forms controllers are configured in:

parallel        kp, ki [1/s], kd [s], tf [s]
ideal (ISA)     Kc (1 + 1/(Ti s) + Td s/(Td/N s + 1)): Kc = kp, Ti = kp/ki, Td = kd/kp and
                the filter factor N = Td/tf (the filter time constant tf = Td/N, as
                :meth:`PID.tf_from_n` defines it; N = inf for tf = 0)
series          Kc' (1 + 1/(Ti' s)) (1 + Td' s) (interacting): Kc' = Kc (1 + r)/2,
                Ti' = Ti (1 + r)/2, Td' = Ti (1 - r)/2 with r = sqrt(1 - 4 Td/Ti); it
                exists only where the zeros are real, Ti >= 4 Td (:meth:`PID.series`)
proportional    PB = 100 / (Kc output_span / input_span) %: the gain in span units (percent
band            of input span per percent of output span), Kc in input units per output
                unit; without spans PB = 100/Kc assumes unit spans
reset rate      60 / Ti[s] repeats per minute

Times are kept in seconds; ``time_unit`` ("s", "min" or "h") only says how to show them.
Pure functions of numbers: no printing, no I/O.

References
----------
.. [1] K. J. Åström, T. Hägglund, *Advanced PID Control*, ISA, 2006, sec. 3.4
       (series/interacting and ideal forms, the condition Ti >= 4 Td).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from .controller import PID

__all__ = ["TIME_UNITS", "Forms", "proportional_band", "repeats_per_minute", "time_in"]

#: The units of time and seconds per unit.
TIME_UNITS: dict[str, float] = {"s": 1.0, "min": 60.0, "h": 3600.0}


def time_in(seconds: float, unit: str) -> float:
    """``seconds`` expressed in ``unit`` (a key of :data:`TIME_UNITS`)."""
    if unit not in TIME_UNITS:
        raise ParameterError(f"units.time: must be one of {', '.join(TIME_UNITS)}, got "
                             f"{unit!r}")
    return seconds / TIME_UNITS[unit]


def repeats_per_minute(Ti: float) -> float:
    """Reset rate 60 / Ti (Ti in seconds) in repeats per minute; 0 for Ti = inf."""
    return 0.0 if math.isinf(Ti) else 60.0 / Ti


def proportional_band(Kc: float, output_span: float = 1.0, input_span: float = 1.0) -> float:
    """Proportional band in percent: 100 / (|Kc| output_span / input_span).

    ``Kc`` is in input (controller-output) units per output (measurement) unit; the spans
    are the ranges of the measurement and of the controller output in those units, so
    ``Kc output_span / input_span`` is the dimensionless gain of the faceplate (percent of
    the output range per percent of the measurement range). inf for Kc = 0.
    """
    for name, span in (("plant.units.output_span", output_span),
                       ("plant.units.input_span", input_span)):
        if not (isinstance(span, int | float) and span > 0 and math.isfinite(span)):
            raise ParameterError(f"{name}: must be a finite number > 0, got {span!r}")
    gain = abs(Kc) * output_span / input_span
    return math.inf if gain == 0.0 else 100.0 / gain


@dataclass(frozen=True)
class Forms:
    """A PID in every industrial form (times in seconds; ``time_unit`` is for display).

    Attributes
    ----------
    kp, ki, kd, tf : float
        Parallel gains: kp, ki in 1/s, kd in s, tf in s.
    Kc, Ti, Td : float or None
        Ideal (ISA) form; Ti = inf without integral action; None for kp = 0.
    N : float or None
        Derivative filter factor Td/tf (inf for an unfiltered derivative; None without a
        derivative or an ideal form).
    series : tuple of (Kc', Ti', Td') or None
        The series (interacting) form of the unfiltered controller, where it exists.
    series_note : str
        Why there is no series form ("" when there is one).
    pb_pct : float or None
        Proportional band in percent (None for kp = 0).
    spans : bool
        The band used the plant's spans (False: unit spans assumed).
    repeats_per_min : float or None
        Reset rate 60/Ti in repeats per minute.
    time_unit : str
        "s", "min" or "h": how times are shown.
    """

    kp: float
    ki: float
    kd: float
    tf: float
    Kc: float | None
    Ti: float | None
    Td: float | None
    N: float | None
    series: tuple[float, float, float] | None
    series_note: str
    pb_pct: float | None
    spans: bool
    repeats_per_min: float | None
    time_unit: str = "s"

    @classmethod
    def of(cls, pid: PID, *, time_unit: str = "s", output_span: float | None = None,
           input_span: float | None = None) -> Forms:
        """Every form of ``pid``.

        Parameters
        ----------
        pid : PID
        time_unit : {"s", "min", "h"}
            How times are shown (they are stored in seconds).
        output_span, input_span : float, optional
            Ranges of the measurement and the controller output (both or neither) for
            the proportional band; without them unit spans are assumed.

        Raises
        ------
        ParameterError
            A time unit not in :data:`TIME_UNITS`, a span that is not > 0, or one span
            alone.
        """
        time_in(1.0, time_unit)
        if (output_span is None) != (input_span is None):
            raise ParameterError("plant.units: needs both output_span and input_span, "
                                 f"got output_span={output_span!r}, input_span={input_span!r}")
        spans = output_span is not None
        try:
            Kc, Ti, Td = pid.ideal()
        except ParameterError:
            return cls(pid.kp, pid.ki, pid.kd, pid.tf, None, None, None, None, None,
                       "no ideal or series form for kp = 0", None, spans, None, time_unit)
        N = None if pid.kd == 0.0 else (math.inf if pid.tf == 0.0 else Td / pid.tf)
        series: tuple[float, float, float] | None
        try:
            series = pid.series()
            note = ""
        except ParameterError:
            series = None
            u = time_unit
            note = (f"no series (interacting) form: Ti = {time_in(Ti, u):.4g} {u} < 4 Td = "
                    f"{4 * time_in(Td, u):.4g} {u} "
                    "(complex zeros)")
        pb = proportional_band(Kc, output_span or 1.0, input_span or 1.0)
        return cls(pid.kp, pid.ki, pid.kd, pid.tf, Kc, Ti, Td, N, series, note, pb, spans,
                   repeats_per_minute(Ti), time_unit)

    def t(self, seconds: float) -> float:
        """A time of this controller in the display unit."""
        return time_in(seconds, self.time_unit)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready (inf stays a float: the JSON writer turns it into null).

        Keys: time_unit, parallel {kp, ki, kd, tf}, ideal {Kc, Ti, Td, N}, series {Kc, Ti,
        Td} or null, series_note, proportional_band_pct, spans ("given" or "unit spans
        assumed"), reset_repeats_per_min. ``parallel`` and ``ideal``/``series`` times are
        in ``time_unit`` (ki in 1/time_unit).
        """
        u = TIME_UNITS[self.time_unit]
        out: dict[str, object] = {
            "time_unit": self.time_unit,
            "parallel": {"kp": self.kp, "ki": self.ki * u, "kd": self.kd / u,
                         "tf": self.tf / u},
            "ideal": None if self.Kc is None else {
                "Kc": self.Kc, "Ti": self.t(self.Ti or 0.0), "Td": self.t(self.Td or 0.0),
                "N": self.N},
            "series": None if self.series is None else {
                "Kc": self.series[0], "Ti": self.t(self.series[1]),
                "Td": self.t(self.series[2])},
            "series_note": self.series_note,
            "proportional_band_pct": self.pb_pct,
            "spans": "given" if self.spans else "unit spans assumed",
            "reset_repeats_per_min": self.repeats_per_min,
        }
        return out
