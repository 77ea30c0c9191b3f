"""One browser session of ``optune app``: its design, its warm solvers, the knob, exports.

A :class:`Session` holds the current :class:`Design` (the config, optune's
:class:`~optune.tuning.TuneResult` and the exact-delay responses the page draws), its own
:class:`~optune.tuning.SolverCache` (the NLPs stay built between re-tunes: the knob's
re-tune is a warm re-solve), the trade-off sweep and the session's upload folder. Every
number shown is optune's: the tune by :func:`optune.tuning.tune`, the responses by
:func:`optune.io.figures.figure_files` (``draw=False``), the text by
:mod:`optune.io.report`, the exports by :func:`optune.io.report.result_dict`,
:func:`optune.io.report.result_markdown` and :meth:`optune.io.config.TuneConfig.to_dict`.

The knob
--------
One slider from "fast" (position 0) to "robust" (position 100) sets the M_s limit
(``constraints.max_sensitivity``) linearly between :data:`MS_FAST` = 2.0 and
:data:`MS_ROBUST` = 1.2: ``M_s limit = 2.0 - 0.008 * position``. A smaller peak of the
sensitivity |S(jω)| is a larger distance 1/M_s of the Nyquist curve from -1: more
robust, slower. 2.0 is the usual upper end of the recommended range (Åström & Hägglund:
1.2 to 2.0); for the paper plant it is not binding (its optimum has M_s 1.796). On
release the design is re-tuned warm: IPOPT from the current gains on the session's built
NLP, without the rules' starts and table (:meth:`Session.retune_ms`); the rules'
comparison follows (:meth:`Session.with_rules`).
"""

from __future__ import annotations

import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from ..analysis import loop_frequency_responses
from ..analysis.envelope import Envelope
from ..analysis.frequency import LoopFrequencyResponse
from ..analysis.simulation import Response
from ..errors import ParameterError
from ..io.config import TuneConfig, apply_overrides, parse_config
from ..io.figures import figure_files, robust_envelopes
from ..io.format import dumps_json, format_number
from ..io.report import (
    forms_lines,
    optimum_label,
    result_dict,
    result_markdown,
    summary_text,
    verification_line,
)
from ..model.controller import PID
from ..tuning import SolverCache, TuneResult, tune

__all__ = ["MS_FAST", "MS_ROBUST", "KNOB_STEPS", "SWEEP_POINTS", "ms_of_knob", "knob_of_ms",
           "Design", "TradeOff", "Session", "verdict_word", "config_yaml"]

#: The knob's M_s limit at "fast" (position 0) and at "robust" (position 100).
MS_FAST: float = 2.0
MS_ROBUST: float = 1.2
#: The knob's positions (0 .. KNOB_STEPS).
KNOB_STEPS: int = 100
#: The M_s limits of the quick trade-off sweep.
SWEEP_POINTS: tuple[float, ...] = (1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 2.0)


def ms_of_knob(position: float) -> float:
    """The M_s limit of a knob position (0 fast .. :data:`KNOB_STEPS` robust)."""
    if not 0.0 <= position <= KNOB_STEPS:
        raise ParameterError(f"knob: a position in [0, {KNOB_STEPS}], got {position!r}")
    return round(MS_FAST + (MS_ROBUST - MS_FAST) * position / KNOB_STEPS, 4)


def knob_of_ms(ms: float | None) -> float:
    """The knob position of an M_s limit (clipped to the knob's range; None: fast)."""
    if ms is None:
        return 0.0
    pos = (MS_FAST - ms) / (MS_FAST - MS_ROBUST) * KNOB_STEPS
    return float(min(max(pos, 0.0), KNOB_STEPS))


def verdict_word(result: TuneResult) -> str:
    """``VERIFIED`` or ``UNVERIFIED``, the first word of the CLI's verdict line."""
    return verification_line(result).split()[0]


def config_yaml(cfg: TuneConfig) -> str:
    """``config.yaml`` of a design: the config's canonical mapping
    (:meth:`TuneConfig.to_dict`, which :func:`~optune.io.config.parse_config` reads back
    to the same config), the empty study left out."""
    data = cfg.to_dict()
    if data.get("study") is None:
        data.pop("study", None)
    head = ("# written by optune app; `optune tune config.yaml` tunes this design again "
            "(the same gains)\n")
    return head + yaml.safe_dump(data, sort_keys=False, default_flow_style=None,
                                 allow_unicode=True)


