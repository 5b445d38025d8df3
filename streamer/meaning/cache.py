"""On-disk cache of built semantic spaces.

A space is built once and stored under the per-user cache directory
(``platformdirs.user_cache_dir("kansei-face")``, or ``$KANSEI_CACHE_DIR``) in a directory
named ``<name>-<key>``, where ``key`` hashes everything the space depends on (dictionary
source path and file sizes/mtimes, vocabulary, negation rule, format version: whatever the
caller puts in ``params``).

Layout of one entry: uncompressed ``.npy`` files (M as CSR ``data``/``indices``/``indptr``,
the basis Q, the eigenvalues, the headwords as one UTF-8 string joined by newlines, and any
``extras`` arrays the caller adds) plus ``meta.json`` written last, which records the
parameters, the basic words, the build time and a CRC-32 and shape of every array. Loading
checks all of them; a missing, truncated or corrupt entry raises
:class:`~streamer.errors.SpaceCacheError`, which :func:`load_or_build` turns into a warning
and a rebuild (never a crash). "Corrupt" includes a ``meta.json`` that is not an object or
nests absurdly deep, an ``.npy`` header claiming a size its file does not hold (it is read and
compared before anything is allocated), an ``extras`` name with no array, arrays whose
content makes no matrix (:class:`~streamer.meaning.rows.SparseRows` checks its offsets and
column indices: a crafted entry can carry valid checksums) and extras the caller's ``check``
refuses. Entries are
written to a temporary directory and renamed into place, so concurrent builders never see half
an entry.

An array named in ``mapped`` (the default model's 32 MB basis Q, read only by the slow
scoring path) is memory-mapped instead of read: its pages reach the process only when read,
and its checksum is computed from the file, not through the mapping. :func:`read_rows`
reads such an array in row blocks from its file, so a computation over all of it at load
(the items in feature coordinates) does not leave its pages in the process either. (On
Windows a mapped file cannot be replaced: ``kansei space build --force`` while a
``kansei serve`` of the same entry runs is refused with a one-line error.)
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import tempfile
import time
import zlib
from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from streamer import checks
from streamer.collector import collector_paused
from streamer.errors import ConfigError, SpaceCacheError
from streamer.meaning.rows import SparseRows
from streamer.meaning.space import SemanticSpace
from streamer.userconfig import ENV_CACHE_DIR, cache_root

__all__ = [
    "CACHE_FORMAT",
    "ENV_CACHE_DIR",
    "BuiltSpace",
    "EntryState",
    "LoadedSpace",
    "cache_key",
    "cache_root",
    "entry_path",
    "entry_size",
    "inspect_entry",
    "load_or_build",
    "load_space",
    "read_rows",
    "save_space",
]

#: Bump when the on-disk layout changes; old entries are then simply never found.
CACHE_FORMAT: Final = 1
_META: Final = "meta.json"
_CORE_ARRAYS: Final = ("m_data", "m_indices", "m_indptr", "basis", "eigenvalues", "headwords")

logger = logging.getLogger(__name__)


def cache_key(params: Mapping[str, Any]) -> str:
    """A short stable hash of JSON-ready ``params``."""
    blob = json.dumps({"format": CACHE_FORMAT, **params}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def entry_path(name: str, params: Mapping[str, Any], root: Path | None = None) -> Path:
    return (root or cache_root()) / f"{name}-{cache_key(params)}"


def entry_size(path: Path) -> int:
    """Bytes on disk of one entry."""
    return sum(p.stat().st_size for p in path.iterdir() if p.is_file()) if path.is_dir() else 0


@dataclass(frozen=True, slots=True)
class BuiltSpace:
    """What a builder returns: the space, extra arrays to store, extra JSON metadata."""

    space: SemanticSpace
    extras: Mapping[str, np.ndarray] = field(default_factory=dict)
    info: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class LoadedSpace:
    """A space from the cache (or just built), with where it lives and how it was made."""

    space: SemanticSpace
    extras: Mapping[str, np.ndarray]
    meta: Mapping[str, Any]
    path: Path
    built: bool
    load_seconds: float
    #: What the caller's ``check`` made of the extras (see :func:`load_or_build`).
    checked: Any = None


def content_digest(meta: Mapping[str, Any]) -> str:
    """A digest of a loaded entry's content (every array's CRC-32, shape and type, from its
    ``meta``): the key of what is built from the space and kept elsewhere."""
    blob = json.dumps(meta.get("arrays", {}), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _crc(array: np.ndarray) -> int:
    return zlib.crc32(np.ascontiguousarray(array).view(np.uint8).ravel().data)


def _arrays_of(space: SemanticSpace) -> dict[str, np.ndarray]:
    joined = "\n".join(space.headwords).encode("utf-8")
    return {
        "m_data": np.ascontiguousarray(space.matrix.data, dtype=np.float64),
        "m_indices": np.ascontiguousarray(space.matrix.indices, dtype=np.int32),
        "m_indptr": np.ascontiguousarray(space.matrix.indptr, dtype=np.int64),
        "basis": np.ascontiguousarray(space.basis, dtype=np.float64),
        "eigenvalues": np.ascontiguousarray(space.eigenvalues, dtype=np.float64),
        "headwords": np.frombuffer(joined, dtype=np.uint8),
    }


def _make_temporary(path: Path) -> Path:
    """A new temporary folder beside ``path`` (the cache folder made if needed)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    except OSError as exc:
        raise SpaceCacheError(
            f"cannot write the space cache in {path.parent}: {exc.strerror or exc} "
            f"(set {ENV_CACHE_DIR} to a writable folder)") from None


