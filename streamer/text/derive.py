"""Derivational fallback: a word nobody knows, read through the word it is derived from.

WordNet lists lemmas and its morphy undoes inflection only; chat and affect lexicons are
full of derived forms it does not list ("creepily", "hilariousness", "yuckiness",
"cringey"). :class:`Deriver` strips one derivational affix at a time (rules in
``data/derivation.toml``) and asks ``lookup`` about the stem, breadth first, so the
shortest derivation wins; ``un``-type prefixes mark the result negated ("unfunny"). A pure
function of the word and ``lookup``; the caller caches it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Generic, TypeVar

from streamer import checks
from streamer.errors import ConfigError
from streamer.tomlfile import read_toml

__all__ = ["DERIVATION_PATH", "Derivation", "DerivationRules", "Deriver", "load_derivation"]

DERIVATION_PATH: Final = Path(__file__).with_name("data") / "derivation.toml"
PREFIX_RULES: Final = ("negate", "same")
_VOWELS: Final = frozenset("aeiou")

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class DerivationRules:
    suffixes: tuple[tuple[str, tuple[str, ...]], ...]
    prefixes: tuple[tuple[str, bool], ...]  # (prefix, negates)
    max_steps: int
    min_stem: int


@dataclass(frozen=True, slots=True)
class Derivation(Generic[T]):
    """``found`` (what ``lookup`` said about ``stem``), reached from the word by ``steps``
    affixes; ``negated`` when an odd number of negating prefixes were stripped."""

    stem: str
    found: T
    negated: bool
    steps: int


def _int(value: object, where: str, least: int) -> int:
    if not checks.is_whole(value) or value < least:
        raise ConfigError(f"{where} must be an integer >= {least}")
    return value


def load_derivation(path: Path = DERIVATION_PATH) -> DerivationRules:
    data = read_toml(path, "derivation rules")
    where = str(path)
    suffixes: list[tuple[str, tuple[str, ...]]] = []
    for item in data.get("suffixes", []):
        if (not isinstance(item, list) or len(item) != 2 or not isinstance(item[0], str)
                or not item[0] or not isinstance(item[1], list)
                or not all(isinstance(r, str) for r in item[1])):
            raise ConfigError(f"{where}: a suffix is [suffix, [replacement, ...]], got {item!r}")
        suffixes.append((item[0].lower(), tuple(r.lower() for r in item[1])))
    prefixes: list[tuple[str, bool]] = []
    for item in data.get("prefixes", []):
        if (not isinstance(item, list) or len(item) != 2 or not isinstance(item[0], str)
                or item[1] not in PREFIX_RULES):
            raise ConfigError(f"{where}: a prefix is [prefix, \"negate\"|\"same\"], got {item!r}")
        prefixes.append((item[0].lower(), item[1] == "negate"))
    return DerivationRules(
        suffixes=tuple(sorted(suffixes, key=lambda s: -len(s[0]))),
        prefixes=tuple(prefixes),
        max_steps=_int(data.get("max_steps"), f"{where} max_steps", 1),
        min_stem=_int(data.get("min_stem"), f"{where} min_stem", 1),
    )


class Deriver(Generic[T]):
    """Finds the nearest known base of a derived word (see the module docstring)."""

    def __init__(self, rules: DerivationRules, lookup: Callable[[str], T | None]) -> None:
        self.rules = rules
        self._lookup = lookup

    def _stems(self, word: str) -> list[tuple[str, bool]]:
        rules = self.rules
        out: list[tuple[str, bool]] = []
        for suffix, replacements in rules.suffixes:
            if not word.endswith(suffix) or len(word) - len(suffix) < rules.min_stem - 1:
                continue
            base = word[: -len(suffix)]
            for replacement in replacements:
                out.append((base + replacement, False))
            # a doubled final consonant ("saddest", "funnier" is handled by y -> i)
            if len(base) >= 3 and base[-1] == base[-2] and base[-1] not in _VOWELS:
                out.append((base[:-1], False))
        for prefix, negates in rules.prefixes:
            if word.startswith(prefix) and len(word) - len(prefix) >= rules.min_stem:
                out.append((word[len(prefix):].lstrip("-"), negates))
        return [(s, n) for s, n in dict.fromkeys(out) if len(s) >= rules.min_stem]

    def derive(self, word: str) -> Derivation[T] | None:
        """The first stem ``lookup`` knows, fewest affixes first; None if there is none."""
        frontier: Sequence[tuple[str, bool]] = [(word, False)]
        seen = {word}
        for step in range(1, self.rules.max_steps + 1):
            following: list[tuple[str, bool]] = []
            for form, negated in frontier:
                for stem, negates in self._stems(form):
                    if stem in seen:
                        continue
                    seen.add(stem)
                    found = self._lookup(stem)
                    if found is not None:
                        return Derivation(stem, found, negated ^ negates, step)
                    following.append((stem, negated ^ negates))
            frontier = following
        return None
