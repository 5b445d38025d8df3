"""The speller's index on disk: built once per model and lexicons, then read in a tenth of
the time (:class:`~streamer.text.spelling.Speller`, :func:`streamer.pipeline.build_speller`).

Building a :class:`~streamer.text.spelling.Speller` asks the model about 60,000 words and
computes symspellpy's symmetric deletes of 52,000 of them: 0.9 s of a 1.5-s warm start of
``kansei serve`` on the 2-core machine (the model itself loads in 0.3 s). What it computes
depends only on the model's vocabulary, the affect and glue words (the shipped and the
user's lexicons) and symspellpy's frequency list, so it is kept in the cache folder as JSON,
under a key of all of them (:func:`index_key`): a changed lexicon, model or symspellpy gets
a new file; the oldest are removed beyond :data:`KEPT`.

The file is data, never code (no pickle): a file that is not exactly what
:func:`write_index` writes (truncated, edited, another format) is ignored, and the index is
built again, and the file replaced.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import logging
import os
import tempfile
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path
from typing import Any, Final

from streamer.text.spelling import SpellingIndex, index_settings

__all__ = ["FORMAT", "KEPT", "MAX_BYTES", "index_key", "index_path", "read_index",
           "write_index"]

logger = logging.getLogger(__name__)

FORMAT: Final = 1
#: Index files kept in the cache folder (a few lexicon sets, a model upgrade); ~8 MB each.
KEPT: Final = 4
#: Largest file read (today's is 8 MB): anything bigger is not one of ours.
MAX_BYTES: Final = 64 * 1024 * 1024
_PREFIX: Final = "spelling-"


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
    return directory / f"{_PREFIX}{key}.json"


def _strings(value: Any) -> bool:
    return type(value) is list and all(type(v) is str for v in value)


def _parse(data: Any, key: str) -> SpellingIndex | None:
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("key") != key:
        return None
    words, deletes = data.get("words"), data.get("deletes")
    max_length = data.get("max_length")
    if not (isinstance(words, dict) and isinstance(deletes, dict)
            and isinstance(max_length, int) and not isinstance(max_length, bool)):
        return None
    if not all(type(c) is int and c > 0 for c in words.values()):
        return None
    # every delete points at indexed words (JSON keys are strings): one set operation, not
    # a check of 550,000 list items one by one
    if not all(type(v) is list for v in deletes.values()):
        return None
    try:
        if not set(itertools.chain.from_iterable(deletes.values())) <= words.keys():
            return None
    except TypeError:  # an unhashable item (a list in a list)
        return None
    lists = [data.get(name) for name in ("candidates", "glue", "unindexed")]
    if not all(_strings(v) for v in lists):
        return None
    candidates, glue, unindexed = (frozenset(v) for v in lists if isinstance(v, list))
    if not candidates <= words.keys():
        return None
    return SpellingIndex(candidates=candidates, glue=glue, unindexed=unindexed,
                         words=words, deletes=deletes, max_length=max_length)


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
    try:
        data = json.loads(raw)
    except (ValueError, RecursionError):
        data = None
    index = _parse(data, key)
    if index is None:
        logger.warning("%s is not a speller index this version wrote; building it again", path)
    return index


def write_index(directory: Path, key: str, index: SpellingIndex) -> None:
    """Keep ``index`` under ``key`` (atomically: a reader sees the old file or the new one),
    then remove the oldest index files beyond :data:`KEPT`. A folder that cannot be written
    costs the next start the build again, nothing else."""
    blob = json.dumps({
        "format": FORMAT, "key": key,
        "words": dict(index.words), "deletes": {k: list(v) for k, v in index.deletes.items()},
        "max_length": index.max_length, "candidates": sorted(index.candidates),
        "glue": sorted(index.glue), "unindexed": sorted(index.unindexed),
    }, separators=(",", ":"), sort_keys=True).encode("utf-8")
    path = index_path(directory, key)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=directory)
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(blob)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    except OSError as exc:
        logger.info("cannot keep the speller index in %s: %s", directory, exc)
        return
    _prune(directory, keep=path)


def _prune(directory: Path, keep: Path) -> None:
    try:
        found = [p for p in directory.glob(f"{_PREFIX}*.json") if p != keep]
        found.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return
    for old in found[KEPT - 1:]:
        with contextlib.suppress(OSError):
            old.unlink()