def save_space(
    path: Path,
    built: BuiltSpace,
    params: Mapping[str, Any],
    build_seconds: float,
) -> None:
    """Write one entry atomically (temporary directory, then rename into ``path``).

    If another process already put an entry at ``path`` the new one is discarded.
    """
    arrays = _arrays_of(built.space)
    for name, array in built.extras.items():
        if name in arrays:
            raise SpaceCacheError(f"extra array name {name!r} is reserved")
        arrays[name] = np.ascontiguousarray(array)
    tmp = _make_temporary(path)
    try:
        for name, array in arrays.items():
            np.save(tmp / f"{name}.npy", array, allow_pickle=False)
        meta = {
            "format": CACHE_FORMAT,
            "params": dict(params),
            "basic_words": list(built.space.basic_words),
            "shape": list(built.space.matrix.shape),
            "rank": built.space.rank,
            "build_seconds": build_seconds,
            "info": dict(built.info),
            "extras": sorted(built.extras),
            "arrays": {
                name: {"crc32": _crc(a), "shape": list(a.shape), "dtype": a.dtype.str}
                for name, a in arrays.items()
            },
        }
        (tmp / _META).write_text(json.dumps(meta, default=str), encoding="utf-8")
        if path.exists():
            trash = Path(tempfile.mkdtemp(prefix=f".{path.name}.old.", dir=path.parent))
            os.replace(path, trash / "entry")
            shutil.rmtree(trash, ignore_errors=True)
        try:
            os.rename(tmp, path)
        except OSError:
            if not (path / _META).is_file():
                raise
            logger.info("another process cached %s first; keeping its entry", path)
    except OSError as exc:
        raise SpaceCacheError(f"cannot write the space cache {path}: {exc}") from exc
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


#: Deepest nesting of meta.json (it needs 4).
_META_DEPTH: Final = 16


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} in the cache metadata")


