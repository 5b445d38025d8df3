"""The speller's index on disk: built once per model and lexicons, then read back in a few
hundredths of a second (:class:`~streamer.text.spelling.Speller`,
:func:`streamer.pipeline.build_speller`).

Building a :class:`~streamer.text.spelling.Speller` asks the model about 60,000 words and
computes symspellpy's symmetric deletes of 52,000 of them: 0.9 s of a 1.5-s warm start of
``kansei serve`` on the 2-core machine (the model itself loads in 0.3 s). What it computes
depends only on the model's vocabulary, the affect and glue words (the shipped and the
user's lexicons) and symspellpy's frequency list, so it is kept in the cache folder under a
key of all of them (:func:`index_key`): a changed lexicon, model or symspellpy gets a new
file; the oldest are removed beyond :data:`KEPT`.

Layout (format 2): one line of JSON (the format, the key, the longest word and the byte
size of each section), then the sections back to back: the words' counts (int64), where
each delete's words start in the next section (int64, one more than there are deletes), the
deletes' words and the candidates as positions in the word list (int32), then the indexed
words, the deletes, the glue words and the unindexed words, each UTF-8 text of one line a
word. Words are positions, not strings, so checking that every delete names an indexed
word is one range check of an array (the JSON of format 1 spent 0.2 s of every start parsing
550,000 strings and checking them against the words), and a delete's words are made only
when a lookup asks for them (:class:`Deletes`).

The file is data, never code (no pickle): a file that is not exactly what
:func:`write_index` writes (truncated, edited, another format) is ignored, and the index is
built again, and the file replaced.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Iterable, Iterator, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any, Final

import numpy as np

from streamer.keptfiles import prune, write_atomically
from streamer.text.spelling import SpellingIndex, index_settings

__all__ = ["FORMAT", "KEPT", "MAX_BYTES", "Deletes", "index_key", "index_path", "read_index",
           "write_index"]

logger = logging.getLogger(__name__)

FORMAT: Final = 2
#: Index files kept in the cache folder (a few lexicon sets, a model upgrade); ~5 MB each.
KEPT: Final = 4
#: Largest file read (today's is 5 MB): anything bigger is not one of ours.
MAX_BYTES: Final = 64 * 1024 * 1024
_PREFIX: Final = "spelling-"
_SUFFIX: Final = ".idx"
#: Longest first line read: the header is about 250 bytes.
_MAX_HEADER: Final = 4096
#: The sections, in file order, and their element types (the arrays first, so that each
#: starts at a multiple of 8 bytes: the header line is padded to one).
_ARRAYS: Final = (("counts", "<i8"), ("starts", "<i8"), ("items", "<i4"),
                  ("candidates", "<i4"))
_TEXTS: Final = ("words", "deletes", "glue", "unindexed")
_SECTIONS: Final = tuple(name for name, _ in _ARRAYS) + _TEXTS
_HEADER_FIELDS: Final = frozenset({"format", "key", "max_length", "sizes"})


class Deletes(Mapping[str, list[str]]):
    """symspellpy's delete -> words table as read from the file: each delete's list is made
    when a lookup asks for it. Making all 18,000 lists of 550,000 words at each start cost
    50 ms (and as much again in collections of the young objects); a lookup asks for a few
    dozen, a microsecond or two each the first time, then kept (as symspellpy's dict, the
    lists are only read)."""

    def __init__(self, deletes: list[str], starts: list[int], items: np.ndarray,
                 words: np.ndarray) -> None:
        self._at = dict(zip(deletes, range(len(deletes)), strict=True))
        self._starts = starts
        self._items = items
        self._words = words
        self._made: dict[str, list[str]] = {}

    def __getitem__(self, delete: str) -> list[str]:
        found = self._made.get(delete)
        if found is None:
            i = self._at[delete]
            found = self._words[self._items[self._starts[i]:self._starts[i + 1]]].tolist()
            self._made[delete] = found
        return found

    def __contains__(self, delete: object) -> bool:
        return delete in self._at

    def __iter__(self) -> Iterator[str]:
        return iter(self._at)

    def __len__(self) -> int:
        return len(self._at)


def index_key(vocabulary: str, affect: Iterable[str], glue: Iterable[str]) -> str:
    """The key of the index for a model whose vocabulary digest is ``vocabulary`` and the
    ``affect`` and ``glue`` words, with symspellpy's version and the speller's settings."""
    blob = json.dumps({
        "format": FORMAT,
        "symspellpy": metadata.version("symspellpy"),
        "settings": index_settings(),
        "vocabulary": vocabulary,
        "affect": sorted(set(affect)),
        "glue": sorted(set(glue)),
    }, sort_keys=True)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:20]


def index_path(directory: Path, key: str) -> Path:
    return directory / f"{_PREFIX}{key}{_SUFFIX}"


def _lines(text: str) -> list[str] | None:
    """The lines of ``text``, each ended by a newline (so that an empty word, a delete of
    every letter, is a line too), or None."""
    if not text:
        return []
    return text[:-1].split("\n") if text.endswith("\n") else None


def _header(raw: bytes, key: str) -> tuple[dict[str, int], int, int] | None:
    """The sections' sizes, the longest word and where the sections start, or None."""
    end = raw.find(b"\n", 0, _MAX_HEADER)
    if end < 0:
        return None
    try:
        head = json.loads(raw[:end])
    except (ValueError, RecursionError):
        return None
    if (not isinstance(head, dict) or head.keys() != _HEADER_FIELDS
            or head["format"] != FORMAT or head["key"] != key):
        return None
    sizes, max_length = head["sizes"], head["max_length"]
    if not (isinstance(sizes, dict) and sizes.keys() == set(_SECTIONS)
            and all(type(v) is int and v >= 0 for v in sizes.values())
            and type(max_length) is int and max_length >= 0):
        return None
    body = end + 1
    if body % 8 or body + sum(sizes.values()) != len(raw):
        return None
    return sizes, max_length, body


