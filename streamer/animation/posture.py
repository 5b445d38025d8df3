"""Emotion postures: ``posture.toml`` as a table, and one emotion mix -> one posture.

A :class:`Posture` is a head rotation and an eye offset in degrees. ``posture.toml`` gives
one per basic emotion (sources in the file); :func:`posture_of` weights them by a text
event's emotion shares. The animator then blends events' postures by their envelope weights.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Final

from streamer import checks
from streamer.errors import ConfigError
from streamer.tomlfile import read_toml
from streamer.vocab import EMOTIONS, GAZE_AXES, HEAD_AXES

__all__ = ["KEYS", "POSTURE_PATH", "Posture", "parse_postures", "posture_of", "postures"]

POSTURE_PATH: Final = Path(__file__).with_name("posture.toml")
#: Keys of an emotion's row: head_<axis> then gaze_<axis>, in vocabulary order.
KEYS: Final = tuple(f"head_{a}" for a in HEAD_AXES) + tuple(f"gaze_{a}" for a in GAZE_AXES)
_LIMIT: Final = 30.0  # degrees: anything beyond is a typo, not a posture


@dataclass(frozen=True, slots=True)
class Posture:
    """Degrees per :data:`KEYS` entry (head axes then gaze axes)."""

    values: tuple[float, ...] = (0.0,) * len(KEYS)

    @property
    def head(self) -> tuple[float, ...]:
        return self.values[: len(HEAD_AXES)]

    @property
    def gaze(self) -> tuple[float, ...]:
        return self.values[len(HEAD_AXES):]

    @property
    def is_rest(self) -> bool:
        return not any(self.values)


def parse_postures(data: Mapping[str, Any], origin: str = "<postures>") -> dict[str, Posture]:
    source = data.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ConfigError(f"{origin}: missing 'source' (where the postures come from)")
    rows = {k: v for k, v in data.items() if k != "source"}
    unknown = sorted(set(rows) - set(EMOTIONS))
    if unknown:
        raise ConfigError(f"{origin}: unknown emotion {unknown[0]!r}; known: {', '.join(EMOTIONS)}")
    out: dict[str, Posture] = {}
    for emotion in EMOTIONS:
        row = rows.get(emotion, {})
        if not isinstance(row, dict):
            raise ConfigError(f"{origin} [{emotion}] must be a table")
        bad = sorted(set(row) - set(KEYS))
        if bad:
            raise ConfigError(f"{origin} [{emotion}]: unknown key {bad[0]!r}; "
                              f"known: {', '.join(KEYS)}")
        values = []
        for key in KEYS:
            v = row.get(key, 0.0)
            if not (checks.is_number(v) and abs(v) <= _LIMIT):
                raise ConfigError(f"{origin} [{emotion}].{key} must be degrees within "
                                  f"±{_LIMIT:g}, got {v!r}")
            values.append(float(v))
        out[emotion] = Posture(tuple(values))
    return out


@cache
def postures(path: Path = POSTURE_PATH) -> Mapping[str, Posture]:
    return parse_postures(read_toml(path, "posture table"), str(path))


def posture_of(emotions: Mapping[str, float], gain: float = 1.0,
               table: Mapping[str, Posture] | None = None) -> Posture:
    """``gain · Σ share_e · posture_e`` over the emotion shares (0-1 each)."""
    rows = table or postures()
    acc = [0.0] * len(KEYS)
    for emotion, share in emotions.items():
        row = rows.get(emotion)
        if row is None or share <= 0.0:
            continue
        for k, v in enumerate(row.values):
            acc[k] += gain * share * v
    return Posture(tuple(acc))