def _parse_meta(path: Path) -> dict[str, Any]:
    """``meta.json`` of the entry at ``path`` as an object of sane depth, for the loader and
    for :func:`inspect_entry` alike: :class:`SpaceCacheError` (saying what is wrong, without
    the path) if it is not; OSError and ValueError (not JSON, NaN) pass through."""
    text = (path / _META).read_text(encoding="utf-8")
    try:
        meta = json.loads(text, parse_constant=_reject_constant)
    except RecursionError:
        # json's decoder recurses per level: a file of 100,000 "[" ends here, not as a crash.
        raise SpaceCacheError("metadata nested too deeply") from None
    if not isinstance(meta, dict):
        raise SpaceCacheError("metadata is not an object")
    try:
        checks.nesting(meta, "metadata", _META_DEPTH)
    except ConfigError as exc:
        raise SpaceCacheError(str(exc)) from None
    return meta


def _read_meta(path: Path) -> dict[str, Any]:
    try:
        meta = _parse_meta(path)
    except SpaceCacheError as exc:
        raise SpaceCacheError(f"cache entry {path}: {exc}") from None
    if meta.get("format") != CACHE_FORMAT:
        raise SpaceCacheError(f"cache entry {path} has another format")
    specs = meta.get("arrays")
    if not isinstance(specs, dict) or not all(
            isinstance(spec, dict) and isinstance(spec.get("dtype"), str)
            and isinstance(spec.get("crc32"), int) and isinstance(spec.get("shape"), list)
            and all(checks.is_whole(n) and n >= 0
                    for n in spec["shape"]) for spec in specs.values()):
        raise SpaceCacheError(f"cache entry {path}: metadata lists its arrays wrongly")
    extras = meta.get("extras", [])
    if not isinstance(extras, list) or any(name not in specs for name in extras):
        raise SpaceCacheError(f"cache entry {path}: metadata names an extra array it lacks")
    return meta


def _check_header(file: Path, name: str, expected: Mapping[str, Any]) -> int:
    """Compare the ``.npy`` header with the metadata and the file's size before ``np.load``
    allocates what the header claims (a flipped byte can claim hundreds of GiB); the offset of
    the data in the file."""
    with file.open("rb") as fh:
        version = np.lib.format.read_magic(fh)
        read = {(1, 0): np.lib.format.read_array_header_1_0,
                (2, 0): np.lib.format.read_array_header_2_0}.get(version)
        if read is None:
            raise SpaceCacheError(f"cached array {name} has an unknown .npy version")
        shape, fortran, dtype = read(fh)
        offset = fh.tell()
    data_bytes = file.stat().st_size - offset
    if list(shape) != list(expected["shape"]) or dtype.str != expected["dtype"] or fortran:
        raise SpaceCacheError(f"cached array {name} has the wrong shape or type")
    if data_bytes != int(np.prod(shape, dtype=np.int64)) * dtype.itemsize:
        raise SpaceCacheError(f"cached array {name} is truncated or padded")
    return offset


#: Bytes read at a time when a mapped array is checksummed or read in blocks.
_READ_CHUNK: Final = 1 << 20


def _file_crc(file: Path, offset: int) -> int:
    crc = 0
    with file.open("rb") as fh:
        fh.seek(offset)
        while chunk := fh.read(_READ_CHUNK):
            crc = zlib.crc32(chunk, crc)
    return crc


def _map_array(path: Path, name: str, expected: Mapping[str, Any]) -> np.ndarray:
    file = path / f"{name}.npy"
    offset = _check_header(file, name, expected)
    if _file_crc(file, offset) != int(expected["crc32"]):
        raise SpaceCacheError(f"cached array {name} is corrupt (checksum mismatch)")
    mapped: np.ndarray = np.load(file, mmap_mode="r", allow_pickle=False)
    return mapped


def read_rows(array: np.ndarray, rows: int = 256) -> Iterator[np.ndarray]:
    """``array``'s row blocks; for a memory-mapped array (see the module docstring) read from
    its file, so that its mapped pages stay out of the process."""
    filename = getattr(array, "filename", None)
    if not isinstance(array, np.memmap) or filename is None or array.ndim != 2:
        for start in range(0, len(array), rows):
            yield np.asarray(array[start:start + rows])
        return
    width = array.shape[1]
    with open(filename, "rb") as fh:
        fh.seek(array.offset)
        for start in range(0, array.shape[0], rows):
            count = min(rows, array.shape[0] - start)
            block = np.fromfile(fh, dtype=array.dtype, count=count * width)
            if block.size != count * width:
                raise SpaceCacheError(f"cached array {filename} shrank while being read")
            yield block.reshape(count, width)


