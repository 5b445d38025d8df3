"""Where a channel's corrections are kept: one JSON Lines file per channel.

``<config dir>/corrections/<name>.jsonl`` (:func:`streamer.userconfig.config_dir`); the
name is the channel made safe for every file system (lower-case letters, digits, ``.``,
``_``, ``-``; at most 60 characters) and eight hex digits of its SHA-256, so two channels
never share a file and no name is reserved on Windows (``twitch:#Aki`` ->
``twitch_aki-1f0c….jsonl``). Each line is one :meth:`Correction.to_dict`, so the channel's
name is in the file.

Every change rewrites the file atomically (a temporary file, then a rename), so a crash
leaves the old file or the new one. A table is read again when its file changed (another
``kansei corrections undo`` while ``kansei serve`` runs takes effect at its next line).
A file that cannot be read — not UTF-8, a line that is not a correction, over
:data:`MAX_FILE_BYTES` — is one warning and an empty table; the next correction moves it
aside (``….jsonl.bad``) rather than writing over it. At most :data:`MAX_ENTRIES` corrections
a channel, :data:`MAX_CHANNELS` channels' tables in memory at once.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import re
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from streamer.corrections.table import (
    LABELS,
    MAX_TEXT,
    Correction,
    CorrectionTable,
    label_of,
)
from streamer.errors import ConfigError
from streamer.userconfig import config_dir

__all__ = ["FOLDER", "MAX_CHANNELS", "MAX_ENTRIES", "MAX_FILE_BYTES", "CorrectionFiles",
           "file_name", "user_files"]

log = logging.getLogger(__name__)

#: The folder of the config directory the files are in.
FOLDER: Final = "corrections"
#: Corrections a channel keeps (an undo makes room).
MAX_ENTRIES: Final = 500
#: Largest file read (500 corrections of 500 characters fit with room to spare).
MAX_FILE_BYTES: Final = 1_000_000
#: Channels whose tables are kept in memory at once (the least recently used goes; a full
#: table's index is about a megabyte).
MAX_CHANNELS: Final = 16
#: Longest channel name taken.
MAX_CHANNEL: Final = 200
_UNSAFE: Final = re.compile(r"[^a-z0-9._-]+")


def file_name(channel: str) -> str:
    """The file name of ``channel``'s corrections (see the module docstring)."""
    slug = _UNSAFE.sub("_", channel.casefold()).strip("._-")[:60] or "channel"
    digest = hashlib.sha256(channel.encode("utf-8")).hexdigest()[:8]
    return f"{slug}-{digest}.jsonl"


def _check_channel(channel: Any) -> str:
    if not isinstance(channel, str) or not channel.strip() or len(channel) > MAX_CHANNEL \
            or not channel.isprintable():
        raise ConfigError(f"a channel is a name such as twitch:#name or local (at most "
                          f"{MAX_CHANNEL} characters), not {str(channel)[:40]!r}")
    return channel.strip()


def _correction(obj: Any, channel: str) -> Correction:
    if not isinstance(obj, dict):
        raise ValueError("not a JSON object")
    number, text, at, line = obj.get("number"), obj.get("text"), obj.get("at", 0.0), \
        obj.get("line", 0)
    if not (isinstance(number, int) and not isinstance(number, bool) and number > 0
            and isinstance(text, str) and text
            and len(text) <= MAX_TEXT and isinstance(line, int) and line >= 0
            and isinstance(at, int | float) and math.isfinite(at)):
        raise ValueError("a correction needs number, text, label")
    if obj.get("channel") != channel:
        raise ValueError("another channel's correction")
    shown = obj.get("shown", "")
    if shown not in ("", *LABELS):
        raise ValueError(f"unknown shown {shown!r}")
    source, user = obj.get("source", ""), obj.get("user", "")
    if not (isinstance(source, str) and isinstance(user, str)):
        raise ValueError("source and user are strings")
    try:
        label = label_of(obj.get("label"))
    except ConfigError as exc:
        raise ValueError(str(exc)) from None
    return Correction(number, channel, text, label, shown, line, source[:40], user[:100],
                      float(at))


@dataclass
class _Loaded:
    table: CorrectionTable
    stamp: tuple[int, int] | None  # (mtime_ns, size) of the file read; None: no file
    bad: bool = False  # the file is unreadable: moved aside before the next write
    next_number: int = 1
    #: each correction's line of the file, by number (a rewrite encodes only the new one)
    encoded: dict[int, str] = field(default_factory=dict)


