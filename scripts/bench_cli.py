#!/usr/bin/env python
"""Benchmark of the everyday command line (issue 22): CPU seconds of whole processes.

Each command runs in a fresh interpreter ``--repeats`` times; the median CPU time (user +
system of the child, which the machine's load disturbs least) is printed with its ratio to
``import numpy`` measured in the same run, and whether CasADi and scipy.stats were
imported. Targets: ``import optune`` <= 3x ``import numpy``; ``optune --help``,
``validate`` and every bad-input error <= 0.5 s; ``tune configs/paper.yaml`` whole process
<= 1.2 s on an idle machine.

Usage::

    python scripts/bench_cli.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
PROBE = "import sys; print('casadi' in sys.modules, 'scipy.stats' in sys.modules)"


def cpu(cmd: list[str]) -> tuple[float, str]:
    """(CPU seconds of the child, its last stdout line)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    last = (p.stdout.strip().splitlines() or [""])[-1]
    return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), last


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)
    out = tempfile.mkdtemp(prefix="bench_cli_")
    cli = [PY, "-c", "import sys; from optune.cli import main; code = main(sys.argv[1:]); "
           + PROBE + "; raise SystemExit(code)"]
    cases = {
        "import numpy": [PY, "-c", "import numpy"],
        "import optune": [PY, "-c", "import optune; " + PROBE],
        "optune --help": cli + ["--help"],
        "optune validate configs/paper.yaml": cli + ["validate", "configs/paper.yaml"],
        "bad input (--set plant.gain=0)": cli + ["tune", "configs/paper.yaml", "--set",
                                                 "plant.gain=0"],
        "bad CSV column (fit --time tim)": cli + ["fit", "examples/thermal_lab.csv", "--time",
                                                  "tim", "--input", "heater", "--output", "T"],
        "tune configs/paper.yaml --no-figures": cli + ["tune", "configs/paper.yaml", "--out",
                                                       os.path.join(out, "nf"), "-q",
                                                       "--no-figures"],
        "tune configs/paper.yaml": cli + ["tune", "configs/paper.yaml", "--out",
                                          os.path.join(out, "f"), "-q"],
    }
    print(f"bench_cli: load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} "
          f"({os.cpu_count()} CPUs), {a.repeats} runs each, median CPU seconds")
    base = None
    for name, cmd in cases.items():
        runs = [cpu(cmd) for _ in range(a.repeats)]
        med = statistics.median(t for t, _ in runs)
        base = med if base is None else base
        probe = runs[-1][1] if name != "import numpy" else ""
        loaded = ""
        if probe.count(" ") == 1 and all(w in ("True", "False") for w in probe.split()):
            c, s = probe.split()
            loaded = f"  casadi {'yes' if c == 'True' else 'no'}, scipy.stats " \
                     f"{'yes' if s == 'True' else 'no'}"
        print(f"  {name:40s} {med:6.3f} s  {med / base:5.1f}x numpy{loaded}")
    print(f"bench_cli: load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
