"""``python3 -m tests.attack.battery``: a short, bounded battery of attacks on ``kansei serve``.

Each attack runs against a ``kansei serve`` subprocess on loopback (WebSocket, OSC in, MJPEG
preview and a recording on) while a well-behaved viewer in another process counts the frames
it receives. Per attack the report holds:

``fps`` / ``worst_fps``
    the watcher's frames per second over the attack, and in its worst second;
``lag_ms``
    how far behind the stream fell (frame arrival minus frame time, above its best);
``rss_mb`` / ``rss_growth_mb``
    the server's peak resident memory during the attack and its growth over it (read from
    /proc on Linux, through psutil elsewhere if it is installed, else null: the report's
    ``memory_source`` says which);
``log_kb``
    what the server wrote to stderr meanwhile;
``alive``
    whether a new client still got a ``hello`` afterwards;

plus what the attack itself observed (replies, closed connections, exit codes). Offline
attacks (corrupt recordings, config files and cache entries) report what the command did
instead. A server that stops answering is killed and a new one started, so the battery
always ends; it takes about four minutes. Nothing here is asserted: the figures go into
docs (``Security and limits``) so that the next regression shows as a number. It runs on
Linux, macOS and Windows: the server is stopped as Ctrl-C stops it (SIGINT; on Windows
Ctrl-Break, the server started in a process group of its own); the open-file-limit and
full-disk rows need Unix and a Linux tmpfs, and report why they were skipped elsewhere.

    python3 -m tests.attack.battery            the whole battery
    python3 -m tests.attack.battery --quick    shorter attacks (smoke run)
    python3 tests/attack/battery/attacks.py watch PORT    the watcher process (internal)
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import importlib
import json
import math
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

__all__ = [
    "ATTACKS",
    "Attack",
    "Context",
    "RawWs",
    "Server",
    "closed_count",
    "corrupt_recordings",
    "deep_bundle",
    "expect_reply",
    "frame_line",
    "header_line",
    "http_get",
    "interrupt",
    "is_reset",
    "main",
    "memory_source",
    "mjpeg_viewer_ok",
    "osc_message",
    "osc_send",
    "raw_clients",
    "report",
    "run_cli",
]

KANSEI: Final = (sys.executable, "-m", "streamer")
HOST: Final = "127.0.0.1"
#: Watcher report period, seconds.
_PERIOD: Final = 0.25
_EMOJI: Final = "\U0001f600" * 2000
#: Seconds a flooder waits when every socket it writes to is full: the server is not
#: reading, and spinning would only take the CPU the server under test needs (2 cores).
_BLOCKED: Final = 0.02


# -- the watcher (its own process) -----------------------------------------------------------
def _reject_constant(name: str) -> float:
    raise ValueError(f"not JSON: {name}")


async def _watch(port: int) -> None:
    """Print ``{"t", "frames", "lag_ms", "bad", "connected"}`` every ``_PERIOD`` seconds."""
    from websockets.asyncio.client import connect

    counts = {"frames": 0, "bad": 0, "lag": 0.0, "connected": 0, "analysis": 0, "params": 0}
    best = math.inf

    async def reporter() -> None:
        while True:
            await asyncio.sleep(_PERIOD)
            line = {"t": time.monotonic(), "frames": counts["frames"], "bad": counts["bad"],
                    "lag_ms": round(counts["lag"] * 1e3, 1), "connected": counts["connected"],
                    "analysis": counts["analysis"], "params": counts["params"]}
            print(json.dumps(line), flush=True)
            counts.update(frames=0, bad=0, lag=0.0, analysis=0, params=0)

    task = asyncio.create_task(reporter())
    url = f"ws://{HOST}:{port}/ws"
    while True:
        try:
            async with connect(url, compression=None, max_size=None, open_timeout=5,
                               ping_interval=None, close_timeout=1) as ws:
                counts["connected"] = 1
                async for raw in ws:
                    try:
                        msg = json.loads(raw, parse_constant=_reject_constant)
                    except ValueError:
                        counts["bad"] += 1
                        continue
                    kind = msg.get("type")
                    if kind == "params" or (kind == "analysis" and msg.get("id")):
                        counts[kind] += 1  # analyses: those analysed (id 0: dropped, told)
                    if kind == "frame":
                        counts["frames"] += 1
                        delay = time.monotonic() - float(msg["t"])
                        best = min(best, delay)
                        counts["lag"] = max(counts["lag"], delay - best)
        except (OSError, TimeoutError, Exception):  # the server is what is under test
            counts["connected"] = 0
            await asyncio.sleep(0.2)
        if task.done():
            return


# -- raw clients (sans-I/O websockets over plain sockets: full control, no reading) ----------
class RawWs:
    """A WebSocket client over a plain socket that reads only when told to."""

    def __init__(self, port: int, path: str = "/ws", timeout: float = 5.0,
                 rcvbuf: int | None = None, headers: dict[str, str] | None = None) -> None:
        from websockets.client import ClientProtocol
        from websockets.protocol import State
        from websockets.uri import parse_uri

        self.protocol = ClientProtocol(parse_uri(f"ws://{HOST}:{port}{path}"), max_size=None)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf is not None:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(timeout)
        self.sock.connect((HOST, port))
        request = self.protocol.connect()
        for key, value in (headers or {}).items():
            request.headers[key] = value
        self.protocol.send_request(request)
        self.sock.sendall(b"".join(self.protocol.data_to_send()))
        while self.protocol.state is State.CONNECTING:
            data = self.sock.recv(65536)
            if not data:
                raise ConnectionError("closed during the handshake")
            self.protocol.receive_data(data)
        if self.protocol.state is not State.OPEN:
            raise ConnectionError("handshake refused")
        self.sock.setblocking(False)
        self._pending = b""
        self.gone = False

    def queue_text(self, text: str) -> bool:
        """Try to send one message without blocking; False if the socket is full (or the
        server closed it: see :attr:`gone`)."""
        if self.gone or (self._pending and not self.flush()):
            return False
        self.protocol.send_text(text.encode())
        self._pending += b"".join(self.protocol.data_to_send())
        self.flush()
        return True

    def flush(self) -> bool:
        while self._pending and not self.gone:
            try:
                sent = self.sock.send(self._pending)
            except BlockingIOError:
                return False
            except OSError:
                self.gone = True  # closed by the server: what some attacks are after
                return False
            self._pending = self._pending[sent:]
        return not self.gone

    def read_messages(self) -> list[str]:
        """Drain what has arrived (non-blocking); the text messages in it."""
        from websockets.frames import Frame, Opcode

        self.drain()
        out = []
        for event in self.protocol.events_received():
            if isinstance(event, Frame) and event.opcode is Opcode.TEXT:
                out.append(bytes(event.data).decode())
        return out

    def drain(self) -> str:
        """Read everything waiting: 'open', 'eof' or 'reset'."""
        while True:
            try:
                data = self.sock.recv(1 << 16)
            except BlockingIOError:
                return "open"
            except OSError:
                return "reset"
            if not data:
                self.protocol.receive_eof()
                return "eof"
            self.protocol.receive_data(data)

    def close(self) -> None:
        self.sock.close()


def _text(text: str) -> str:
    return json.dumps({"type": "text", "text": text})


def expect_reply(ws: RawWs, seconds: float = 3.0) -> list[dict[str, Any]]:
    end = time.monotonic() + seconds
    out: list[dict[str, Any]] = []
    while time.monotonic() < end:
        for raw in ws.read_messages():
            msg = json.loads(raw)
            if msg.get("type") in ("error", "params"):
                out.append(msg)
        if out:
            return out
        state = ws.drain()
        if state != "open":
            close = ws.protocol.close_rcvd
            return [{"type": "closed", "code": None if close is None else close.code}]
        time.sleep(0.02)
    return out


def osc_message(address: str, *args: Any) -> bytes:
    from pythonosc.osc_message_builder import OscMessageBuilder

    builder = OscMessageBuilder(address)
    for arg in args:
        builder.add_arg(arg)
    return bytes(builder.build().dgram)


def osc_send(port: int, data: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        tx.sendto(data, (HOST, port))


def http_get(port: int, path: str, timeout: float = 5.0) -> int | None:
    """The status of ``GET path`` (None: no answer)."""
    try:
        with socket.create_connection((HOST, port), timeout) as sock:
            sock.sendall(f"GET {path} HTTP/1.1\r\nHost: {HOST}\r\n\r\n".encode())
            head = sock.recv(4096)
    except OSError:
        return None
    match = re.match(rb"HTTP/1\.[01] (\d{3})", head)
    return int(match.group(1)) if match else None


def mjpeg_viewer_ok(port: int, timeout: float = 4.0) -> str:
    """A new MJPEG viewer: 'ok' (a JPEG arrived), or the status / failure it met."""
    try:
        with socket.create_connection((HOST, port), timeout) as sock:
            sock.settimeout(timeout)
            sock.sendall(b"GET /preview.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
            data = b""
            end = time.monotonic() + timeout
            while time.monotonic() < end and b"\xff\xd8" not in data:
                chunk = sock.recv(65536)
                if not chunk:
                    break
                data += chunk
    except OSError as exc:
        return f"failed ({type(exc).__name__})"
    if b"\xff\xd8" in data:
        return "ok"
    match = re.match(rb"HTTP/1\.[01] (\d{3})", data)
    return f"status {int(match.group(1))}" if match else "no answer"


def is_reset(sock: socket.socket) -> bool:
    """Whether the server has cut ``sock`` (reset or closed), found without reading from it
    (a stalled client stays stalled while it is watched). Reading the reset clears it:
    callers remember the answer."""
    sock.setblocking(False)
    if sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR):
        return True  # a reset arrived (the unread data before it stays readable)
    try:
        return sock.recv(1, socket.MSG_PEEK) == b""
    except BlockingIOError:
        return False
    except OSError:
        return True


def closed_count(socks: list[socket.socket]) -> int:
    """How many of ``socks`` the server has closed (EOF or reset after draining)."""
    closed = 0
    for sock in socks:
        sock.setblocking(False)
        while True:
            try:
                data = sock.recv(1 << 16)
            except BlockingIOError:
                break
            except OSError:
                closed += 1
                break
            if not data:
                closed += 1
                break
    return closed


# -- the server under attack -------------------------------------------------------------------
_PROC: Final = Path("/proc")


def _psutil() -> Any:
    """psutil where it is installed (macOS, Windows: no /proc), else None."""
    try:
        return importlib.import_module("psutil")
    except ImportError:
        return None


def memory_source() -> str | None:
    """Where the battery reads a process's memory and CPU time: "/proc" (Linux),
    "psutil" (if installed), or None (the figures are then reported as null)."""
    if _PROC.is_dir():
        return "/proc"
    return "psutil" if _psutil() is not None else None


def _rss_mb(pid: int) -> float | None:
    if _PROC.is_dir():
        try:
            status = (_PROC / str(pid) / "status").read_text()
        except OSError:
            return None
        match = re.search(r"VmRSS:\s+(\d+) kB", status)
        return int(match.group(1)) / 1024 if match else None
    psutil = _psutil()
    if psutil is None:
        return None
    try:
        return float(psutil.Process(pid).memory_info().rss) / 2**20
    except psutil.Error:
        return None


def _cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a process."""
    if _PROC.is_dir():
        try:
            fields = (_PROC / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            return None
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    psutil = _psutil()
    if psutil is None:
        return None
    try:
        times = psutil.Process(pid).cpu_times()
    except psutil.Error:
        return None
    return float(times.user + times.system)


#: Windows has no SIGINT to send to another process: a child started in a new process group
#: gets Ctrl-Break instead (``SIGBREAK``, which kansei stops on like Ctrl-C).
_WINDOWS: Final = sys.platform == "win32"
_NEW_GROUP: Final = getattr(subprocess, "CREATE_NEW_PROCESS_GROUP", 0) if _WINDOWS else 0
_CTRL_C: Final = getattr(signal, "CTRL_BREAK_EVENT", signal.SIGINT) if _WINDOWS else signal.SIGINT


def interrupt(proc: subprocess.Popen[Any]) -> None:
    """What Ctrl-C does to ``proc`` (started with ``creationflags=_NEW_GROUP``)."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            proc.send_signal(_CTRL_C)


def _limit_nofile(n: int) -> Callable[[], None]:
    def apply() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_NOFILE, (n, n))

    return apply


class Server:
    """One ``kansei serve`` subprocess, its stderr in a file, and a watcher process."""

    def __init__(self, workdir: Path, args: tuple[str, ...], nofile: int | None = None,
                 watch: bool = True, env: dict[str, str] | None = None,
                 stdin: bool = False, verbose: int = 0) -> None:
        self.log_path = Path(tempfile.mkstemp(prefix="serve-", suffix=".log", dir=workdir)[1])
        self._log = self.log_path.open("wb")
        preexec = _limit_nofile(nofile) if nofile is not None and os.name == "posix" else None
        self.proc = subprocess.Popen(
            [*KANSEI, *(["-" + "v" * verbose] if verbose else []), "serve", "--ws", f"{HOST}:0",
             *args],
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=self._log, preexec_fn=preexec,
            creationflags=_NEW_GROUP,
            env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})})
        self.said = self._wait_started(len([a for a in args if a in _DESCRIBED]) + 1)
        self.port = int(re.search(r":(\d+)/ws", self.said["listening"]).group(1))  # type: ignore[union-attr]
        self.osc_port = _port_of(self.said.get("osc in"))
        self.preview_port = _port_of(self.said.get("preview"))
        self.lines: list[dict[str, Any]] = []
        #: a hostile peer the server was pointed at (:class:`HostileVts`), if any
        self.peer: Any = None
        self.env = env or {}
        self.watcher: subprocess.Popen[str] | None = None
        self._peak = 0.0
        self._sampling = True
        self._sampler = threading.Thread(target=self._sample, daemon=True)
        self._sampler.start()
        if watch:
            self.watcher = subprocess.Popen(
                [sys.executable, str(Path(__file__).resolve()), "watch", str(self.port)],
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            threading.Thread(target=self._read_watcher, daemon=True).start()
            self.wait_for_frames(10.0)

    def _wait_started(self, keys: int) -> dict[str, str]:
        end = time.monotonic() + 90
        ready_by = time.monotonic() + 45  # a server whose model never says ready goes on
        said: dict[str, str] = {}
        while time.monotonic() < end:
            said = {}
            for line in self.log_path.read_text(errors="replace").splitlines():
                key, _, rest = line.removeprefix("kansei: ").partition(": ")
                said.setdefault(key, rest.strip())
            if "listening" in said and len(said) > keys and (
                    any(key.startswith("meaning model ready") for key in said)
                    or time.monotonic() > ready_by):
                # Measured once the model (and what loads with it) is in: an attack's memory
                # is what the attack adds, not the start-up's background load.
                return said
            if self.proc.poll() is not None:
                raise RuntimeError(f"serve exited at start: {self.log_text()[-500:]}")
            time.sleep(0.1)
        raise RuntimeError("serve did not start within 90 s")

    def _read_watcher(self) -> None:
        assert self.watcher is not None and self.watcher.stdout is not None
        for line in self.watcher.stdout:
            with contextlib.suppress(ValueError):
                self.lines.append(json.loads(line))

    def _sample(self) -> None:
        while self._sampling and self.proc.poll() is None:
            rss = _rss_mb(self.proc.pid)
            if rss is not None:
                self._peak = max(self._peak, rss)
            time.sleep(0.1)

    def wait_for_frames(self, seconds: float) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if any(line["frames"] for line in self.lines[-4:]):
                return True
            time.sleep(0.1)
        return False

    def rss(self) -> float | None:
        return _rss_mb(self.proc.pid)

    def reset_peak(self) -> None:
        self._peak = self.rss() or 0.0

    @property
    def peak(self) -> float:
        return self._peak

    def log_size(self) -> int:
        return self.log_path.stat().st_size

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace")

    def log_lines(self) -> int:
        return len(self.log_text().splitlines())

    def messages_between(self, kind: str, start: float, end: float) -> int:
        """``analysis`` or ``params`` messages the watcher got in ``[start, end]``."""
        return sum(line.get(kind, 0) for line in self.lines if start < line["t"] <= end)

    def frames_between(self, start: float, end: float) -> tuple[float, float, float, int]:
        """fps, worst 1-s fps, worst lag (ms) and bad messages seen in ``[start, end]``."""
        window = [line for line in self.lines if start < line["t"] <= end]
        if not window:
            return 0.0, 0.0, 0.0, 0
        frames = [line["frames"] for line in window]
        per = max(1, round(1.0 / _PERIOD))
        sums = [sum(frames[i:i + per]) for i in range(max(1, len(frames) - per + 1))]
        span = max(_PERIOD, end - start)
        return (sum(frames) / span, min(sums) * (per * _PERIOD) ** -1 if sums else 0.0,
                max(line["lag_ms"] for line in window), sum(line["bad"] for line in window))

    def alive(self) -> bool:
        if self.proc.poll() is not None:
            return False
        try:
            ws = RawWs(self.port, timeout=3.0)
        except OSError:
            return False
        try:
            end = time.monotonic() + 3.0
            while time.monotonic() < end:
                if any('"hello"' in m for m in ws.read_messages()):
                    return True
                time.sleep(0.05)
            return False
        finally:
            ws.close()

    def stop(self, timeout: float = 10.0) -> dict[str, Any]:
        """Ctrl-C it (:func:`interrupt`); how it ended (seconds, exit code, the stopped line)."""
        t0 = time.monotonic()
        interrupt(self.proc)
        try:
            code: int | None = self.proc.wait(timeout)
            seconds: float | None = round(time.monotonic() - t0, 2)
        except subprocess.TimeoutExpired:
            code, seconds = None, None
            self.proc.kill()
            self.proc.wait()
        self._finish()
        text = self.log_text()
        return {"exit": code, "stop_s": seconds, "stopped_line": "kansei: stopped" in text,
                "traceback": "Traceback" in text}

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._finish()

    def _finish(self) -> None:
        self._sampling = False
        if self.watcher is not None and self.watcher.poll() is None:
            self.watcher.kill()
            self.watcher.wait()
        self._log.close()


_DESCRIBED: Final = ("--osc-in", "--preview", "--record")


def _port_of(described: str | None) -> int | None:
    if described is None:
        return None
    match = re.search(r":(\d+)", described)
    return int(match.group(1)) if match else None


# -- attacks -----------------------------------------------------------------------------------
@dataclass
class Context:
    server: Server
    seconds: float
    workdir: Path
    stop: threading.Event = field(default_factory=threading.Event)


def _until(ctx: Context, seconds: float | None = None) -> Iterator[float]:
    """Yield the time left until the attack's end (or ``seconds``)."""
    end = time.monotonic() + (ctx.seconds if seconds is None else seconds)
    while (left := end - time.monotonic()) > 0 and not ctx.stop.is_set():
        yield left


def idle(ctx: Context) -> dict[str, Any]:
    """Nothing: the watcher's baseline on this machine, at this moment."""
    for _ in _until(ctx):
        time.sleep(0.1)
    return {}


def busy_analysis_viewers(ctx: Context) -> dict[str, Any]:
    """Not an attack: 200 viewers that read everything while one client sends a
    2,000-emoji text (about 0.15 s of analysis each) every 0.2 s — the analysis thread
    busy while the loop writes to many sockets."""
    viewers = raw_clients(ctx.server.port, 200, rcvbuf=None)
    sender = RawWs(ctx.server.port)
    n = 0
    last = 0.0
    for _ in _until(ctx):
        if time.monotonic() - last >= 0.2:
            last = time.monotonic()
            sender.queue_text(_text(_EMOJI[: 2000 - n % 7]))
            n += 1
        for viewer in (*viewers, sender):
            viewer.drain()
            viewer.protocol.events_received()
        time.sleep(0.02)
    for viewer in (*viewers, sender):
        viewer.close()
    return {"viewers": len(viewers), "texts": n}


def osc_negative_size(ctx: Context) -> dict[str, Any]:
    """One 20-byte OSC bundle whose element size is -8 (timetag 0: stepping back 8 bytes
    lands on a size of 0, which steps forward to the -8 again)."""
    assert ctx.server.osc_port is not None
    data = b"#bundle\x00" + bytes(8) + struct.pack(">i", -8)
    osc_send(ctx.server.osc_port, data)
    for _ in _until(ctx):
        time.sleep(0.1)
    return {"datagrams": 1, "bytes": len(data)}


def raw_clients(port: int, count: int, rcvbuf: int | None = 4096) -> list[RawWs]:
    out = []
    for _ in range(count):
        try:
            out.append(RawWs(port, rcvbuf=rcvbuf))
        except OSError:
            break
    return out


def ws_stalled_readers(ctx: Context) -> dict[str, Any]:
    """200 clients that never read while one sender posts 5 texts a second (for twice the
    attack time: long enough for the stalled ones to be found out)."""
    stalled = raw_clients(ctx.server.port, 200)
    sender = RawWs(ctx.server.port)
    n = 0
    for _ in _until(ctx, 2 * ctx.seconds):
        sender.queue_text(_text(f"so happy number {n} " + "joy " * 50))
        sender.read_messages()
        n += 1
        time.sleep(0.2)
    closed = closed_count([c.sock for c in stalled])
    for c in (*stalled, sender):
        c.close()
    return {"stalled": len(stalled), "texts": n, "stalled_closed_by_server": closed}


def ws_stalled_flooders(ctx: Context) -> dict[str, Any]:
    """200 clients that never read, each sending 2,000-emoji texts as fast as it can (for
    twice the attack time)."""
    flooders = raw_clients(ctx.server.port, 200)
    message = _text(_EMOJI)
    sent = 0
    for _ in _until(ctx, 2 * ctx.seconds):
        progress = False
        for c in flooders:
            if c.queue_text(message):
                sent += 1
                progress = True
        if not progress:
            time.sleep(_BLOCKED)
    closed = closed_count([c.sock for c in flooders])
    for c in flooders:
        c.close()
    return {"flooders": len(flooders), "messages_sent": sent, "closed_by_server": closed}


def _flood(ctx: Context, make: Callable[[int], str], clients: int = 1,
           pace: float = 0.0) -> dict[str, Any]:
    conns = raw_clients(ctx.server.port, clients, rcvbuf=None)
    sent = 0
    replies = 0
    for _ in _until(ctx):
        full = True
        for c in conns:
            if c.queue_text(make(sent)):
                sent += 1
                full = False
            replies += len(c.read_messages())
        if pace:
            time.sleep(pace)
        elif full:
            time.sleep(_BLOCKED)
    states = [c.drain() for c in conns]
    for c in conns:
        c.close()
    return {"messages_sent": sent, "replies_read": replies,
            "closed_by_server": sum(s != "open" for s in states)}


def ws_params_flood(ctx: Context) -> dict[str, Any]:
    """One client sending params changes as fast as it can."""
    return _flood(ctx, lambda i: json.dumps({"type": "params", "k": 8 + i % 5}))


def ws_text_flood(ctx: Context) -> dict[str, Any]:
    """One client sending texts as fast as it can."""
    words = ("happy", "sad", "angry", "scared", "surprised", "disgusted")
    return _flood(ctx, lambda i: _text(f"so {words[i % 6]} {i}"))


def ws_invalid_json_flood(ctx: Context) -> dict[str, Any]:
    """One client sending invalid JSON as fast as it can."""
    return _flood(ctx, lambda i: "{not json " + "x" * 200)


def ws_emoji_5x5(ctx: Context) -> dict[str, Any]:
    """Five clients, each 5 texts a second of 2,000 emoji (about 40 ms of analysis each)."""
    return _flood(ctx, lambda i: _text(_EMOJI[: 2000 - i % 7]), clients=5, pace=0.2)


def osc_new_port_flood(ctx: Context) -> dict[str, Any]:
    """OSC texts, each from a new source port, as fast as possible."""
    assert ctx.server.osc_port is not None
    sent = 0
    for _ in _until(ctx):
        osc_send(ctx.server.osc_port, osc_message("/kansei/text", f"so happy {sent}"))
        sent += 1
    return {"datagrams": sent}


def fd_exhaustion(ctx: Context) -> dict[str, Any]:
    """300 idle TCP connections to a server limited to 256 open files."""
    socks = []
    for _ in range(300):
        try:
            socks.append(socket.create_connection((HOST, ctx.server.port), 2))
        except OSError:
            break
    time.sleep(1.0)
    try:
        newcomer = RawWs(ctx.server.port, timeout=3.0)
        newcomer.close()
        new_client = "ok"
    except OSError as exc:
        new_client = f"failed ({type(exc).__name__})"
    for _ in _until(ctx, max(0.0, ctx.seconds - 1.0)):
        time.sleep(0.1)
    for sock in socks:
        sock.close()
    return {"idle_connections": len(socks), "new_client": new_client}


def mjpeg_stalled_viewers(ctx: Context) -> dict[str, Any]:
    """32 MJPEG viewers that never read; then a new viewer tries, at half time and at the
    end (the attack runs twice the attack time: long enough for the stalled ones to be
    found out)."""
    port = ctx.server.preview_port
    assert port is not None
    socks = []
    for _ in range(32):
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.connect((HOST, port))
        sock.sendall(b"GET /preview.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
        socks.append(sock)
    for _ in _until(ctx, ctx.seconds):
        time.sleep(0.1)
    early = mjpeg_viewer_ok(port)
    for _ in _until(ctx, ctx.seconds):
        time.sleep(0.1)
    late = mjpeg_viewer_ok(port)
    closed = closed_count(socks)
    for sock in socks:
        sock.close()
    return {"stalled": len(socks), "new_viewer_early": early, "new_viewer_late": late,
            "stalled_closed_by_server": closed}


def mjpeg_slowloris(ctx: Context) -> dict[str, Any]:
    """500 connections to the preview port sending a request a byte a second."""
    port = ctx.server.preview_port
    assert port is not None
    socks = []
    for _ in range(500):
        try:
            sock = socket.create_connection((HOST, port), 2)
            sock.sendall(b"GET /preview.mjpg HTTP/1.1\r\nX-a: ")
            socks.append(sock)
        except OSError:
            break
    viewer = "not tried"
    last = time.monotonic()
    for left in _until(ctx):
        if time.monotonic() - last >= 1.0:
            last = time.monotonic()
            for sock in socks:
                with contextlib.suppress(OSError):
                    sock.send(b"a")
        if viewer == "not tried" and left < ctx.seconds / 2:
            viewer = mjpeg_viewer_ok(port)
        time.sleep(0.05)
    closed = closed_count(socks)
    for sock in socks:
        sock.close()
    return {"connections": len(socks), "new_viewer": viewer,
            "held_at_end": len(socks) - closed}


def ws_params_huge(ctx: Context) -> dict[str, Any]:
    """params k = 1e308, then k = 1e300 with alpha = 1.0000000000000002, then a text."""
    ws = RawWs(ctx.server.port)
    replies = []
    for change in ({"k": 1e308}, {"k": 1e300, "alpha": 1.0000000000000002}):
        ws.queue_text(json.dumps({"type": "params", **change}))
        replies += [r.get("error", r["type"]) for r in expect_reply(ws)]
    ws.queue_text(_text("so happy and joyful"))
    bad = 0
    for _ in _until(ctx):
        for raw in ws.read_messages():
            try:
                json.loads(raw, parse_constant=_reject_constant)
            except ValueError:
                bad += 1
        time.sleep(0.05)
    ws.queue_text(json.dumps({"type": "params", "k": 10.0, "alpha": 18.0}))
    time.sleep(0.3)
    ws.close()
    return {"replies": replies, "non_json_messages": bad}


def ws_huge_int(ctx: Context) -> dict[str, Any]:
    """A 4,000-digit integer as intensity, k and alpha."""
    digits = "9" * 4000
    out = {}
    for key, body in (("intensity", f'{{"type":"text","text":"hi","intensity":{digits}}}'),
                      ("k", f'{{"type":"params","k":{digits}}}'),
                      ("alpha", f'{{"type":"params","alpha":{digits}}}')):
        ws = RawWs(ctx.server.port)
        ws.queue_text(body)
        reply = expect_reply(ws)
        out[key] = reply[0].get("error") or f"closed {reply[0].get('code')}" if reply else None
        ws.close()
    for _ in _until(ctx, max(0.0, ctx.seconds - 2)):
        time.sleep(0.1)
    return {"replies": out}


def deep_bundle(depth: int) -> bytes:
    data = osc_message("/kansei/text", "deep")
    for _ in range(depth):
        data = b"#bundle\x00" + struct.pack(">Q", 1) + struct.pack(">i", len(data)) + data
    return data


def osc_deep_bundle(ctx: Context) -> dict[str, Any]:
    """OSC bundles nested 2,500 deep, 5 a second."""
    assert ctx.server.osc_port is not None
    data = deep_bundle(2500)
    sent = 0
    for _ in _until(ctx):
        osc_send(ctx.server.osc_port, data)
        sent += 1
        time.sleep(0.2)
    return {"datagrams": sent, "bytes": len(data)}


# -- issue 19: peers we connect to, credentials, origins, slow viewers ---------------------------
class HostileVts:
    """A misbehaving stand-in VTube Studio (:mod:`streamer.bench.vts_standin` ``--mode``) in
    its own process; counts what it printed."""

    def __init__(self, mode: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "streamer.bench.vts_standin", "--mode", mode],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        self.url = f"ws://{HOST}:{self.proc.stdout.readline().split()[1]}"
        self.counts: dict[str, int] = {}
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            word, _, number = line.strip().partition(" ")
            self.counts[word] = int(number) if number else self.counts.get(word, 0) + 1

    def close(self) -> None:
        with contextlib.suppress(OSError):
            assert self.proc.stdin is not None
            self.proc.stdin.close()
        try:
            self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def _log_lines(ctx: Context, since: int, needle: str = "") -> int:
    text = ctx.server.log_text().encode()[since:].decode(errors="replace")
    return sum(1 for line in text.splitlines() if needle in line)


def vts_tokens_refused(ctx: Context) -> dict[str, Any]:
    """A VTube Studio that grants every token and refuses every one (row 19.4)."""
    peer: HostileVts = ctx.server.peer
    log0 = ctx.server.log_size()
    for _ in _until(ctx):
        time.sleep(0.1)
    token = Path(ctx.server.env["KANSEI_CONFIG_DIR"]) / "vts-token.secret"
    return {"token_requests": peer.counts.get("token", 0),
            "auth_requests": peer.counts.get("auth", 0),
            "connections": peer.counts.get("connection", 0),
            "token_file_kept": token.exists(), "log_lines": _log_lines(ctx, log0),
            "gave_up_line": _log_lines(ctx, 0, "tokens in a row")}


def vts_event_flood(ctx: Context) -> dict[str, Any]:
    """A VTube Studio sending ~100-byte events as fast as the connection takes them
    (row 19.5)."""
    peer: HostileVts = ctx.server.peer
    log0 = ctx.server.log_size()
    for _ in _until(ctx):
        time.sleep(0.1)
    return {"events_sent": peer.counts.get("flood", 0),
            "connections": peer.counts.get("connection", 0),
            "log_lines": _log_lines(ctx, log0)}


def vts_huge_message(ctx: Context) -> dict[str, Any]:
    """A VTube Studio answering with one 50 MB message, on every connection (row 19.12)."""
    peer: HostileVts = ctx.server.peer
    log0 = ctx.server.log_size()
    for _ in _until(ctx):
        time.sleep(0.1)
    return {"connections": peer.counts.get("connection", 0),
            "log_lines": _log_lines(ctx, log0),
            "dropped_lines": _log_lines(ctx, log0, "over 1024 kB")}


def remote_token_secrecy(ctx: Context) -> dict[str, Any]:
    """``--allow-remote -vv`` (row 19.7): where the token is, and whether it leaks through
    stderr, the command line or the access log while clients present it."""
    kept = Path(ctx.server.env["KANSEI_CONFIG_DIR"]) / "remote-token.secret"
    token = kept.read_text(encoding="utf-8").strip()
    statuses = []
    for _ in _until(ctx):
        with contextlib.suppress(OSError):
            ws = RawWs(ctx.server.port, path=f"/ws?token={token}", timeout=3.0)
            ws.close()
        statuses.append(http_get(ctx.server.port, f"/?token={token}"))
        time.sleep(0.2)
    cmdline = _PROC / str(ctx.server.proc.pid) / "cmdline"
    text = ctx.server.log_text()
    return {"token_bytes": len(token.encode()), "requests": len(statuses),
            "said_where": str(kept) in text, "token_in_log": token in text,
            "token_in_cmdline": token in cmdline.read_text(errors="replace")
            if cmdline.exists() else None,
            "access_log_redacted": "token=***" in text}


def _upgrade(address: str, port: int, headers: str) -> str:
    """The status line of a WebSocket upgrade to ``address`` with ``headers``."""
    try:
        with socket.create_connection((address, port), 3) as sock:
            sock.settimeout(3)
            sock.sendall(f"GET /ws HTTP/1.1\r\nHost: {address}:{port}\r\n{headers}"
                         "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: "
                         "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
                         .encode())
            return sock.recv(200).split(b"\r\n", 1)[0].decode(errors="replace")
    except OSError as exc:
        return f"failed ({type(exc).__name__})"


def origin_every_address(ctx: Context) -> dict[str, Any]:
    """A server on 0.0.0.0 (row 19.8), reached at 127.0.0.1 and at 127.0.0.2 (standing in for
    the LAN address) with the Origin a viewer page loaded from there sends; and a rebinding
    name."""
    port = ctx.server.port
    out = {}
    for _ in _until(ctx):
        out = {"origin_127.0.0.1": _upgrade("127.0.0.1", port,
                                            f"Origin: http://127.0.0.1:{port}\r\n"),
               "origin_lan_like": _upgrade("127.0.0.2", port,
                                           f"Origin: http://127.0.0.2:{port}\r\n"),
               "origin_rebound_name": _upgrade("127.0.0.2", port,
                                               f"Origin: http://rebound.example:{port}\r\n")}
        time.sleep(0.5)
    return out


def ws_two_origins(ctx: Context) -> dict[str, Any]:
    """Handshakes with two Origin headers, ten a second (row 19.12)."""
    port = ctx.server.port
    statuses: dict[str, int] = {}
    for _ in _until(ctx):
        own = f"http://127.0.0.1:{port}"
        status = _upgrade(HOST, port, f"Origin: {own}\r\nOrigin: https://evil.example\r\n")
        statuses[status] = statuses.get(status, 0) + 1
        time.sleep(0.1)
    return {"statuses": statuses}


def ws_half_open(ctx: Context) -> dict[str, Any]:
    """Connection exhaustion (row 19.12): 1,500 connections to the WebSocket port that send
    nothing, and 100 more a second for the whole attack; a newcomer at half time."""
    socks: list[socket.socket] = []

    def open_some(n: int) -> None:
        for _ in range(n):
            try:
                socks.append(socket.create_connection((HOST, ctx.server.port), 2))
            except OSError:
                return

    open_some(1500)
    newcomer = "not tried"
    last = time.monotonic()
    for left in _until(ctx):
        if time.monotonic() - last >= 0.1:
            last = time.monotonic()
            open_some(10)
        if newcomer == "not tried" and left < ctx.seconds / 2:
            try:
                RawWs(ctx.server.port, timeout=3.0).close()
                newcomer = "ok"
            except OSError as exc:
                newcomer = f"failed ({type(exc).__name__})"
        time.sleep(0.01)
    closed = closed_count(socks)
    for sock in socks:
        sock.close()
    return {"connections": len(socks), "closed_by_server": closed, "newcomer": newcomer}


class _SlowViewer(threading.Thread):
    """An MJPEG viewer reading ``rate`` bytes a second until it is cut off."""

    def __init__(self, port: int, rate: int, stop: threading.Event) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.connect((HOST, port))
        self.sock.sendall(b"GET /preview.mjpg HTTP/1.1\r\nHost: x\r\n\r\n")
        self.sock.settimeout(0.5)
        self.rate = rate
        self.stop = stop
        self.cut = False
        self.start()

    def run(self) -> None:
        while not self.stop.is_set():
            try:
                if not self.sock.recv(max(1, self.rate // 10)):
                    self.cut = True
                    return
            except TimeoutError:
                continue
            except OSError:
                self.cut = True
                return
            time.sleep(0.1)


def mjpeg_slow_viewers(ctx: Context) -> dict[str, Any]:
    """32 MJPEG viewers each reading 24 KB/s (row 19.10); a new viewer tries at the attack
    time and at twice it."""
    port = ctx.server.preview_port
    assert port is not None
    done = threading.Event()
    viewers = [_SlowViewer(port, 24_000, done) for _ in range(32)]
    for _ in _until(ctx, ctx.seconds):
        time.sleep(0.1)
    early = mjpeg_viewer_ok(port)
    for _ in _until(ctx, ctx.seconds):
        time.sleep(0.1)
    late = mjpeg_viewer_ok(port)
    done.set()
    cut_off = sum(v.cut for v in viewers)
    for viewer in viewers:
        viewer.join(2)
        viewer.sock.close()
    return {"slow": len(viewers), "cut_by_server": cut_off, "new_viewer_early": early,
            "new_viewer_late": late}


def http_bad_paths(ctx: Context) -> dict[str, Any]:
    """HTTP paths that are not files: a NUL byte, a 300-character segment, a traversal."""
    paths = {"/%00": "/%00", "long_segment": "/" + "a" * 300,
             "traversal": "/%2e%2e/%2e%2e/etc/passwd", "index": "/"}
    out = {name: http_get(ctx.server.port, path) for name, path in paths.items()}
    for _ in _until(ctx, max(0.0, ctx.seconds - 2)):
        time.sleep(0.1)
    return {"status": out}


def record_disk_full(ctx: Context) -> dict[str, Any]:
    """Recording onto a 64 KiB file system: it fills up in about three seconds."""
    for _ in _until(ctx):
        time.sleep(0.1)
    return {}


def fps_tiny(ctx: Context) -> dict[str, Any]:
    return {}


# -- issue 19 (engine rows) ---------------------------------------------------------------------
#: Source addresses of the many-hosts OSC flood: 127.0.0.2-21 (all loopback on Linux and
#: Windows; macOS has 127.0.0.1 only, and the row says how many it could use).
_OSC_HOSTS: Final = tuple(f"127.0.0.{i}" for i in range(2, 22))


def _rate_log(ctx: Context, lines0: int, t0: float) -> dict[str, Any]:
    """The log lines the row wrote, and per minute of it."""
    lines = ctx.server.log_lines() - lines0
    minutes = max(1e-9, (time.monotonic() - t0) / 60.0)
    return {"log_lines": lines, "log_lines_per_min": round(lines / minutes, 1)}


def osc_many_hosts(ctx: Context) -> dict[str, Any]:
    """OSC texts from 20 loopback source addresses, 150 datagrams a second each (over the
    shared OSC budget), then as long again of quiet: the flood rule's idle sweep forgets the
    senders meanwhile (the KeyError of issue 19, row 1, came at that point)."""
    assert ctx.server.osc_port is not None
    lines0, t0 = ctx.server.log_lines(), time.monotonic()
    socks = []
    for host in _OSC_HOSTS:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((host, 0))
        except OSError:
            sock.close()
            continue
        socks.append(sock)
    sent = 0
    tick = 1.0 / 150
    next_t = time.monotonic()
    for _ in _until(ctx, ctx.seconds / 2):
        for n, sock in enumerate(socks):
            with contextlib.suppress(OSError):
                sock.sendto(osc_message("/kansei/text", f"so happy {n} {sent}"),
                            (HOST, ctx.server.osc_port))
                sent += 1
        next_t += tick
        time.sleep(max(0.0, next_t - time.monotonic()))
    for sock in socks:
        sock.close()
    for _ in _until(ctx, ctx.seconds / 2 + 4.5):  # past a sweep (every 256 frames)
        time.sleep(0.1)
    return {"hosts": len(socks), "datagrams": sent, **_rate_log(ctx, lines0, t0)}


def huge_rig(count: int, inputs: int = 1) -> str:
    """A rig file of ``count`` parameters, each driven by ``inputs`` sources."""
    from streamer.rigs import known_sources

    sources = known_sources()
    entries = []
    for i in range(count):
        driven = ", ".join(f'"{sources[(i + k) % len(sources)]}" = 0.5' for k in range(inputs))
        entries.append(f'[parameters.P{i}]\ninputs = {{ {driven} }}\n')
    return "".join(entries)


def rig_params_huge(ctx: Context) -> dict[str, Any]:
    """Rig files of 20,000 parameters for ``--vmc-shapes`` and ``--vrchat-map``."""
    path = ctx.workdir / "huge-rig.toml"
    path.write_text(huge_rig(20_000))
    out = {}
    for name, flags in (("vmc_shapes", ["--vmc", f"{HOST}:39539", "--vmc-shapes"]),
                        ("vrchat_map", ["--vrchat", f"{HOST}:9000", "--vrchat-map"])):
        result = run_cli(["serve", "--ws", f"{HOST}:0", *flags, str(path)], ctx.workdir,
                         timeout=20)
        out[name] = {k: result[k] for k in ("exit", "traceback", "last_line", "seconds")}
    return out


def rig_largest_fps120(ctx: Context) -> dict[str, Any]:
    """The largest rig allowed (1,024 parameters of 4 inputs each) on VMC at ``--fps 120``
    (the server of this row): the frame loop overruns, and still yields to clients and to
    Ctrl-C."""
    lines0, t0 = ctx.server.log_lines(), time.monotonic()
    handshakes: list[float | None] = []
    for _ in _until(ctx):
        start = time.monotonic()
        ok = ctx.server.alive()  # a new client's handshake and hello
        handshakes.append(round(time.monotonic() - start, 3) if ok else None)
        time.sleep(0.5)
    return {"handshakes": len(handshakes), "failed": handshakes.count(None),
            "slowest_hello_s": max((h for h in handshakes if h is not None), default=None),
            **_rate_log(ctx, lines0, t0)}


def _stdin_write(ctx: Context, chunks: Iterator[bytes]) -> int:
    pipe = ctx.server.proc.stdin
    assert pipe is not None
    written = 0
    for chunk in chunks:
        if ctx.stop.is_set():
            break
        try:
            pipe.write(chunk)
        except (BrokenPipeError, OSError):
            break
        written += len(chunk)
    with contextlib.suppress(BrokenPipeError, OSError):
        pipe.flush()
    return written


def stdin_overlong_lines(ctx: Context, lines: int = 20_000) -> dict[str, Any]:
    """``lines`` lines of 10,001 characters (one over the text limit) on standard input."""
    lines0, t0 = ctx.server.log_lines(), time.monotonic()
    line = b"x" * 10_001 + b"\n"
    written = _stdin_write(ctx, (line * 100 for _ in range(lines // 100)))
    _stdin_write(ctx, iter([b"so happy after the flood\n"]))
    for _ in _until(ctx, max(1.0, ctx.seconds - (time.monotonic() - t0))):
        time.sleep(0.1)
    return {"lines": written // len(line), "mb": round(written / 2**20, 1),
            **_rate_log(ctx, lines0, t0)}


def stdin_huge_line(ctx: Context, mb: int = 300) -> dict[str, Any]:
    """One line of ``mb`` MB on standard input, then a short one."""
    lines0, t0 = ctx.server.log_lines(), time.monotonic()
    block = b"y" * 2**20
    written = _stdin_write(ctx, (block for _ in range(mb)))
    _stdin_write(ctx, iter([b"\nso happy after the huge line\n"]))
    for _ in _until(ctx, max(1.0, ctx.seconds - (time.monotonic() - t0))):
        time.sleep(0.1)
    return {"mb": round(written / 2**20, 1), **_rate_log(ctx, lines0, t0)}


def weights_1e308(ctx: Context) -> dict[str, Any]:
    """A chat lexicon weight and a rig weight of 1e308."""
    lexicon = ctx.workdir / "lexicon-1e308.toml"
    lexicon.write_text('[KEKW]\nwords = ["laugh"]\nweight = 1e308\n')
    rig = ctx.workdir / "rig-1e308.toml"
    rig.write_text('[rig]\nextends = "vrchat"\n[parameters."Kansei/Happiness"]\n'
                   'inputs = { happiness = 1e308 }\n')
    out = {}
    for name, args in (("lexicon_au", ["au", "--lexicon", str(lexicon), "KEKW"]),
                       ("lexicon_serve", ["serve", "--ws", f"{HOST}:0", "--lexicon",
                                          str(lexicon)]),
                       ("rig_vrchat", ["serve", "--ws", f"{HOST}:0", "--vrchat",
                                       f"{HOST}:9000", "--vrchat-map", str(rig)])):
        result = run_cli(args, ctx.workdir, timeout=30)
        out[name] = {k: result[k] for k in ("exit", "traceback", "last_line")}
    return out


def cache_crafted(ctx: Context) -> dict[str, Any]:
    """Space cache entries whose arrays say impossible things (column indices past the
    matrix, row offsets running backwards, a NaN) with their checksums fixed up, loaded
    in-process with a tiny space: rebuilt, or a traceback?"""
    import zlib

    import numpy as np

    from streamer.meaning import cache
    from streamer.meaning.space import build_space

    def builder() -> Any:
        space = build_space(np.array([[1, 1, 0], [1, 0, 1], [0, 0, 1]], float),
                            ["a", "b", "c"], ["x", "y", "z"])
        return cache.BuiltSpace(space)

    def crafted(name: str, change: Callable[[Any], Any]) -> Callable[[Path], None]:
        def write(entry: Path) -> None:
            array = change(np.load(entry / f"{name}.npy"))
            np.save(entry / f"{name}.npy", array, allow_pickle=False)
            meta = json.loads((entry / "meta.json").read_text())
            meta["arrays"][name]["crc32"] = zlib.crc32(np.ascontiguousarray(array).data)
            (entry / "meta.json").write_text(json.dumps(meta))
        return write

    def at(array: Any, index: int, value: Any) -> Any:
        out = array.copy()
        out[index] = value
        return out

    corruptions = {
        "index_past_columns": crafted("m_indices", lambda a: at(a, 0, 1000)),
        "index_negative": crafted("m_indices", lambda a: at(a, 0, -5)),
        "offsets_backwards": crafted("m_indptr", lambda a: at(a, 1, a[-1])),
        "value_nan": crafted("m_data", lambda a: at(a, 0, np.nan)),
    }
    out = {}
    for name, corrupt in corruptions.items():
        root = ctx.workdir / f"cache-{name}"
        cache.load_or_build("t", {"n": 1}, builder, root=root)
        corrupt(cache.entry_path("t", {"n": 1}, root))
        try:
            loaded = cache.load_or_build("t", {"n": 1}, builder, root=root)
            for row in range(loaded.space.matrix.shape[0]):
                loaded.space.matrix.dense_row(row)
            out[name] = "rebuilt" if loaded.built else "loaded"
        except Exception as exc:
            out[name] = f"{type(exc).__name__}"
        shutil.rmtree(root, ignore_errors=True)
    return out


def spoken_speakers(ctx: Context, speakers: int = 50, chars: int = 10_000,
                    speak: bool = True) -> dict[str, Any]:
    """``speakers`` clients, each sending a ``chars``-character spoken text a second
    (``speak=False``: the same texts unspoken, to tell the mouth's cost from the analysis')."""
    lines0, t0 = ctx.server.log_lines(), time.monotonic()
    conns = raw_clients(ctx.server.port, speakers, rcvbuf=None)
    words = ("happy", "wonderful", "stream", "tonight", "amazing", "really", "thanks",
             "everyone", "for", "coming")
    sent = 0
    last = 0.0
    for _ in _until(ctx):
        if time.monotonic() - last >= 1.0:
            last = time.monotonic()
            for n, c in enumerate(conns):
                text = " ".join(words[(n + k) % len(words)] for k in range(chars // 6))
                if c.queue_text(json.dumps({"type": "text", "text": text[:chars],
                                            "speak": speak})):
                    sent += 1
        for c in conns:
            c.read_messages()
        time.sleep(0.05)
    for c in conns:
        c.close()
    return {"speakers": len(conns), "texts": sent, **_rate_log(ctx, lines0, t0)}

def irc_hostile(ctx: Context) -> dict[str, Any]:
    """The IRC server the chat input reads (a :class:`~streamer.bench.chat_server.HostileServer`
    on loopback, one per row) turns hostile for the attack: it floods ``PING`` and never
    reads our ``PONG`` s, floods chat lines, lines of 1,200 tags or
    ``USERNOTICE``/``CLEARCHAT``/``NOTICE`` spam as fast as it can, or says ``RECONNECT`` on
    every connection."""
    peer = ctx.server.peer
    lines0, sent0, conns0 = ctx.server.log_lines(), peer.sent_lines, peer.connections
    t0 = time.monotonic()
    peer.hold = False
    for _ in _until(ctx):
        time.sleep(0.1)
    return {"server_lines_sent": peer.sent_lines - sent0,
            "connections": peer.connections - conns0,
            "seconds": round(time.monotonic() - t0, 1),
            "log_lines": ctx.server.log_lines() - lines0}


ServerKind = str


@dataclass(frozen=True)
class Attack:
    name: str
    run: Callable[[Context], dict[str, Any]]
    #: "main" (the shared server), "lowfd", "diskfull", "tinyfps", or "offline"
    server: ServerKind = "main"


def run_cli(args: list[str], workdir: Path, timeout: float = 30.0,
             env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``kansei ARGS``: exit code, whether it printed a traceback, its last line, peak
    memory (Unix)."""
    t0 = time.monotonic()
    proc = subprocess.Popen([*KANSEI, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, cwd=workdir, creationflags=_NEW_GROUP,
                            env={**os.environ, **(env or {})})
    timer = threading.Timer(timeout, interrupt, (proc,))
    timer.start()
    assert proc.stderr is not None
    err = proc.stderr.read().decode(errors="replace")
    peak_mb: float | None = None
    if hasattr(os, "wait4"):
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        # ru_maxrss is in KiB on Linux, in bytes on macOS.
        peak_mb = round(usage.ru_maxrss / (2**20 if sys.platform == "darwin" else 1024), 1)
    else:  # pragma: no cover
        proc.wait()
    timer.cancel()
    lines = [line for line in err.splitlines() if line.strip()]
    # Long enough for a one-line error that names a file in a deep temporary folder.
    return {"exit": proc.returncode, "traceback": "Traceback" in err,
            "last_line": lines[-1][:400] if lines else "", "peak_mb": peak_mb,
            "seconds": round(time.monotonic() - t0, 2)}


def header_line(**over: Any) -> dict[str, Any]:
    from streamer.vocab import AU_NAMES, EMOTIONS

    header: dict[str, Any] = {
        "type": "header", "format": "kansei-recording", "version": 2, "fps": 60,
        "au_names": list(AU_NAMES), "emotions": list(EMOTIONS),
        "head_axes": ["yaw", "pitch", "roll"], "gaze_axes": ["yaw", "pitch"],
        "visemes": ["A", "I", "U", "E", "O"], "params": {}, "animation": {}}
    header.update(over)
    return header


def frame_line(seq: int, au: float = 0.1, **over: Any) -> dict[str, Any]:
    from streamer.vocab import AU_NAMES, EMOTIONS

    frame: dict[str, Any] = {
        "type": "frame", "seq": seq, "t": round(seq / 60, 6), "event": 0,
        "au": [au] * len(AU_NAMES), "emotions": [0.0] * len(EMOTIONS),
        "head": [0.0, 0.0, 0.0], "gaze": [0.0, 0.0], "visemes": [0.0] * 5}
    frame.update(over)
    return frame


def _event(analysis: Any) -> dict[str, Any]:
    return {"type": "event", "id": 1, "t": 0.02, "text": "x", "intensity": None,
            "source": "ws", "user": "", "speak": False, "duration": None, "meta": {},
            "analysis": analysis}


def corrupt_recordings() -> dict[str, list[str]]:
    deep = "[" * 3000 + "]" * 3000
    frames = [json.dumps(frame_line(i)) for i in range(3)]
    head = json.dumps(header_line())
    return {
        "int_5000_digits": [head, frames[0].replace('"seq": 0', '"seq": ' + "9" * 5000)],
        "deep_nesting": [head, frames[0], json.dumps(_event(None)).replace("null", deep)],
        "analysis_not_object": [head, *frames, json.dumps(_event("oops"))],
        "header_params_list": [json.dumps(header_line(params=[1, 2])), *frames],
        "header_animation_str": [json.dumps(header_line(animation="fast")), *frames],
        "au_1e308": [head, json.dumps(frame_line(0, au=1e308))],
        "au_minus_5": [head, json.dumps(frame_line(0, au=-5.0))],
        "fps_nan": [json.dumps(header_line()).replace('"fps": 60', '"fps": NaN'), *frames],
        "fps_zero": [json.dumps(header_line(fps=0)), *frames],
    }


def replay_corrupt(ctx: Context) -> dict[str, Any]:
    """Each corrupt recording into ``kansei replay``: exit code, traceback?"""
    out = {}
    for name, lines in corrupt_recordings().items():
        path = ctx.workdir / f"{name}.jsonl"
        path.write_text("\n".join(lines) + "\n")
        result = run_cli(["replay", str(path), "--ws", f"{HOST}:0", "--speed", "100"],
                          ctx.workdir, timeout=15)
        out[name] = {k: result[k] for k in ("exit", "traceback", "last_line")}
    return out


def replay_large(ctx: Context) -> dict[str, Any]:
    """A large valid recording (about 60 MB) replayed at 2,000x: peak memory."""
    path = ctx.workdir / "large.jsonl"
    count = 20_000 if ctx.seconds < 4 else 200_000
    template = json.dumps(frame_line(0, au=0.123456))
    with path.open("w") as fh:
        fh.write(json.dumps(header_line()) + "\n")
        for i in range(count):
            fh.write(template.replace('"seq": 0', f'"seq": {i}', 1)
                     .replace('"t": 0.0', f'"t": {i / 60:.6f}', 1) + "\n")
    size_mb = path.stat().st_size / 2**20
    result = run_cli(["replay", str(path), "--ws", f"{HOST}:0", "--speed", "2000"],
                      ctx.workdir, timeout=120)
    path.unlink()
    return {"file_mb": round(size_mb, 1), **result}


def _toml_run(ctx: Context, name: str, text: str) -> dict[str, Any]:
    path = ctx.workdir / f"{name}.toml"
    path.write_text(text)
    # It either refuses the file at once, or starts: then the timer's SIGINT stops it.
    result = run_cli(["serve", "--config", str(path), "--ws", f"{HOST}:0"], ctx.workdir,
                      timeout=20)
    return {k: result[k] for k in ("exit", "traceback", "last_line", "seconds")}


def toml_synthesis_huge(ctx: Context) -> dict[str, Any]:
    """``[synthesis] k = 1e308`` in the config file."""
    return _toml_run(ctx, "huge", "[synthesis]\nk = 1e308\n")


def toml_deep(ctx: Context) -> dict[str, Any]:
    """A config value nested 3,000 deep."""
    return _toml_run(ctx, "deep", "x = " + "[" * 3000 + "]" * 3000 + "\n")


def cache_corrupt(ctx: Context) -> dict[str, Any]:
    """Corrupt entries of the space cache, loaded in-process with a tiny space: does
    ``load_or_build`` rebuild, or raise?"""
    import numpy as np

    from streamer.meaning import cache
    from streamer.meaning.space import build_space

    def builder() -> Any:
        space = build_space(np.array([[1, 1, 0], [1, 0, 1], [0, 0, 1]], float),
                            ["a", "b", "c"], ["x", "y", "z"])
        return cache.BuiltSpace(space, extras={"blob": np.arange(5, dtype=np.int64)})

    def meta_is(value: str) -> Callable[[Path], None]:
        def write(entry: Path) -> None:
            (entry / "meta.json").write_text(value)
        return write

    def unknown_extra(entry: Path) -> None:
        meta = json.loads((entry / "meta.json").read_text())
        meta["extras"].append("ghost")
        (entry / "meta.json").write_text(json.dumps(meta))

    def huge_npy(entry: Path) -> None:
        path = entry / "basis.npy"
        data = path.read_bytes()
        header = "{'descr': '<f8', 'fortran_order': False, 'shape': (100000000000,), }"
        blob = b"\x93NUMPY\x01\x00" + struct.pack("<H", 118) + header.ljust(117).encode() + b"\n"
        path.write_bytes(blob + data[128:])

    corruptions: dict[str, Callable[[Path], None]] = {
        "meta_null": meta_is("null"), "meta_list": meta_is("[]"),
        "meta_deep": meta_is("[" * 100_000 + "]" * 100_000),
        "npy_745_gib": huge_npy, "unknown_extra": unknown_extra,
        "arrays_not_object": meta_is('{"format": 1, "arrays": 5}'),
    }
    out = {}
    for name, corrupt in corruptions.items():
        root = ctx.workdir / f"cache-{name}"
        cache.load_or_build("t", {"n": 1}, builder, root=root)
        corrupt(cache.entry_path("t", {"n": 1}, root))
        try:
            loaded = cache.load_or_build("t", {"n": 1}, builder, root=root)
            out[name] = "rebuilt" if loaded.built else "loaded"
        except (Exception, RecursionError, MemoryError) as exc:
            out[name] = f"{type(exc).__name__}"
        shutil.rmtree(root, ignore_errors=True)
    return out


ATTACKS: Final[tuple[Attack, ...]] = (
    Attack("0 idle", idle),
    Attack("1 osc_negative_size", osc_negative_size),
    Attack("2a ws_stalled_readers", ws_stalled_readers),
    Attack("2b ws_stalled_flooders", ws_stalled_flooders),
    Attack("3 ws_params_flood", ws_params_flood),
    Attack("4a ws_text_flood", ws_text_flood),
    Attack("4b ws_invalid_json_flood", ws_invalid_json_flood),
    Attack("4c ws_emoji_5x5", ws_emoji_5x5),
    Attack("4d osc_new_port_flood", osc_new_port_flood),
    Attack("4e busy_analysis_viewers", busy_analysis_viewers),
    Attack("5 fd_exhaustion", fd_exhaustion, "lowfd"),
    Attack("6a mjpeg_stalled_viewers", mjpeg_stalled_viewers),
    Attack("6b mjpeg_slowloris", mjpeg_slowloris),
    Attack("7a ws_params_huge", ws_params_huge),
    Attack("7b toml_synthesis_huge", toml_synthesis_huge, "offline"),
    Attack("8 ws_huge_int", ws_huge_int),
    Attack("9 osc_deep_bundle", osc_deep_bundle),
    Attack("10 http_bad_paths", http_bad_paths),
    Attack("11 record_disk_full", record_disk_full, "diskfull"),
    Attack("12 fps_tiny", fps_tiny, "tinyfps"),
    Attack("13a replay_corrupt", replay_corrupt, "offline"),
    Attack("13b replay_large", replay_large, "offline"),
    Attack("14 cache_corrupt", cache_corrupt, "offline"),
    Attack("15 toml_deep", toml_deep, "offline"),
    # issue 19, the engine's rows
    Attack("19.1 osc_many_hosts", osc_many_hosts),
    Attack("19.3a rig_params_huge", rig_params_huge, "offline"),
    Attack("19.3b rig_largest_fps120", rig_largest_fps120, "bigrig"),
    Attack("19.6a stdin_overlong_lines", stdin_overlong_lines, "stdin"),
    Attack("19.6b stdin_huge_line", stdin_huge_line, "stdin"),
    Attack("19.11 weights_1e308", weights_1e308, "offline"),
    Attack("19.12a cache_crafted", cache_crafted, "offline"),
    Attack("19.12b spoken_speakers", spoken_speakers),
    # issue 19, the VTS and server rows
    Attack("19.4 vts_tokens_refused", vts_tokens_refused, "vts-reject"),
    # the baseline of 19.5: a server with the VTS plugin beside a VTube Studio that behaves
    Attack("19.5a vts_answering", idle, "vts-answer"),
    Attack("19.5 vts_event_flood", vts_event_flood, "vts-flood"),
    Attack("19.7 remote_token_secrecy", remote_token_secrecy, "remote"),
    Attack("19.8 origin_every_address", origin_every_address, "wildcard"),
    Attack("19.10 mjpeg_slow_viewers", mjpeg_slow_viewers),
    Attack("19.12c vts_huge_message", vts_huge_message, "vts-huge"),
    Attack("19.12d ws_two_origins", ws_two_origins),
    Attack("19.12e ws_half_open", ws_half_open),
    # issue 19, the chat rows
    Attack("19.2 irc_ping_flood", irc_hostile, "irc:ping"),
    Attack("19.9a irc_line_flood", irc_hostile, "irc:lines"),
    Attack("19.9b irc_tag_flood", irc_hostile, "irc:tags"),
    Attack("19.9c irc_notice_flood", irc_hostile, "irc:notices"),
    Attack("19.9d irc_reconnect_loop", irc_hostile, "irc:reconnect"),
)


# -- the battery -------------------------------------------------------------------------------
def _live(server: Server, attack: Attack, seconds: float, workdir: Path) -> dict[str, Any]:
    ctx = Context(server, seconds, workdir)
    server.reset_peak()
    rss0 = server.rss()
    cpu0 = _cpu_seconds(server.proc.pid)
    log0 = server.log_size()
    t0 = time.monotonic()
    result: dict[str, Any] = {}
    box: dict[str, Any] = {}

    def body() -> None:
        try:
            box["result"] = attack.run(ctx)
        except Exception as exc:  # an attack that fails is a figure too
            box["result"] = {"attack_error": f"{type(exc).__name__}: {exc}"[:200]}

    thread = threading.Thread(target=body, daemon=True)
    thread.start()
    thread.join(seconds + 60)
    ctx.stop.set()
    thread.join(10)
    t1 = time.monotonic()
    cpu1 = _cpu_seconds(server.proc.pid)
    result = box.get("result", {"attack_error": "did not finish"})
    time.sleep(_PERIOD * 2)  # the watcher's last report of the window
    fps, worst, lag, bad = server.frames_between(t0 + 0.25, t1)
    rss1 = server.rss()
    busy = _settle(server.proc.pid)
    out: dict[str, Any] = {
        "fps": round(fps, 1), "worst_fps": round(worst, 1), "lag_ms": round(lag),
        "rss_mb": round(server.peak, 1) if server.peak else None,
        "rss_growth_mb": round(rss1 - rss0, 1) if rss0 is not None and rss1 is not None
        else None,
        "server_cpu": round((cpu1 - cpu0) / (t1 - t0), 2) if cpu0 is not None
        and cpu1 is not None else None,
        "log_kb": round((server.log_size() - log0) / 1024, 1),
        "non_json_frames": bad,
        "busy_after_s": busy,
        "alive": server.alive(),
        **result,
    }
    return out


def _settle(pid: int, limit: float = 30.0) -> float | None:
    """Seconds the server stays busy (over a fifth of a core) after an attack — work it
    queued and still does — up to ``limit``; None where CPU time cannot be read."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        cpu0 = _cpu_seconds(pid)
        time.sleep(0.5)
        cpu1 = _cpu_seconds(pid)
        if cpu0 is None or cpu1 is None:
            return None
        if (cpu1 - cpu0) / 0.5 < 0.2:
            return round(time.monotonic() - t0, 1)
    return limit


def _special_server(kind: str, workdir: Path) -> tuple[Server | None, str, Callable[[], None]]:
    """A server for one attack; (server, why not, cleanup)."""
    if kind.startswith("irc:"):
        return chat_server(workdir, kind.removeprefix("irc:"))
    if kind == "lowfd":
        if os.name != "posix":
            return None, "needs RLIMIT_NOFILE (Unix)", lambda: None
        return Server(workdir, (), nofile=256), "", lambda: None
    if kind.startswith("vts-"):
        peer = HostileVts(kind.removeprefix("vts-"))
        config = tempfile.mkdtemp(prefix="config-", dir=workdir)
        try:
            server = Server(workdir, ("--vts", peer.url), env={"KANSEI_CONFIG_DIR": config})
        except Exception:
            peer.close()
            raise
        server.peer = peer
        return server, "", peer.close
    if kind == "remote":
        config = tempfile.mkdtemp(prefix="config-", dir=workdir)
        return Server(workdir, ("--allow-remote",), env={"KANSEI_CONFIG_DIR": config},
                      verbose=2), "", lambda: None
    if kind == "wildcard":
        if not sys.platform.startswith("linux"):
            return None, "needs 127.0.0.2 on loopback (Linux)", lambda: None
        config = tempfile.mkdtemp(prefix="config-", dir=workdir)
        return Server(workdir, ("--allow-remote", "--ws", "0.0.0.0:0"),
                      env={"KANSEI_CONFIG_DIR": config}), "", lambda: None
    if kind == "tinyfps":
        return Server(workdir, ("--fps", "0.0001"), watch=False), "", lambda: None
    if kind == "stdin":
        return Server(workdir, ("--stdin",), stdin=True), "", lambda: None
    if kind == "bigrig":
        from streamer.rigs.mapping import MAX_PARAMETERS

        rig = workdir / "largest-rig.toml"
        rig.write_text(huge_rig(MAX_PARAMETERS, inputs=4))
        sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a VMC receiver that
        sink.bind((HOST, 0))  # never reads: the datagrams fill its buffer and are dropped
        server = Server(workdir, ("--fps", "120", "--vmc", f"{HOST}:{sink.getsockname()[1]}",
                                  "--vmc-shapes", str(rig)))
        return server, "", sink.close
    if kind == "diskfull":
        if not sys.platform.startswith("linux"):
            return None, "needs a small tmpfs (Linux, as root)", lambda: None
        mount = workdir / "tiny-fs"
        mount.mkdir(exist_ok=True)
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)],
                              capture_output=True, check=False)
        if done.returncode != 0:
            return None, "cannot mount a small tmpfs here (needs root)", lambda: None

        def umount() -> None:
            subprocess.run(["umount", "-l", str(mount)], capture_output=True, check=False)

        try:
            server = Server(workdir, ("--record", str(mount / "rec.jsonl")))
        except Exception:
            umount()
            raise
        return server, "", umount
    raise ValueError(kind)


def chat_server(workdir: Path, mode: str) -> tuple[Server, str, Callable[[], None]]:
    """``kansei serve --chat`` reading a :class:`HostileServer` in ``mode``, held until the
    attack (:func:`irc_hostile`) lets it go: (server, "", cleanup)."""
    from streamer.bench.chat_server import HostileServer

    peer = HostileServer(mode, hold=True)
    stop_peer = peer.in_thread()
    try:
        server = Server(workdir, ("--chat", f"irc://{HOST}:{peer.port}/#attack"))
    except Exception:
        stop_peer()
        raise
    server.peer = peer
    end = time.monotonic() + 15
    while peer.connections == 0 and time.monotonic() < end:
        time.sleep(0.1)
    return server, "", stop_peer


def _battery(seconds: float, only: tuple[str, ...] = ()) -> dict[str, Any]:
    out: dict[str, Any] = {}
    workdir = Path(tempfile.mkdtemp(prefix="kansei-attack-"))
    main_args = ("--osc-in", f"{HOST}:0", "--preview", f"{HOST}:0",
                 "--record", str(workdir / "main.jsonl"))
    main: Server | None = None
    try:
        for attack in ATTACKS:
            if only and not any(attack.name.split()[1].startswith(o) or
                                attack.name.split()[0] == o for o in only):
                continue
            _progress(attack.name)
            if attack.server == "offline":
                ctx = Context(None, seconds, workdir)  # type: ignore[arg-type]
                out[attack.name] = attack.run(ctx)
                continue
            if attack.server == "main":
                if main is None or not main.alive():
                    if main is not None:
                        out.setdefault("restarts", []).append(
                            {"before": attack.name, **main.stop(timeout=3)})
                    main = Server(workdir, main_args)
                out[attack.name] = _live(main, attack, seconds, workdir)
                continue
            server, why, cleanup = _special_server(attack.server, workdir)
            try:
                if server is None:
                    out[attack.name] = {"skipped": why}
                    continue
                if attack.server == "tinyfps":
                    time.sleep(1.0)
                    out[attack.name] = {"rss_mb": server.rss(), **server.stop()}
                    continue
                result = _live(server, attack, seconds, workdir)
                if attack.server == "diskfull":
                    result["log_lines"] = len(server.log_text().splitlines())
                    result["recording_errors"] = [
                        line[:160] for line in server.log_text().splitlines()
                        if "record" in line.lower() or "No space" in line][:4]
                out[attack.name] = {**result, **server.stop()}
            finally:
                if server is not None:
                    server.kill()
                cleanup()
        if main is not None:
            out["ctrl_c_after_battery"] = main.stop()
    finally:
        if main is not None:
            main.kill()
        shutil.rmtree(workdir, ignore_errors=True)
    return out


def _progress(what: str) -> None:
    print(f"kansei bench: attack: {what}", file=sys.stderr, flush=True)


def report(args: argparse.Namespace) -> dict[str, Any]:
    quick = bool(getattr(args, "quick", False))
    seconds = 2.5 if quick else 5.0
    only = tuple(getattr(args, "attacks", ()) or ())
    out: dict[str, Any] = {"seconds_per_attack": seconds, "memory_source": memory_source()}
    if out["memory_source"] is None:
        out["note"] = ("no /proc and no psutil here: memory and CPU figures are null "
                       "(pip install psutil to have them)")
    return {**out, "attacks": _battery(seconds, only)}


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "watch":
        with contextlib.suppress(KeyboardInterrupt, BrokenPipeError):
            asyncio.run(_watch(int(argv[1])))
        return 0
    parser = argparse.ArgumentParser(prog="python3 -m tests.attack.battery")
    parser.add_argument("attacks", nargs="*", help="run only these (number or name prefix)")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    json.dump(report(args), sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
