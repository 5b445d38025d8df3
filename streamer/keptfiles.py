"""Files kept in the cache folder (the speller's index, the pronouncing dictionary's copy):
written so that a reader sees the old file or the new one, never half of one, and the oldest
removed beyond a count, so that upgrades and other checkouts do not fill the folder."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

__all__ = ["prune", "write_atomically"]


def write_atomically(path: Path, blob: bytes) -> None:
    """``blob`` as the file ``path`` (its folder made if need be), through a temporary file
    beside it and a rename. An :class:`OSError` (a folder that cannot be written, a full
    disk) leaves no temporary file behind."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(blob)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def prune(directory: Path, pattern: str, keep: Path, kept: int,
          stale: Iterable[str] = ()) -> None:
    """Remove the files of ``directory`` matching ``pattern`` but the newest ``kept`` (``keep``,
    just written, and the newest ``kept - 1`` others), and every file matching a ``stale``
    pattern (an older format's). What cannot be listed or removed is left."""
    try:
        found = [p for p in directory.glob(pattern) if p != keep]
        found.sort(key=lambda p: p.stat().st_mtime, reverse=True)
        old = found[kept - 1:] + [p for s in stale for p in directory.glob(s)]
    except OSError:
        return
    for path in old:
        with contextlib.suppress(OSError):
            path.unlink()
