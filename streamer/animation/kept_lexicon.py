"""The pronouncing dictionary's compact copy in the cache folder: CMUdict's head words in
order and their phones, as :class:`~streamer.animation.pronunciation.Pronunciations` holds
them, read back at a start instead of parsing ``cmudict.dict`` again.

Parsing the 134,000 lines (variants skipped, the words sorted) cost 0.15 s of CPU at every
start of ``kansei serve`` and of every spoken ``kansei`` command; reading two texts that are
already in order and finding their newlines costs a tenth of that. The copy is keyed by the
dictionary file's path, size and modification time and :data:`FORMAT` (another ``cmudict``
gets another copy; the oldest beyond :data:`KEPT` are removed).

Layout: one line of JSON (the format, the key, the byte size of the words' text and the
CRC-32 of both texts), then the words and the phones, UTF-8, a line each. Data, never code:
a file that is not exactly that (truncated, edited, another format) is ignored, and the
dictionary parsed and the copy written again; the caller checks that there are as many
words as phones (:meth:`Pronunciations.from_texts`).
"""

from __future__ import annotations

import hashlib
import json
import logging
import zlib
from pathlib import Path
from typing import Final

from streamer.keptfiles import prune, write_atomically

__all__ = ["FORMAT", "KEPT", "MAX_BYTES", "copy_path", "read_copy", "write_copy"]

logger = logging.getLogger(__name__)

FORMAT: Final = 1
#: Copies kept (a ``cmudict`` upgrade, two checkouts with their own environments); ~3 MB each.
KEPT: Final = 2
#: Largest file read (today's is 3.3 MB): anything bigger is not one of ours.
MAX_BYTES: Final = 32 * 1024 * 1024
_PREFIX: Final = "cmudict-"
_SUFFIX: Final = ".txt"
_MAX_HEADER: Final = 1024
_FIELDS: Final = frozenset({"format", "key", "words", "crc32"})


def _key(source: Path) -> str | None:
    try:
        stat = source.stat()
    except OSError:
        return None
    blob = json.dumps([FORMAT, str(source.resolve()), stat.st_size, stat.st_mtime_ns])
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:20]


def copy_path(directory: Path, source: Path) -> Path | None:
    """Where the copy of the dictionary ``source`` is kept in ``directory`` (None: the
    dictionary cannot be looked at)."""
    key = _key(source)
    return None if key is None else directory / f"{_PREFIX}{key}{_SUFFIX}"


def read_copy(directory: Path, source: Path) -> tuple[str, str] | None:
    """The words and the phones kept for the dictionary ``source`` (texts of a line each),
    or None (no copy, not readable, not ours)."""
    path = copy_path(directory, source)
    if path is None:
        return None
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError:
        return None
    found = _parse(raw, path.stem.removeprefix(_PREFIX))
    if found is None:
        logger.warning("%s is not a pronouncing dictionary copy this version wrote; "
                       "parsing the dictionary again", path)
    return found


def _parse(raw: bytes, key: str) -> tuple[str, str] | None:
    end = raw.find(b"\n", 0, _MAX_HEADER)
    if end < 0 or len(raw) > MAX_BYTES:
        return None
    try:
        head = json.loads(raw[:end])
    except (ValueError, RecursionError):
        return None
    if (not isinstance(head, dict) or head.keys() != _FIELDS or head["format"] != FORMAT
            or head["key"] != key):
        return None
    words, crc = head["words"], head["crc32"]
    body = memoryview(raw)[end + 1:]
    if not (type(words) is int and 0 <= words <= len(body) and type(crc) is int
            and zlib.crc32(body) == crc):
        return None
    try:
        return str(body[:words], "utf-8"), str(body[words:], "utf-8")
    except UnicodeDecodeError:
        return None


def write_copy(directory: Path, source: Path, words: str, phones: str) -> None:
    """Keep ``words`` and ``phones`` as the copy of ``source`` (atomically), then remove the
    oldest copies beyond :data:`KEPT`. A folder that cannot be written costs the next start
    the parse, nothing else."""
    path = copy_path(directory, source)
    if path is None:
        return
    try:
        texts = [words.encode("utf-8"), phones.encode("utf-8")]
    except UnicodeEncodeError:  # a lone surrogate: not a dictionary of ours to keep
        return
    body = b"".join(texts)
    head = {"format": FORMAT, "key": path.stem.removeprefix(_PREFIX),
            "words": len(texts[0]), "crc32": zlib.crc32(body)}
    blob = json.dumps(head, sort_keys=True).encode("utf-8") + b"\n" + body
    try:
        write_atomically(path, blob)
    except OSError as exc:
        logger.info("cannot keep the pronouncing dictionary's copy in %s: %s", directory, exc)
        return
    prune(directory, f"{_PREFIX}*{_SUFFIX}", keep=path, kept=KEPT)