@dataclass(frozen=True)
class Design:
    """A tuned design as the page shows it.

    Attributes
    ----------
    config : TuneConfig
    result : TuneResult
    responses : list of (label, Response)
        The exact-delay responses of the optimum, then the rules (each scenario).
    loops : list of LoopFrequencyResponse
        The loops of the optimum and the rules on the exact delay.
    seconds : float
        Wall time of the tune.
    quick : bool
        A knob re-tune (warm, without the rules' starts; the rules' rows from the last
        full tune until :meth:`Session.with_rules`).
    envelopes : tuple of Envelope
        A robust design's bands over the set (the robust and the nominal optimum:
        :func:`optune.io.figures.robust_envelopes`); empty for a nominal design.
    """

    config: TuneConfig
    result: TuneResult
    responses: list[tuple[str, Response]]
    loops: list[LoopFrequencyResponse]
    seconds: float
    quick: bool = False
    envelopes: tuple[Envelope, ...] = ()

    @property
    def title(self) -> str:
        return self.config.name or "design"

    def gains(self) -> dict[str, str]:
        """kp, ki, kd (and tf) as the CLI's parallel form prints them (6 digits)."""
        pid = self.result.pid
        return {k: format_number(getattr(pid, k), sig=6) for k in ("kp", "ki", "kd", "tf")
                if getattr(pid, k) is not None}

    def summary(self) -> str:
        """``optune tune``'s stdout for this design."""
        return summary_text(self.result, title=self.title, units=self.config.units)

    def faceplate(self) -> list[str]:
        return forms_lines(self.result.pid, self.config.units, self.result.spec.time_unit)

    def result_json(self) -> str:
        return dumps_json(result_dict(self.result, config=self.config.to_dict(),
                                      name=self.title, units=self.config.units))

    def report_md(self) -> str:
        return result_markdown(self.result, title=self.title, units=self.config.units)

    def ms(self) -> float:
        """The optimum's M_s on the exact delay."""
        return float(self.result.verification.frequency.ms)


@dataclass(frozen=True)
class TradeOff:
    """The quick M_s sweep: for each limit, the verified design's M_s and objective."""

    limits: tuple[float, ...]
    ms: tuple[float, ...]
    objective: tuple[float, ...]
    verified: tuple[bool, ...]
    criterion: str


def _controllers(result: TuneResult) -> list[tuple[str, PID]]:
    return [(optimum_label(result), result.pid)] + [(b.name, b.pid) for b in result.baselines]


