"""Issue 12, rows 1-10 against one real ``kansei serve`` (WebSocket, OSC in, MJPEG preview and
a recording on): each attack runs while a well-behaved viewer in another process counts its
frames; the viewer keeps its frame rate, the server its memory and its log small, and at the
end the server stops cleanly on Ctrl-C.

The attacks are the ones ``python3 -m tests.attack.battery`` measures
(:mod:`attack.battery.attacks`), run shorter; the limits are lowered through the ordinary
flags and config keys so that stalled clients are found out within the test's seconds.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from attack.battery import attacks as attack

from streamer.pipeline import Pipeline
from streamer.wire.recording import read_recording

#: A viewer keeps at least this share of the frame rate it had just before the attack...
KEEP: float = 0.5
#: ...and never drops below this many frames in any one second (it did not freeze).
FLOOR: float = 5.0
#: What each row may add to the server's resident memory, MB (its peak during the row over
#: its start, and what is left at the end). Measured 2026-12-15 on the 2-core test machine,
#: the module run three times in order and each row alone once (alone is the worst case:
#: in order, a row reuses heap an earlier row grew); the largest growth seen, then the bound:
#: 1: 0.0 -> 10; 2 (60 stalled): 6.7 -> 25; 2b (40 flooders): 26.3 -> 60; 3: 0.0 -> 10;
#: 4 text / invalid JSON / OSC ports: 0.3 -> 10; 4 emoji 5x5: 14.5 -> 40; 6a: 3.9 -> 15;
#: 6b: 0.05 -> 10; 7: 0.5 -> 10; 8, 9, 10: 0.0 -> 10. The rows that bloated the server
#: before the fixes (2: +136 MB in 60 s; 2b: gigabytes, still climbing) grew past these within
#: seconds; for the others the bound catches a new leak. Where memory cannot be read (no /proc
#: and no psutil) only the frame rate is checked.
MEMORY_MB: dict[str, float] = {
    "1": 10, "2": 25, "2b": 60, "3": 10, "4 ws_text_flood": 10,
    "4 ws_invalid_json_flood": 10, "4 ws_emoji_5x5": 40, "4 osc_new_port_flood": 10,
    "6a": 15, "6b": 10, "7": 10, "8": 10, "9": 10, "10": 10,
}


@pytest.fixture(scope="module")
def server(pipeline: Pipeline, tmp_path_factory: pytest.TempPathFactory
           ) -> Iterator[attack.Server]:
    """The server under attack; the ``pipeline`` fixture has cached the model's space."""
    workdir = tmp_path_factory.mktemp("attack")
    config = workdir / "limits.toml"
    config.write_text("[outputs.preview]\nrequest_seconds = 2.0\nstall_seconds = 1.5\n"
                      "max_viewers = 4\nmax_connections = 48\n", encoding="utf-8")
    srv = attack.Server(workdir, (
        "--config", str(config), "--osc-in", "127.0.0.1:0", "--preview", "127.0.0.1:0",
        "--record", str(workdir / "session.jsonl"), "--ws-stall-seconds", "1.5"))
    try:
        yield srv
    finally:
        srv.kill()


@dataclass
class Run:
    result: dict[str, Any]
    baseline: float
    fps: float
    worst: float
    #: the server's resident memory, MB: at the end over the start, and its peak over the start
    #: (None where it cannot be read: no /proc and no psutil)
    rss_growth: float | None
    peak_growth: float | None
    log_bytes: int
    start: float
    end: float


def run(server: attack.Server, do: Callable[[attack.Context], dict[str, Any]],
        seconds: float = 2.5) -> Run:
    t = time.monotonic()
    time.sleep(1.25)
    baseline = server.frames_between(t, time.monotonic())[0]
    server.reset_peak()
    rss0 = server.rss()
    log0 = server.log_size()
    ctx = attack.Context(server, seconds, server.log_path.parent)
    start = time.monotonic()
    result = do(ctx)
    end = time.monotonic()
    time.sleep(0.6)  # the watcher's report for the last moments
    fps, worst, _lag, _bad = server.frames_between(start + 0.25, end)
    rss1 = server.rss()
    growth = peak = None
    if rss0 is not None and rss1 is not None:
        growth, peak = rss1 - rss0, max(server.peak, rss1) - rss0
    return Run(result, baseline, fps, worst, growth, peak, server.log_size() - log0, start, end)


