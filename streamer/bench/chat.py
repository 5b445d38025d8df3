"""``kansei bench chat``: a busy Twitch channel into the real engine (JSON figures).

A Twitch-dialect server in another process (:mod:`streamer.bench.chat_server`) floods the
joined channel with ``200`` lines/s from ``500`` users (Twitch tags, emotes, a fifth of them
subscribers, some ``!commands``) for ``--seconds`` of flood in all (default 60), in bursts of
5 s with 5 s of silence between: each frame is filed as *flood* (chat lines arrived in the last
0.25 s) or *silent*, so both are measured under the same load of a shared machine. The engine
runs as ``kansei serve`` runs it (default model, analysis in a thread, the WebSocket server as
an output, the chat input connected over loopback) in two phases, each on its own connection:

* ``policy``: the default chat policy (10 lines/s per channel, 0.5/s per user) — what a
  streamer gets;
* ``every_line``: rates wide open, every line analysed and blended into the mood — the
  engine's own headroom.

Each phase reports frame-clock lateness (p50/p99/max) and process CPU while silent and while
flooded, frames skipped, lines read / taken / dropped by reason, texts the engine accepted or
coalesced, lines folded into the mood, and RSS sampled every second (bounded: the peak does
not keep growing). The machine's load average is reported too.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from streamer.bench.engine import _analyser, _pcts
from streamer.engine.engine import settle_heap

__all__ = ["report"]

RATE = 200.0
USERS = 500
#: Seconds of flood, then as many of silence, alternating: both measured under the same load.
CYCLE = 5.0
#: Seconds of silence after the join before the first flood.
IDLE = 2.0


def _rss_mb() -> float | None:
    """Resident memory now, in MB (None where the OS does not say cheaply)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return round(int(line.split()[1]) / 1024, 1)
    except OSError:
        pass
    return None


def _load() -> list[float] | None:
    getloadavg = getattr(os, "getloadavg", None)
    return [round(x, 2) for x in getloadavg()] if getloadavg is not None else None


def _progress(what: str) -> None:
    print(f"kansei bench: chat: {what}", file=sys.stderr, flush=True)


async def _server(idle: float, seconds: float,
                  cycle: float) -> tuple[asyncio.subprocess.Process, int]:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "streamer.bench.chat_server", "--rate", str(RATE), "--users",
        str(USERS), "--seconds", str(seconds), "--idle", str(idle), "--cycle", str(cycle),
        stdout=asyncio.subprocess.PIPE)
    assert proc.stdout is not None
    line = (await asyncio.wait_for(proc.stdout.readline(), 60)).decode()
    return proc, int(line.split()[1])


class _Probe:
    """An output that files each frame's lateness and the CPU spent since the previous
    frame under *flood* (chat lines arrived within the last ``window`` seconds) or
    *silent*."""

    def __init__(self, engine: Any, lines: Callable[[], int], window: float = 0.25) -> None:
        self._engine = engine
        self._lines = lines
        self._window = window
        self._last_count = 0
        self._last_line_at = -1e9
        self._last = (time.monotonic(), time.process_time())
        self.recording = False
        self.lateness: dict[str, list[float]] = {"silent": [], "flood": []}
        self.cpu: dict[str, list[float]] = {"silent": [0.0, 0.0], "flood": [0.0, 0.0]}
        self.events = 0

    async def start(self, info: Any) -> None: ...
    def send_event(self, event: Any) -> None:
        if event.id:  # analysed (id 0: a line dropped before analysis, told with its reason)
            self.events += 1
    def send_params(self, event: Any) -> None: ...
    async def close(self) -> None: ...

    def send_frame(self, frame: Any) -> None:
        wall, cpu = time.monotonic(), time.process_time()
        count = self._lines()
        if count != self._last_count:
            self._last_count, self._last_line_at = count, wall
        kind = "flood" if wall - self._last_line_at < self._window else "silent"
        if self.recording:
            self.lateness[kind].append(self._engine.lateness[-1])
            spent = self.cpu[kind]
            spent[0] += cpu - self._last[1]
            spent[1] += wall - self._last[0]
        self._last = (wall, cpu)


