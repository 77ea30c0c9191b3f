"""``docs/tutorial.ipynb`` runs from top to bottom with the README's command (issues 14, 24).

The notebook is executed by a real Jupyter kernel (``jupyter nbconvert --execute``, the
``python3`` kernel that ``pip install ipykernel`` registers in the environment), with this
source tree first on the kernel's path, so the tutorial cannot rot. It is stored without
outputs.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "docs" / "tutorial.ipynb"


def test_tutorial_is_stored_without_outputs() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code
    assert all(not c.outputs and c.execution_count is None for c in code)
    assert nb.metadata["kernelspec"]["name"] == "python3"


#: The README's command that runs the tutorial (issue 24: it must work after the README's
#: install line, so nbconvert is in the test extras).
README_COMMAND = ("jupyter nbconvert --to notebook --execute docs/tutorial.ipynb "
                  "--output-dir out/tutorial")


def test_the_readme_states_the_command_that_runs_the_tutorial() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert README_COMMAND in readme


def test_tutorial_runs_with_the_readme_command(tmp_path: Path) -> None:
    pytest.importorskip("nbconvert")
    # the kernel imports this tree's optune (not another installed copy); no time limit
    # is asserted (a shared machine's load is not the tutorial's), only nbconvert's
    # per-cell timeout so that a hung kernel cannot hang the suite
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"]
                                     if env.get("PYTHONPATH") else "")
    env.pop("MPLBACKEND", None)  # the kernel's inline backend
    jupyter = Path(sys.executable).with_name("jupyter")
    argv = README_COMMAND.split()
    argv[0] = str(jupyter) if jupyter.exists() else "jupyter"
    argv[argv.index("--output-dir") + 1] = str(tmp_path)
    proc = subprocess.run([*argv, "--ExecutePreprocessor.timeout=300"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    nb = nbformat.read(tmp_path / NOTEBOOK.name, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors
    text = "\n".join(o.get("text", "") for c in code for o in c.outputs
                     if o.output_type == "stream")
    assert "TuneResult(VERIFIED" in text
    assert "optune tune\n" in text  # the summary: the command line's text
    # the result's Jupyter repr, the DataFrames and the figures were displayed
    data = [o.get("data", {}) for c in code for o in c.outputs
            if o.output_type in ("execute_result", "display_data")]
    assert any("text/markdown" in d and "VERIFIED" in d["text/markdown"] for d in data)
    assert sum("image/png" in d for d in data) >= 2
    assert any("text/html" in d and "theta [s]" in d["text/html"] for d in data)
