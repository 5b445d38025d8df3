"""The emotion -> Action Unit matrix ``T`` (paper eq. 6, Fig. 4), kept as data.

``emfacs_T.toml`` beside this module holds one table per AU (``[AU01]`` ...) with a ``name``
and one number per emotion that the AU expresses (omitted = 0), plus a top-level ``source``.
Every AU of :data:`streamer.vocab.AU_NAMES` must have a row; unknown AUs or emotions,
negative or non-finite values are refused with a :class:`~streamer.errors.ConfigError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from streamer import checks
from streamer.errors import ConfigError
from streamer.tomlfile import read_toml
from streamer.vocab import AU_NAMES, EMOTIONS

__all__ = ["DEFAULT_TABLE_PATH", "AUTable", "default_table", "load_table", "parse_table"]

DEFAULT_TABLE_PATH = Path(__file__).with_name("emfacs_T.toml")


@dataclass(frozen=True, eq=False)
class AUTable:
    """``T`` as a read-only ``len(AU_NAMES) x len(EMOTIONS)`` array plus its provenance."""

    matrix: npt.NDArray[np.float64]
    au_labels: Mapping[str, str]
    source: str

    def cell(self, au: str, emotion: str) -> float:
        """``T[au, emotion]`` by name."""
        return float(self.matrix[AU_NAMES.index(au), EMOTIONS.index(emotion)])

    def column(self, emotion: str) -> dict[str, float]:
        """The AUs (with their weights) that describe ``emotion``; zero cells left out."""
        col = self.matrix[:, EMOTIONS.index(emotion)]
        return {au: float(v) for au, v in zip(AU_NAMES, col, strict=True) if v != 0.0}


def parse_table(data: Mapping[str, Any], origin: str = "<table>") -> AUTable:
    """Validate a decoded TOML document and build the matrix."""
    source = data.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ConfigError(f"{origin}: missing 'source' (where the AU values come from)")
    unknown_aus = sorted(k for k in data if k != "source" and k not in AU_NAMES)
    if unknown_aus:
        raise ConfigError(
            f"{origin}: unknown Action Unit {unknown_aus[0]!r}; expected one of "
            f"{', '.join(AU_NAMES)}"
        )
    missing = [au for au in AU_NAMES if au not in data]
    if missing:
        raise ConfigError(f"{origin}: no row for {', '.join(missing)} (every AU needs one)")
    matrix = np.zeros((len(AU_NAMES), len(EMOTIONS)), dtype=np.float64)
    labels: dict[str, str] = {}
    for row, au in enumerate(AU_NAMES):
        entry = data[au]
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{origin}: [{au}] must be a table")
        name = entry.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{origin}: [{au}] needs a name")
        labels[au] = name
        for key, value in entry.items():
            if key == "name":
                continue
            if key not in EMOTIONS:
                raise ConfigError(
                    f"{origin}: [{au}] unknown emotion {key!r}; expected one of "
                    f"{', '.join(EMOTIONS)}"
                )
            if not checks.is_numeric(value):
                raise ConfigError(f"{origin}: [{au}] {key} = {value!r} is not a number")
            if not checks.is_number(value) or value < 0:
                raise ConfigError(
                    f"{origin}: [{au}] {key} = {value!r}; AU weights must be finite and >= 0"
                )
            matrix[row, EMOTIONS.index(key)] = float(value)
    matrix.setflags(write=False)
    return AUTable(matrix=matrix, au_labels=labels, source=source)


def load_table(path: Path) -> AUTable:
    """Read and validate a ``T`` table file."""
    return parse_table(read_toml(path, "AU table"), origin=str(path))


@cache
def default_table() -> AUTable:
    """The shipped EMFACS table, loaded once per process."""
    return load_table(DEFAULT_TABLE_PATH)