def kept_up(server: attack.Server, r: Run, memory_mb: float) -> None:
    """The viewer kept its frame rate, the server answers and its memory grew by less than
    ``memory_mb`` (at its peak during the attack, and at the end)."""
    assert r.baseline > 20, f"the viewer was not getting frames before the attack ({r})"
    assert r.fps >= KEEP * r.baseline, f"frame rate {r.fps:.1f} vs {r.baseline:.1f} before"
    assert r.worst >= FLOOR, f"a second with {r.worst:.0f} frames: the stream froze"
    assert server.alive(), "a new client still gets its hello"
    if attack.memory_source() is not None:
        assert r.peak_growth is not None and r.rss_growth is not None, "memory not read"
        assert r.peak_growth < memory_mb, (
            f"the server grew {r.peak_growth:.1f} MB during the attack (bound {memory_mb})")
        assert r.rss_growth < memory_mb, f"{r.rss_growth:.1f} MB kept after the attack"


def test_1_an_osc_bundle_element_of_size_minus_8_is_refused_once(
        server: attack.Server) -> None:
    r = run(server, attack.osc_negative_size)
    kept_up(server, r, MEMORY_MB["1"])
    assert r.log_bytes < 4096, "one rejection line, not a loop of warnings"
    assert "size -8" in server.log_text()


def test_2_clients_that_stop_reading_are_closed_and_their_memory_freed(
        server: attack.Server) -> None:
    def stalled(ctx: attack.Context) -> dict[str, Any]:
        readers = attack.raw_clients(ctx.server.port, 60)
        sender = attack.RawWs(ctx.server.port)
        socks = [c.sock for c in readers]
        end = time.monotonic() + 9.0
        i = 0
        # Texts flow (frames too) until every stalled client is cut off, or 9 s: kernel
        # buffers take the first ~2 s, then 1.5 s of taking nothing, then a 1 s grace.
        cut: set[int] = set()
        while time.monotonic() < end and len(cut) < len(socks):
            sender.queue_text(json.dumps({"type": "text", "text": f"so happy {i} " * 150}))
            sender.read_messages()
            i += 1
            time.sleep(0.2)
            cut |= {n for n, sock in enumerate(socks) if n not in cut and attack.is_reset(sock)}
        closed = len(cut)
        for c in (*readers, sender):
            c.close()
        return {"closed": closed, "stalled": len(readers),
                "seconds": 9.0 - (end - time.monotonic())}

    r = run(server, stalled)
    kept_up(server, r, MEMORY_MB["2"])
    assert r.result["stalled"] == 60
    assert r.result["closed"] == 60, "every client that stopped reading was closed"
    assert r.result["seconds"] < 7, r.result
    assert "closed for not reading" in server.log_text()


def test_2b_clients_that_flood_big_texts_and_never_read_are_closed(
        server: attack.Server) -> None:
    """Row 2b scaled down (40 clients, not 200): each floods 2,000-emoji texts as fast as
    its socket takes them and never reads. Before the send queues this grew the server by
    gigabytes; now each is closed for not reading (a 1008 close frame it never reads, then a
    reset) within seconds, and the viewer keeps its frames."""
    count = 40

    def flooders(ctx: attack.Context) -> dict[str, Any]:
        clients = attack.raw_clients(ctx.server.port, count)
        message = json.dumps({"type": "text", "text": "\U0001f600" * 2000})
        cut: set[int] = set()
        sent = 0
        end = time.monotonic() + 9.0
        while time.monotonic() < end and len(cut) < len(clients):
            progress = False
            for n, c in enumerate(clients):
                if n not in cut and c.queue_text(message):
                    sent += 1
                    progress = True
            if not progress:
                time.sleep(0.02)  # every socket full: the server is not reading them
            # A send that met the reset took the error (gone); else the socket still holds it.
            cut |= {n for n, c in enumerate(clients)
                    if n not in cut and (c.gone or attack.is_reset(c.sock))}
        for c in clients:
            c.close()
        return {"flooders": len(clients), "closed": len(cut), "sent": sent,
                "seconds": 9.0 - (end - time.monotonic())}

    r = run(server, flooders)
    kept_up(server, r, MEMORY_MB["2b"])
    assert r.result["flooders"] == count
    assert r.result["closed"] == count, r.result
    assert r.result["seconds"] < 7, r.result
    assert r.result["sent"] > 10 * count, "they flooded"


