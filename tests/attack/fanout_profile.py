"""The WebSocket server's fan-out cost per client: ``python3 -m tests.attack.fanout_profile
[CLIENTS] [--nosend] [--profile]`` (issue 19, row 12b; figures in docs/security.md).

A server with CLIENTS (51) loopback clients (readers in a child process that drain their
sockets without parsing) sends 600 frames, 300 analyses of a 10,000-character spoken line and
300 dropped lines, the loop running between them; each prints its CPU and wall time per call
and per client. ``--nosend`` stubs the kernel's send out (the Python side alone),
``--profile`` adds cProfile's table."""
from __future__ import annotations

import asyncio
import cProfile
import io
import pstats
import selectors
import subprocess
import sys
import time

CLIENTS = int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].isdigit() else 51
PROFILE = "--profile" in sys.argv


def reader(port: int, n: int) -> None:
    from tests.attack.battery.attacks import RawWs
    conns = [RawWs(port) for _ in range(n)]
    sel = selectors.DefaultSelector()
    for c in conns:
        sel.register(c.sock, selectors.EVENT_READ)
    print("ready", flush=True)
    while True:
        for key, _ in sel.select(1.0):
            try:
                if not key.fileobj.recv(1 << 20):
                    return
            except BlockingIOError:
                pass
            except OSError:
                return


async def main() -> None:
    from adapters.ws_server import WebSocketServer, WsConfig
    from streamer.bench.outputs import _frames
    from streamer.contract.frame import AcceptedEvent, TextEvent
    from streamer.contract.ports import EngineInfo

    server = WebSocketServer(WsConfig(port=0))
    await server.start(EngineInfo(fps=60))
    child = subprocess.Popen([sys.executable, "-m", "tests.attack.fanout_profile", "--reader",
                              str(server.port), str(CLIENTS)], stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None
    await asyncio.get_running_loop().run_in_executor(None, child.stdout.readline)
    for _ in range(200):
        if server.clients >= CLIENTS:
            break
        await asyncio.sleep(0.05)
    assert server.clients >= CLIENTS, server.clients
    if "--nosend" in sys.argv:  # the Python side alone: the kernel's send costs nothing
        class _Null:
            def __init__(self, sock):
                self._sock = sock

            def send(self, data):
                return len(data)

            def __getattr__(self, name):
                return getattr(self._sock, name)

        for ws in server._peers:
            ws.transport._sock = _Null(ws.transport._sock)
    frames = _frames(600)
    words = ["happy", "wonderful", "stream", "tonight", "amazing", "really", "thanks",
             "everyone", "for", "coming"]
    text = " ".join(words[k % 10] for k in range(10_000 // 6))
    analysis = {"words": text.split()[:1700], "weights": [0.5] * 1700, "unknown": [],
                "emotions": {"joy": 0.9}, "au": {"AU12": 0.7}, "text": text}
    dropped = AcceptedEvent(0, 1.0, TextEvent(text, source="ws", speak=True), {}, False,
                            "busy")
    analysed = AcceptedEvent(7, 1.0, TextEvent(text, source="ws", speak=True), analysis)

    async def spaced(label: str, call, count: int) -> None:
        wall = cpu = 0.0
        prof = cProfile.Profile() if PROFILE else None
        for i in range(count):
            w0, c0 = time.perf_counter(), time.thread_time()
            if prof:
                prof.enable()
            call(i)
            if prof:
                prof.disable()
            wall += time.perf_counter() - w0
            cpu += time.thread_time() - c0
            await asyncio.sleep(1 / 120)
        print(f"{label}: {1e6 * cpu / count:.0f} us CPU, {1e6 * wall / count:.0f} us wall "
              f"per call ({1e6 * cpu / count / CLIENTS:.1f} us CPU per client); "
              f"skipped {server.frames_skipped}, closed {server.closed_slow}")
        if prof:
            s = io.StringIO()
            pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(16)
            print(s.getvalue())

    await spaced("frame", lambda i: server.send_frame(frames[i]), 600)
    await spaced("analysis (10,000-char spoken line)", lambda i: server.send_event(analysed), 300)
    await spaced("dropped line (id 0)", lambda i: server.send_event(dropped), 300)
    child.kill()
    await server.close()


if __name__ == "__main__":
    if sys.argv[1:2] == ["--reader"]:
        reader(int(sys.argv[2]), int(sys.argv[3]))
    else:
        asyncio.run(main())
