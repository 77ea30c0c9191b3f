"""The ``optune`` command line: parse arguments -> library calls -> report/plot -> write.

Commands
--------
``optune tune CONFIG [--out DIR] [--set PATH=VALUE ...] [--svg] [--no-figures] [--wide]``
    Optimise, verify on the exact delay, print a summary and write DIR (default
    :func:`default_out`: ``out/<config stem>``, or for a file named ``config.yaml``, as
    ``optune fit`` writes it, ``out/<its folder>``): ``result.json``, ``report.md``,
    ``responses.csv``, ``step.png``, ``nyquist.png``, ``bode.png``, ``sensitivity.png``
    (and ``.svg`` with ``--svg``; none with ``--no-figures``).
``optune compare CONFIG [--out DIR] [--set ...] [--svg]``
    The baseline rules only (no optimisation), checked on the exact delay; prints the
    table; with ``--out`` writes the same files (``optimum`` null in result.json).
``optune validate CONFIG [--set ...]``
    ``OK: <summary>`` (exit 0; a study config: with its number of points, every point
    planned and validated) or the error line (exit 2).
``optune fit DATA.csv --time COL --input COL --output COL [--model foptd|soptd|iptd]
[--config T] [--out DIR] [--confidence 0.95] [--drift auto|yes|no] [--lag auto|yes|no]
[--exact-timing] [--time-unit s|ms|min|h] [--input-range LO HI] [--force]``
    Fit k e^(-θs)/(τs + 1) (``soptd``: two lags or an oscillatory pair; ``iptd``: an
    integrator, its lag with ``--lag``) to a step test (CSV or TSV with a header; time in
    seconds, ``--time-unit``, or ISO date-times; a repeated stamp is one instant), print
    the fit and write DIR (default ``out/<data stem>``): ``fit.json``, ``config.yaml``
    (T, default a template for the plant's class, with the fitted plant and its
    uncertainty box, ready for ``optune tune``; ``controller.sample_time`` the
    data's sampling interval, a suggestion said so in a comment; with ``--input-range``,
    the actuator's range in input units, ``controller.output_limits`` about the input
    before the step and back-calculation anti-windup) and ``fit.png``. Bad data or a bad
    ``--input-range`` exit 2 and write nothing; a fit that is not identified exits 1 and
    writes no config.yaml (``--force``: written, marked FORCED).
``optune app [--config FILE] [--port 8050] [--host 127.0.0.1] [--no-browser]``
    The tuner in a local web page (:mod:`optune.app`; needs ``pip install optune[app]``,
    else one line and exit 2): opens the browser on it; with ``--config`` the page opens
    with that config loaded and tuned. ``--host`` other than this machine's is warned.
``optune reproduce [--out DIR]``
    The paper's reproduction: prints :func:`optune.paper.reproduction.format_report`, writes
    ``paper.json``, ``report.txt`` and the figures to DIR (default ``out/reproduce``).

Exit codes: 0 success; 1 infeasible specification, unverified result or a fit not
identified; 2 bad input
(invalid config or ``--set``, missing file, bad YAML, bad option, an ``--out`` that
cannot be written or that another optune run is writing); 3 internal error (a
bug: one line ``optune: internal error: ...``, the traceback with ``-v``); 141 stdout was
closed early (``optune tune CONFIG | head -2``: quiet, no traceback, as a process killed by
SIGPIPE). Errors are
one line on stderr (``optune: error: ...``), without a traceback; an invalid value ends
with where it came from: ``(in CONFIG)``, or ``(in --set PATH=VALUE)`` for the override
that caused it.

Writing (the same for ``tune``, ``compare --out``, ``reproduce`` and ``study``; see
:mod:`optune.io.publish`): before any computation DIR is checked and locked. It must be a
folder or not exist, its missing parent folders must be creatable (they are created,
and removed again if nothing is published), and an existing DIR must be writable;
otherwise the run stops at once with ``optune: error: --out: ...`` and exit 2 (``not
writable`` where a file cannot be created there, e.g. on ``/proc``). The lock
is an exclusive ``flock`` on ``.DIR.lock`` beside DIR, held until the last file is in
place; a second optune run on the same DIR is refused at once (``--out: DIR is in use
by another optune run (pid N) ...``, exit 2) and writes nothing. The lock file holds
the holder's pid and is deleted at the end; a killed run's lock is released by the
kernel with the process, so it never blocks a later run.
Nothing is written unless the run succeeded up to its outputs. On an infeasible
specification (exit 1) nothing is written either. An unverified result *is* written,
marked UNVERIFIED in stdout, report.md and result.json, and exits 1. Files are first
written to a fresh ``.DIR.tmp-XXXX`` folder next to DIR; then the folder is renamed to
DIR (if DIR does not exist: one atomic step) or each file is moved into DIR with
:func:`os.replace`, and optune files of an earlier run that this run does not produce
(e.g. the SVGs of an earlier ``--svg`` run) are removed. Other files in DIR are kept.
``study`` writes study.csv (appended, resumable), study.md and its figures straight
into DIR, under the same lock.

The comparison table on stdout fits 100 columns (the Padé values, e_ss, peak, t_r and GM
are left out as needed, and a line says which); ``--wide`` prints every column. Every
line of prose (the spec, the verdict, warnings, the solver, ``wrote ...``) is wrapped at
100 columns, continuation lines indented by two spaces.

Progress goes to stderr (``-q`` silences it, ``-v`` adds elapsed times and prints the
table of every IPOPT start and the notes); results go to stdout.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, NoReturn

from .errors import ConfigError, InfeasibleSpecError, ParameterError, SolverError
from .io.publish import OutputDir
from .threads import limit_threads

__all__ = ["main", "build_parser", "default_out", "GENERIC_STEMS", "TUNE_FILES",
           "REPRODUCE_FILES", "FIT_FILES"]

PROG = "optune"
#: Every file ``tune`` / ``compare`` may write (the "optune files" of a DIR).
TUNE_FILES: tuple[str, ...] = (
    "result.json", "report.md", "responses.csv",
    "step.png", "nyquist.png", "bode.png", "sensitivity.png",
    "step.svg", "nyquist.svg", "bode.svg", "sensitivity.svg",
    "envelope.png", "envelope.svg",
)
#: Every file ``reproduce`` may write.
REPRODUCE_FILES: tuple[str, ...] = (
    "paper.json", "report.txt", "oscillation_pade.png", "oscillation_exact.png",
    "pade_p_gains.png", "two_cases.png", "controllers.png",
)

#: Every file ``fit`` may write.
FIT_FILES: tuple[str, ...] = ("fit.json", "config.yaml", "fit.png")

EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3
#: A closed stdout (``optune ... | head``): 128 + SIGPIPE, as a process killed by it.
EXIT_PIPE = 141


# ============================================================================ plumbing
class _UsageError(Exception):
    """An argparse error, reported as one line and exit 2."""


class _ArgumentParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise _UsageError(message)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _write_text(stream: Any, text: str) -> None:
    """Write ``text`` even to a stream whose encoding lacks ω, θ or é."""
    try:
        stream.write(text)
    except UnicodeEncodeError:
        enc = getattr(stream, "encoding", None) or "ascii"
        stream.write(text.encode(enc, errors="replace").decode(enc, errors="replace"))
    stream.flush()


def _out(text: str) -> None:
    _write_text(sys.stdout, text if text.endswith("\n") else text + "\n")


def _error(message: object, kind: str = "error") -> None:
    _write_text(sys.stderr, f"{PROG}: {kind}: {_one_line(message)}\n")


class _Progress:
    """Progress messages to stderr: ``optune: <msg>`` (``-v``: with elapsed seconds)."""

    def __init__(self, quiet: bool, verbose: bool) -> None:
        self.quiet, self.verbose = quiet, verbose
        self.t0 = time.perf_counter()

    def __call__(self, message: str) -> None:
        if self.quiet:
            return
        prefix = f"[{time.perf_counter() - self.t0:6.1f} s] " if self.verbose else ""
        _write_text(sys.stderr, f"{PROG}: {prefix}{_one_line(message)}\n")


# ============================================================================ parser
_EPILOG = """\
exit codes: 0 success; 1 infeasible specification or UNVERIFIED result; 2 bad input;
3 internal error (a bug; -v shows the traceback).
Every gain is re-checked on the exact delay by an independent simulator and the exact
frequency response e^(-j w theta). Run 'optune COMMAND --help' for a command's options.
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (errors raise instead of exiting; see :func:`main`)."""
    from .version import __version__

    common = _ArgumentParser(add_help=False)
    verbosity = common.add_mutually_exclusive_group()
    verbosity.add_argument("-q", "--quiet", action="store_true", default=argparse.SUPPRESS,
                           help="no progress messages on stderr")
    verbosity.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                           help="timed progress; print every IPOPT start and the notes")

    parser = _ArgumentParser(
        prog=PROG, parents=[common],
        description="Optimal PID tuning for first-order-plus-time-delay plants "
                    "k e^(-theta s)/(tau s + 1): CasADi/IPOPT on a Pade model, every gain "
                    "verified on the exact delay.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND",
                                parser_class=_ArgumentParser)

    def config_args(p: argparse.ArgumentParser, *, out: bool, out_help: str) -> None:
        p.add_argument("config", metavar="CONFIG", help="YAML configuration file")
        p.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="PATH=VALUE",
                       help="override a config field, e.g. "
                            "--set constraints.max_sensitivity=1.6 (repeatable; VALUE is "
                            "YAML: null, 1.6, [imc, amigo], {n: 10})")
        if out:
            p.add_argument("--wide", action="store_true",
                           help="print every column of the comparison table (by default it "
                                "fits 100 columns)")
            p.add_argument("--out", metavar="DIR", type=Path, default=None, help=out_help)
            p.add_argument("--svg", action="store_true",
                           help="write SVG figures as well as PNG")
            p.add_argument("--no-figures", action="store_true",
                           help="write no figures (batch use: result.json, report.md and "
                                "responses.csv only)")

    p = sub.add_parser(
        "tune", parents=[common], help="optimise the PID gains and verify them",
        description="Optimise the controller of CONFIG, verify it on the exact delay, "
                    "compare it with the baseline rules and write the results.",
        epilog="writes DIR/result.json, report.md, responses.csv, step.png, nyquist.png, "
               "bode.png, sensitivity.png (+ .svg with --svg). Exit 0 verified, "
               "1 infeasible/UNVERIFIED, 2 bad input.")
    config_args(p, out=True, out_help="output folder (default: out/<config stem>; for a "
                                      "file named config.yaml, out/<its folder>)")
    p.set_defaults(func=_cmd_tune)

    p = sub.add_parser(
        "compare", parents=[common], help="baseline rules only (no optimisation)",
        description="Evaluate the baseline tuning rules of CONFIG on the exact delay "
                    "(no optimisation) and print the comparison table.",
        epilog="with --out DIR: writes result.json (optimum null), report.md, "
               "responses.csv and the figures.")
    config_args(p, out=True, out_help="also write the report and figures to DIR")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser(
        "validate", parents=[common], help="check a configuration file",
        description="Validate CONFIG (after --set overrides): print 'OK: <summary>' and "
                    "exit 0, or the error and exit 2.")
    config_args(p, out=False, out_help="")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser(
        "study", parents=[common], help="sweeps and Pareto fronts over a grid of configs",
        description="Run the design study of CONFIG's study: block (a tune per point, in "
                    "parallel, warm-started from the neighbouring point, resumable).",
        epilog="writes DIR/study.csv (incrementally: re-running skips finished points), "
               "study.md and the figures. Exit 0 all points done, 1 a point errored or "
               "is unverified, 2 bad input, 130 interrupted.")
    p.add_argument("config", metavar="CONFIG", help="YAML configuration with a study: block")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="PATH=VALUE", help="override a config field (repeatable)")
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="output folder (default: out/<config stem>; for a file named "
                        "config.yaml, out/<its folder>)")
    p.add_argument("--workers", metavar="N", type=int, default=None,
                   help="worker processes (default: the config's study.workers, or all "
                        "cores)")
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser(
        "fit", parents=[common], help="a FOPTD, SOPTD or IPTD model from step-test data",
        description="Fit k e^(-theta s)/(tau s + 1), a SOPTD or an IPTD to measured data (the "
                    "delay continuous, the initial state estimated) with confidence intervals "
                    "that allow for correlated residuals; write a config ready for 'optune "
                    "tune'.",
        epilog="writes DIR/fit.json, config.yaml (plant and plant.uncertainty from the "
               "fit; controller.sample_time the data's sampling interval, a "
               "suggestion; with --input-range, controller.output_limits) and fit.png. "
               "Exit 0 fitted and identified; 1 not identified (a gain against the data's "
               "steady change, a lag slower than the record, a "
               "gain the data do not pin down): fit.json and fit.png are written, "
               "config.yaml only with --force (marked FORCED); 2 bad data or options "
               "(nothing written).")
    p.add_argument("data", metavar="DATA", type=Path, help="CSV or TSV file with a header row")
    p.add_argument("--time", required=True, metavar="COL",
                   help="time column: numbers (seconds, or --time-unit) or ISO date-times "
                        "(2026-03-01 12:00:00[.250][+01:00]: seconds from the first); a "
                        "repeated stamp is one instant (an input logged before and after "
                        "a switch: a step there)")
    p.add_argument("--time-unit", choices=("s", "ms", "min", "h"), default=None,
                   help="unit of a numeric time column (default s; ms for an Arduino's "
                        "millis()); the fit is reported in seconds")
    p.add_argument("--input", required=True, metavar="COL",
                   help="input column (held between samples)")
    p.add_argument("--output", required=True, metavar="COL", help="output column")
    p.add_argument("--model", choices=("foptd", "soptd", "iptd"), default="foptd",
                   help="model structure (foptd: k e^(-theta s)/(tau s + 1), the default; "
                        "soptd: k e^(-theta s)/((tau1 s + 1)(tau2 s + 1)), or an oscillatory "
                        "pair where the data call for it; iptd: k e^(-theta s)/s, k in 1/s)")
    p.add_argument("--config", metavar="TEMPLATE", type=Path, default=None,
                   help="YAML config whose plant is replaced by the fit in DIR/config.yaml "
                        "(default: the paper's objective and constraints)")
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="output folder (default: out/<data stem>)")
    p.add_argument("--confidence", metavar="P", type=float, default=0.95,
                   help="level of the intervals, in (0, 1) (default 0.95)")
    p.add_argument("--drift", choices=("auto", "yes", "no"), default=None,
                   help="fit a linear drift of the output: where significant (auto, the "
                        "default), always or never; for iptd the slope before the test, "
                        "always by default")
    p.add_argument("--lag", choices=("auto", "yes", "no"), default=None,
                   help="iptd only: fit a lag k e^(-theta s)/(s (tau s + 1)) where "
                        "significant (auto, the default), always or never")
    p.add_argument("--exact-timing", action="store_true",
                   help="the input changed exactly at its logged samples (by default a "
                        "change may have happened up to a sample earlier: theta's interval "
                        "reaches that much higher)")
    p.add_argument("--force", action="store_true",
                   help="write config.yaml even for a fit that is not identified (marked "
                        "FORCED in config.yaml and fit.json; the exit code stays 1)")
    p.add_argument("--input-range", nargs=2, metavar=("LO", "HI"), default=None,
                   help="the actuator's range in input units, as logged (e.g. 0 100 for a "
                        "valve in %%): config.yaml's controller.output_limits [LO - u0, "
                        "HI - u0] about the input before the step, with back-calculation "
                        "anti-windup, its tracking time by rule")
    p.set_defaults(func=_cmd_fit)

    p = sub.add_parser(
        "reproduce", parents=[common], help="reproduce the paper (Enwerem & Okoro)",
        description="Recompute every number of the paper, print each beside optune's "
                    "value, write paper.json, report.txt and the figures.")
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="output folder (default: out/reproduce)")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "app", parents=[common], help="the tuner in a local web page (pip install optune[app])",
        description="Serve the tuner as a web page on this machine and open it in the "
                    "browser: a plant by its fields or a step-test upload, the spec, the "
                    "verified result, a fast-robust knob, exports.",
        epilog="needs the app extra: pip install optune[app]. Binds 127.0.0.1 (this "
               "machine only) unless --host says otherwise.")
    p.add_argument("--config", metavar="FILE", default=None,
                   help="YAML config to open the page with, loaded and tuned")
    p.add_argument("--port", type=int, default=8050, help="TCP port (default 8050; 0: any "
                                                          "free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1; 0.0.0.0 serves the network: "
                        "warned)")
    p.add_argument("--no-browser", action="store_true", help="do not open the browser")
    p.set_defaults(func=_cmd_app)
    return parser


# ============================================================================ helpers
def _load(args: argparse.Namespace, *, planned: list[Any] | None = None,
          compute: bool = True) -> tuple[Any, Any]:
    """(TuneConfig, TuneSpec) of the command's CONFIG and --set overrides.

    Beyond the parser, the spec is built and the simulator's work limit checked (a
    horizon beyond it is refused here, before any work); given a list ``planned``, a
    study block is parsed and its points planned, and ``planned`` receives the
    (StudySpec, points) pair (planned once: the caller reuses them). Every message names
    where the value came from: the file or the ``--set`` that caused it
    (:func:`optune.io.config.load_config`).
    """
    from .io.config import load_config

    def check(cfg: Any) -> None:
        from .analysis import check_spec_work  # once the config parses

        check_spec_work(cfg.plant, cfg.spec())
        if planned is not None and cfg.study is not None:
            from .study import parse_study, plan_points

            st = parse_study(cfg.study)
            planned[:] = [st, plan_points(cfg, st)]

    cfg = load_config(args.config, args.overrides, check=check)
    if compute:
        limit_threads()   # the input is valid: the command line owns its process now
    return cfg, cfg.spec()


#: Config file names (without extension) too generic to name an output folder by.
GENERIC_STEMS: tuple[str, ...] = ("config",)


def default_out(config_path: str | os.PathLike[str]) -> Path:
    """The default output folder of a config file: ``out/<stem>``, or for a file with a
    generic name (:data:`GENERIC_STEMS`: ``config.yaml``, as ``optune fit`` writes it)
    ``out/<name of its folder>``: ``optune tune out/lab1/config.yaml`` writes
    ``out/lab1``, so that configs of different experiments never share a folder."""
    path = Path(config_path)
    if path.stem.lower() not in GENERIC_STEMS:
        return Path("out") / path.stem
    folder = path.resolve().parent.name
    return Path("out") / (folder or path.stem)


def _title(cfg: Any, config_path: str) -> str:
    return cfg.name or Path(config_path).stem


def _bytes_writer(files: Mapping[str, bytes]) -> Callable[[Path], list[str]]:
    def produce(tmp: Path) -> list[str]:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        return list(files)
    return produce


def _agg() -> None:
    """Figures are rendered off-screen (matplotlib's Agg backend: no display needed)."""
    import matplotlib

    matplotlib.use("Agg")


def _robust_rules(plant: Any, spec: Any, rows: Sequence[Any], say: Callable[[str], None],
                  checkers: Sequence[Any]) -> tuple[Any, list[Any]]:
    """The set of a robust config and each rule of ``rows`` screened on it (as the robust
    tuner screens them: the base plants first, the whole set only where they pass), each
    with its per-plant check (None: on the exact delay)."""
    from .analysis import PlantSet, screen_set
    from .tuning import RobustBaseline

    pset = PlantSet.of(plant, spec)
    say(f"checking {len(rows)} rule(s) on the set ({len(pset.base_plants())} base plants, "
        f"a grid of {len(pset.grid_plants())})")
    out = []
    for row, checker in zip(rows, checkers, strict=True):
        rv, full = screen_set(pset, row.pid, spec, checker=checker)
        out.append(RobustBaseline(row.name, row.pid, rv, full))
    return pset, out


def _flags(args: argparse.Namespace) -> tuple[bool, bool]:
    return bool(getattr(args, "quiet", False)), bool(getattr(args, "verbose", False))


def _wrote(out: Path, paths: Sequence[Path]) -> str:
    return _wrapped(f"wrote {out}: " + ", ".join(p.name for p in paths))


def _wrapped(text: str) -> str:
    """``text`` (its lines) wrapped at 100 columns, continuation lines indented (as every
    prose line of stdout: :func:`optune.io.format.wrap_lines`)."""
    from .io.format import wrap_lines

    return "\n".join(wrap_lines(text.splitlines()))


# ============================================================================ commands
def _cmd_validate(args: argparse.Namespace) -> int:
    from .io.describe import describe_spec

    planned: list[Any] = []
    cfg, spec = _load(args, planned=planned,   # a study: every point planned and validated
                      compute=False)
    base = "all that apply" if cfg.baselines is None else (", ".join(cfg.baselines) or "none")
    study = ""
    if planned:
        st, points = planned
        study = (f"; study: {len(points)} point{'s' if len(points) != 1 else ''} "
                 f"({st.mode} of {', '.join(st.fields)})")
    _out(_wrapped(f"OK: {args.config}: {_title(cfg, args.config)}: "
                  f"{describe_spec(cfg.plant, spec)}; baselines: {base}{study}"))
    return EXIT_OK


def _cmd_tune(args: argparse.Namespace) -> int:
    quiet, verbose = _flags(args)
    say = _Progress(quiet, verbose)
    cfg, spec = _load(args)   # bad input is refused before the tuner is imported
    from .io.figures import envelope_files, figure_files
    from .io.format import dumps_json
    from .io.report import (
        optimum_label,
        responses_csv,
        result_dict,
        result_markdown,
        summary_text,
    )
    from .tuning import tune

    out = args.out if args.out is not None else default_out(args.config)
    with OutputDir(out) as dest:  # checked and locked before the tune, until written
        title = _title(cfg, args.config)
        say(f"tuning {title}: {cfg.plant.describe()}")
        result = tune(cfg.plant, spec, progress=say)
        controllers = [(optimum_label(result), result.pid)]
        controllers += [(b.name, b.pid) for b in result.baselines]
        _agg()
        dep = result.deployed   # the controller as deployed: its loop in the figures
        figs, responses = figure_files(
            cfg.plant, result.spec, controllers, ms_achieved=result.verification.frequency.ms,
            margins=result.verification.frequency, svg=args.svg, say=say,
            implementations=None if dep is None else
            [dep.implementation] + [r.check.implementation for r in dep.rows],
            draw=not args.no_figures)
        if result.robust is not None and not args.no_figures:
            figs.update(envelope_files(result, svg=args.svg, say=say))
        names = ["result.json", "report.md", "responses.csv", *figs]
        files: dict[str, bytes] = {
            "result.json": dumps_json(result_dict(result, config=cfg.to_dict(), name=title,
                                                  units=cfg.units)).encode("utf-8"),
            "report.md": result_markdown(result, title=title, files=names,
                                         units=cfg.units).encode("utf-8"),
            "responses.csv": responses_csv(responses).encode("utf-8"),
            **figs,
        }
        say(f"writing {out}")
        paths = dest.publish(_bytes_writer(files), TUNE_FILES)
    _out(summary_text(result, title=title, verbose=verbose, units=cfg.units, wide=args.wide))
    _out(_wrote(out, paths))
    return EXIT_OK if result.verified else EXIT_FAIL


def _cmd_compare(args: argparse.Namespace) -> int:
    quiet, verbose = _flags(args)
    say = _Progress(quiet, verbose)
    cfg, spec = _load(args)   # bad input is refused before the analysis is imported
    from .io.figures import figure_files
    from .io.format import dumps_json
    from .io.report import compare_dict, compare_markdown, compare_text, responses_csv
    from .rules import baseline_rows

    title = _title(cfg, args.config)
    robust = spec.is_robust
    if robust:   # one horizon for every plant of the set, as robust tuning simulates
        from .analysis import PlantSet

        spec = replace(spec, horizon=PlantSet.of(cfg.plant, spec).horizon(spec))

    impls: list[Any] | None = None   # the rules as deployed: each one's implementation

    def evaluate() -> tuple[list[Any], dict[str, Any]]:
        nonlocal impls
        extra: dict[str, Any] = {}
        if spec.deployed:
            from .tuning.deployed import deployed_checker, deployed_rows
            from .tuning.pipeline import deployed_baseline_row

            say("running the baseline rules as deployed (exact hybrid loop)")
            drows, notes = deployed_rows(cfg.plant, spec.nominal())
            rows = [deployed_baseline_row(r) for r in drows]
            impls = [r.check.implementation for r in drows]
            checkers: list[Any] = [deployed_checker(i) for i in impls]
            extra = {"deployed": True, "notes": notes}
        else:
            say("verifying the baseline rules on the exact delay")
            rows = baseline_rows(cfg.plant, spec.nominal())
            checkers = [None] * len(rows)
        if not robust:
            return rows, extra
        pset, robust_rows = _robust_rules(cfg.plant, spec, rows, say, checkers)
        return rows, {**extra, "plant_set": pset, "robust_rows": robust_rows}

    if args.out is None:
        rows, on_set = evaluate()
        _out(compare_text(cfg.plant, spec, rows, title=title, wide=args.wide, **on_set))
        return EXIT_OK
    with OutputDir(args.out) as dest:  # checked and locked before the work, until written
        rows, on_set = evaluate()
        text = compare_text(cfg.plant, spec, rows, title=title, wide=args.wide, **on_set)
        _agg()
        figs, responses = figure_files(cfg.plant, spec, [(b.name, b.pid) for b in rows],
                                       ms_achieved=None, svg=args.svg, say=say,
                                       optimum=False, draw=not args.no_figures,
                                       implementations=impls)
        names = ["result.json", "report.md", "responses.csv", *figs]
        files: dict[str, bytes] = {
            "result.json": dumps_json(compare_dict(cfg.plant, spec, rows,
                                                   config=cfg.to_dict(),
                                                   **on_set)).encode("utf-8"),
            "report.md": compare_markdown(cfg.plant, spec, rows, title=title,
                                          files=names, **on_set).encode("utf-8"),
            "responses.csv": responses_csv(responses).encode("utf-8"),
            **figs,
        }
        say(f"writing {args.out}")
        paths = dest.publish(_bytes_writer(files), TUNE_FILES)
    _out(text)
    _out(_wrote(args.out, paths))
    return EXIT_OK


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .paper import format_report, reproduce

    quiet, verbose = _flags(args)
    limit_threads()   # the command line owns its process (optune.threads)
    say = _Progress(quiet, verbose)
    out = args.out if args.out is not None else Path("out") / "reproduce"
    holder: dict[str, Any] = {}

    def produce(tmp: Path) -> list[str]:
        import matplotlib

        matplotlib.use("Agg")
        say("reproducing the paper (Enwerem & Okoro): Routh, Z-N, simulations, figures")
        rep = reproduce(tmp, figures=True)
        names = [p.name for p in rep.files] + ["report.txt"]
        rep = replace(rep, files=tuple(out / n for n in names))
        text = format_report(rep)
        (tmp / "report.txt").write_text(text, encoding="utf-8")
        holder["text"] = text
        return names

    with OutputDir(out) as dest:  # checked and locked before the work, until written
        say(f"writing {out}")
        dest.publish(produce, REPRODUCE_FILES)
    _out(holder["text"])
    return EXIT_OK


def _cmd_fit(args: argparse.Namespace) -> int:
    from .io.config import read_yaml
    from .io.measurements import read_step_test

    quiet, verbose = _flags(args)
    say = _Progress(quiet, verbose)
    if not 0.0 < args.confidence < 1.0:
        raise ParameterError(f"--confidence: must be in (0, 1), got {args.confidence:g}")
    model = args.model
    if args.lag is not None and model != "iptd":
        raise ParameterError(f"--lag: only with --model iptd (a lag of the integrator), got "
                             f"--model {model}")
    choice = {"auto": None, "yes": True, "no": False}
    template = None if args.config is None else read_yaml(args.config)
    source = str(args.data)
    cols = read_step_test(args.data, args.time, args.input, args.output,
                          time_unit=args.time_unit,
                          arguments={"time": "--time", "input": "--input",
                                     "output": "--output", "time_unit": "--time-unit"})
    t, u, y = cols.t, cols.u, cols.y
    limit_threads()   # the data are read: the command line owns its process now
    import matplotlib

    matplotlib.use("Agg")
    from .identification import MODEL_ROWS, Labels, fit_model, sampling_interval
    from .io.fit_plot import fit_figure
    from .io.fit_report import (
        InputRange,
        check_input_range,
        config_text,
        deployed_notes,
        fit_config,
        fit_dict,
    )
    from .io.format import dumps_json
    from .io.plot import figure_bytes

    if model != "foptd" and t.size < MODEL_ROWS[model]:
        raise ParameterError(f"--model {model}: {t.size} rows in {source}, at least "
                             f"{MODEL_ROWS[model]} are needed for its parameters")
    actuator: InputRange | None = None
    range_warnings: list[str] = []
    if args.input_range is not None:
        low, high = args.input_range
        actuator, range_warnings = check_input_range(low, high, u, name="--input-range",
                                                     column=args.input)
    out = args.out if args.out is not None else Path("out") / args.data.stem
    with OutputDir(out) as dest:  # checked and locked before the fit, until written
        say(f"fitting {'an' if model == 'iptd' else 'a'} {model.upper()} model to {source} "
            f"({t.size} rows)")
        fit = fit_model(model, t, u, y, confidence=args.confidence,
                        labels=Labels(args.time, args.input, args.output),
                        drift="default" if args.drift is None else choice[args.drift],
                        lag=None if args.lag is None else choice[args.lag],
                        exact_timing=args.exact_timing)
        forced = args.force and not fit.identified
        sampling = sampling_interval(t)  # the file's time steps (the fit has >= 10 stamps)
        columns = {"time": args.time, "input": args.input, "output": args.output}
        files: dict[str, bytes] = {
            "fit.json": dumps_json(fit_dict(fit, source=source, columns=columns,
                                            forced=forced, time=cols.time_info(),
                                            sampling=sampling, input_range=actuator)
                                   ).encode("utf-8"),
        }
        notes: dict[str, str] = {}
        if fit.identified or args.force:
            raw, _ = fit_config(fit, template, name=args.data.stem, force=forced,
                                sampling=sampling, input_range=actuator)
            files["config.yaml"] = config_text(
                raw, fit, source=source, forced=forced,
                template=None if args.config is None else str(args.config),
                sampling=sampling, input_range=actuator).encode("utf-8")
            notes = deployed_notes(raw, fit, sampling=sampling, input_range=actuator)
        files["fit.png"] = figure_bytes(fit_figure(fit, labels=(args.output, args.input)))
        say(f"writing {out}")
        paths = dest.publish(_bytes_writer(files), FIT_FILES)
    _out(_wrapped(fit.summary()))
    for text in notes.values():
        _out(_wrapped(f"  note: config.yaml controller.{text}"))
    for text in range_warnings:
        _out(_wrapped(f"  warning: {text}"))
    if not fit.identified:
        _out(_wrapped("NOT IDENTIFIED: " + (
            "config.yaml written as forced (--force), marked FORCED; a design on it rests on "
            "parameters the data do not determine" if forced else
            "no config.yaml written (--force writes it, marked FORCED); repeat the test "
            "longer, from a steady start, or fit another model")))
    _out(_wrote(out, paths))
    return EXIT_OK if fit.identified else EXIT_FAIL


def _cmd_app(args: argparse.Namespace) -> int:
    from .app import missing_extra

    missing = missing_extra()
    if missing:
        _error(f"optune app needs the app extra ({', '.join(missing)} not installed): "
               "pip install optune[app]")
        return EXIT_USAGE
    quiet, verbose = _flags(args)
    say = _Progress(quiet, verbose)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        _error(f"--host {args.host}: the page is served beyond this machine, to anyone who "
               "can reach it, without authentication", kind="warning")
    if not 0 <= args.port <= 65535:
        raise ParameterError(f"--port: an integer in 0..65535, got {args.port}")
    from .app.server import create_app, serve

    limit_threads()   # the command line owns its process (optune.threads)
    app = create_app(args.config, say=say)
    try:
        serve(app, host=args.host, port=args.port, open_browser=not args.no_browser, say=say,
              log_requests=verbose)
    except OSError as exc:
        raise ParameterError(f"--port {args.port}: cannot serve on {args.host}: "
                             f"{exc.strerror or exc}") from None
    except KeyboardInterrupt:
        return EXIT_OK
    return EXIT_OK


def study_main(config_path: str, out: str | Path | None, overrides: Sequence[str] = (),
               quiet: bool = False, *, workers: int | None = None) -> int:
    """``optune study CONFIG [--out DIR] [--set PATH=VALUE ...]`` (DIR default:
    :func:`default_out`).

    Returns the exit code: 0 every point done (infeasible points are results), 1 any
    point errored or is unverified, 2 bad input (one line ``optune: error: ...`` on
    stderr), 130 interrupted (Ctrl-C; 143 for SIGTERM) with a valid, resumable CSV.
    """
    from .io.config import load_config
    from .study import ProgressBar, StudyInterrupted, parse_study, run_study

    def error(msg: object) -> None:
        sys.stderr.write(f"optune: error: {_one_line(msg)}\n")
        sys.stderr.flush()

    bar = None if quiet else ProgressBar(sys.stderr)
    try:
        cfg = load_config(config_path, overrides, check=lambda c: parse_study(c.study))
        out_dir = Path(out) if out else default_out(config_path)
        result = run_study(cfg, out_dir, workers=workers, progress=bar)
    except StudyInterrupted as exc:
        if bar is not None:
            bar.close()
        r = exc.result
        error(f"interrupted: {r.done}/{r.total} points done; {r.csv_path} is valid — run the "
              f"same command again to resume")
        return 128 + int(exc.signum)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        error("interrupted")
        return 130
    except ConfigError as exc:
        if bar is not None:
            bar.close()
        error(exc)
        return 2
    if bar is not None:
        bar.close()
    if not quiet:
        c = result.counts()
        rate = result.computed / result.wall_time_s if result.wall_time_s > 0 else 0.0
        _out(_wrapped(f"{'OK' if result.exit_code == 0 else 'DONE WITH PROBLEMS'}: "
                      f"{result.done}/{result.total} points — {c['verified']} verified, "
                      f"{c['unverified']} unverified, {c['infeasible']} infeasible, "
                      f"{c['error']} errors; computed {result.computed} "
                      f"in {result.wall_time_s:.1f} s ({rate:.2f} pt/s, {result.workers} "
                      f"worker{'s' if result.workers != 1 else ''}), resumed "
                      f"{result.resumed}"))
        files = [result.csv_path] + ([result.md_path] if result.md_path else []) + \
            list(result.figures)
        _out(_wrapped("wrote " + ", ".join(str(p) for p in files)))
    return result.exit_code


def _cmd_study(args: argparse.Namespace) -> int:
    quiet, _ = _flags(args)
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers: must be an integer >= 1, got {args.workers}")
    limit_threads()   # the command line owns its process (optune.threads)
    return study_main(args.config, args.out, args.overrides, quiet, workers=args.workers)


# ============================================================================ main
def _closed_pipe() -> int:
    """stdout's reader went away (``optune tune CONFIG | head -2``): stop quietly.

    The exit code is that of a process killed by SIGPIPE, 128 + 13 = 141, as ``git log |
    head`` or ``yes | head`` leave it (a shell shows it only under ``set -o pipefail``):
    the output was cut short, but nothing went wrong. stdout is pointed at /dev/null so
    that the interpreter's last flush does not raise again (the recipe of the Python
    documentation, "Note on SIGPIPE" in :mod:`signal`).
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no real stdout: nothing to redirect
        pass
    return EXIT_PIPE


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it).

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).
    """
    try:
        return _main(argv)
    except BrokenPipeError:
        return _closed_pipe()


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    except _UsageError as exc:
        _error(exc)
        return EXIT_USAGE
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    if getattr(args, "func", None) is None:
        _error("a command is required: tune, compare, validate, study, reproduce or fit "
               "(see optune --help)")
        return EXIT_USAGE
    try:
        return int(args.func(args))
    except ParameterError as exc:  # ConfigError included: bad input
        _error(exc)
        return EXIT_USAGE
    except InfeasibleSpecError as exc:
        from .spec import field_named

        msg = _one_line(exc)
        field = field_named(exc.constraint)   # the message names the field as the YAML does
        if field is not None and field.path and msg.startswith(f"{field.name}:"):
            msg = field.path + msg[len(field.name):]
        if exc.constraint and exc.constraint not in msg:
            msg += f" (constraint: {exc.constraint})"
        _error(msg, "infeasible")
        return EXIT_FAIL
    except SolverError as exc:
        _error(f"solver failed ({exc.status or 'no status'}): {exc}")
        return EXIT_FAIL
    except KeyboardInterrupt:
        _error("interrupted")
        return 130
    except BrokenPipeError:
        raise   # a closed stdout: main() stops quietly
    except Exception as exc:  # a bug: one line, the traceback with -v
        if getattr(args, "verbose", False):
            import traceback

            traceback.print_exc(file=sys.stderr)
        _error(f"{type(exc).__name__}: {exc} (this is a bug in optune; run with -v for the "
               "traceback)", "internal error")
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
