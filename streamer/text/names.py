"""Names and chat vocabulary read as known words with no emotion (``data/names.toml``).

Games, platforms, streaming and internet words ("fortnite", "vtuber", "roblox", "yeet")
are not in an English dictionary; without this table the speller would "correct" them into
emotion words (fortnite -> fortunate) and word segmentation would split them (roblox ->
rob lox). The file's header documents the format; a malformed file is a
:class:`~streamer.errors.ConfigError` naming the file and section.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Final

from streamer.errors import ConfigError
from streamer.text.entries import MAX_PHRASE_WORDS, table_of
from streamer.tomlfile import read_toml

__all__ = ["NAMES_PATH", "Names", "read_names"]

NAMES_PATH: Final = Path(__file__).with_name("data") / "names.toml"
_FIELDS: Final = frozenset({"words", "source", "override"})


@dataclass(frozen=True, slots=True)
class Names:
    """One-token names (lower case) -> whether they win over the dictionary, and the
    multi-token names (lower-case word tuples, matched as phrases)."""

    tokens: Mapping[str, bool]
    phrases: frozenset[tuple[str, ...]]

    def lookup(self, form: str, in_dictionary: bool) -> bool:
        """Whether lower-case ``form`` is a name (a plural ``s`` allowed); with
        ``in_dictionary`` (the dictionary has the word) only overriding names count."""
        for key in (form, form[:-1] if len(form) > 3 and form.endswith("s") else ""):
            override = self.tokens.get(key)
            if override is not None and (override or not in_dictionary):
                return True
        return False


def read_names(path: Path = NAMES_PATH) -> Names:
    tokens: dict[str, bool] = {}
    phrases: set[tuple[str, ...]] = set()
    for section, table in read_toml(path, "names table").items():
        where = f"{path} [{section}]"
        table = table_of(table, _FIELDS, where, "words")
        words = table.get("words")
        if not isinstance(words, list) or not all(isinstance(w, str) and w.strip()
                                                  for w in words):
            raise ConfigError(f"{where} words: expected a list of names, got {words!r}")
        override = table.get("override", False)
        if not isinstance(override, bool):
            raise ConfigError(f"{where} override: expected true or false, got {override!r}")
        for name in words:
            parts = tuple(name.lower().split())
            if len(parts) > MAX_PHRASE_WORDS:
                raise ConfigError(f"{where} {name!r}: names have at most {MAX_PHRASE_WORDS} "
                                  "words")
            if len(parts) == 1:
                tokens[parts[0]] = tokens.get(parts[0], False) or override
            else:
                phrases.add(parts)
    return Names(MappingProxyType(tokens), frozenset(phrases))