class CorrectionFiles:
    """The corrections of every channel, in ``folder`` (one file each)."""

    def __init__(self, folder: Path, max_entries: int = MAX_ENTRIES) -> None:
        self.folder = folder
        self.max_entries = max_entries
        self._loaded: OrderedDict[str, _Loaded] = OrderedDict()

    def path(self, channel: str) -> Path:
        return self.folder / file_name(_check_channel(channel))

    def table(self, channel: str) -> CorrectionTable:
        """``channel``'s corrections as its file holds them now (empty without a file)."""
        return self._load(channel).table

    def channels(self) -> list[str]:
        """The channels with a corrections file, by name."""
        names: set[str] = set()
        try:
            paths = sorted(self.folder.glob("*.jsonl"))
        except OSError:
            return []
        for path in paths:
            try:
                with path.open("rb") as f:
                    first = f.readline(MAX_FILE_BYTES)
                channel = json.loads(first.decode("utf-8")).get("channel")
            except (OSError, ValueError, AttributeError):
                continue
            if isinstance(channel, str) and path.name == file_name(channel):
                names.add(channel)
        return sorted(names)

    def warm(self) -> int:
        """Read every channel's file now (at most :data:`MAX_CHANNELS`), so that no channel's
        first line waits for it (500 corrections take about 0.1 s to read); how many."""
        names = self.channels()[:MAX_CHANNELS]
        for name in names:
            self._load(name)
        return len(names)

    def add(self, channel: str, text: str, label: str, *, shown: str = "", line: int = 0,
            source: str = "", user: str = "", at: float = 0.0) -> Correction:
        """Store a correction (:class:`ConfigError`: a bad label, an empty text, a full
        table, a folder that cannot be written); the correction stored."""
        loaded = self._load(channel)
        label = label_of(label)
        text = " ".join(text.split())[:MAX_TEXT]
        if not text:
            raise ConfigError("correction: the line's text is empty")
        if len(loaded.table) >= self.max_entries:
            raise ConfigError(f"{channel} has {self.max_entries} corrections, the most kept; "
                              "undo some first (kansei corrections undo)")
        correction = Correction(loaded.next_number, channel, text, label, shown, line,
                                source, user, at)
        self._write(channel, loaded, loaded.table.with_added(correction))
        return correction

    def undo(self, channel: str, number: int | None = None) -> Correction:
        """Take back correction ``number`` of ``channel`` (None: its newest);
        :class:`ConfigError` if there is none."""
        loaded = self._load(channel)
        items = loaded.table.corrections
        if not items:
            raise ConfigError(f"{channel} has no corrections to undo")
        if number is None:
            gone = items[-1]
        else:
            found = [c for c in items if c.number == number]
            if not found:
                raise ConfigError(f"{channel} has no correction {number}; see kansei "
                                  "corrections list")
            gone = found[0]
        self._write(channel, loaded, loaded.table.without(gone.number))
        return gone

    # -- the files -----------------------------------------------------------------------
    def _stamp(self, path: Path) -> tuple[int, int] | None:
        try:
            st = path.stat()
        except OSError:
            return None
        return st.st_mtime_ns, st.st_size

    def _load(self, channel: str) -> _Loaded:
        path = self.path(channel)
        stamp = self._stamp(path)
        loaded = self._loaded.get(channel)
        if loaded is not None and loaded.stamp == stamp:
            self._loaded.move_to_end(channel)
            return loaded
        loaded = self._read(channel, path, stamp)
        self._loaded[channel] = loaded
        self._loaded.move_to_end(channel)
        while len(self._loaded) > MAX_CHANNELS:
            self._loaded.popitem(last=False)
        return loaded

    def _read(self, channel: str, path: Path, stamp: tuple[int, int] | None) -> _Loaded:
        if stamp is None:
            return _Loaded(CorrectionTable(), None)
        try:
            if stamp[1] > MAX_FILE_BYTES:
                raise ValueError(f"over {MAX_FILE_BYTES} bytes")
            with path.open("rb") as f:
                data = f.read(MAX_FILE_BYTES + 1).decode("utf-8")
            items = [_correction(json.loads(raw), channel)
                     for raw in data.splitlines() if raw.strip()]
            if len(items) > self.max_entries:
                raise ValueError(f"over {self.max_entries} corrections")
        except (OSError, ValueError, RecursionError) as exc:
            log.warning("the corrections file %s cannot be read (%s); %s starts with "
                        "none, and the file is moved aside at its next correction",
                        path, str(exc)[:200], channel)
            return _Loaded(CorrectionTable(), stamp, bad=True)
        numbers = [c.number for c in items]
        return _Loaded(CorrectionTable.of(items), stamp,
                       next_number=max(numbers, default=0) + 1)

    def _write(self, channel: str, loaded: _Loaded, table: CorrectionTable) -> None:
        path = self.path(channel)
        tmp = path.with_name(path.name + ".tmp")
        encoded = {c.number: loaded.encoded.get(c.number)
                   or json.dumps(c.to_dict(), ensure_ascii=False) + "\n"
                   for c in table.corrections}
        body = "".join(encoded.values())
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            if loaded.bad:
                os.replace(path, path.with_name(path.name + ".bad"))
            with tmp.open("w", encoding="utf-8", newline="\n") as f:
                f.write(body)
            os.replace(tmp, path)
        except OSError as exc:
            raise ConfigError(f"cannot store corrections in {path.parent}: "
                              f"{exc.strerror or exc} (set KANSEI_CONFIG_DIR to a writable "
                              "folder)") from None
        numbers = [c.number for c in table.corrections]
        self._loaded[channel] = _Loaded(
            table, self._stamp(path),
            next_number=max(loaded.next_number, max(numbers, default=0) + 1), encoded=encoded)


def user_files() -> CorrectionFiles:
    """The user's corrections: :data:`FOLDER` of the config directory."""
    return CorrectionFiles(config_dir() / FOLDER)
