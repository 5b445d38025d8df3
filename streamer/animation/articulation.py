"""What each phone does to the mouth (``phones.toml``) and how mouth shapes move the jaw.

:func:`phone_table` reads and checks ``phones.toml`` (see its header for the sources): per
ARPAbet phone an inherent duration, the VRM viseme weights it aims at (plus a glide target
for diphthongs), its coarticulation dominance and the lip closure it requires.

:data:`JAW_AU26` and :data:`LIPS_AU25` say how far the visemes drop the jaw (AU26) and part
the lips (AU25): jaw opening follows vowel height — low /a/ opens most, mid /e o/ less, high
/i u/ least (the jaw-height ordering of vowels, e.g. Lindblom & Sundberg 1971, "Acoustical
consequences of lip, tongue, jaw, and larynx movement", JASA 50:1166–1179). Lips part on
every vowel; rounded /u/ leaves them nearly together.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

from streamer import checks
from streamer.errors import ConfigError
from streamer.tomlfile import read_toml
from streamer.vocab import VISEMES

__all__ = ["JAW_AU26", "LIPS_AU25", "PHONES_PATH", "PhoneShape", "parse_phone_table",
           "phone_table"]

PHONES_PATH: Final = Path(__file__).with_name("phones.toml")

#: Jaw drop per unit of each viseme (VISEMES order is irrelevant: keyed by name).
JAW_AU26: Final[Mapping[str, float]] = MappingProxyType(
    {"A": 1.0, "O": 0.7, "E": 0.5, "I": 0.3, "U": 0.3})
#: Lips apart per unit of each viseme.
LIPS_AU25: Final[Mapping[str, float]] = MappingProxyType(
    {"A": 1.0, "O": 1.0, "E": 1.0, "I": 1.0, "U": 0.6})

#: Every phone the pronunciation side can produce (CMUdict's 39 plus SIL).
REQUIRED_PHONES: Final = frozenset({
    "AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW",
    "B", "CH", "D", "DH", "F", "G", "HH", "JH", "K", "L", "M", "N", "NG", "P", "R", "S",
    "SH", "T", "TH", "V", "W", "Y", "Z", "ZH", "SIL"})

Shape = tuple[float, ...]  # one value per VISEMES entry


@dataclass(frozen=True, slots=True)
class PhoneShape:
    duration: float  # seconds (inherent)
    visemes: Shape
    to: Shape | None  # diphthong glide target
    dominance: float
    closure: float


def _unit(value: Any) -> bool:
    return checks.is_number(value) and 0.0 <= value <= 1.0


def _shape(value: Any, where: str) -> Shape:
    if not isinstance(value, dict):
        raise ConfigError(f"{where} must be a table of visemes")
    unknown = sorted(set(value) - set(VISEMES))
    if unknown:
        raise ConfigError(f"{where}: unknown viseme {unknown[0]!r}; known: {', '.join(VISEMES)}")
    if not all(_unit(v) for v in value.values()):
        raise ConfigError(f"{where}: viseme weights must be numbers in [0, 1]")
    return tuple(float(value.get(v, 0.0)) for v in VISEMES)


def parse_phone_table(data: Mapping[str, Any], origin: str = "<phones>") -> dict[str, PhoneShape]:
    missing = sorted(REQUIRED_PHONES - set(data))
    if missing:
        raise ConfigError(f"{origin}: no entry for phone {missing[0]!r}")
    table: dict[str, PhoneShape] = {}
    for name, row in data.items():
        where = f"{origin} [{name}]"
        if name not in REQUIRED_PHONES:
            raise ConfigError(f"{where}: not an ARPAbet phone")
        if not isinstance(row, dict):
            raise ConfigError(f"{where} must be a table")
        duration = row.get("duration")
        dominance = row.get("dominance")
        closure = row.get("closure", 0.0)
        if not (checks.is_number(duration) and duration > 0):
            raise ConfigError(f"{where}: duration must be a number of milliseconds > 0")
        if not (checks.is_number(dominance) and dominance > 0):
            raise ConfigError(f"{where}: dominance must be a number > 0")
        if not _unit(closure):
            raise ConfigError(f"{where}: closure must be in [0, 1]")
        to = row.get("to")
        table[name] = PhoneShape(float(duration) / 1000.0, _shape(row.get("visemes"), where),
                                 None if to is None else _shape(to, where + ".to"),
                                 float(dominance), float(closure))
    return table


@cache
def phone_table(path: Path = PHONES_PATH) -> Mapping[str, PhoneShape]:
    return MappingProxyType(parse_phone_table(read_toml(path, "phone table"), str(path)))
