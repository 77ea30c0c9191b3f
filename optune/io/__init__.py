"""Input and output: the YAML config and its ``--set`` overrides, the formatting of
numbers, tables and JSON, the report (JSON, markdown, text, CSV), the figures (drawn
from computed data) and the atomic publishing of an output folder."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import attach

if TYPE_CHECKING:   # the re-exports, imported on first use (optune.lazy)
    from .config import (
        ControllerSpec,
        ObjectiveSpec,
        TuneConfig,
        apply_overrides,
        load_config,
        parse_config,
        read_yaml,
        tune_config,
    )
    from .describe import describe_spec
    from .format import (
        clean_json,
        dumps_json,
        format_number,
        markdown_table,
        text_table,
        with_model,
    )
    from .plot import (
        bode_figure,
        envelope_figure,
        figure_bytes,
        nyquist_figure,
        sensitivity_figure,
        step_figure,
    )
    from .publish import OutputDir
    from .report import (
        VERIFICATION_STATEMENT,
        ComparisonRow,
        compare_dict,
        compare_markdown,
        compare_text,
        comparison_rows,
        comparison_table,
        responses_csv,
        result_dict,
        result_markdown,
        summary_text,
    )

__getattr__, __dir__, _exports = attach(__name__, __file__)

__all__ = ["ControllerSpec", "ObjectiveSpec", "OutputDir", "TuneConfig", "apply_overrides",
           "load_config", "parse_config", "read_yaml", "tune_config",
           # format
           "clean_json", "dumps_json", "format_number", "markdown_table", "text_table",
           "with_model",
           # report
           "VERIFICATION_STATEMENT", "ComparisonRow", "compare_dict", "compare_markdown",
           "compare_text", "comparison_rows", "comparison_table", "describe_spec",
           "responses_csv", "result_dict", "result_markdown", "summary_text",
           # plot
           "bode_figure", "envelope_figure", "figure_bytes", "nyquist_figure",
           "sensitivity_figure", "step_figure"]
