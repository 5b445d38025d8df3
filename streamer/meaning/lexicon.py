"""Evaluation lexicons: ``word<TAB>emotion`` files and the ones bundled with Kansei Face.

Format, one entry a line::

    # comment lines and blank lines are skipped
    cheerful<TAB>happiness
    terror<TAB>fear

The emotion is one of :data:`streamer.vocab.EMOTIONS` or an alias (``joy`` -> happiness,
see :func:`streamer.vocab.canonical_emotion`). A malformed line (no tab, an empty word, an
unknown emotion) raises :class:`~streamer.errors.LexiconError` naming the file and line:
silently dropping lines would make an evaluation figure mean something else than its
file says. A word listed twice with the same emotion is kept once; listed with two different
emotions it is an error too (a six-way top-1 needs one true answer), and so is a file with
no entries at all. A leading UTF-8 byte-order mark and CRLF line ends are accepted.

Bundled, licence-clean lexicons (derived from WordNet 3.0 alone; see :mod:`streamer.meaning.items`)
live in ``streamer/meaning/data/wordnet_emotions_{train,dev,test}.tsv``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from streamer.errors import LexiconError
from streamer.vocab import EMOTIONS, canonical_emotion

__all__ = [
    "BUNDLED_SPLITS",
    "Lexicon",
    "LexiconEntry",
    "bundled_lexicon",
    "data_lexicon",
    "data_lexicon_bytes",
    "format_lexicon",
    "parse_lexicon",
    "read_lexicon",
    "read_text",
]

#: Names of the bundled WordNet-derived splits.
BUNDLED_SPLITS: tuple[str, ...] = ("train", "dev", "test")


@dataclass(frozen=True, slots=True)
class LexiconEntry:
    word: str
    emotion: str  # canonical, one of EMOTIONS


@dataclass(frozen=True, slots=True)
class Lexicon:
    """Labelled words in file order (duplicates removed)."""

    entries: tuple[LexiconEntry, ...]
    name: str = ""

    def __len__(self) -> int:
        return len(self.entries)

    @property
    def words(self) -> tuple[str, ...]:
        return tuple(entry.word for entry in self.entries)

    def counts(self) -> dict[str, int]:
        """Number of words per emotion, keyed in EMOTIONS order."""
        out = dict.fromkeys(EMOTIONS, 0)
        for entry in self.entries:
            out[entry.emotion] += 1
        return out

    def without(self, words: Iterable[str]) -> Lexicon:
        """This lexicon less ``words`` (e.g. the words a model learned from)."""
        drop = set(words)
        kept = tuple(entry for entry in self.entries if entry.word not in drop)
        return Lexicon(kept, self.name)


def parse_lexicon(text: str, name: str = "<lexicon>") -> Lexicon:
    """Parse lexicon text; see the module docstring for the format and the errors."""
    entries: list[LexiconEntry] = []
    seen: dict[str, str] = {}
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark from some editors
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        line = raw.rstrip()
        if "\t" not in line:
            raise LexiconError(f"{name}:{number}: expected 'word<TAB>emotion', got {raw!r}")
        word_part, _, emotion_part = line.partition("\t")
        word = word_part.strip().lower()
        if not word:
            raise LexiconError(f"{name}:{number}: empty word")
        emotion = canonical_emotion(emotion_part.split("\t")[0])
        if emotion is None:
            raise LexiconError(
                f"{name}:{number}: unknown emotion {emotion_part.strip()!r}; "
                f"use one of {', '.join(EMOTIONS)} (or joy)"
            )
        previous = seen.get(word)
        if previous is not None:
            if previous != emotion:
                raise LexiconError(
                    f"{name}:{number}: {word!r} labelled {emotion} here but {previous} earlier"
                )
            continue
        seen[word] = emotion
        entries.append(LexiconEntry(word, emotion))
    if not entries:
        raise LexiconError(f"{name}: no 'word<TAB>emotion' lines")
    return Lexicon(tuple(entries), name)


def read_text(path: Path, kind: str = "lexicon file") -> str:
    """An evaluation file's UTF-8 text; a missing, unreadable or non-UTF-8 file is a
    :class:`LexiconError` naming it (``kind`` says what was missing)."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise LexiconError(f"{path}: no such {kind}") from exc
    except UnicodeDecodeError as exc:
        raise LexiconError(f"{path}: not UTF-8 text ({exc.reason})") from exc
    except OSError as exc:
        raise LexiconError(f"{path}: cannot read ({exc.strerror})") from exc


def read_lexicon(path: Path) -> Lexicon:
    """Read a lexicon file (UTF-8)."""
    return parse_lexicon(read_text(path), str(path))


def bundled_lexicon(split: str) -> Lexicon:
    """One of the bundled WordNet-derived splits: ``train``, ``dev`` or ``test``."""
    if split not in BUNDLED_SPLITS:
        raise LexiconError(f"unknown bundled split {split!r}; choose {', '.join(BUNDLED_SPLITS)}")
    return data_lexicon(f"wordnet_emotions_{split}.tsv")


def data_lexicon(filename: str) -> Lexicon:
    """A lexicon file shipped in ``streamer/meaning/data`` (e.g. ``empath_train.tsv``)."""
    return parse_lexicon(_data_file(filename).read_text("utf-8"), filename)


def data_lexicon_bytes(filename: str) -> bytes:
    """The bytes of a lexicon file shipped in ``streamer/meaning/data`` (a cache key's)."""
    return _data_file(filename).read_bytes()


def _data_file(filename: str) -> Traversable:
    data = resources.files("streamer.meaning.data").joinpath(filename)
    if not data.is_file():
        raise LexiconError(f"no bundled lexicon file {filename!r}")
    return data


def format_lexicon(entries: Iterable[LexiconEntry], header: str = "") -> str:
    """Lexicon text for ``entries`` (the inverse of :func:`parse_lexicon`)."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines.extend(f"{entry.word}\t{entry.emotion}" for entry in entries)
    return "\n".join(lines) + "\n"
