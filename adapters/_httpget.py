"""One bounded HTTP(S) GET (or POST: :func:`request`) over asyncio streams: the status and
the body, or a
:class:`GetFailed` naming what went wrong.

Small on purpose (a REST API polled every few seconds needs no client library): HTTP/1.1
with ``Connection: close``, a body by ``Content-Length``, chunks, or up to the end of the
stream, never more than ``max_bytes``; the whole exchange within ``timeout`` (cancelling it
is immediate, so Ctrl-C never waits for a slow server). TLS certificates are verified.
Error details name the host, never the URL (its query may hold an API key).
"""

from __future__ import annotations

import asyncio
import ssl
from typing import Final
from urllib.parse import urlsplit

__all__ = ["GetFailed", "get", "request"]

_MAX_HEADERS: Final = 100
_LINE: Final = 16 * 1024
_READ: Final = 64 * 1024


class GetFailed(Exception):
    """``kind``: ``timeout``, ``connect``, ``tls``, ``too large`` or ``bad answer``."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


async def get(url: str, *, timeout: float = 15.0, max_bytes: int = 4 * 1024 * 1024,
              context: ssl.SSLContext | None = None) -> tuple[int, bytes]:
    return await request("GET", url, timeout=timeout, max_bytes=max_bytes, context=context)


async def request(method: str, url: str, *, headers: tuple[tuple[str, str], ...] = (),
                  body: bytes = b"", timeout: float = 15.0, max_bytes: int = 4 * 1024 * 1024,
                  context: ssl.SSLContext | None = None) -> tuple[int, bytes]:
    """``method`` ``url`` with these extra ``headers`` (never in an error) and ``body``."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise GetFailed("connect", f"not an http(s) URL: {parts.scheme}://{parts.hostname}")
    tls = parts.scheme == "https"
    host = parts.hostname
    try:
        port = parts.port or (443 if tls else 80)
    except ValueError:
        raise GetFailed("connect", f"bad port for {host}") from None
    try:
        return await asyncio.wait_for(
            _get(parts.path or "/", parts.query, host, port, tls, max_bytes,
                 (context or ssl.create_default_context()) if tls else None,
                 method, headers, body), timeout)
    except TimeoutError:
        raise GetFailed("timeout", f"{host}:{port} gave no answer in {timeout:g} s") from None


async def _get(path: str, query: str, host: str, port: int, tls: bool, max_bytes: int,
               context: ssl.SSLContext | None, method: str = "GET",
               headers: tuple[tuple[str, str], ...] = (),
               body: bytes = b"") -> tuple[int, bytes]:
    try:
        reader, writer = await asyncio.open_connection(
            host, port, ssl=context, server_hostname=host if tls else None, limit=_LINE)
    except ssl.SSLCertVerificationError as exc:
        raise GetFailed("tls", f"the certificate of {host} is not trusted "
                               f"({exc.verify_message})") from None
    except (OSError, ssl.SSLError) as exc:
        raise GetFailed("connect", f"cannot connect to {host}:{port}: "
                                   f"{getattr(exc, 'strerror', None) or exc}") from None
    try:
        name = f"[{host}]" if ":" in host else host
        default = 443 if tls else 80
        host_header = name if port == default else f"{name}:{port}"
        target = f"{path}?{query}" if query else path
        extra = "".join(f"{k}: {v}\r\n" for k, v in headers
                        if "\r" not in k + v and "\n" not in k + v)
        if body or method != "GET":
            extra += f"Content-Length: {len(body)}\r\n"
        writer.write((f"{method} {target} HTTP/1.1\r\nHost: {host_header}\r\n"
                      "User-Agent: kansei-face\r\nAccept: application/json\r\n"
                      f"Accept-Encoding: identity\r\n{extra}Connection: close\r\n\r\n"
                      ).encode() + body)
        await writer.drain()
        return await _answer(reader, host, max_bytes)
    except (OSError, ssl.SSLError, asyncio.IncompleteReadError, asyncio.LimitOverrunError,
            ValueError) as exc:
        raise GetFailed("bad answer", f"{host}: {type(exc).__name__}") from None
    finally:
        writer.close()


async def _line(reader: asyncio.StreamReader) -> bytes:
    line = await reader.readline()
    if not line.endswith(b"\n"):
        raise asyncio.IncompleteReadError(line, None)
    return line.rstrip(b"\r\n")


async def _answer(reader: asyncio.StreamReader, host: str, max_bytes: int) -> tuple[int, bytes]:
    status_line = (await _line(reader)).split(None, 2)
    if len(status_line) < 2 or not status_line[0].startswith(b"HTTP/") \
            or not status_line[1].isdigit():
        raise GetFailed("bad answer", f"{host}: not an HTTP status line")
    status = int(status_line[1])
    headers: dict[str, str] = {}
    for _ in range(_MAX_HEADERS + 1):
        line = await _line(reader)
        if not line:
            break
        key, _, value = line.decode("latin-1").partition(":")
        headers[key.strip().lower()] = value.strip()
    else:
        raise GetFailed("bad answer", f"{host}: more than {_MAX_HEADERS} headers")
    too_large = GetFailed("too large", f"{host} answered more than {max_bytes:,} bytes")
    if "chunked" in headers.get("transfer-encoding", "").lower():
        body = bytearray()
        while True:
            size = int((await _line(reader)).split(b";")[0].strip() or b"x", 16)
            if size == 0:
                return status, bytes(body)
            if len(body) + size > max_bytes:
                raise too_large
            body += await reader.readexactly(size)
            await _line(reader)
    length = headers.get("content-length")
    if length is not None:
        if not length.isdigit():
            raise GetFailed("bad answer", f"{host}: bad Content-Length")
        if int(length) > max_bytes:
            raise too_large
        return status, await reader.readexactly(int(length))
    body = bytearray()
    while chunk := await reader.read(_READ):
        body += chunk
        if len(body) > max_bytes:
            raise too_large
    return status, bytes(body)