def test_3_a_params_flood_is_paced_and_applied_at_most_ten_times_a_second(
        server: attack.Server) -> None:
    r = run(server, attack.ws_params_flood)
    kept_up(server, r, MEMORY_MB["3"])
    applied = server.messages_between("params", r.start, r.end + 0.5)
    assert applied <= 10 * (r.end - r.start) + 5, f"{applied} params broadcasts"
    assert r.result["messages_sent"] > 1000, "the flood did flood"


@pytest.mark.parametrize("flood", [attack.ws_text_flood, attack.ws_invalid_json_flood,
                                   attack.ws_emoji_5x5])
def test_4_floods_over_websocket_do_not_take_the_frame_rate(
        server: attack.Server, flood: Callable[[attack.Context], dict[str, Any]]) -> None:
    r = run(server, flood)
    kept_up(server, r, MEMORY_MB[f"4 {flood.__name__}"])
    assert r.log_bytes < 8192


def test_4_osc_from_a_new_port_per_datagram_is_one_sender(server: attack.Server) -> None:
    r = run(server, attack.osc_new_port_flood)
    kept_up(server, r, MEMORY_MB["4 osc_new_port_flood"])
    analyses = server.messages_between("analysis", r.start, r.end + 0.5)
    # The flood rule allows one host a burst of 10, then 5 a second.
    assert analyses <= 10 + 5 * (r.end - r.start) + 3, f"{analyses} texts analysed"
    assert r.result["datagrams"] > 1000


def test_6_stalled_mjpeg_viewers_are_cut_off_and_slowloris_cannot_lock_viewers_out(
        server: attack.Server) -> None:
    r = run(server, attack.mjpeg_stalled_viewers, seconds=2.5)
    kept_up(server, r, MEMORY_MB["6a"])
    assert r.result["new_viewer_late"] == "ok", r.result
    assert r.result["stalled_closed_by_server"] == r.result["stalled"]
    r = run(server, attack.mjpeg_slowloris, seconds=4.0)
    kept_up(server, r, MEMORY_MB["6b"])
    assert r.result["new_viewer"] == "ok", r.result
    assert r.result["held_at_end"] == 0, "the request deadline is for the whole request"


def test_7_params_out_of_range_are_refused_and_messages_stay_json(
        server: attack.Server) -> None:
    r = run(server, attack.ws_params_huge, seconds=1.5)
    kept_up(server, r, MEMORY_MB["7"])
    assert r.result["replies"] == ["bad_params", "bad_params"]
    assert r.result["non_json_messages"] == 0


def test_8_huge_integers_get_error_replies_not_a_closed_connection(
        server: attack.Server) -> None:
    r = run(server, attack.ws_huge_int, seconds=3.0)  # 1 s after the replies: frames counted
    kept_up(server, r, MEMORY_MB["8"])
    assert r.result["replies"] == {"intensity": "bad_message", "k": "bad_params",
                                   "alpha": "bad_params"}
    assert "Traceback" not in server.log_text()


def test_9_deeply_nested_osc_bundles_cost_one_short_line(server: attack.Server) -> None:
    r = run(server, attack.osc_deep_bundle)
    kept_up(server, r, MEMORY_MB["9"])
    assert r.result["datagrams"] >= 10
    assert r.log_bytes < 4096, f"{r.log_bytes} bytes of log for {r.result['datagrams']}"


def test_10_bad_http_paths_are_404(server: attack.Server) -> None:
    r = run(server, attack.http_bad_paths, seconds=3.0)  # 1 s after the requests
    kept_up(server, r, MEMORY_MB["10"])
    assert r.result["status"] == {"/%00": 404, "long_segment": 404, "traversal": 404,
                                  "index": 200}


def test_every_row_leaves_no_traceback_and_osc_still_works(server: attack.Server) -> None:
    assert server.osc_port is not None
    t = time.monotonic()
    time.sleep(1.5)  # the OSC host's flood-rule bucket refills after row 4
    attack.osc_send(server.osc_port, attack.osc_message("/kansei/text", "so happy"))
    time.sleep(1.0)
    assert server.messages_between("analysis", t, time.monotonic()) >= 1
    assert "Traceback" not in server.log_text()


def test_ctrl_c_after_the_attacks_stops_cleanly_with_the_recording_intact(
        server: attack.Server) -> None:
    record = Path(server.said["recording"])
    ended = server.stop()
    assert ended["exit"] == 0 and ended["stopped_line"] and not ended["traceback"], ended
    assert ended["stop_s"] is not None and ended["stop_s"] < 5
    rec = read_recording(record)
    assert rec.complete and len(rec.frames) > 100
