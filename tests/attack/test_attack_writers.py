"""Issue 19, "every writer toward a peer has a high-water mark": WebSocket clients that flood
pings and never read. The WebSocket library answers every ping with a pong written straight to
the transport, bytes our send queue never saw; without a mark on the transport's own fill,
ten such clients grew a real ``kansei serve`` by 47 MB before the 5 s stall rule closed them
(21 MB with the mark).
(The chat input's writer has its test in tests/chat/test_chat_servers.py.)
"""

from __future__ import annotations

import time
from pathlib import Path

from attack.battery import attacks as attack

from streamer.pipeline import Pipeline

#: A masked client ping with 125 bytes of payload (each answered with a 127-byte pong).
PING = bytes([0x89, 0x80 | 125]) + bytes(4) + b"p" * 125


def test_clients_flooding_pings_without_reading_are_closed_at_the_mark(
        pipeline: Pipeline, tmp_path: Path) -> None:
    srv = attack.Server(tmp_path, ())  # the default stall_seconds: 5 s
    try:
        clients = [attack.RawWs(srv.port, rcvbuf=4096) for _ in range(10)]
        srv.reset_peak()
        rss0 = srv.rss()
        t0 = time.monotonic()
        cut = [False] * len(clients)
        while time.monotonic() - t0 < 10.0 and not all(cut):
            for i, client in enumerate(clients):
                if cut[i]:
                    continue
                try:
                    client.sock.send(PING * 200)
                except BlockingIOError:
                    pass
                except OSError:
                    cut[i] = True
                if not cut[i] and attack.is_reset(client.sock):
                    cut[i] = True
            time.sleep(0.005)
        took = time.monotonic() - t0
        assert all(cut), f"{sum(cut)} of {len(cut)} closed in {took:.1f} s"
        if attack.memory_source() is not None and rss0 is not None:
            assert srv.peak - rss0 < 30, f"{srv.peak - rss0:.1f} MB more"
        log = srv.log_text()
        assert "took nothing for" not in log, "closed at the mark, not by the 5 s stall rule"
        assert "not reading: more than 1114112 bytes waiting" in log
        assert srv.alive()
        for client in clients:
            client.close()
    finally:
        srv.kill()
