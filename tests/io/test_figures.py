"""optune.io.figures: the figure files of a tune draw the spec's limits."""

from __future__ import annotations

from typing import Any

import pytest

import optune.io.figures as figures
from optune.model.controller import PID
from optune.model.plants import PAPER_PLANT
from optune.spec import Constraints, TuneSpec


@pytest.mark.parametrize("limits", [{}, {"max_sensitivity": 1.6},
                                    {"max_control_sensitivity": 20.0},
                                    {"max_complementary_sensitivity": 1.3},
                                    {"max_sensitivity": 1.8, "max_control_sensitivity": 12.0,
                                     "max_complementary_sensitivity": 1.2}])
def test_sensitivity_png_draws_the_specs_limits(monkeypatch: pytest.MonkeyPatch,
                                                limits: dict[str, float]) -> None:
    seen: dict[str, Any] = {}
    draw = figures.sensitivity_figure

    def spy(loops: Any, **kw: Any) -> Any:
        seen.update(kw)
        return draw(loops, **kw)

    monkeypatch.setattr(figures, "sensitivity_figure", spy)
    spec = TuneSpec(structure="pid", tf=0.01, constraints=Constraints(**limits))
    files, _ = figures.figure_files(PAPER_PLANT, spec, [("optimum", PID(2.6, 2.3, 0.287, 0.01))],
                                    ms_achieved=None, svg=False, say=lambda _: None)
    assert "sensitivity.png" in files
    assert seen["ms_limit"] == limits.get("max_sensitivity")
    assert seen["ks_limit"] == limits.get("max_control_sensitivity")
    assert seen["mt_limit"] == limits.get("max_complementary_sensitivity")
