"""WebSocket + HTTP server: frames out, text and params in, the web viewer's files.

One port serves both: ``/ws`` is the WebSocket endpoint (protocol in
:mod:`streamer.wire.messages`), every other path is one of the viewer's files, looked up in a
table built at start (``/`` → ``index.html``): a request path never reaches the file system,
so ``/%00``, a 300-character segment or ``/../x`` are simply not in the table (404).

The control page: ``/control`` (``control.html``) is served to this machine only, or with remote
use on to a peer holding the token (403 / 401 otherwise). A client that sends
``{"type":"subscribe","topic":"status"}`` gets a ``status`` message at once and once a second
after — the links of the outputs and sources ``serve`` hands over (``show_links()``) and the
engine's ``control_status()`` — from one task that runs only while someone is subscribed.
Only subscribers get the ``analysis`` of a line dropped before analysis (id 0).

Frames: each frame is encoded and framed once, and the same bytes are written to every
client. Two strategies, measured by ``kansei bench engine``:

``broadcast`` (default)
    one write per client from inside the tick — no task switch per client;
``tasks``
    one task per client awaiting a latest-wins :class:`~streamer.contract.fanout.Subscription`
    and ``await send()`` — strict backpressure, more CPU with many clients.

Limits (``docs/security``; each a ``[ws]`` key, most a flag too):

* every message to a client — frames, analyses, params, error replies — goes through its
  :class:`~adapters.limits.SendQueue`: frames are skipped while more than
  ``max_buffer_bytes`` wait (latest-wins); a client with more than ``send_queue_bytes``
  waiting, or behind for ``stall_seconds``, has stopped reading and is closed (1008 with the
  reason), its buffer freed at once — ``broadcast()`` alone would queue without bound and
  keepalive pings wait behind a full buffer forever;
* each client's messages are paced by a :class:`~adapters.limits.MessageBudget`
  (``message_rate`` a second, bursts of ``message_burst``; all clients together
  ``message_rate_all``): over it the server stops reading that client, and TCP slows the
  sender down — a flood costs the loop a bounded amount of work, whatever it holds;
* at most ``max_connections`` connections (kept under the open-file limit); at the cap a
  newcomer evicts the oldest connection still in its handshake, else it gets 503;
* the opening handshake must finish within ``handshake_seconds``; messages over
  ``max_message_bytes`` close the connection with 1009.

Security: binds 127.0.0.1 by default; a WebSocket handshake carrying a browser ``Origin``
other than this server's own (``http://HOST:PORT``, plus ``localhost``/``127.0.0.1`` aliases
on loopback) or one listed in ``allow_origins`` is refused with 403. A server listening on
every address (``0.0.0.0``, ``::``) is reachable at each address of the machine, so its own
origin is the address the request arrived at — as an IP literal only, never a name from the
request (a name is what DNS rebinding controls; names go in ``allow_origins``). Handshakes
without an ``Origin`` (command-line tools, bots) are accepted; two ``Origin`` (or
``Authorization``) headers are a 400. With remote use on (``--allow-remote``),
a peer that is not on this machine must present the token — ``?token=`` on the ``/ws`` URL
or ``Authorization: Bearer`` — or gets 401.

``POST /api/event`` (a bot's line or a trigger by name: ``{"text", "trigger", "user",
"source"}``, as the WebSocket's ``event`` message) is read on the same port by
:class:`adapters._post.PostReader` (the WebSocket library takes no request body), under the
same Origin and token rules, its body at most ``max_message_bytes``, one request per
connection. Both go through the trigger table as a chat line does, and through the chat
input's policy when there is one (:meth:`WebSocketServer.use_gate`). ``POST
/api/avatar?name=NAME`` (a
model dropped on the viewer or the control page, ``Content-Type: model/gltf-binary``) is
read the same way, its body at most ``AVATAR_MAX_BYTES`` (refused by its Content-Length
before any of it is read), one upload at a time, and kept in the config directory's
``avatars/`` by :func:`adapters.avatars.keep_avatar`.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import functools
import hmac
import itertools
import logging
import mimetypes
import socket
from collections.abc import Awaitable, Callable, Mapping, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final, cast
from urllib.parse import parse_qs, unquote, urlsplit

from websockets.asyncio.server import Server, ServerConnection, broadcast, serve
from websockets.datastructures import Headers, MultipleValuesError
from websockets.exceptions import ConnectionClosed
from websockets.frames import Frame as WsFrame
from websockets.frames import Opcode
from websockets.http11 import Request, Response
from websockets.protocol import State

from adapters._post import Post, PostError, PostReader, response
from adapters.avatars import (
    AVATAR_MAX_BYTES,
    AVATAR_PATH,
    CURRENT,
    UPLOAD_PATH,
    UploadError,
    avatar_table,
    check_avatar,
    keep_avatar,
)
from adapters.limits import (
    ConnectionGate,
    MessageBudget,
    SendQueue,
    SendVerdict,
    cut,
    fd_cap,
    quiet_accept_errors,
)
from streamer import checks
from streamer.contract.fanout import Fanout, FanoutClosed
from streamer.contract.frame import (
    AcceptedEvent,
    ControlsEvent,
    CorrectionEvent,
    Frame,
    ParamsEvent,
    TextEvent,
    TriggerEvent,
)
from streamer.contract.ports import BotGate, Control, EngineInfo, LinkState, LinkStatus, Reporting
from streamer.contract.ratelimit import RateConfig, TokenBucket
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.endpoint import Endpoint, is_loopback_host, listen_failed
from streamer.errors import ConfigError, KanseiError
from streamer.logs import RateLimitedLog, RateLimitedLogger
from streamer.options import Option, Section
from streamer.rigs import Rig, load_rig, rig_spec
from streamer.suggest import did_you_mean
from streamer.triggers.matcher import NAMED_KEY
from streamer.wire import messages

__all__ = ["DEFAULT_WS", "SPEC", "STRATEGIES", "WebSocketServer", "WsConfig",
           "default_static_dir"]

log = logging.getLogger(__name__)

STRATEGIES: Final = ("broadcast", "tasks")
WS_PATH: Final = "/ws"
API_PATH: Final = "/api/event"
DEFAULT_WS: Final = Endpoint("127.0.0.1", 8765)
DEFAULT_MAX_MESSAGE_BYTES: Final = 64 * 1024
DEFAULT_SEND_QUEUE_BYTES: Final = 1024 * 1024
DEFAULT_STALL_SECONDS: Final = 5.0
DEFAULT_MAX_CONNECTIONS: Final = 1000
DEFAULT_MESSAGE_RATE: Final = 20.0
DEFAULT_MESSAGE_BURST: Final = 40
#: All clients together: a busy analysis thread makes every read cost a GIL hand-over
#: (up to the switch interval), so reads are budgeted, not only analyses.
DEFAULT_MESSAGE_RATE_ALL: Final = 200.0
DEFAULT_HANDSHAKE_SECONDS: Final = 10.0
#: Share of the open-file limit the WebSocket port may hold (the preview has its own).
FD_SHARE: Final = 0.75
#: Frames websockets buffers per client before it stops reading that client; with the
#: message budget this bounds what a flooder holds in our memory (x max_message_bytes).
RECEIVE_QUEUE: Final = 4
#: After a slow client's close frame is queued, its connection is cut this much later.
CLOSE_GRACE: Final = 1.0
#: Longest wait for connections to close at shutdown before they are cut.
SHUTDOWN_SECONDS: Final = 3.0
_TYPES: Final[Mapping[str, str]] = {
    ".html": "text/html; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".mjs": "text/javascript; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".json": "application/json",
    ".svg": "image/svg+xml",
    ".png": "image/png",
    ".ico": "image/x-icon",
    ".txt": "text/plain; charset=utf-8",
    ".vrm": "model/gltf-binary",
}
_LOOPBACK: Final = ("127.0.0.1", "localhost", "::1")
#: Hosts meaning "every address of this machine".
_WILDCARD: Final = ("0.0.0.0", "::", "")
_BUSY: Final = (b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\n"
                b"Content-Length: 21\r\nConnection: close\r\n\r\ntoo many connections\n")
#: WebSocket close code for a client that broke a limit (RFC 6455: policy violation).
POLICY_VIOLATION: Final = 1008
#: The control page's paths: served to this machine, or to a peer holding the token.
CONTROL_PATHS: Final = frozenset({"/control", "/control.html"})
#: Seconds between two status messages to the control page's subscribers.
STATUS_INTERVAL: Final = 1.0


def default_static_dir() -> Path:
    import web_viewer

    return Path(web_viewer.__file__).resolve().parent


def _static_table(root: Path) -> dict[str, Path]:
    """URL path -> file, for every servable file under ``root`` (no dot-files, no Python)."""
    table: dict[str, Path] = {}
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root)
        if not path.is_file() or path.suffix == ".py" \
                or any(part.startswith((".", "_")) for part in rel.parts):
            continue
        table["/" + rel.as_posix()] = path
    if "/index.html" in table:
        table["/"] = table["/index.html"]
    if "/control.html" in table:
        table["/control"] = table["/control.html"]
    return table


@dataclass(frozen=True, slots=True)
class WsConfig:
    host: str = "127.0.0.1"
    port: int = 8765
    allow_origins: tuple[str, ...] = ()
    max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES
    #: waiting bytes over which frames are skipped (latest-wins)
    max_buffer_bytes: int = 64 * 1024
    #: waiting bytes over which the client is closed
    send_queue_bytes: int = DEFAULT_SEND_QUEUE_BYTES
    #: seconds a client may stay over max_buffer_bytes before it is closed
    stall_seconds: float = DEFAULT_STALL_SECONDS
    #: Kernel send buffer per client. Loopback defaults to megabytes — minutes of frames a
    #: slow viewer would still have to chew through; capping it lets latest-wins kick in
    #: within a second or two instead.
    socket_send_buffer: int | None = 64 * 1024
    strategy: str = "broadcast"
    static_dir: Path | None = None  # None: the installed web_viewer package
    ping_interval: float | None = 20.0
    max_connections: int = DEFAULT_MAX_CONNECTIONS
    message_rate: float = DEFAULT_MESSAGE_RATE
    message_burst: int = DEFAULT_MESSAGE_BURST
    message_rate_all: float = DEFAULT_MESSAGE_RATE_ALL
    handshake_seconds: float = DEFAULT_HANDSHAKE_SECONDS
    #: the token peers beyond loopback must present (None: remote use is off)
    token: str | None = None
    #: the VRM model the viewer shows (``--avatar``), served as /avatar/current.vrm
    avatar: Path | None = None
    #: the rig (as for the VMC output) evaluated into each frame's ``avatar`` values
    avatar_rig: str | Path = "vrm1"
    #: the folder of models kept for ``?avatar=NAME`` (the user's config directory)
    avatars_dir: Path | None = None

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ConfigError(f"unknown ws strategy {self.strategy!r}; "
                              f"choose from {', '.join(STRATEGIES)}")
        if self.max_message_bytes < 64:
            raise ConfigError("max_message_bytes must be at least 64")
        if self.send_queue_bytes < self.max_buffer_bytes:
            raise ConfigError("send_queue_bytes must be at least max_buffer_bytes")
        # The largest message costs this many budget units; a burst must hold it.
        if self.message_burst < MessageBudget.cost(self.max_message_bytes):
            raise ConfigError(f"message_burst must be at least "
                              f"{MessageBudget.cost(self.max_message_bytes)} for messages of "
                              f"{self.max_message_bytes} bytes")


def _text_response(status: HTTPStatus, text: str) -> Response:
    body = text.encode()
    headers = Headers([("Content-Type", "text/plain; charset=utf-8"),
                       ("Content-Length", str(len(body))),
                       ("X-Content-Type-Options", "nosniff")])
    return Response(status.value, status.phrase, headers, body)


class _Connection(ServerConnection):
    """A connection that passes the server's :class:`ConnectionGate` on arrival, or is
    answered 503 and closed before it costs anything more."""

    def __init__(self, owner: WebSocketServer, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._owner = owner
        #: the first bytes, until they say whether this is a POST (None: decided)
        self._sniff: bytearray | None = bytearray()
        self._post: PostReader | None = None
        self._answered = False
        self._uploading = False  # holds the server's one upload slot

    def data_received(self, data: bytes) -> None:
        if self._answered:
            return
        if self._post is not None:
            self._feed_post(data)
            return
        if self._sniff is not None:
            self._sniff += data
            seen = bytes(self._sniff)
            if len(seen) < 5 and b"POST ".startswith(seen):
                return
            self._sniff = None
            if seen.startswith(b"POST "):
                self._post = PostReader(max_body=self._owner.config.max_message_bytes,
                                        limits={UPLOAD_PATH: AVATAR_MAX_BYTES})
                self._feed_post(seen)
                return
            data = seen
        super().data_received(data)

    def _feed_post(self, data: bytes) -> None:
        assert self._post is not None
        try:
            post = self._post.feed(data)
            if self._post.path == UPLOAD_PATH and not self._uploading:
                # A model's body is buffered whole (up to AVATAR_MAX_BYTES): one at a time.
                if self._owner._upload_slot is not None:
                    raise PostError(HTTPStatus.SERVICE_UNAVAILABLE,
                                    "another model is being uploaded; try again")
                self._owner._upload_slot = self
                self._uploading = True
        except PostError as exc:
            self._owner._refused("POST from %s: %s", self.remote_address[0], exc)
            self._answer(exc.status, messages.encode_error("bad_message", str(exc)))
            return
        if post is None:
            return
        answer = self._owner._api_post(self, post)
        if isinstance(answer, tuple):
            self._answer(*answer)
            return
        self._answered = True  # nothing more is read meanwhile
        task = asyncio.get_running_loop().create_task(self._answer_later(answer))
        self._owner._tasks.add(task)
        task.add_done_callback(self._owner._tasks.discard)

    async def _answer_later(self, answer: Awaitable[tuple[HTTPStatus, str]]) -> None:
        status, body = await answer
        self._answered = False
        self._answer(status, body)

    def _answer(self, status: HTTPStatus, body: str) -> None:
        self._answered = True
        self._post = None  # the body's buffer goes now, not with the connection
        if self._uploading:
            self._uploading = False
            self._owner._upload_slot = None
        transport = self.transport
        if not transport.is_closing():
            transport.write(response(status, body))
            transport.close()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        super().connection_made(transport)
        if not self._owner._admit(self):
            cast(asyncio.Transport, transport).write(_BUSY)
            transport.close()
            return
        sock = transport.get_extra_info("socket")
        size = self._owner.config.socket_send_buffer
        if size is not None and sock is not None:
            # Kernel buffers as small as the user-space limits: a stalled client shows up
            # within a second or two, and a flooder's bytes wait in its own kernel, not ours.
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, size)
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, size)

    def connection_lost(self, exc: Exception | None) -> None:
        self._owner._gate.release(self)
        self._post = None
        if self._uploading:
            self._uploading = False
            self._owner._upload_slot = None
        super().connection_lost(exc)


@dataclass(slots=True, eq=False)
class _Peer:
    """One open WebSocket client."""

    name: str
    ws: ServerConnection
    queue: SendQueue
    budget: MessageBudget
    closing: bool = False
    subscribed: bool = False  # gets the control page's status messages


class WebSocketServer:
    """An :class:`~streamer.contract.ports.Output` and the WebSocket input, on one port."""

    def __init__(self, config: WsConfig | None = None, control: Control | None = None,
                 face: str = "default") -> None:
        self.config = config or WsConfig()
        self.control = control
        #: the chat input, when there is one: bots' lines meet its policy (use_gate)
        self._bot_gate: BotGate | None = None
        # Only a shipped style's name means something to a browser (a file path does not).
        self.face = face if face.isidentifier() else "default"
        self._server: Server | None = None
        self._peers: dict[ServerConnection, _Peer] = {}
        self._ids = itertools.count(1)
        self._hello = ""
        self._info: EngineInfo | None = None
        self.rig: Rig = load_rig(self.config.avatar_rig)
        self._avatars: Mapping[str, Path] = {}
        #: the connection whose model upload is being read (one at a time), if any
        self._upload_slot: _Connection | None = None
        self._tasks: set[asyncio.Task[None]] = set()
        self._messages: Fanout[str] = Fanout()
        self._origins: frozenset[str] = frozenset()
        self._static: dict[str, Path] = {}
        self._closing = False
        self._gate: ConnectionGate[ServerConnection] = ConnectionGate(
            self.config.max_connections)
        rate_all = self.config.message_rate_all
        self._shared_budget = TokenBucket(RateConfig(rate_all, max(1, int(rate_all))), 0.0)
        self._wake: Callable[[], None] | None = None
        self._named: dict[str, _Peer] = {}
        self._link_outputs: tuple[Reporting, ...] = ()
        self._link_sources: tuple[Reporting, ...] = ()
        self._status_task: asyncio.Task[None] | None = None
        self._last_t = 0.0
        self.status_sent = 0
        self.port = 0
        self.frames_sent = 0
        self.frames_skipped = 0  # (client, frame) pairs skipped because a buffer was full
        self.errors_sent = 0
        self.closed_slow = 0  # clients closed for not reading
        self._refused = RateLimitedLog(log, "WebSocket handshakes refused", first=5)
        self._slow = RateLimitedLog(log, "WebSocket clients closed for not reading", first=5)
        self._busy = RateLimitedLog(log, "connections refused: the WebSocket port is full "
                                    "(--ws-max-connections)", first=1)
        self._evicted = RateLimitedLog(log, "the WebSocket port is full (--ws-max-connections): "
                                       "connections still in their handshake dropped for "
                                       "newcomers", first=1, every=10_000)
        self._bad = RateLimitedLog(log, "WebSocket messages refused", first=5,
                                   level=logging.INFO)
        self._status_failed = RateLimitedLog(log, "control page status failed", first=3)
        self._write_failed = RateLimitedLog(log, "WebSocket writes failed", first=1)

    # -- lifecycle -----------------------------------------------------------------------
    async def start(self, info: EngineInfo) -> None:
        if self._server is not None:
            return  # registered both as input and output
        self._info = info
        self._avatars = avatar_table(self.config.avatar, self.config.avatars_dir)
        self._hello = self._encode_hello(info)
        self._static = _static_table((self.config.static_dir or default_static_dir()).resolve())
        loop = asyncio.get_running_loop()
        quiet_accept_errors(loop)
        self._gate = ConnectionGate(fd_cap(self.config.max_connections, FD_SHARE,
                                           "WebSocket server"))
        try:
            self._server = await serve(
                self._handle,
                self.config.host,
                self.config.port,
                process_request=self._process_request,
                compression=None,  # per-message deflate costs ~3x CPU per frame
                max_size=self.config.max_message_bytes,
                max_queue=RECEIVE_QUEUE,
                ping_interval=self.config.ping_interval,
                ping_timeout=self.config.ping_interval,
                open_timeout=self.config.handshake_seconds,
                close_timeout=2.0,  # a stalled peer must not hold up shutdown for long
                # websockets logs per connection (handshake failures, keepalive timeouts,
                # skipped broadcasts): each distinct line a few times, then 1 in 1000.
                logger=RateLimitedLogger(log),
                create_connection=cast(type[ServerConnection],
                                       functools.partial(_Connection, self)),
            )
        except OSError as exc:
            raise listen_failed("--ws", "[ws] listen", self.config.host, self.config.port,
                                exc) from None
        sock = next(iter(self._server.sockets))
        self.port = int(sock.getsockname()[1])
        self._origins = self._own_origins() | frozenset(self.config.allow_origins)

    def _encode_hello(self, info: EngineInfo) -> str:
        current = f"{AVATAR_PATH}{CURRENT}.vrm"
        avatar = None
        if self.config.avatar is not None:
            stem = "".join(c if c.isalnum() or c in "_-" else "-"
                           for c in self.config.avatar.stem)[:40] or CURRENT
            avatar = {"name": stem, "url": current}
        kept = [p.removeprefix(AVATAR_PATH).removesuffix(".vrm") for p in self._avatars
                if p != current]
        return messages.encode_hello(info, self.face, avatar, kept)

    def _own_origins(self) -> frozenset[str]:
        host = self.config.host
        hosts = set() if host in _WILDCARD else {f"[{host}]" if ":" in host else host}
        if host in _LOOPBACK or host in _WILDCARD:
            hosts |= {"127.0.0.1", "localhost", "[::1]"}
        return frozenset(f"http://{h}:{self.port}" for h in hosts)

    def _arrival_origin(self, connection: ServerConnection) -> str | None:
        """On a wildcard bind, the origin of the address this request arrived at (an IP
        literal: what a browser sends for a page it loaded from ``http://ADDRESS:PORT/``)."""
        if self.config.host not in _WILDCARD:
            return None
        try:
            address = str(connection.local_address[0])
        except (TypeError, IndexError, OSError):
            return None
        address = address.split("%", 1)[0].removeprefix("::ffff:")  # v4 over a v6 socket
        return f"http://[{address}]:{self.port}" if ":" in address else \
            f"http://{address}:{self.port}"

    @property
    def ws_url(self) -> str:
        return f"ws://{self._url_host}:{self.port}{WS_PATH}"

    @property
    def http_url(self) -> str:
        return f"http://{self._url_host}:{self.port}/"

    @property
    def _url_host(self) -> str:
        h = self.config.host
        return f"[{h}]" if ":" in h else h

    @property
    def clients(self) -> int:
        return len(self._peers)

    # -- Audience: with no client the engine may rest ------------------------------------
    @property
    def watched(self) -> bool:
        return bool(self._peers)

    def on_watched(self, wake: Callable[[], None]) -> None:
        self._wake = wake

    async def close(self) -> None:
        if self._server is None:
            return
        self._closing = True
        self._messages.close()
        if self._status_task is not None:
            self._status_task.cancel()
        # A client whose buffer is full would hold the closing handshake (and so shutdown)
        # until it reads: cut those now.
        for peer in list(self._peers.values()):
            if peer.ws.transport.get_write_buffer_size() > self.config.max_buffer_bytes:
                cut(peer.ws.transport)
        server, self._server = self._server, None
        server.close()
        try:
            await asyncio.wait_for(server.wait_closed(), SHUTDOWN_SECONDS)
        except TimeoutError:
            for connection in list(server.connections):
                cut(connection.transport)
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(server.wait_closed(), SHUTDOWN_SECONDS)

    # -- connections ---------------------------------------------------------------------
    def _admit(self, connection: ServerConnection) -> bool:
        admitted, evicted = self._gate.admit(connection)
        if evicted is not None:
            cut(evicted.transport)  # the oldest still in its handshake gives way
            self._evicted("%d open", len(self._gate))
        if not admitted:
            self._busy("%d open", len(self._gate))
        return admitted

    # -- HTTP ----------------------------------------------------------------------------
    def _process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        try:
            return self._route(connection, request)
        except (ValueError, MultipleValuesError) as exc:
            # The client's request, not our fault: a path urlsplit refuses ("//[x"), a header
            # that must be one given twice (Origin, Authorization). 400, never the 500 (and
            # traceback) of an exception in process_request.
            self._refused("bad request from %s: %s", connection.remote_address[0], exc)
            return _text_response(HTTPStatus.BAD_REQUEST, "bad request\n")

    def _route(self, connection: ServerConnection, request: Request) -> Response | None:
        parts = urlsplit(request.path)
        if parts.path.startswith(AVATAR_PATH):
            return self._checked(connection, request, parts.query) \
                or self._avatar(parts.path)
        if parts.path != WS_PATH:
            if unquote(parts.path) in CONTROL_PATHS:
                refused = self._control_refused(connection, request, parts.query)
                if refused is not None:
                    return refused
            return self._file(parts.path)
        return self._checked(connection, request, parts.query)

    def _checked(self, connection: ServerConnection, request: Request,
                 query: str) -> Response | None:
        """The refusal for a request that breaks the Origin or token rule, else None."""
        origins = request.headers.get_all("Origin")
        if len(origins) > 1 or len(request.headers.get_all("Authorization")) > 1:
            self._refused("%s sent a header twice", connection.remote_address[0])
            return _text_response(HTTPStatus.BAD_REQUEST,
                                  "one Origin and one Authorization header at most\n")
        origin = origins[0] if origins else None
        if origin is not None and origin not in self._origins \
                and origin != self._arrival_origin(connection):
            self._refused("origin %r (allow it with --allow-origin)", origin)
            return _text_response(HTTPStatus.FORBIDDEN, f"origin {origin} not allowed\n")
        if not self._authorised(connection, request, query):
            self._refused("%s without the token", connection.remote_address[0])
            return _text_response(HTTPStatus.UNAUTHORIZED,
                                  "remote clients need the token: add ?token=TOKEN\n")
        return None

    def _authorised(self, connection: ServerConnection, request: Request, query: str) -> bool:
        return self._token_ok(connection, request.headers.get("Authorization", ""), query)

    def _token_ok(self, connection: ServerConnection, header: str, query: str) -> bool:
        token = self.config.token
        if token is None or is_loopback_host(str(connection.remote_address[0])):
            return True
        offered = parse_qs(query).get("token", [""])[-1]
        if header.startswith("Bearer "):
            offered = header.removeprefix("Bearer ").strip()
        return hmac.compare_digest(offered.encode(), token.encode())

    def _api_post(self, connection: ServerConnection, post: Post
                  ) -> tuple[HTTPStatus, str] | Awaitable[tuple[HTTPStatus, str]]:
        """``POST /api/event`` or ``/api/avatar``: the status and JSON body of the answer
        (an awaitable of them when a model is written)."""
        peer = str(connection.remote_address[0])
        try:
            parts = urlsplit(post.target)
        except ValueError:
            parts = urlsplit("/")
        if parts.path not in (API_PATH, UPLOAD_PATH):
            return HTTPStatus.NOT_FOUND, messages.encode_error(
                "bad_message", f"POST goes to {API_PATH} or {UPLOAD_PATH}")
        origins, auth = post.all("origin"), post.all("authorization")
        if len(origins) > 1 or len(auth) > 1:
            return HTTPStatus.BAD_REQUEST, messages.encode_error(
                "bad_message", "one Origin and one Authorization header at most")
        origin = origins[0] if origins else None
        if origin is not None and origin not in self._origins \
                and origin != self._arrival_origin(connection):
            self._refused("POST: origin %r (allow it with --allow-origin)", origin)
            return HTTPStatus.FORBIDDEN, messages.encode_error(
                "bad_message", f"origin {origin} not allowed")
        if not self._token_ok(connection, auth[0] if auth else "", parts.query):
            self._refused("POST: %s without the token", peer)
            return HTTPStatus.UNAUTHORIZED, messages.encode_error(
                "bad_message", "remote clients need the token: Authorization: Bearer TOKEN")
        kinds = post.all("content-type")
        if parts.path == UPLOAD_PATH:
            return self._upload(post, parts.query, kinds, peer)
        if not kinds or kinds[0].split(";")[0].strip().lower() != "application/json":
            # Also keeps out a web page's form posts (text/plain needs no CORS preflight).
            return HTTPStatus.UNSUPPORTED_MEDIA_TYPE, messages.encode_error(
                "bad_message", "send Content-Type: application/json")
        try:
            request = messages.decode_post(post.body)
            self._submit_event(request, peer)
        except KanseiError as exc:
            code = exc.code if exc.code in messages.ERROR_CODES else "bad_message"
            self._bad("POST %s (%s): %s", peer, code, exc)
            return HTTPStatus.BAD_REQUEST, messages.encode_error(code, str(exc))
        return HTTPStatus.ACCEPTED, messages.to_json({"type": "accepted"})

    def use_gate(self, gate: BotGate) -> None:
        """Bots' lines go to the chat input's policy from now on
        (:class:`~streamer.contract.ports.BotDoor`)."""
        self._bot_gate = gate

    def _upload(self, post: Post, query: str, kinds: list[str], peer: str
                ) -> tuple[HTTPStatus, str] | Awaitable[tuple[HTTPStatus, str]]:
        folder = self.config.avatars_dir
        if folder is None:
            return HTTPStatus.NOT_FOUND, messages.encode_error(
                "bad_message", "kansei: this server keeps no models (no config directory)")
        # A type a web page's plain form cannot send, so another site's page needs a CORS
        # preflight (which this server never grants) to post here.
        if not kinds or kinds[0].split(";")[0].strip().lower() != "model/gltf-binary":
            return HTTPStatus.UNSUPPORTED_MEDIA_TYPE, messages.encode_error(
                "bad_message", "send the model with Content-Type: model/gltf-binary")
        name = parse_qs(query).get("name", [""])[-1]

        async def store() -> tuple[HTTPStatus, str]:
            try:
                # Tens of MB written and synced: in a thread, so frames go on meanwhile.
                kept = await asyncio.to_thread(keep_avatar, folder, name, post.body)
            except UploadError as exc:
                self._bad("avatar upload from %s: %s", peer, exc)
                return exc.status, messages.encode_error("bad_message", str(exc))
            except OSError as exc:
                self._bad("avatar upload from %s: %s", peer, exc)
                return HTTPStatus.INSUFFICIENT_STORAGE, messages.encode_error(
                    "bad_message", f"kansei: cannot write to {folder}: "
                    f"{exc.strerror or exc} — free some space there")
            self._avatars = avatar_table(self.config.avatar, folder)
            if self._info is not None:
                self._hello = self._encode_hello(self._info)
            log.info("avatar %s kept in %s", kept, folder)
            return HTTPStatus.CREATED, messages.to_json(
                {"type": "avatar", "name": kept, "url": f"{AVATAR_PATH}{kept}.vrm"})

        return store()

    def _submit_event(self, request: messages.EventRequest, client: str) -> None:
        """A bot's line or named trigger: through the chat's policy when there is a chat
        input (:meth:`use_gate`), else through the trigger table; either way as a chat line
        goes."""
        control = self.control
        if control is None:
            raise messages.WireError("bad_message", "this server is a replay: read-only")
        meta: dict[str, Any] = {"login": request.user.casefold()} if request.user else {}
        if request.trigger:
            names = [t["name"] for t in control.control_status().get("triggers", ())]
            if request.trigger not in names:
                raise messages.WireError(
                    "bad_message", f"no trigger named {request.trigger!r}"
                    f"{did_you_mean(request.trigger, names)}; the trigger table names "
                    f"{', '.join(names[:20]) or 'none'} ([[triggers]] name = ...)")
            meta[NAMED_KEY] = request.trigger
        elif not request.text.strip():
            raise messages.WireError("bad_text", "empty text: send a line, or a trigger's "
                                     "name as 'trigger'")
        event = TextEvent(request.text, None, request.source, f"{client}/{request.user}",
                          user=request.user, meta=MappingProxyType(meta))
        if self._bot_gate is not None:
            self._bot_gate.take_bot(event, request.trigger)
            return
        after = control.match_triggers(event)
        if after is not None and (after.text.strip() or not request.trigger):
            control.submit(after)

    def _file(self, path: str) -> Response:
        # A lookup, not a path join: whatever the request holds (NUL, 300-character
        # segments, "..") it is either one of the table's keys or a 404.
        candidate = self._static.get(unquote(path))
        if candidate is None:
            return _text_response(HTTPStatus.NOT_FOUND, "not found\n")
        try:
            body = candidate.read_bytes()
        except OSError:
            return _text_response(HTTPStatus.NOT_FOUND, "not found\n")
        kind = _TYPES.get(candidate.suffix.lower()) \
            or mimetypes.guess_type(candidate.name)[0] or "application/octet-stream"
        headers = Headers([("Content-Type", kind), ("Content-Length", str(len(body))),
                           ("Cache-Control", "no-cache"),
                           ("X-Content-Type-Options", "nosniff")])
        return Response(HTTPStatus.OK.value, HTTPStatus.OK.phrase, headers, body)

    def _avatar(self, path: str) -> Response:
        # The user's own model: checked again when asked for (it may have changed on disk),
        # never more than AVATAR_MAX_BYTES read.
        candidate = self._avatars.get(unquote(path))
        if candidate is None:
            return _text_response(HTTPStatus.NOT_FOUND, "no such avatar: start kansei serve "
                                  "with --avatar model.vrm\n")
        try:
            check_avatar(candidate, "avatar")
            with candidate.open("rb") as f:
                body = f.read(AVATAR_MAX_BYTES + 1)
        except (KanseiError, OSError) as exc:
            return _text_response(HTTPStatus.NOT_FOUND, f"{exc}\n")
        if len(body) > AVATAR_MAX_BYTES:
            return _text_response(HTTPStatus.NOT_FOUND, "avatar too large\n")
        headers = Headers([("Content-Type", _TYPES[".vrm"]), ("Content-Length", str(len(body))),
                           ("Cache-Control", "no-cache"),
                           ("X-Content-Type-Options", "nosniff")])
        return Response(HTTPStatus.OK.value, HTTPStatus.OK.phrase, headers, body)

    # -- WebSocket -----------------------------------------------------------------------
    async def _handle(self, ws: ServerConnection) -> None:
        self._gate.activate(ws)
        loop = asyncio.get_running_loop()
        peer = _Peer(
            f"ws-{next(self._ids)}", ws,
            SendQueue(self.config.max_buffer_bytes, self.config.send_queue_bytes,
                      self.config.stall_seconds),
            MessageBudget(RateConfig(self.config.message_rate, self.config.message_burst),
                          self._shared_budget, self.config.message_rate_all, loop.time()))
        pump: asyncio.Task[None] | None = None
        try:
            self._peers[ws] = peer
            self._named[peer.name] = peer
            self._send_message([peer], self._hello)
            if len(self._peers) == 1 and self._wake is not None:
                self._wake()  # the first watcher: a resting engine makes frames again
            if self.config.strategy == "tasks":
                pump = asyncio.create_task(self._pump(peer))
            async for raw in ws:
                if self._closing:
                    break  # shutting down: what is still queued is not worth the wait
                # Pace the client: until its budget allows, nothing more is read from it. A
                # client that has gone already only has what websockets had queued (at
                # most RECEIVE_QUEUE messages): taken without waiting.
                while ws.protocol.state is State.OPEN and \
                        (delay := peer.budget.wait(len(raw), loop.time())) > 0:
                    await asyncio.sleep(delay)
                reply = self._on_message(raw, peer.name)
                if reply is not None:
                    self.errors_sent += 1
                    self._send_message([peer], reply)
        except ConnectionClosed as exc:
            log.debug("%s closed: %s", peer.name, exc)
        finally:
            self._peers.pop(ws, None)
            self._named.pop(peer.name, None)
            if pump is not None:
                pump.cancel()

    async def _pump(self, peer: _Peer) -> None:
        with self._messages.subscribe() as sub:
            try:
                while True:
                    message = await sub.get()
                    try:
                        await asyncio.wait_for(peer.ws.send(message), self.config.stall_seconds)
                    except TimeoutError:
                        self._close_slow(peer, f"not reading: behind for "
                                               f"{self.config.stall_seconds:g} s")
                        return
            except (ConnectionClosed, FanoutClosed):
                return

    def _on_message(self, raw: str | bytes, client: str) -> str | None:
        """Handle one client message; the error reply, if any."""
        try:
            request = messages.decode_client(raw)
            if isinstance(request, messages.SubscribeRequest):
                self._subscribe(client)
                return None
            if self.control is None:
                raise messages.WireError("bad_message", "this server is a replay: read-only")
            if isinstance(request, messages.TextRequest):
                # A test line from the control page fires triggers as a chat line would.
                event = self.control.match_triggers(TextEvent(
                    request.text, request.intensity, "ws", client, speak=request.speak,
                    duration=request.duration))
                if event is not None:
                    self.control.submit(event)
            elif isinstance(request, messages.ControlRequest):
                try:
                    self.control.set_controls(request.changes, "ws", client)
                except ConfigError as exc:
                    raise messages.WireError("bad_control", str(exc)) from None
            elif isinstance(request, messages.EventRequest):
                self._submit_event(request, client)
            elif isinstance(request, messages.CorrectRequest | messages.CorrectionsRequest
                            | messages.UndoCorrectionRequest):
                self._correction(request, client)
            else:
                self.control.set_params(request.changes, "ws", client)
        except KanseiError as exc:
            # Each error class carries the code its reply is sent with.
            self._bad("%s (%s): %s", client, exc.code, exc)
            return messages.encode_error(exc.code, str(exc))
        return None

    # -- sending ---------------------------------------------------------------------------
    def _write(self, peer: _Peer, data: bytes) -> None:
        self._broadcast([peer.ws], data)
        peer.queue.wrote(peer.ws.transport.get_write_buffer_size())

    def _broadcast(self, connections: list[ServerConnection], data: bytes) -> None:
        """One text message to every connection in ``connections`` (all open), framed once.

        A server's frames are not masked and no extension is negotiated (compression is
        off), so the frame's bytes are the same for every client: they are built here once
        and the one bytes object goes to each transport — ``websockets.broadcast`` would
        frame (copy) the message and walk its protocol once per client. A connection whose
        protocol holds bytes of its own not yet written, is in the middle of a fragmented
        message or has an extension goes through the library instead."""
        wire = WsFrame(Opcode.TEXT, data).serialize(mask=False, extensions=[])
        other = []
        for ws in connections:
            protocol = ws.protocol
            if protocol.writes or protocol.expect_continuation_frame or protocol.extensions:
                other.append(ws)
                continue
            try:
                ws.transport.write(wire)
            except RuntimeError as exc:  # the transport is closing under us: it goes anyway
                self._write_failed("%s: %s", ws.id, exc)
        if other:
            broadcast(other, data, text=True)

    def _send_message(self, peers: Any, message: str) -> None:
        """A message every peer must get (hello, analysis, params, an error reply): written
        now, or kept in the peer's queue while it is behind. Never waits."""
        data = message.encode()  # one bytes object, shared by every queue holding it
        now = asyncio.get_running_loop().time()
        skip = self.config.max_buffer_bytes
        ready = []
        for peer in peers:
            ws = peer.ws
            if ws.protocol.state is not State.OPEN:
                continue  # closing (a slow client in its grace period among them)
            queue = peer.queue
            buffered = ws.transport.get_write_buffer_size()
            if buffered <= skip and not queue.pending and queue.idle_since is None:
                ready.append(ws)  # keeping up: what SendQueue.message says, without asking
                continue
            verdict = queue.message(data, buffered, now)
            if verdict is SendVerdict.SEND:
                ready.append(ws)
            elif verdict is SendVerdict.CLOSE:
                self._close_slow(peer, peer.queue.reason)
        if ready:
            self._broadcast(ready, data)

    def _send_frame(self, message: str) -> None:
        """A frame to every peer that keeps up; peers behind first get their queued
        messages as far as they take them, and skip the frame."""
        data = message.encode()
        now = asyncio.get_running_loop().time()
        skip = self.config.max_buffer_bytes
        ready = []
        for peer in self._peers.values():
            ws = peer.ws
            if ws.protocol.state is not State.OPEN:
                continue
            queue = peer.queue
            buffered = ws.transport.get_write_buffer_size()
            if buffered <= skip and not queue.pending and queue.idle_since is None:
                ready.append(ws)  # the common case, kept cheap: 1,000 clients a tick
                continue
            if not self._catch_up(peer, buffered, now):
                continue
            verdict = queue.frame(ws.transport.get_write_buffer_size(), now)
            if verdict is SendVerdict.SEND:
                ready.append(ws)
            elif verdict is SendVerdict.SKIP:
                self.frames_skipped += 1
            else:
                self._close_slow(peer, queue.reason)
        if ready:
            self._broadcast(ready, data)
        self.frames_sent += len(ready)

    def _catch_up(self, peer: _Peer, buffered: int, now: float) -> bool:
        """Write what the peer's queue lets out now; False if the peer was closed."""
        out = peer.queue.ready(buffered, now)
        if out is None:
            self._close_slow(peer, peer.queue.reason)
            return False
        for data in out:
            self._write(peer, data)
        return True

    def _close_slow(self, peer: _Peer, reason: str) -> None:
        """Close a client that stopped reading: a close frame with the reason (it gets it if
        it ever reads again), then, shortly after, the connection is cut and its buffer freed."""
        if peer.closing:
            return
        peer.closing = True
        self.closed_slow += 1
        self._slow("%s: %s", peer.name, reason)
        peer.queue.clear()  # its queued messages are freed now, not when it goes
        ws = peer.ws
        with contextlib.suppress(Exception):  # the protocol may already be closing
            ws.protocol.fail(POLICY_VIOLATION, reason[:120])
            ws.send_data()
        asyncio.get_running_loop().call_later(CLOSE_GRACE, cut, ws.transport)

    # -- the control page -------------------------------------------------------------------
    def _control_refused(self, connection: ServerConnection, request: Request,
                         query: str) -> Response | None:
        """The control page steers the stream: this machine may open it; another only with
        remote use on and its token (``/control?token=``), like ``/ws``."""
        if is_loopback_host(str(connection.remote_address[0])):
            return None
        if self.config.token is None:
            self._refused("%s asked for the control page (remote use is off)",
                          connection.remote_address[0])
            return _text_response(HTTPStatus.FORBIDDEN, "the control page is for this machine "
                                  "only; start with --allow-remote to open it from another\n")
        if not self._authorised(connection, request, query):
            self._refused("%s asked for the control page without the token",
                          connection.remote_address[0])
            return _text_response(HTTPStatus.UNAUTHORIZED,
                                  "remote use needs the token: open /control?token=TOKEN\n")
        return None

    def show_links(self, outputs: Sequence[Reporting], sources: Sequence[Reporting]) -> None:
        """The adapters whose links the status message lists (:class:`LinkBoard`)."""
        self._link_outputs = tuple(outputs)
        self._link_sources = tuple(sources)

    def status(self, now: float) -> tuple[LinkStatus, ...]:
        """This server's own link: listening, and how many clients it has."""
        if self._server is None:
            return (LinkStatus("viewer", LinkState.STOPPED, "not listening"),)
        return (LinkStatus("viewer", LinkState.CONNECTED,
                           f"{len(self._peers)} open on {self.http_url}"),)

    def _correction(self, request: messages.CorrectRequest | messages.CorrectionsRequest
                    | messages.UndoCorrectionRequest, client: str) -> None:
        """A correction, a list of them or an undo (docs/streaming/corrections.md); the list
        goes to the asking client only, a change to everyone (``send_correction``)."""
        desk = self.control.corrections if self.control is not None else None
        if desk is None:
            raise messages.WireError("bad_correction", "corrections are a default-model "
                                     "feature; this server reads words as the paper did "
                                     "(--mode paper)")
        try:
            if isinstance(request, messages.CorrectRequest):
                desk.correct(request.emotion, line=request.line, text=request.text,
                             channel=request.channel, source="ws", user=client)
            elif isinstance(request, messages.UndoCorrectionRequest):
                desk.undo(request.channel, request.number, source="ws", user=client)
            else:
                peer = self._named.get(client)
                if peer is not None:
                    self._send_message([peer], messages.encode_corrections(
                        desk.listed(request.channel)))
        except ConfigError as exc:
            raise messages.WireError("bad_correction", str(exc)) from None

    def send_correction(self, event: CorrectionEvent) -> None:
        self._send_message(list(self._peers.values()), messages.encode_correction(event))

    def _subscribe(self, client: str) -> None:
        peer = self._named.get(client)
        if peer is None or peer.subscribed:
            return
        peer.subscribed = True
        self._send_message([peer], self.status_message())
        if self._status_task is None or self._status_task.done():
            self._status_task = asyncio.create_task(self._status_loop(), name="ws-status")

    def status_message(self) -> str:
        now = asyncio.get_running_loop().time()
        outputs = tuple(link for r in self._link_outputs for link in self._links(r, now))
        sources = tuple(link for r in self._link_sources for link in self._links(r, now))
        engine: Mapping[str, Any] = {}
        if self.control is not None:
            try:
                engine = self.control.control_status()
            except Exception:  # a bug there costs the page its engine part, not the loop
                self._status_failed("the engine", exc_info=True)
        return messages.encode_status(self._last_t, outputs, sources, engine)

    def _links(self, reporting: Reporting, now: float) -> tuple[LinkStatus, ...]:
        try:
            return tuple(reporting.status(now))
        except Exception:  # one adapter's bug costs its line on the page, nothing more
            name = type(reporting).__name__
            self._status_failed("%s", name, exc_info=True)
            return (LinkStatus(name, LinkState.STOPPED, "status unknown (see the log)"),)

    async def _status_loop(self) -> None:
        """Once a second while someone is subscribed; then it ends (nobody pays for it)."""
        while not self._closing:
            await asyncio.sleep(STATUS_INTERVAL)
            subscribers = [p for p in self._peers.values() if p.subscribed]
            if not subscribers:
                return
            self._send_message(subscribers, self.status_message())
            self.status_sent += len(subscribers)

    # -- Output --------------------------------------------------------------------------
    def send_frame(self, frame: Frame) -> None:
        self._last_t = frame.t
        if not self._peers:
            return  # encoding was two thirds of an idle tick's cost
        # once, for every client; the avatar rig's values ride along for the VRM style
        message = messages.encode_frame(frame, self.rig.evaluate(frame))
        if self.config.strategy == "broadcast":
            self._send_frame(message)
            return
        self._messages.publish(message)
        now = asyncio.get_running_loop().time()
        for peer in list(self._peers.values()):
            if peer.queue.pending and peer.ws.protocol.state is State.OPEN:
                self._catch_up(peer, peer.ws.transport.get_write_buffer_size(), now)

    def send_event(self, event: AcceptedEvent) -> None:
        # A line dropped before analysis is for the control page, which lists it; a viewer
        # ignores it, and in a flood there are as many of them as lines (issue 19, row 12b).
        peers = [p for p in self._peers.values() if event.id or p.subscribed]
        if peers:
            self._send_message(peers, messages.encode_analysis(event))

    def send_controls(self, event: ControlsEvent) -> None:
        if self._info is not None:
            self._info = dataclasses.replace(self._info, controls=dict(event.controls))
            self._hello = messages.encode_hello(self._info, self.face)
        self._send_message(list(self._peers.values()), messages.encode_controls(event))

    def send_trigger(self, event: TriggerEvent) -> None:
        self._send_message(list(self._peers.values()), messages.encode_trigger(event))

    def send_params(self, event: ParamsEvent) -> None:
        if self._info is not None:
            self._info = dataclasses.replace(self._info, params=dict(event.params))
            self._hello = self._encode_hello(self._info)
        self._send_message(list(self._peers.values()), messages.encode_params(event.params))


def _build(values: Mapping[str, Any], ctx: BuildContext) -> WebSocketServer:
    listen: Endpoint = values["listen"]
    config = WsConfig(listen.host, listen.port, tuple(values["allow_origins"]),
                      values["max_message_bytes"], strategy=values["strategy"],
                      send_queue_bytes=values["send_queue_bytes"],
                      stall_seconds=values["stall_seconds"],
                      max_connections=values["max_connections"],
                      message_rate=values["message_rate"],
                      message_burst=values["message_burst"],
                      message_rate_all=values["message_rate_all"],
                      handshake_seconds=values["handshake_seconds"], token=ctx.token,
                      avatar=values["avatar"], avatar_rig=values["avatar_rig"],
                      avatars_dir=ctx.config_dir / "avatars" if ctx.config_dir else None)
    return WebSocketServer(config, control=ctx.control, face=ctx.face)


def _describe(server: WebSocketServer) -> str:
    # The first line is the one scripts (and tests) read the bound port from.
    kind = "viewer" if server.control is not None else "replay viewer (read-only)"
    lines = [f"listening: {server.ws_url}  {server.http_url}",
             f"{kind}: open {server.http_url} in a browser; OBS browser source: "
             f"{server.http_url}?transparent=1"]
    if server.control is not None:
        lines.append(f"control page (pause, caps, test lines): {server.http_url}control")
    if server.config.avatar is not None:
        lines.append(f"avatar: {server.config.avatar.name} in the viewer (rig "
                     f"{server.rig.name}); OBS browser source: "
                     f"{server.http_url}?transparent=1&framing=bust")
    if server.config.token is not None and not is_loopback_host(server.config.host):
        lines.append(f"remote viewers: open {server.http_url}?token=TOKEN, a moderator's "
                     f"control page {server.http_url}control?token=TOKEN (the token of "
                     "remote use; local clients need none)")
    return "\n".join(lines)


def _avatar_option(value: Any, what: str) -> Path:
    # Only the name here: a config file's relative path is taken from its folder after the
    # check; the file itself is checked (check_avatar) when the server starts.
    path = checks.path(value, what)
    if path.suffix.lower() not in (".vrm", ".glb"):
        raise ConfigError(f"{what} must be a VRM model file (.vrm), not {str(path)!r}"[:300])
    return path


def _count(low: int, high: int) -> Any:
    return lambda v, w: checks.integer(v, w, low=low, high=high)


def _seconds(low: float, high: float) -> Any:
    return lambda v, w: checks.number(v, w, low=low, high=high, low_open=True)


SPEC: Final = AdapterSpec(
    name="ws",
    role="output",
    section=Section("ws", "WebSocket server and viewer", (
        Option("listen", checks.endpoint,
               "WebSocket + viewer HTTP address (port 0 = any free port)", DEFAULT_WS,
               flag="--ws", metavar="HOST:PORT"),
        Option("allow_origins", lambda v, w: checks.list_of(checks.text, v, w),
               "also accept WebSocket input from this browser Origin (repeatable)", (),
               flag="--allow-origin", metavar="ORIGIN", takes="append",
               toml="array of strings"),
        Option("max_message_bytes", _count(64, 16 * 1024 * 1024),
               "largest WebSocket message accepted, in bytes (over it: closed with 1009)",
               DEFAULT_MAX_MESSAGE_BYTES, flag="--max-message-bytes", metavar="N",
               toml="integer"),
        Option("strategy", lambda v, w: checks.choice(v, w, STRATEGIES),
               "how frames reach WebSocket clients: broadcast (one write per client in the "
               "tick) or tasks (a task per client)", "broadcast", flag="--ws-strategy",
               metavar="STRATEGY"),
        Option("max_connections", _count(1, 1_000_000),
               "most WebSocket and HTTP connections held at once (lowered to fit the "
               "open-file limit)", DEFAULT_MAX_CONNECTIONS, flag="--ws-max-connections",
               metavar="N", toml="integer"),
        Option("send_queue_bytes", _count(64 * 1024, 1024 * 1024 * 1024),
               "bytes that may wait for one client before it is closed (1008) as not reading",
               DEFAULT_SEND_QUEUE_BYTES, flag="--ws-send-queue", metavar="BYTES",
               toml="integer"),
        Option("stall_seconds", _seconds(0.0, 3600.0),
               "seconds a client may fall behind (frames skipped) before it is closed (1008)",
               DEFAULT_STALL_SECONDS, flag="--ws-stall-seconds", metavar="S", toml="number"),
        Option("message_rate", _seconds(0.0, 1_000_000.0),
               "messages a second one client may send (over it, reading it waits)",
               DEFAULT_MESSAGE_RATE, flag="--ws-message-rate", metavar="N", toml="number"),
        Option("message_burst", _count(5, 1_000_000),
               "messages one client may send at once before its rate applies",
               DEFAULT_MESSAGE_BURST, toml="integer"),
        Option("message_rate_all", _seconds(0.0, 10_000_000.0),
               "messages a second all clients together may send", DEFAULT_MESSAGE_RATE_ALL,
               toml="number"),
        Option("handshake_seconds", _seconds(0.0, 3600.0),
               "seconds a connection has to finish its HTTP request / WebSocket handshake",
               DEFAULT_HANDSHAKE_SECONDS, toml="number"),
    ), primary="listen", moved=(("avatar", "[viewer] avatar"),
                                ("avatar_rig", "[viewer] avatar_rig"))),
    also=(Section("viewer", "The viewer's VRM model (docs/streaming/vrm.md)", (
        Option("avatar", _avatar_option,
               "your VRM model (.vrm, 0.x or 1.0, at most 64 MB) for the viewer's 3-D face "
               "style: served as /avatar/current.vrm and shown instead of the drawn face",
               None, flag="--avatar", metavar="MODEL.vrm", relative_path=True),
        Option("avatar_rig", lambda v, w: rig_spec(v, w),
               "how frames drive the viewer's VRM model: vrm1, vrm0, arkit (perfect sync) or "
               "your rig file (.toml), as for the VMC output", "vrm1", flag="--avatar-rig",
               metavar="RIG", relative_path=True),
    ), description="Models dropped on the viewer or the control page are kept in the config "
                   "folder's avatars/ and picked with ?avatar=NAME."),),
    build=_build,
    describe=_describe,
    commands=("serve", "replay"),
    always=("serve",),
    listens=("listen",),
    order=0,
)
