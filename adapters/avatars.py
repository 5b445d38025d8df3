"""The VRM models the viewer may show (docs/streaming/vrm.md) — checks, the table, keeping.

``kansei serve --avatar model.vrm`` (``[viewer] avatar``) is served as
``/avatar/current.vrm``; models kept in the user's config directory (``avatars/NAME.vrm``)
as ``/avatar/NAME.vrm``, picked with ``?avatar=NAME``. Like the viewer's own files, the
table is built at start (and again after an upload): a request path is a key or a 404,
never a path join.

A model dropped on the viewer or the control page is sent to ``POST /api/avatar?name=NAME``
(:data:`UPLOAD_PATH`) and kept by :func:`keep_avatar`: checked (a glTF binary naming the
VRMC_vrm or VRM extension, at most :data:`AVATAR_MAX_BYTES`), under a safe name
(:func:`kept_name`), within :data:`MAX_KEPT` files and :data:`KEPT_MAX_BYTES` in all,
written to a temporary file beside it and renamed, so a model is there whole or not at all.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import struct
import tempfile
from collections.abc import Mapping
from http import HTTPStatus
from pathlib import Path
from typing import Final

from streamer.errors import ConfigError

__all__ = ["AVATAR_MAX_BYTES", "AVATAR_PATH", "CURRENT", "KEPT_MAX_BYTES", "MAX_KEPT",
           "UPLOAD_PATH", "UploadError", "avatar_table", "check_avatar", "keep_avatar",
           "kept_name", "vrm_version"]

#: Largest model served or accepted by the page: VRoid Studio exports are 10-40 MB; a
#: model with 4K textures can reach 60. Larger is refused with the fix (smaller textures).
AVATAR_MAX_BYTES: Final = 64 * 1024 * 1024
#: URL folder of the models.
AVATAR_PATH: Final = "/avatar/"
#: The name ``--avatar`` is served under.
CURRENT: Final = "current"
#: Most models listed from the config directory's avatars folder (and kept by uploads).
MAX_KEPT: Final = 100
#: Most bytes of models an upload may bring the avatars folder to.
KEPT_MAX_BYTES: Final = 1024 * 1024 * 1024
#: Where the viewer and the control page send a dropped model (``?name=NAME``).
UPLOAD_PATH: Final = "/api/avatar"
_NAME: Final = re.compile(r"[A-Za-z0-9_-]{1,40}")
_GLB_MAGIC: Final = 0x46546C67  # "glTF"
_JSON_CHUNK: Final = 0x4E4F534A  # "JSON"
#: Longest glTF JSON chunk read to find the extension (real models: a few hundred KB).
_MAX_JSON: Final = 16 * 1024 * 1024


def vrm_version(head: bytes) -> str | None:
    """"1.0" (VRMC_vrm) or "0.x" (VRM) for the start of a .vrm file (its GLB header and JSON
    chunk), None if it is not a VRM model."""
    if len(head) < 20:
        return None
    magic, _, _, length, kind = struct.unpack_from("<IIIII", head)
    if magic != _GLB_MAGIC or kind != _JSON_CHUNK or length > min(len(head) - 20, _MAX_JSON):
        return None
    try:
        gltf = json.loads(head[20:20 + length])
    except (ValueError, RecursionError):
        return None
    extensions = gltf.get("extensions") if isinstance(gltf, dict) else None
    if not isinstance(extensions, dict):
        return None
    if "VRMC_vrm" in extensions:
        return "1.0"
    if "VRM" in extensions:
        return "0.x"
    return None


def check_avatar(path: Path, what: str = "--avatar") -> Path:
    """``path`` if it is a VRM model within :data:`AVATAR_MAX_BYTES`; else one ConfigError."""
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(20)
            if len(head) == 20:
                head += f.read(min(struct.unpack_from("<I", head, 12)[0], _MAX_JSON))
    except OSError as exc:
        raise ConfigError(f"{what} {path}: {exc.strerror or exc} — give the path of a .vrm "
                          "file") from None
    if size > AVATAR_MAX_BYTES:
        raise ConfigError(f"{what} {path}: {size / 2**20:.0f} MB; a VRM model may be at most "
                          f"{AVATAR_MAX_BYTES // 2**20} MB — export it with smaller textures")
    if vrm_version(head) is None:
        raise ConfigError(f"{what} {path}: not a VRM model (no VRMC_vrm or VRM extension) — "
                          "export it as .vrm from VRoid Studio or UniVRM")
    return path


def avatar_table(current: Path | None, kept: Path | None) -> Mapping[str, Path]:
    """URL path -> model: ``current`` (checked) and up to :data:`MAX_KEPT` ``*.vrm`` files
    named like ``NAME.vrm`` in the folder ``kept`` (unchecked until asked for)."""
    table: dict[str, Path] = {}
    if kept is not None and kept.is_dir():
        for path in sorted(kept.glob("*.vrm"))[:MAX_KEPT]:
            if _NAME.fullmatch(path.stem) and path.stem != CURRENT and path.is_file():
                table[f"{AVATAR_PATH}{path.stem}.vrm"] = path
    if current is not None:
        table[f"{AVATAR_PATH}{CURRENT}.vrm"] = check_avatar(current)
    return table


class UploadError(Exception):
    """An upload refused: the HTTP status and the one line the page shows."""

    def __init__(self, status: HTTPStatus, message: str) -> None:
        super().__init__(message)
        self.status = status


def kept_name(file_name: str) -> str:
    """The name a dropped file is kept under: its stem, every run of other characters than
    letters, digits, ``_`` and ``-`` made one ``-`` (none at the ends), at most 40 characters
    ("My Model.vrm" -> My-Model)."""
    stem = re.sub(r"\.vrm$", "", file_name, flags=re.IGNORECASE)
    name = re.sub(r"[^A-Za-z0-9_-]+", "-", stem).strip("-")[:40]
    if not _NAME.fullmatch(name) or name == CURRENT:
        raise UploadError(HTTPStatus.BAD_REQUEST, f"kansei: cannot keep a model named "
                          f"{file_name[:60]!r} — give it a name of letters and digits")
    return name


def keep_avatar(folder: Path, file_name: str, body: bytes) -> str:
    """Keep ``body`` as ``folder/NAME.vrm`` (see the module docstring); the name kept under.
    Nothing is written unless every check passes."""
    name = kept_name(file_name)
    if len(body) > AVATAR_MAX_BYTES:
        raise UploadError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                          f"kansei: {file_name} is {len(body) / 2**20:.0f} MB; a VRM model may "
                          f"be at most {AVATAR_MAX_BYTES // 2**20} MB — export it with smaller "
                          "textures")
    if vrm_version(body[:20 + _MAX_JSON]) is None:
        raise UploadError(HTTPStatus.UNSUPPORTED_MEDIA_TYPE,
                          f"kansei: {file_name} is not a VRM model (no VRMC_vrm or VRM "
                          "extension) — export it as .vrm from VRoid Studio or UniVRM")
    others = [p for p in folder.glob("*.vrm") if p.stem != name and p.is_file()] \
        if folder.is_dir() else []
    total = sum(p.stat().st_size for p in others) + len(body)
    if len(others) >= MAX_KEPT or total > KEPT_MAX_BYTES:
        raise UploadError(HTTPStatus.INSUFFICIENT_STORAGE,
                          f"kansei: {folder} holds {len(others)} models "
                          f"({(total - len(body)) / 2**20:.0f} MB); at most {MAX_KEPT} and "
                          f"{KEPT_MAX_BYTES // 2**20} MB are kept — delete some there")
    folder.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=".upload-", suffix=".part", dir=folder)
    try:
        with os.fdopen(handle, "wb") as f:
            f.write(body)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, folder / f"{name}.vrm")
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
    return name
