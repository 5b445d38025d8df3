"""Live MJPEG preview of the face: ``GET /preview.mjpg`` (multipart/x-mixed-replace).

Anything that reads an MJPEG stream can show the engine's face: OBS (media source / browser
source), ffmpeg/ffplay, VLC, or a browser ``<img src=".../preview.mjpg">``. ``/preview.jpg``
returns the current frame once.

One renderer task draws at most ``fps`` frames per second of *engine* time (frame ``t``, not a
wall clock) and only while someone watches; each JPEG goes into a latest-wins fan-out, so a
slow reader skips frames instead of queueing them and never delays anyone else. Requests are
parsed by websockets' sans-I/O HTTP/1.1 parser; responses are serialised by it as well.

Limits (``[outputs.preview]`` keys): at most ``max_viewers`` streams and ``max_connections``
connections in all (kept under the open-file limit; at the cap a newcomer evicts the oldest
connection still sending its request, so a slowloris crowd cannot lock viewers out); a request
must arrive whole within ``request_seconds`` (one deadline for the whole request, not per
read); a viewer that takes no data for ``stall_seconds`` is cut off, its slot freed, and so is
one that reads, but slower than the stream: its send buffer stays above the high-water mark
most of the time, ``slow_seconds`` more than half of it (it would only ever see old frames,
and hold a slot others could use).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

from websockets.datastructures import Headers
from websockets.exceptions import SecurityError
from websockets.http11 import Request, Response
from websockets.streams import StreamReader

from adapters.limits import ConnectionGate, WaitBudget, cut, fd_cap, quiet_accept_errors
from streamer import checks
from streamer.contract.fanout import Fanout, FanoutClosed, Subscription
from streamer.contract.frame import AcceptedEvent, Frame, ParamsEvent
from streamer.contract.ports import EngineInfo
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.endpoint import Endpoint, listen_failed
from streamer.errors import ConfigError, KanseiError, RecordingError
from streamer.face.model import FaceModel, Motion, load_face
from streamer.logs import RateLimitedLog
from streamer.options import Option, Section

__all__ = [
    "BOUNDARY",
    "DEFAULT_PORT",
    "DEFAULT_PREVIEW",
    "PREVIEW_PATH",
    "SPEC",
    "STILL_PATH",
    "PreviewOutput",
    "PreviewServer",
    "encode_jpeg",
]

log = logging.getLogger(__name__)

DEFAULT_PORT: Final[int] = 8766
DEFAULT_PREVIEW: Final = Endpoint("127.0.0.1", DEFAULT_PORT)
DEFAULT_FPS: Final = 15.0
DEFAULT_SIZE: Final = 384
PREVIEW_PATH: Final[str] = "/preview.mjpg"
STILL_PATH: Final[str] = "/preview.jpg"
BOUNDARY: Final[str] = "kanseiframe"
MAX_REQUEST_BYTES: Final[int] = 8192
#: Seconds a connection has to send its whole request.
REQUEST_TIMEOUT: Final[float] = 5.0
#: Seconds a viewer may take no data before it is cut off.
STALL_SECONDS: Final[float] = 5.0
#: Seconds a viewer may keep its send buffer above the high-water mark beyond half of its
#: time (it reads slower than the stream) before it is cut off (:class:`WaitBudget`). A
#: viewer that keeps up never waits at all; one on a congested link now and then catches up.
SLOW_SECONDS: Final[float] = 2.0
#: The send buffer's high-water mark (asyncio's default, stated): a few frames.
HIGH_WATER: Final = 64 * 1024
MAX_CLIENTS: Final[int] = 32
#: Connections held at once, viewers and requests still arriving together.
MAX_CONNECTIONS: Final[int] = 64
#: Share of the open-file limit the preview port may hold (the WebSocket port has its own).
FD_SHARE: Final = 0.2
#: Kernel send buffer per viewer: a few frames, so a stalled viewer shows within seconds.
VIEWER_SEND_BUFFER: Final = 128 * 1024
JPEG_QUALITY: Final[int] = 85
#: Engine time going back by more than this (seconds) resets the pacing grid.
_TIME_JUMP: Final[float] = 1.0


def encode_jpeg(
    au: Mapping[str, float],
    size: tuple[int, int],
    *,
    model: FaceModel | None = None,
    labels: Mapping[str, float] | None = None,
    quality: int = JPEG_QUALITY,
    motion: Motion | None = None,
) -> bytes:
    """One face as JPEG bytes (no supersampling: a preview must be cheap)."""
    # Imported here, not at the top: OpenCV holds ~15 MB, and every kansei serve imports
    # this module (for its flags) while few turn the preview on.
    import cv2

    from streamer.face.render import render_face

    try:
        image = render_face(au, size, model=model, supersample=1, labels=labels,
                            motion=motion)
        ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    except cv2.error as exc:
        raise RecordingError(f"cannot render the preview: {exc}") from None
    if not ok:
        raise RecordingError("JPEG encoding failed")
    return bytes(buf.tobytes())


def _part_header(length: int) -> bytes:
    return (f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {length}\r\n\r\n").encode(
        "ascii"
    )


def _response(
    status: int, reason: str, content_type: str, body: bytes = b"", stream: bool = False
) -> bytes:
    headers = Headers()
    headers["Content-Type"] = content_type
    headers["Cache-Control"] = "no-cache, no-store"
    headers["Connection"] = "close"
    if not stream:
        headers["Content-Length"] = str(len(body))
    return Response(status, reason, headers, body).serialize()


def _reply(writer: asyncio.StreamWriter, data: bytes) -> None:
    """Write ``data`` unless the client has gone: asyncio drops such a write, uvloop raises
    RuntimeError — a client that hangs up early is no error of ours."""
    if writer.is_closing():
        return
    with contextlib.suppress(RuntimeError, ConnectionError):
        writer.write(data)


class PreviewServer:
    """Serves the face of every frame published on ``frames`` as MJPEG over HTTP.

    ``face`` is a shipped style's name (``"anime"``), a face model file, or a loaded
    :class:`FaceModel`; None is the default face. A bad name or file fails here, at start-up.
    """

    def __init__(
        self,
        frames: Fanout[Frame],
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        fps: float = 15.0,
        size: tuple[int, int] = (384, 384),
        *,
        face: str | Path | FaceModel | None = None,
        labels: bool = False,
        max_clients: int = MAX_CLIENTS,
        max_connections: int = MAX_CONNECTIONS,
        request_timeout: float = REQUEST_TIMEOUT,
        stall_seconds: float = STALL_SECONDS,
        slow_seconds: float = SLOW_SECONDS,
    ) -> None:
        if not 0 < fps <= 60:
            raise ConfigError(f"preview fps must be within (0, 60], got {fps}")
        limit = _max_size()
        if not all(isinstance(v, int) and 16 <= v <= limit for v in size) or len(size) != 2:
            raise ConfigError(
                f"preview size must be (width, height) within 16-{limit}, got {size}"
            )
        self.frames = frames
        self.host = host
        self.port = port
        self.fps = fps
        self.size = size
        self.model = face if isinstance(face, FaceModel) else load_face(face)
        self.labels = labels
        self.max_clients = max_clients
        self.max_connections = max(max_clients, max_connections)
        self.request_timeout = request_timeout
        self.stall_seconds = stall_seconds
        self.slow_seconds = slow_seconds
        #: viewers cut off: took nothing / read slower than the stream
        self.stalled = 0
        self.slow = 0
        self._gate: ConnectionGate[asyncio.StreamWriter] = ConnectionGate(self.max_connections)
        self._bad_requests = RateLimitedLog(log, "MJPEG preview: bad requests", first=3,
                                            level=logging.INFO)
        self._busy = RateLimitedLog(log, "MJPEG preview: connections refused, the port is "
                                    "full", first=1)
        self._stalled = RateLimitedLog(log, "MJPEG preview: viewers cut off for not reading",
                                       first=3, level=logging.INFO)
        self._slow = RateLimitedLog(log, "MJPEG preview: viewers cut off for reading slower "
                                    "than the stream", first=3, level=logging.INFO)
        self._render_errors = RateLimitedLog(log, "MJPEG preview: cannot render a frame",
                                             first=3)
        self.jpegs: Fanout[bytes] = Fanout()
        self.rendered = 0
        self._server: asyncio.Server | None = None
        self._renderer: asyncio.Task[None] | None = None
        self._source: Subscription[Frame] | None = None
        self._clients: set[asyncio.StreamWriter] = set()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}{PREVIEW_PATH}"

    @property
    def clients(self) -> int:
        return len(self._clients)

    async def start(self) -> None:
        quiet_accept_errors(asyncio.get_running_loop())
        self._gate = ConnectionGate(fd_cap(self.max_connections, FD_SHARE, "MJPEG preview"))
        try:
            self._server = await asyncio.start_server(self._serve, self.host, self.port)
        except OSError as exc:
            raise listen_failed("--preview", "[outputs.preview] listen", self.host, self.port,
                                exc) from None
        self._source = self.frames.subscribe()
        sockets = self._server.sockets
        if sockets:
            self.port = int(sockets[0].getsockname()[1])
        self._renderer = asyncio.create_task(self._render_loop(self._source), name="mjpeg-render")
        log.info("MJPEG preview on %s", self.url)

    async def close(self) -> None:
        if self._renderer is not None:
            self._renderer.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._renderer
            self._renderer = None
        if self._source is not None:
            self._source.close()
        self.jpegs.close()
        for writer in list(self._clients):
            writer.close()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
            self._server = None

    async def _render_loop(self, source: Subscription[Frame]) -> None:
        period = 1.0 / self.fps
        next_t: float | None = None
        while True:
            try:
                frame = await source.get()
            except FanoutClosed:
                return
            if not self._clients and self.jpegs.latest is not None:
                continue  # nobody watching: render nothing
            if next_t is not None and frame.t < next_t - _TIME_JUMP:
                next_t = None  # the clock went back (engine restarted, replay): start over
            if next_t is not None and frame.t < next_t:
                continue
            # Step on the grid of engine time so a late frame doesn't shift later ones.
            next_t = frame.t + period if next_t is None else max(next_t + period, frame.t)
            labels = frame.emotions if self.labels else None
            try:
                jpeg = await asyncio.to_thread(
                    encode_jpeg,
                    frame.au,
                    self.size,
                    model=self.model,
                    labels=labels,
                    motion=Motion.of(frame),
                )
            except KanseiError as exc:
                # One bad frame must not end the preview; the next frame gets a fresh try.
                self._render_errors("frame %d: %s", frame.seq, exc)
                continue
            self.rendered += 1
            self.jpegs.publish(jpeg)

    async def _read_request(self, reader: asyncio.StreamReader) -> Request:
        buffer = StreamReader()
        parser = Request.parse(buffer.read_line)
        received = 0
        # One deadline for the whole request: a peer sending a byte a second must not hold
        # its connection for longer than a well-behaved one would take.
        async with asyncio.timeout(self.request_timeout):
            while True:
                try:
                    next(parser)
                except StopIteration as done:
                    request: Request = done.value
                    return request
                data = await reader.read(4096)
                received += len(data)
                if received > MAX_REQUEST_BYTES:
                    raise ValueError("request head too large")
                if data:
                    buffer.feed_data(data)
                else:
                    buffer.feed_eof()

    def _admit(self, writer: asyncio.StreamWriter) -> bool:
        admitted, evicted = self._gate.admit(writer)
        if evicted is not None:
            cut(evicted.transport)  # the oldest still sending its request gives way
        if not admitted:
            self._busy("%d connections open", len(self._gate))
        return admitted

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peer = writer.get_extra_info("peername")
        if not self._admit(writer):
            _reply(writer, _response(503, "Service Unavailable", "text/plain",
                                   b"too many connections\n"))
            writer.close()
            return
        try:
            try:
                request = await self._read_request(reader)
            except (
                EOFError,
                ValueError,
                NotImplementedError,
                UnicodeDecodeError,
                TimeoutError,
                SecurityError,  # too many headers, a header line too long
            ) as exc:
                self._bad_requests("from %s: %s", peer, exc or type(exc).__name__)
                _reply(writer, _response(400, "Bad Request", "text/plain", b"bad request\n"))
                return
            self._gate.activate(writer)
            path = request.path.split("?", 1)[0]
            if request.method != "GET":
                body = b"only GET is supported\n"
                _reply(writer, _response(405, "Method Not Allowed", "text/plain", body))
            elif path == STILL_PATH:
                await self._send_still(writer)
            elif path == PREVIEW_PATH:
                await self._stream(writer)
            else:
                body = f"not found; the preview is at {PREVIEW_PATH}\n".encode()
                _reply(writer, _response(404, "Not Found", "text/plain", body))
        except (ConnectionError, OSError, RuntimeError) as exc:
            # RuntimeError: uvloop's word for writing to a transport the peer already closed.
            log.debug("MJPEG preview: client %s went away: %s", peer, exc)
        finally:
            self._gate.release(writer)
            self._clients.discard(writer)
            writer.close()
            with contextlib.suppress(ConnectionError, OSError):
                await writer.wait_closed()

    async def _next_jpeg(self, sub: Subscription[bytes]) -> bytes:
        latest = self.jpegs.latest
        if latest is not None:
            return latest
        return await sub.get()

    async def _send_still(self, writer: asyncio.StreamWriter) -> None:
        self._clients.add(writer)  # a still also needs a rendered frame
        with self.jpegs.subscribe() as sub:
            try:
                jpeg = await self._next_jpeg(sub)
            except FanoutClosed:
                return
        _reply(writer, _response(200, "OK", "image/jpeg", jpeg))
        await self._drain(writer)

    async def _drain(self, writer: asyncio.StreamWriter, lag: WaitBudget | None = None) -> None:
        """Wait until the viewer takes the data, at most ``stall_seconds``; with ``lag``, also
        count the wait against it. A viewer that stalled, or keeps us waiting most of the
        time (``lag`` spent), is cut off (aborted, so its buffered frames are freed at once)."""
        loop = asyncio.get_running_loop()
        started = loop.time()
        try:
            await asyncio.wait_for(writer.drain(), self.stall_seconds)
        except TimeoutError:
            self.stalled += 1
            self._stalled("%s took nothing for %g s", writer.get_extra_info("peername"),
                          self.stall_seconds)
            cut(writer.transport)
            raise ConnectionAbortedError("viewer stalled") from None
        now = loop.time()
        if lag is not None and lag.waited(now - started, now):
            self.slow += 1
            self._slow("%s kept its send buffer full most of the time", writer.get_extra_info(
                "peername"))
            cut(writer.transport)
            raise ConnectionAbortedError("viewer too slow")

    async def _stream(self, writer: asyncio.StreamWriter) -> None:
        if len(self._clients) >= self.max_clients:
            _reply(writer, _response(503, "Service Unavailable", "text/plain",
                                     b"too many viewers\n"))
            return
        self._clients.add(writer)
        sock = writer.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, VIEWER_SEND_BUFFER)
        writer.transport.set_write_buffer_limits(high=HIGH_WATER)
        content_type = f"multipart/x-mixed-replace; boundary={BOUNDARY}"
        _reply(writer, _response(200, "OK", content_type, stream=True))
        lag = WaitBudget(self.slow_seconds)
        with self.jpegs.subscribe() as sub:
            try:
                jpeg = await self._next_jpeg(sub)
                while True:
                    writer.write(_part_header(len(jpeg)) + jpeg + b"\r\n")
                    # A slow reader waits here (newer frames replace older); one that reads
                    # nothing, or keeps us waiting most of the time, is cut off.
                    await self._drain(writer, lag)
                    jpeg = await sub.get()
            except FanoutClosed:
                return


class PreviewOutput:
    """The preview as an ordinary engine output: frames go into its own fan-out, which the
    :class:`PreviewServer` renders from."""

    def __init__(self, server_args: Mapping[str, Any]) -> None:
        self.frames: Fanout[Frame] = Fanout()
        self.server = PreviewServer(self.frames, **server_args)

    @property
    def url(self) -> str:
        return self.server.url

    async def start(self, info: EngineInfo) -> None:
        await self.server.start()

    def send_frame(self, frame: Frame) -> None:
        self.frames.publish(frame)

    def send_event(self, event: AcceptedEvent) -> None:
        return None

    def send_params(self, event: ParamsEvent) -> None:
        return None

    async def close(self) -> None:
        await self.server.close()
        self.frames.close()


def _seconds(value: Any, what: str) -> float:
    return checks.number(value, what, low=0.0, high=3600.0, low_open=True)


def _max_size() -> int:
    from streamer.face.render import MAX_SIZE

    return MAX_SIZE


def _build(values: Mapping[str, Any], ctx: BuildContext) -> PreviewOutput:
    listen: Endpoint = values["listen"]
    side: int = values["size"]
    return PreviewOutput({"host": listen.host, "port": listen.port, "fps": values["fps"],
                          "size": (side, side), "face": ctx.face,
                          "max_clients": values["max_viewers"],
                          "max_connections": values["max_connections"],
                          "request_timeout": values["request_seconds"],
                          "stall_seconds": values["stall_seconds"],
                          "slow_seconds": values["slow_seconds"]})


SPEC: Final = AdapterSpec(
    name="preview",
    role="output",
    section=Section("outputs.preview", "MJPEG preview", (
        Option("listen", checks.endpoint,
               f"serve the face as MJPEG at http://HOST:PORT{PREVIEW_PATH} (bare --preview: "
               f"{DEFAULT_PREVIEW})", None, flag="--preview", metavar="HOST:PORT",
               takes="optional", const=str(DEFAULT_PREVIEW)),
        Option("fps", lambda v, w: checks.number(v, w, low=0.0, high=60.0, low_open=True),
               "preview frames per second", DEFAULT_FPS, flag="--preview-fps", metavar="N",
               toml="number"),
        Option("size", lambda v, w: checks.integer(v, w, low=16, high=_max_size()),
               "preview width and height in pixels", DEFAULT_SIZE, flag="--preview-size",
               metavar="PX", toml="integer"),
        Option("max_viewers", lambda v, w: checks.integer(v, w, low=1, high=10_000),
               "MJPEG streams served at once (more get 503)", MAX_CLIENTS,
               flag="--preview-max-viewers", metavar="N", toml="integer"),
        Option("max_connections", lambda v, w: checks.integer(v, w, low=1, high=100_000),
               "connections held at once, viewers and requests still arriving (lowered to "
               "fit the open-file limit)", MAX_CONNECTIONS, toml="integer"),
        Option("request_seconds", _seconds, "seconds a connection has to send its whole "
               "request", REQUEST_TIMEOUT, toml="number"),
        Option("stall_seconds", _seconds, "seconds a viewer may take no data before it is cut "
               "off", STALL_SECONDS, toml="number"),
        Option("slow_seconds", _seconds, "seconds a viewer that reads slower than the stream "
               "may keep its send buffer full before it is cut off", SLOW_SECONDS,
               toml="number"),
    ), primary="listen"),
    build=_build,
    describe=lambda out: f"preview: {out.url}",
    commands=("serve", "replay"),
    listens=("listen",),
    order=30,
)