def _load_array(path: Path, name: str, expected: Mapping[str, Any]) -> np.ndarray:
    file = path / f"{name}.npy"
    _check_header(file, name, expected)
    array = np.load(file, allow_pickle=False)
    if list(array.shape) != list(expected["shape"]) or array.dtype.str != expected["dtype"]:
        raise SpaceCacheError(f"cached array {name} has the wrong shape or type")
    if _crc(array) != int(expected["crc32"]):
        raise SpaceCacheError(f"cached array {name} is corrupt (checksum mismatch)")
    loaded: np.ndarray = array
    return loaded


@dataclass(frozen=True, slots=True)
class EntryState:
    """What a glance at one cache entry shows (see :func:`inspect_entry`)."""

    path: Path
    #: something is there (complete or not)
    present: bool
    #: why the entry cannot be used as it is (None: it looks complete)
    problem: str | None = None
    build_seconds: float | None = None
    size: int = 0

    @property
    def usable(self) -> bool:
        return self.present and self.problem is None


def _array_problem(path: Path, name: str, expected: Mapping[str, Any]) -> str | None:
    """Whether one ``.npy`` file's header matches ``expected`` and the file is long enough
    for it (the header only: nothing large is read)."""
    file = path / f"{name}.npy"
    try:
        with file.open("rb") as f:
            version = np.lib.format.read_magic(f)
            read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                           else np.lib.format.read_array_header_2_0)
            shape, _fortran, dtype = read_header(f)
            needed = f.tell() + int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
            actual = os.fstat(f.fileno()).st_size
    except FileNotFoundError:
        return f"array {name} is missing"
    except (OSError, ValueError) as exc:
        return f"array {name} is unreadable: {exc}"
    if list(shape) != list(expected["shape"]) or dtype.str != expected["dtype"]:
        return f"array {name} has the wrong shape or type"
    if actual < needed:
        return f"array {name} is truncated ({actual} of {needed} bytes)"
    return None


def inspect_entry(path: Path) -> EntryState:
    """A quick look at the entry at ``path``: present, complete (``meta.json``, the format,
    every array's header and length), its recorded build time. Checksums are not verified
    here — :func:`load_space` does that on every load — so this takes milliseconds."""
    meta_path = path / _META
    if not meta_path.is_file():
        return EntryState(path, path.exists(), "incomplete (no meta.json)" if path.exists()
                          else "not built")
    size = entry_size(path)
    try:
        meta = _parse_meta(path)
        specs: Mapping[str, Any] = meta["arrays"]
        seconds = meta.get("build_seconds")
        build_seconds = float(seconds) if checks.is_number(seconds) else None
        if meta.get("format") != CACHE_FORMAT:
            return EntryState(path, True, "written in another format", build_seconds, size)
        missing = [name for name in _CORE_ARRAYS if name not in specs]
        if missing:
            return EntryState(path, True, f"meta.json lacks {', '.join(missing)}",
                              build_seconds, size)
        for name, expected in specs.items():
            problem = _array_problem(path, name, expected)
            if problem is not None:
                return EntryState(path, True, problem, build_seconds, size)
    except (SpaceCacheError, OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        return EntryState(path, True, f"meta.json is unreadable: {exc}", None, size)
    return EntryState(path, True, None, build_seconds, size)


def load_space(
    path: Path, mapped: Collection[str] = ()
) -> tuple[SemanticSpace, dict[str, np.ndarray], dict[str, Any]]:
    """Read one entry, verifying it, the arrays named in ``mapped`` memory-mapped; raises
    :class:`SpaceCacheError` if anything is off."""
    try:
        meta = _read_meta(path)
        specs: Mapping[str, Any] = meta["arrays"]
        arrays = {
            name: (_map_array if name in mapped else _load_array)(path, name, specs[name])
            for name in specs
        }
        m, n = meta["shape"]
        matrix = SparseRows(arrays["m_data"], arrays["m_indices"], arrays["m_indptr"],
                            (int(m), int(n)))
        headwords = tuple(arrays["headwords"].tobytes().decode("utf-8").split("\n"))
        space = SemanticSpace(
            headwords=headwords if m else (),
            basic_words=tuple(meta["basic_words"]),
            matrix=matrix,
            basis=arrays["basis"],
            eigenvalues=arrays["eigenvalues"],
        )
        extras = {name: arrays[name] for name in meta.get("extras", [])}
    except SpaceCacheError:
        raise
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError, EOFError,
            MemoryError, RecursionError) as exc:
        raise SpaceCacheError(f"cache entry {path} is unreadable: {exc}") from exc
    return space, extras, meta


