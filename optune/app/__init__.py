"""``optune app``: the tuner in a local web page (issue 23; ``pip install optune[app]``).

The top layer beside the CLI: it may import every layer of optune, and nothing in optune
imports it but the CLI's ``app`` command (lazily). Modules: ``form`` (the page's fields
and their validation by the config reader), ``session`` (one browser session's state:
the warm solver cache, the current design, the knob's M_s mapping, the trade-off sweep,
the exports), ``jobs`` (long work in a worker process: progress, cancel), ``figures``
(Plotly figures of optune's responses), ``page`` (the Dash layout and callbacks),
``server`` (the Flask/Dash server: bind address, upload limit, start-up tune). Only
``figures``, ``page`` and ``server`` import the web framework (the ``app`` extra).
"""

from __future__ import annotations

import importlib

__all__ = ["EXTRA_MODULES", "missing_extra"]

#: The modules of the ``app`` extra the page needs.
EXTRA_MODULES: tuple[str, ...] = ("dash", "plotly", "flask")


def missing_extra() -> list[str]:
    """The modules of the ``app`` extra that cannot be imported (empty: the app can run)."""
    missing = []
    for name in EXTRA_MODULES:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    return missing
