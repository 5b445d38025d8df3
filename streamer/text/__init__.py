"""Text processing: a chat line -> weighted impression words for the meaning model.

:mod:`~streamer.text.tokens` splits lines, :mod:`~streamer.text.analysis` applies negation,
intensifiers, slang, emoji and elongation rules, :mod:`~streamer.text.rules` loads the data
tables in ``data/``, :mod:`~streamer.text.decode` turns raw bytes into text at the I/O edge.
"""

from __future__ import annotations

from streamer.text.analysis import (
    DEFAULT_MAX_CHARS,
    Lemmatizer,
    TextAnalysis,
    TextAnalyzer,
    check_text,
)
from streamer.text.decode import decode_utf8
from streamer.text.rules import TextRules, default_rules, load_rules

__all__ = [
    "DEFAULT_MAX_CHARS",
    "Lemmatizer",
    "TextAnalysis",
    "TextAnalyzer",
    "TextRules",
    "check_text",
    "decode_utf8",
    "default_rules",
    "load_rules",
]
