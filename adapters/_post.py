"""Reading one HTTP ``POST`` request off a connection, sans I/O, for ``POST /api/event``.

The WebSocket library reads every request on the viewer's port but takes no request body,
so the server hands a connection whose first bytes are ``POST`` to a :class:`PostReader`
instead: bytes go in with :meth:`~PostReader.feed` until it returns the whole request, or
raises :class:`PostError` with the status to answer. Bounded: at most ``max_head`` bytes of
request line and headers, at most ``max_body`` of body (``limits``: another for a path, such
as a model upload's), by ``Content-Length`` before any of the body is read (chunked bodies
are refused with 411), and never more buffered than both together.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from http import HTTPStatus
from typing import Final

__all__ = ["Post", "PostError", "PostReader", "response"]

_MAX_HEADERS: Final = 64


@dataclass(frozen=True, slots=True)
class Post:
    target: str  # path and query, as sent
    headers: tuple[tuple[str, str], ...]  # names lower-case, in order
    body: bytes

    def all(self, name: str) -> list[str]:
        return [value for key, value in self.headers if key == name]


class PostError(Exception):
    def __init__(self, status: HTTPStatus, message: str) -> None:
        super().__init__(message)
        self.status = status


class PostReader:
    def __init__(self, max_head: int = 8 * 1024, max_body: int = 64 * 1024,
                 limits: Mapping[str, int] | None = None) -> None:
        self.max_head = max_head
        self.max_body = max_body
        self.limits = dict(limits or {})
        self._data = bytearray()
        self._head: tuple[str, tuple[tuple[str, str], ...], int] | None = None
        self._body_at = 0

    @property
    def path(self) -> str | None:
        """The request's path (without the query) once its head is read, else None."""
        return None if self._head is None else self._head[0].partition("?")[0]

    def feed(self, data: bytes) -> Post | None:
        self._data += data
        if self._head is None:
            end = self._data.find(b"\r\n\r\n")
            if end < 0:
                if len(self._data) > self.max_head:
                    raise PostError(HTTPStatus.REQUEST_HEADER_FIELDS_TOO_LARGE,
                                    f"request headers over {self.max_head} bytes")
                return None
            if end > self.max_head:
                raise PostError(HTTPStatus.REQUEST_HEADER_FIELDS_TOO_LARGE,
                                f"request headers over {self.max_head} bytes")
            self._head = self._parse_head(bytes(self._data[:end]))
            self._body_at = end + 4
        target, headers, length = self._head
        if len(self._data) - self._body_at < length:
            return None
        body = bytes(self._data[self._body_at:self._body_at + length])
        return Post(target, headers, body)

    def _parse_head(self, head: bytes) -> tuple[str, tuple[tuple[str, str], ...], int]:
        lines = head.split(b"\r\n")
        parts = lines[0].split(b" ")
        if len(parts) != 3 or parts[0] != b"POST" or parts[2] not in (b"HTTP/1.1",
                                                                      b"HTTP/1.0"):
            raise PostError(HTTPStatus.BAD_REQUEST, "not an HTTP/1.1 POST request line")
        try:
            target = parts[1].decode("ascii")
        except UnicodeDecodeError:
            raise PostError(HTTPStatus.BAD_REQUEST, "a request target must be ASCII") from None
        if len(lines) - 1 > _MAX_HEADERS:
            raise PostError(HTTPStatus.REQUEST_HEADER_FIELDS_TOO_LARGE,
                            f"more than {_MAX_HEADERS} headers")
        headers: list[tuple[str, str]] = []
        for line in lines[1:]:
            name, sep, value = line.decode("latin-1").partition(":")
            if not sep or not name or name != name.strip():
                raise PostError(HTTPStatus.BAD_REQUEST, "a malformed header line")
            headers.append((name.lower(), value.strip()))
        found = dict(headers)
        if "transfer-encoding" in found:
            raise PostError(HTTPStatus.LENGTH_REQUIRED, "send the body with a Content-Length")
        lengths = {value for key, value in headers if key == "content-length"}
        if len(lengths) != 1:
            raise PostError(HTTPStatus.LENGTH_REQUIRED, "one Content-Length header is needed")
        (length_text,) = lengths
        if not (length_text.isascii() and length_text.isdigit()) or len(length_text) > 12:
            raise PostError(HTTPStatus.BAD_REQUEST, "a bad Content-Length")
        length = int(length_text)
        limit = self.limits.get(target.partition("?")[0], self.max_body)
        if length > limit:
            raise PostError(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                            f"a body over {limit} bytes")
        return target, tuple(headers), length


def response(status: HTTPStatus, body: str) -> bytes:
    """A complete JSON answer that closes the connection."""
    data = body.encode("utf-8")
    return (f"HTTP/1.1 {status.value} {status.phrase}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(data)}\r\nCache-Control: no-store\r\n"
            "Connection: close\r\n\r\n").encode("ascii") + data
