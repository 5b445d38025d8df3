"""Bytes -> text at the I/O boundary (files, stdin, sockets), with errors a user can act on."""

from __future__ import annotations

import codecs

from streamer.errors import InputError

__all__ = ["decode_utf8"]


def decode_utf8(data: bytes, what: str = "input") -> str:
    """Decode UTF-8 (a leading BOM is dropped); binary data or bad bytes -> InputError."""
    nul = data.find(b"\x00")
    if nul >= 0:
        raise InputError(f"{what} looks binary (NUL byte at offset {nul}); expected UTF-8 text")
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8) :]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = data[exc.start : exc.start + 1]
        raise InputError(
            f"{what} is not UTF-8 text (byte 0x{bad.hex()} at offset {exc.start})"
        ) from None