def _parse(raw: bytes, key: str) -> SpellingIndex | None:
    found = _header(raw, key)
    if found is None:
        return None
    sizes, max_length, at = found
    arrays: dict[str, np.ndarray] = {}
    for name, dtype in _ARRAYS:
        size = sizes[name]
        if size % np.dtype(dtype).itemsize:
            return None
        arrays[name] = np.frombuffer(raw, dtype=dtype, count=size // np.dtype(dtype).itemsize,
                                     offset=at)
        at += size
    texts: dict[str, list[str]] = {}
    for name in _TEXTS:
        try:
            lines = _lines(raw[at:at + sizes[name]].decode("utf-8"))
        except UnicodeDecodeError:
            return None
        if lines is None:
            return None
        texts[name] = lines
        at += sizes[name]
    words, deletes = texts["words"], texts["deletes"]
    counts, starts = arrays["counts"], arrays["starts"]
    items, candidates = arrays["items"], arrays["candidates"]
    n = len(words)
    # every delete and candidate names an indexed word: a range check, not a set of strings
    if (len(counts) != n or len(starts) != len(deletes) + 1
            or (n and not counts.min() > 0)
            or starts[0] != 0 or starts[-1] != len(items) or np.any(np.diff(starts) < 0)
            or any(len(a) and not 0 <= a.min() <= a.max() < n for a in (items, candidates))):
        return None
    word_table = dict(zip(words, counts.tolist(), strict=True))
    if len(word_table) != n or len(set(deletes)) != len(deletes):  # a word listed twice
        return None
    by_position = np.array(words, dtype=object)
    return SpellingIndex(
        candidates=frozenset(by_position[candidates].tolist()),
        glue=frozenset(texts["glue"]), unindexed=frozenset(texts["unindexed"]),
        words=word_table, deletes=Deletes(deletes, starts.tolist(), items, by_position),
        max_length=max_length)


def read_index(directory: Path, key: str) -> SpellingIndex | None:
    """The index kept under ``key``, or None (none kept, unreadable, not ours)."""
    path = index_path(directory, key)
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError:
        return None
    if len(raw) > MAX_BYTES:
        logger.warning("%s is larger than a speller index can be; building it again", path)
        return None
    index = _parse(raw, key)
    if index is None:
        logger.warning("%s is not a speller index this version wrote; building it again", path)
    return index


def _text(words: Iterable[str]) -> bytes | None:
    """``words``, each a line, or None if one cannot be (a newline in a word)."""
    listed = list(words)
    if any("\n" in w for w in listed):
        return None
    return "".join(w + "\n" for w in listed).encode("utf-8")


def _blob(key: str, index: SpellingIndex) -> bytes | None:
    """The file's bytes, or None for an index this layout cannot hold (a glue word with a
    newline or a lone surrogate in it: the speller is then built at each start)."""
    words = list(index.words)
    position = {w: i for i, w in enumerate(words)}
    deletes = list(index.deletes)
    lists = [index.deletes[d] for d in deletes]
    try:
        arrays = {
            "counts": np.array([index.words[w] for w in words], dtype="<i8"),
            "starts": np.cumsum([0] + [len(v) for v in lists], dtype="<i8"),
            "items": np.array([position[w] for v in lists for w in v], dtype="<i4"),
            "candidates": np.array(sorted(position[w] for w in index.candidates),
                                   dtype="<i4"),
        }
    except (KeyError, OverflowError):  # a word outside the index, a count beyond int64
        return None
    try:
        texts = [_text(words), _text(deletes), _text(sorted(index.glue)),
                 _text(sorted(index.unindexed))]
    except UnicodeEncodeError:  # a lone surrogate
        return None
    if any(t is None for t in texts):
        return None
    sections: list[bytes] = [a.tobytes() for a in arrays.values()]
    sections += [t for t in texts if t is not None]
    head: dict[str, Any] = {"format": FORMAT, "key": key, "max_length": index.max_length,
                            "sizes": dict(zip(_SECTIONS, map(len, sections), strict=True))}
    line = json.dumps(head, sort_keys=True, separators=(",", ":")).encode("utf-8")
    line += b" " * (-(len(line) + 1) % 8) + b"\n"
    return b"".join([line, *sections])


def write_index(directory: Path, key: str, index: SpellingIndex) -> None:
    """Keep ``index`` under ``key`` (atomically: a reader sees the old file or the new one),
    then remove the oldest index files beyond :data:`KEPT`. A folder that cannot be written
    costs the next start the build again, nothing else."""
    blob = _blob(key, index)
    if blob is None:
        logger.info("the speller index cannot be kept (a word with a newline in it)")
        return
    path = index_path(directory, key)
    try:
        write_atomically(path, blob)
    except OSError as exc:
        logger.info("cannot keep the speller index in %s: %s", directory, exc)
        return
    # format 1's files (JSON) go too
    prune(directory, f"{_PREFIX}*{_SUFFIX}", keep=path, kept=KEPT, stale=[f"{_PREFIX}*.json"])
