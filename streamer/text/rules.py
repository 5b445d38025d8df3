"""The data tables text processing reads, loaded and validated once.

Files (``streamer/text/data/``): ``stopwords.txt``, ``modifiers.toml`` (negators and the
negation rule, intensifiers, diminishers, two-word phrases, contrast words), ``slang.toml``,
``emoticons.toml``, ``emoji.toml`` (name scaffolding to drop, misleading names to override)
and ``antonyms.tsv`` (generated from WordNet, see :mod:`streamer.text.antonyms`). Each file
documents its own rules; a malformed file is a :class:`~streamer.errors.ConfigError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import MappingProxyType
from typing import Any

from streamer.errors import ConfigError
from streamer.tomlfile import read_toml

__all__ = ["DATA_DIR", "NEGATION_RULES", "Slang", "TextRules", "default_rules", "load_rules"]

DATA_DIR = Path(__file__).with_name("data")
NEGATION_RULES = ("antonym", "weight")


@dataclass(frozen=True, slots=True)
class Slang:
    """A chat abbreviation: the plain words it stands for and how much it counts."""

    words: tuple[str, ...]
    weight: float


@dataclass(frozen=True, eq=False)
class TextRules:
    stopwords: frozenset[str]
    negators: frozenset[str]
    contrast: frozenset[str]
    negation_window: int
    negation_factor: float
    negation_rule: str  # "antonym" (substitute, else weight) or "weight"
    antonyms: Mapping[str, str]
    intensifiers: Mapping[str, float]  # intensifiers and diminishers: word -> multiplier
    phrases: Mapping[tuple[str, str], float]
    slang: Mapping[str, Slang]
    emoticons: Mapping[str, tuple[str, ...]]
    emoticon_repeat: float
    emoji_filler: frozenset[str]
    emoji_overrides: Mapping[str, tuple[str, ...]]

    def is_function_word(self, word: str) -> bool:
        """Known words that are not scored themselves (stop words, negators, modifiers)."""
        return (
            word in self.stopwords
            or word in self.negators
            or word in self.intensifiers
            or word in self.contrast
        )


def _words(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(w, str) and w for w in value):
        raise ConfigError(f"{where}: expected a list of words, got {value!r}")
    return tuple(w.lower() for w in value)


def _multiplier(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: {value!r} is not a number")
    if not (math.isfinite(value) and value >= 0):
        raise ConfigError(f"{where}: {value!r} must be finite and >= 0")
    return float(value)


def load_rules(directory: Path = DATA_DIR) -> TextRules:
    """Read every table under ``directory``."""
    stop_path = directory / "stopwords.txt"
    try:
        lines = stop_path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ConfigError(f"cannot read {stop_path}: {exc.strerror or exc}") from exc
    stopwords = frozenset(
        ln.strip().lower() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")
    )

    mods = read_toml(directory / "modifiers.toml", "text rules")
    where = str(directory / "modifiers.toml")
    window = mods.get("negation_window")
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ConfigError(f"{where}: negation_window must be an integer >= 1")
    factor = mods.get("negation_factor")
    if isinstance(factor, bool) or not isinstance(factor, int | float) or factor > 0:
        raise ConfigError(f"{where}: negation_factor must be a number <= 0")
    rule = mods.get("negation_rule", "antonym")
    if rule not in NEGATION_RULES:
        raise ConfigError(f"{where}: negation_rule must be one of {', '.join(NEGATION_RULES)}")
    intensifiers: dict[str, float] = {}
    for table in ("intensifiers", "diminishers"):
        for word, value in dict(mods.get(table, {})).items():
            intensifiers[word.lower()] = _multiplier(value, f"{where} [{table}] {word}")
    phrases: dict[tuple[str, str], float] = {}
    for phrase, value in dict(mods.get("phrases", {})).items():
        parts = phrase.lower().split()
        if len(parts) != 2:
            raise ConfigError(f"{where} [phrases] {phrase!r}: phrases have two words")
        phrases[(parts[0], parts[1])] = _multiplier(value, f"{where} [phrases] {phrase}")

    slang_path = directory / "slang.toml"
    slang: dict[str, Slang] = {}
    for key, entry in read_toml(slang_path, "text rules").items():
        if not isinstance(entry, dict):
            raise ConfigError(f"{slang_path} [{key}] must be a table with words and weight")
        slang[key.lower()] = Slang(
            words=_words(entry.get("words"), f"{slang_path} [{key}] words"),
            weight=_multiplier(entry.get("weight"), f"{slang_path} [{key}] weight"),
        )

    emo_path = directory / "emoticons.toml"
    emo = read_toml(emo_path, "text rules")
    emoticons = {
        face: _words(words, f"{emo_path} {face!r}")
        for face, words in dict(emo.get("emoticons", {})).items()
    }
    if not emoticons:
        raise ConfigError(f"{emo_path}: no [emoticons] table")

    emoji_path = directory / "emoji.toml"
    emj = read_toml(emoji_path, "text rules")
    overrides = {
        name: _words(words, f"{emoji_path} {name!r}")
        for name, words in dict(emj.get("overrides", {})).items()
    }
    # Imported here so that `python3 -m streamer.text.antonyms` (which regenerates the table)
    # does not import itself through the package.
    from streamer.text.antonyms import read_antonyms

    return TextRules(
        stopwords=stopwords,
        negators=frozenset(_words(mods.get("negators"), f"{where} negators")),
        contrast=frozenset(_words(mods.get("contrast"), f"{where} contrast")),
        negation_window=window,
        negation_factor=float(factor),
        negation_rule=rule,
        antonyms=MappingProxyType(read_antonyms(directory / "antonyms.tsv")),
        intensifiers=MappingProxyType(intensifiers),
        phrases=MappingProxyType(phrases),
        slang=MappingProxyType(slang),
        emoticons=MappingProxyType(emoticons),
        emoticon_repeat=_multiplier(emo.get("repeat_emphasis"), f"{emo_path} repeat_emphasis"),
        emoji_filler=frozenset(_words(emj.get("filler"), f"{emoji_path} filler")),
        emoji_overrides=MappingProxyType(overrides),
    )


@cache
def default_rules() -> TextRules:
    """The shipped tables, read once per process."""
    return load_rules()
