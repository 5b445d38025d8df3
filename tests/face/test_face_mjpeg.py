"""The MJPEG preview over real loopback sockets, read by ffprobe/ffmpeg and raw clients."""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import socket
from collections.abc import AsyncIterator

import cv2
import numpy as np
import pytest

from adapters.mjpeg import BOUNDARY, PREVIEW_PATH, STILL_PATH, PreviewServer
from streamer.contract.fanout import Fanout
from streamer.contract.frame import Frame
from streamer.errors import ConfigError, FaceModelError
from streamer.face.model import Motion, shipped_face
from streamer.face.render import render_face
from streamer.vocab import AU_NAMES

FPS = 30.0
HAPPY = {name: (1.0 if name in ("AU06", "AU12") else 0.0) for name in AU_NAMES}


class Publisher:
    """Stands in for the engine's frame clock: publishes a frame every 1/FPS seconds."""

    def __init__(self, fanout: Fanout[Frame]) -> None:
        self.fanout = fanout
        self.au: dict[str, float] = dict.fromkeys(AU_NAMES, 0.0)
        self.seq = 0

    async def run(self) -> None:
        while True:
            self.seq += 1
            self.fanout.publish(Frame(self.seq, self.seq / FPS, dict(self.au), {}))
            await asyncio.sleep(1 / FPS)


@pytest.fixture
async def preview() -> AsyncIterator[tuple[PreviewServer, Publisher]]:
    frames: Fanout[Frame] = Fanout()
    server = PreviewServer(frames, "127.0.0.1", 0, fps=10.0, size=(96, 96))
    await server.start()
    publisher = Publisher(frames)
    task = asyncio.create_task(publisher.run())
    yield server, publisher
    task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await task
    await server.close()


async def run(*cmd: str) -> tuple[int, bytes, bytes]:
    proc = await asyncio.create_subprocess_exec(
        *cmd, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE
    )
    out, err = await asyncio.wait_for(proc.communicate(), 60)
    assert proc.returncode is not None
    return proc.returncode, out, err


async def test_ffprobe_reads_the_stream(preview: tuple[PreviewServer, Publisher]) -> None:
    server, _ = preview
    assert server.url.startswith("http://127.0.0.1:")
    rc, out, err = await run(
        "/usr/bin/ffprobe",
        "-v",
        "error",
        "-f",
        "mpjpeg",
        "-show_entries",
        "stream=codec_name,width,height",
        "-of",
        "json",
        server.url,
    )
    assert rc == 0, err
    stream = json.loads(out)["streams"][0]
    assert (stream["codec_name"], stream["width"], stream["height"]) == ("mjpeg", 96, 96)


async def test_ffmpeg_decodes_frames_that_follow_the_face(
    preview: tuple[PreviewServer, Publisher],
) -> None:
    server, publisher = preview
    publisher.au = dict(HAPPY)
    rc, out, err = await run(
        "/usr/bin/ffmpeg",
        "-v",
        "error",
        "-f",
        "mpjpeg",
        "-i",
        server.url,
        "-frames:v",
        "3",
        "-f",
        "image2pipe",
        "-c:v",
        "png",
        "-",
    )
    assert rc == 0, err
    first = cv2.imdecode(np.frombuffer(out, np.uint8), cv2.IMREAD_COLOR)
    assert first.shape == (96, 96, 3)
    assert server.rendered >= 3
    # rendering is paced by engine time: about fps frames per second, not the publisher's 30
    assert server.rendered <= publisher.seq / 2


async def read_head(reader: asyncio.StreamReader) -> bytes:
    return await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), 10)


