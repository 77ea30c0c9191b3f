"""Input and output: the YAML config and its ``--set`` overrides, the report (JSON,
markdown, text), the figures and the atomic publishing of an output folder."""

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
from .publish import OutputDir

__all__ = ["ControllerSpec", "ObjectiveSpec", "OutputDir", "TuneConfig", "apply_overrides",
           "load_config", "parse_config", "read_yaml", "tune_config"]
