"""Bytes at the I/O edge."""

from __future__ import annotations

import pytest

from streamer.errors import InputError
from streamer.text.decode import decode_utf8


def test_utf8_and_bom() -> None:
    assert decode_utf8("happy 😂".encode()) == "happy 😂"
    assert decode_utf8(b"\xef\xbb\xbfjoy") == "joy"


def test_bad_bytes_and_binary() -> None:
    with pytest.raises(InputError, match=r"not UTF-8 text \(byte 0xff at offset 4\)"):
        decode_utf8(b"joy \xff")
    with pytest.raises(InputError, match="looks binary"):
        decode_utf8(b"\x7fELF\x00\x01", "input.bin")