async def test_a_stalled_reader_does_not_hold_up_others(
    preview: tuple[PreviewServer, Publisher],
) -> None:
    server, _ = preview
    slow_r, slow_w = await asyncio.open_connection("127.0.0.1", server.port)
    fast_r, fast_w = await asyncio.open_connection("127.0.0.1", server.port)
    for w in (slow_w, fast_w):
        w.write(f"GET {PREVIEW_PATH} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        await w.drain()
    head = await read_head(fast_r)
    assert b"200 OK" in head and f"boundary={BOUNDARY}".encode() in head
    # the fast client keeps receiving parts while the slow one reads nothing
    for _ in range(8):
        part = await read_head(fast_r)
        assert part.startswith(f"--{BOUNDARY}".encode())
        length = int(part.split(b"Content-Length: ")[1].split(b"\r\n")[0])
        jpeg = await asyncio.wait_for(fast_r.readexactly(length + 2), 10)
        assert jpeg[:2] == b"\xff\xd8"  # JPEG start-of-image
    # the stalled client was served all along (latest-wins slot, see Fanout) and still streams
    assert await read_head(slow_r)
    assert (await read_head(slow_r)).startswith(f"--{BOUNDARY}".encode())
    for w in (slow_w, fast_w):
        w.close()


@pytest.mark.parametrize(
    ("request_bytes", "status"),
    [
        (b"GET /nowhere HTTP/1.1\r\nHost: x\r\n\r\n", b"404"),
        (b"BREW /preview.mjpg HTCPCP/1.0\r\n\r\n", b"400"),
        (b"garbage\r\n\r\n", b"400"),
        (b"POST /preview.mjpg HTTP/1.1\r\nHost: x\r\n\r\n", b"405"),
        (b"GET /preview.mjpg HTTP/1.1\r\n" + b"X-A: b\r\n" * 200 + b"\r\n", b"400"),
        (b"GET /preview.mjpg HTTP/1.1\r\nX-Long: " + b"a" * 9000 + b"\r\n\r\n", b"400"),
        (b"GET /pr\xc3\xa9view HTTP/1.1\r\n\r\n", b"400"),
    ],
)
async def test_bad_requests_get_clear_statuses(
    preview: tuple[PreviewServer, Publisher], request_bytes: bytes, status: bytes
) -> None:
    server, _ = preview
    reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
    writer.write(request_bytes)
    await writer.drain()
    response = await asyncio.wait_for(reader.read(), 10)
    assert response.split(b"\r\n")[0].split(b" ")[1] == status
    writer.close()


async def test_still_endpoint_and_vanishing_clients(
    preview: tuple[PreviewServer, Publisher],
) -> None:
    server, _ = preview
    # a client that hangs up mid-stream must not disturb the server
    r, w = await asyncio.open_connection("127.0.0.1", server.port)
    w.write(f"GET {PREVIEW_PATH} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
    await read_head(r)
    w.close()
    reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
    writer.write(b"GET /preview.jpg HTTP/1.1\r\nHost: x\r\n\r\n")
    response = await asyncio.wait_for(reader.read(), 10)
    head, _, body = response.partition(b"\r\n\r\n")
    assert b"200 OK" in head and b"image/jpeg" in head
    image = cv2.imdecode(np.frombuffer(body, np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (96, 96, 3)
    writer.close()


def test_binds_loopback_by_default() -> None:
    server = PreviewServer(Fanout())
    assert server.host == "127.0.0.1"


@pytest.mark.parametrize(
    "kwargs", [{"fps": math.nan}, {"fps": 0}, {"size": (0, 10)}, {"size": (100000, 100)}]
)
def test_nonsense_settings_are_config_errors(kwargs: dict) -> None:
    with pytest.raises(ConfigError):
        PreviewServer(Fanout(), **kwargs)


async def wait_for(condition, timeout: float = 10.0) -> None:
    async with asyncio.timeout(timeout):
        while not condition():
            await asyncio.sleep(0.01)


async def test_pacing_follows_engine_time_and_survives_a_clock_reset() -> None:
    frames: Fanout[Frame] = Fanout()
    server = PreviewServer(frames, "127.0.0.1", 0, fps=10.0, size=(48, 48))
    await server.start()
    try:
        _reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
        writer.write(f"GET {PREVIEW_PATH} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        await writer.drain()
        await wait_for(lambda: server.clients == 1)
        frames.publish(Frame(1, 10.0, HAPPY, {}))
        await wait_for(lambda: server.rendered == 1)
        frames.publish(Frame(3, 0.0, HAPPY, {}))  # engine restarted: rendering resumes
        await wait_for(lambda: server.rendered == 2)
        frames.publish(Frame(4, 0.2, HAPPY, {}))
        await wait_for(lambda: server.rendered == 3)
        writer.close()
    finally:
        await server.close()


async def test_a_taken_port_is_a_config_error_not_a_traceback() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        frames: Fanout[Frame] = Fanout()
        server = PreviewServer(frames, "127.0.0.1", taken.getsockname()[1])
        with pytest.raises(ConfigError, match="--preview: cannot listen"):
            await server.start()
        await server.close()
        assert len(frames) == 0, "no subscription left behind"


async def still_from(server: PreviewServer) -> np.ndarray:
    reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
    writer.write(f"GET {STILL_PATH} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
    await writer.drain()
    data = await asyncio.wait_for(reader.read(), 10)
    writer.close()
    body = data.split(b"\r\n\r\n", 1)[1]
    return cv2.imdecode(np.frombuffer(body, np.uint8), cv2.IMREAD_COLOR)


@pytest.mark.parametrize("face", ["anime", "default"])
async def test_the_preview_draws_the_chosen_face_with_its_head_turned(face: str) -> None:
    frames: Fanout[Frame] = Fanout()
    server = PreviewServer(frames, "127.0.0.1", 0, fps=10.0, size=(96, 96), face=face)
    await server.start()
    try:
        head = {"yaw": 20.0, "pitch": 0.0, "roll": -10.0}
        frames.publish(Frame(1, 1.0, HAPPY, {}, head=head, visemes={"A": 1.0}))
        got = (await still_from(server)).astype(np.int16)
        model = shipped_face(face)
        motion = Motion(head=head, visemes={"A": 1.0})
        want = render_face(HAPPY, (96, 96), model=model, supersample=1, motion=motion)
        still = render_face(HAPPY, (96, 96), model=model, supersample=1)
        other = shipped_face("default" if face == "anime" else "anime")
        wrong_face = render_face(HAPPY, (96, 96), model=other, supersample=1, motion=motion)
        error = np.abs(got - want).mean()
        assert error < 6.0  # JPEG loss only (saturated edges at 96 px)
        assert np.abs(got - still).mean() > 2 * error  # the head turn and the open mouth show
        assert np.abs(got - wrong_face).mean() > 2 * error
    finally:
        await server.close()


def test_an_unknown_face_is_a_clear_error() -> None:
    with pytest.raises(FaceModelError, match="not a shipped face"):
        PreviewServer(Fanout(), face="nosuch")


class _SlowReader:
    """A real viewer socket reading ``rate`` bytes a second (a thread of its own), until the
    server cuts it off."""

    def __init__(self, port: int, rate: int) -> None:
        import threading

        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.connect(("127.0.0.1", port))
        self.sock.sendall(f"GET {PREVIEW_PATH} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        self.rate = rate
        self.taken = 0
        self.cut = False
        self.head = b""
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import time

        self.sock.settimeout(0.5)
        while not self._stop:
            try:
                data = self.sock.recv(max(1, self.rate // 10))
            except TimeoutError:
                continue
            except OSError:
                self.cut = True
                return
            if not data:
                self.cut = True
                return
            if len(self.head) < 64:
                self.head += data[:64]
            self.taken += len(data)
            time.sleep(0.1)

    def close(self) -> None:
        self._stop = True
        self._thread.join(2)
        self.sock.close()


async def test_viewers_reading_slower_than_the_stream_are_cut_and_their_slots_freed(
    caplog: pytest.LogCaptureFixture,
) -> None:
    caplog.set_level(logging.INFO, logger="adapters.mjpeg")
    frames: Fanout[Frame] = Fanout()
    server = PreviewServer(frames, "127.0.0.1", 0, fps=15.0, size=(320, 320), max_clients=4,
                           slow_seconds=0.5, stall_seconds=5.0)
    await server.start()
    publisher = Publisher(frames)
    publisher.au = dict(HAPPY)
    task = asyncio.create_task(publisher.run())
    slow = [_SlowReader(server.port, 20_000) for _ in range(4)]
    try:
        await asyncio.sleep(0.5)
        assert server.clients == 4 and all(b"200 OK" in r.head for r in slow)
        reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
        writer.write(f"GET {PREVIEW_PATH} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        assert b"503" in await read_head(reader), "every slot is held"
        writer.close()
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 15
        while not all(r.cut for r in slow):
            assert loop.time() < deadline, [r.taken for r in slow]
            await asyncio.sleep(0.1)
        assert all(r.taken > 0 for r in slow), "they read: slow, not stalled"
        assert server.slow == 4 and server.stalled == 0
        # The slots are free: a viewer that keeps up gets the stream and keeps it.
        reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
        writer.write(f"GET {PREVIEW_PATH} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        assert b"200 OK" in await read_head(reader)
        end = loop.time() + 2.0
        while loop.time() < end:
            assert await asyncio.wait_for(reader.read(65536), 5)
        assert server.slow == 4
        writer.close()
    finally:
        for r in slow:
            r.close()
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        await server.close()
    lines = [r for r in caplog.records if "slower than the stream" in r.getMessage()]
    assert 1 <= len(lines) <= 3