class Session:
    """The state of one browser session (see the module docstring).

    Calls are serialised by :attr:`lock` (one tune at a time per session; a long job
    runs in a worker process instead, :mod:`optune.app.jobs`).
    """

    def __init__(self, root: Path | None = None) -> None:
        self.cache = SolverCache()
        self.lock = threading.Lock()
        self.design: Design | None = None
        self.tradeoff: TradeOff | None = None
        self.job: Any = None                  # the session's Job (optune.app.jobs)
        self.job_config: TuneConfig | None = None   # the config the job tunes
        self.job_taken: str | None = None     # the id of the job whose end is shown
        self.fit: Any = None                  # the last fit job's result (a dict)
        self.fit_shown: Any = None
        self.upload: str | None = None        # the uploaded file, in :attr:`folder`
        self.base: dict[str, Any] | None = None   # a fit's raw config taken over
        self.sweep_key: str | None = None     # the design the trade-off was swept for
        self._root = root
        self._folder: Path | None = None

    @property
    def folder(self) -> Path:
        """The session's temporary folder (uploads only; made on first use)."""
        if self._folder is None:
            self._folder = Path(tempfile.mkdtemp(prefix="optune-app-", dir=self._root))
        return self._folder

    # ------------------------------------------------------------------ tuning
    def tune(self, cfg: TuneConfig, progress: Callable[[str], None] | None = None) -> Design:
        """Tune ``cfg`` as ``optune tune`` does (rules, starts, polish, verification)."""
        with self.lock:
            t0 = time.perf_counter()
            result = tune(cfg.plant, cfg.spec(), cache=self.cache, progress=progress)
            self.design = self._design(cfg, result, time.perf_counter() - t0)
            return self.design

    def adopt(self, cfg: TuneConfig, result: TuneResult, seconds: float) -> Design:
        """Take over a result tuned elsewhere (a job's worker process)."""
        with self.lock:
            self.design = self._design(cfg, result, seconds)
            return self.design

    def _design(self, cfg: TuneConfig, result: TuneResult, seconds: float, *,
                quick: bool = False, rules: Sequence[tuple[str, Response]] = (),
                rule_loops: Sequence[LoopFrequencyResponse] = ()) -> Design:
        controllers = _controllers(result)
        if quick:   # the rules' curves do not depend on the M_s limit: kept
            controllers = controllers[:1]
        _, responses = figure_files(cfg.plant, result.spec, controllers, ms_achieved=None,
                                    svg=False, say=lambda _m: None, draw=False)
        loops = loop_frequency_responses(cfg.plant, controllers)
        envs = tuple(robust_envelopes(result)) if result.robust is not None else ()
        return Design(cfg, result, list(responses) + list(rules), list(loops) + list(rule_loops),
                      seconds, quick, envs)

    def retune_ms(self, ms_limit: float | None) -> Design:
        """The current design re-tuned for the M_s limit ``ms_limit`` (the knob): warm,
        from the current gains on the session's built NLP, without the rules' starts
        (their rows are kept from the last full tune until :meth:`with_rules`)."""
        with self.lock:
            if self.design is None:
                raise ParameterError("knob: no design yet; tune first")
            prev = self.design
            cfg = with_ms(prev.config, ms_limit)
            t0 = time.perf_counter()
            result = tune(cfg.plant, cfg.spec(baselines=()), cache=self.cache,
                          warm_starts=[("current", prev.result.pid)],
                          baseline_starts=False, start_order=prev.result.pade_order)
            seconds = time.perf_counter() - t0
            n = 1 + len(prev.result.baselines)
            scen = len(prev.result.spec.scenarios)
            rules = [r for i, r in enumerate(prev.responses) if i % n != 0] if scen == 1 \
                else [r for r in prev.responses if not r[0].startswith(
                    ("optimum", "robust optimum"))]
            result = replace(result, spec=cfg.spec(), baselines=prev.result.baselines)
            self.design = self._design(cfg, result, seconds, quick=True, rules=rules,
                                       rule_loops=prev.loops[1:])
            return self.design

    def with_rules(self) -> Design:
        """A knob's design with the rules' rows evaluated under its own constraints (as
        the tuner evaluates them: :func:`optune.rules.baseline_rows`)."""
        from ..rules import baseline_rows

        with self.lock:
            if self.design is None:
                raise ParameterError("rules: no design yet; tune first")
            d = self.design
            if not d.quick:
                return d
            spec = d.config.spec()
            rows = baseline_rows(d.config.plant, spec.nominal()) if spec.baselines != () \
                else []
            result = replace(d.result, baselines=tuple(rows))
            self.design = replace(d, result=result, quick=False)
            return self.design

    def sweep(self, limits: Sequence[float] = SWEEP_POINTS) -> TradeOff:
        """The trade-off curve: the current design re-tuned warm for each M_s limit
        (objective on the exact delay vs the achieved M_s); the current design stays."""
        with self.lock:
            if self.design is None:
                raise ParameterError("sweep: no design yet; tune first")
            base = self.design
            pid = base.result.pid
            ms, obj, ok = [], [], []
            for limit in sorted(limits, reverse=True):
                cfg = with_ms(base.config, limit)
                r = tune(cfg.plant, cfg.spec(baselines=()), cache=self.cache,
                         warm_starts=[("previous", pid)], baseline_starts=False,
                         start_order=base.result.pade_order)
                pid = r.pid
                ms.append(float(r.verification.frequency.ms))
                obj.append(float(r.objective_exact))
                ok.append(bool(r.verified))
            self.tradeoff = TradeOff(tuple(sorted(limits, reverse=True)), tuple(ms),
                                     tuple(obj), tuple(ok), base.result.spec.criterion)
            return self.tradeoff


def with_ms(cfg: TuneConfig, ms_limit: float | None) -> TuneConfig:
    """``cfg`` with ``constraints.max_sensitivity`` set (as ``--set`` would)."""
    text = "null" if ms_limit is None else repr(float(ms_limit))
    return parse_config(apply_overrides(cfg.raw or cfg.to_dict(),
                                        [f"constraints.max_sensitivity={text}"]))
