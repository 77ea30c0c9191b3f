"""What importing optune costs (issue 22): the packages re-export lazily (optune.lazy), so
``import optune`` imports neither CasADi nor scipy.stats, and neither does ``optune
validate``; a name is imported on first use, and a result renders without the io layer
having been imported first. Each check runs in a fresh interpreter."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("casadi", "scipy.stats", "matplotlib")


def _modules_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code``."""
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(*sys.modules)"],
                         capture_output=True, text=True, cwd=ROOT, check=True)
    return set(out.stdout.splitlines()[-1].split())


def test_import_optune_imports_no_solver_no_statistics() -> None:
    loaded = _modules_after("import optune")
    assert not [m for m in HEAVY if m in loaded]
    assert "numpy" not in loaded      # errors, threads and the version only


def test_validate_imports_no_solver_no_statistics() -> None:
    loaded = _modules_after("from optune.cli import main\n"
                            "assert main(['validate', 'configs/paper.yaml']) == 0")
    assert not [m for m in HEAVY if m in loaded]


def test_the_web_framework_is_imported_only_by_the_app() -> None:
    """``optune app``'s framework (the ``app`` extra) is never imported by the core, nor
    by the CLI's other commands (issue 23)."""
    loaded = _modules_after("import optune\nfrom optune.cli import main\n"
                            "assert main(['validate', 'configs/paper.yaml']) == 0\n"
                            "import optune.app")
    assert not [m for m in ("dash", "plotly", "flask") if m in loaded]


def test_a_name_is_imported_on_first_use() -> None:
    loaded = _modules_after("import optune\nassert callable(optune.simulate)")
    assert "optune.analysis.simulation" in loaded and "casadi" not in loaded
    loaded = _modules_after("import optune\nassert callable(optune.tune)")
    assert "casadi" in loaded


def test_every_public_name_resolves() -> None:
    import optune

    missing = [n for n in optune.__all__ if getattr(optune, n, None) is None]
    assert not missing
    assert set(optune.__all__) <= set(dir(optune))
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        _ = optune.nope  # type: ignore[attr-defined]


def test_a_result_renders_without_importing_io_first() -> None:
    """TuneResult.summary() finds its renderer (optune.io.report) by name."""
    code = ("from optune.tuning import tune\nfrom optune.model.plants import FOPTD\n"
            "r = tune(FOPTD(1.0, 1.0, 0.3), baselines=['simc-pid'])\n"
            "assert 'optune tune' in r.summary() and r._repr_markdown_().startswith('# ')")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True)