def _stamp(path: Path) -> tuple[int, int] | None:
    """Which complete entry is at ``path`` (its ``meta.json``'s inode and time), if any."""
    try:
        info = (path / _META).stat()
    except OSError:
        return None
    return info.st_ino, info.st_mtime_ns


def load_or_build(
    name: str,
    params: Mapping[str, Any],
    builder: Callable[[], BuiltSpace],
    *,
    force: bool = False,
    root: Path | None = None,
    mapped: Collection[str] = (),
    check: Callable[[SemanticSpace, Mapping[str, np.ndarray]], Any] | None = None,
) -> LoadedSpace:
    """The cached space ``name`` for ``params``, building (and caching) it when needed.

    A corrupt entry is reported with a warning and rebuilt. ``force`` rebuilds regardless.
    The arrays named in ``mapped`` are memory-mapped (module docstring). ``check`` vets
    what the caller reads from the extras (their shapes, the rows they index): a
    :class:`SpaceCacheError` or ``ValueError`` from it makes a loaded entry corrupt too;
    what it returns is the result's ``checked``, so that the caller does not read the extras
    twice.
    """
    path = entry_path(name, params, root)
    seen = _stamp(path)
    if not force and (path / _META).is_file():
        start = time.perf_counter()
        try:
            space, extras, meta = load_space(path, mapped)
            checked = None if check is None else _checked(check, path, space, extras)
        except SpaceCacheError as exc:
            logger.warning("%s; rebuilding the space", exc)
        else:
            return LoadedSpace(space, extras, meta, path, False, time.perf_counter() - start,
                               checked)
    elif not force and path.exists():
        logger.warning("cache entry %s is incomplete; rebuilding the space", path)
    # Fail before a build of half a minute, not after it: can an entry be written here?
    shutil.rmtree(_make_temporary(path), ignore_errors=True)
    start = time.perf_counter()
    with collector_paused():  # what a build makes lives until it ends: streamer.collector
        built = builder()
    build_seconds = time.perf_counter() - start
    if not force and _stamp(path) not in (None, seen):
        # Another process (a second `kansei serve`, a test worker) cached this entry while we
        # built: keep its entry, which it may be reading now, rather than replace it.
        logger.info("another process cached %s first; keeping its entry", path)
    else:
        save_space(path, built, params, build_seconds)
    start = time.perf_counter()
    space, extras, meta = load_space(path, mapped)
    # a builder's bug: an error, not a loop
    checked = None if check is None else _checked(check, path, space, extras)
    return LoadedSpace(space, extras, meta, path, True, time.perf_counter() - start, checked)


def _checked(check: Callable[[SemanticSpace, Mapping[str, np.ndarray]], Any], path: Path,
             space: SemanticSpace, extras: Mapping[str, np.ndarray]) -> Any:
    try:
        return check(space, extras)
    except SpaceCacheError as exc:
        raise SpaceCacheError(f"cache entry {path}: {exc}") from None
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
        raise SpaceCacheError(f"cache entry {path}: extras unusable: {exc}") from None