async def _phase(analyser: Any, port: int, policy: Any, seconds: float) -> dict[str, Any]:
    from adapters.chat import ChatInput, ChatSettings
    from adapters.ws_server import WebSocketServer, WsConfig
    from streamer.chat.targets import parse_target
    from streamer.engine.analysis import ThreadWorker
    from streamer.engine.engine import Engine

    engine = Engine(analyser, fps=60, worker=ThreadWorker())
    joined = asyncio.Event()
    chat = ChatInput((parse_target(f"irc://127.0.0.1:{port}/#kanseitest", "bench"),),
                     ChatSettings(policy=policy), engine,
                     report=lambda line: joined.set() if "joined" in line else None)
    probe = _Probe(engine, lambda: chat.connections[0].lines if chat.connections else 0)
    ws = WebSocketServer(WsConfig(port=0, ping_interval=None), control=engine)
    await ws.start(engine.info)
    engine.outputs += [probe, ws]
    task = asyncio.create_task(engine.run())
    await chat.start(engine.submit)
    await asyncio.wait_for(joined.wait(), 30)
    probe.recording = True
    skipped0 = engine.skipped
    rss: list[float] = []
    # The server waits IDLE s after the join, then alternates CYCLE s of flood and silence
    # until `seconds` of flood are done; a little more for the last lines to drain.
    end = time.monotonic() + IDLE + 2 * seconds + 1.0
    while time.monotonic() < end:
        value = _rss_mb()
        if value is not None:
            rss.append(value)
        await asyncio.sleep(1.0)
    probe.recording = False
    conn = chat.connections[0]
    mixer = engine._moods.mixer(conn.target.group)
    out = {
        "lateness_silent": _pcts(probe.lateness["silent"]),
        "lateness_flood": _pcts(probe.lateness["flood"]),
        "cpu_core_fraction_silent": _fraction(probe.cpu["silent"]),
        "cpu_core_fraction_flood": _fraction(probe.cpu["flood"]),
        "frames_skipped": engine.skipped - skipped0,
        "lines_read": conn.lines,
        "policy": {k: v for k, v in chat.policy.counts.items() if v},
        "submitted": conn.submitted,
        "accepted_events": probe.events,
        "coalesced": engine.coalesced,
        "dropped_by_budget": engine.dropped,
        "folded_into_mood": mixer.folded if mixer is not None else 0,
        "rss_mb": {"first": rss[0] if rss else None, "peak": max(rss, default=None),
                   "last": rss[-1] if rss else None},
    }
    await chat.close()
    engine.stop()
    await task
    await ws.close()
    return out


def _fraction(spent: list[float]) -> float | None:
    return round(spent[0] / spent[1], 3) if spent[1] > 0 else None


async def _report(seconds: float) -> dict[str, Any]:
    from streamer.chat.policy import PolicyConfig, Rates

    analyser, mode = _analyser()
    analyser.analyse("hello")
    settle_heap()  # as kansei serve does
    cycle = min(CYCLE, seconds)
    proc, port = await _server(IDLE, seconds, cycle)
    out: dict[str, Any] = {"mode": mode, "rate_lines_per_s": RATE, "users": USERS,
                           "flood_seconds": seconds, "cycle_seconds": cycle,
                           "load_before": _load()}
    wide = Rates(user=1000.0, user_burst=1000, channel=10_000.0, channel_burst=10_000,
                 total=10_000.0, total_burst=10_000)
    try:
        for name, policy in (("policy", PolicyConfig()),
                             ("every_line", PolicyConfig(rates=wide))):
            _progress(f"{name}: {RATE:g} lines/s, {cycle:g} s on / {cycle:g} s off, "
                      f"{seconds:g} s of flood")
            out[name] = await _phase(analyser, port, policy, seconds)
    finally:
        proc.terminate()
        await proc.wait()
    out["load_after"] = _load()
    out["target"] = {"flood_p99_within_ms_of_silent": 2.0}
    return out


def report(args: argparse.Namespace) -> dict[str, Any]:
    seconds = getattr(args, "seconds", None)
    if seconds is None:
        seconds = 8.0 if getattr(args, "quick", False) else 60.0
    return asyncio.run(_report(float(seconds)))
