"""Expression synthesis (paper §3.2): six correlations -> Action Unit intensities.

:mod:`~streamer.expression.synthesis` holds the equations (8), (9)-(10), (17), (13) and the
0-1 scaling; :mod:`~streamer.expression.table` loads the emotion -> AU matrix ``T`` from
``emfacs_T.toml``; :mod:`~streamer.expression.params` shares the command-line flags.
"""

from __future__ import annotations

from streamer.expression.synthesis import (
    REMOVAL_RULES,
    Synthesis,
    SynthesisParams,
    facs_letter,
    normalise,
    remove_weak,
    sensation,
    synthesise,
)
from streamer.expression.table import AUTable, default_table, load_table

__all__ = [
    "REMOVAL_RULES",
    "AUTable",
    "Synthesis",
    "SynthesisParams",
    "default_table",
    "facs_letter",
    "load_table",
    "normalise",
    "remove_weak",
    "sensation",
    "synthesise",
]
