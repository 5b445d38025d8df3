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

A YouTube-sized channel follows (``youtube_policy``, ``youtube_every_line``): the YouTube
Data API test peer (:mod:`streamer.bench.youtube_peer`, in a thread) gains
:data:`YOUTUBE_PAGE` messages every :data:`YOUTUBE_PAGE_SECONDS` (2,000 a minute) while the
chat input polls it as it polls YouTube (the peer's ``pollingIntervalMillis`` is the page
period), in cycles of :data:`YOUTUBE_CYCLE` seconds of pages and as many without; a frame is
*flood* within a second of a page's lines arriving.

A third phase, ``eventsub``, is Twitch EventSub: bursts of ``500`` notifications in one
second (cheers, redemptions and resubs with text, follows, subs, gifts, raids), one every
10 s, over the EventSub WebSocket transport from a stand-in server in another process
(:mod:`streamer.bench.eventsub_server`), through the shipped policy, for ``--seconds``.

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
import tempfile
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
#: Seconds of silence after the join before the first flood (``report(..., idle=)``: less).
IDLE = 2.0
#: A YouTube-sized channel: 2,000 messages a minute, read in pages of 75.
YOUTUBE_PAGE = 75
YOUTUBE_PAGE_SECONDS = 60.0 * YOUTUBE_PAGE / 2000.0
#: Seconds of pages, then as many without (four pages each way).
YOUTUBE_CYCLE = 4 * YOUTUBE_PAGE_SECONDS
#: EventSub: this many notifications in one second, once every EVENTSUB_CYCLE seconds.
BURST = 500
EVENTSUB_CYCLE = 10.0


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


async def _phase(analyser: Any, port: int, policy: Any, seconds: float,
                 idle: float) -> dict[str, Any]:
    from adapters.chat import ChatInput, ChatSettings
    from streamer.chat.targets import parse_target

    def make(engine: Any, ready: asyncio.Event) -> Any:
        return ChatInput((parse_target(f"irc://127.0.0.1:{port}/#kanseitest", "bench"),),
                         ChatSettings(policy=policy), engine,
                         report=lambda line: ready.set() if "joined" in line else None)

    # The server waits `idle` s after the join, then alternates CYCLE s of flood and silence
    # until `seconds` of flood are done; a little more for the last lines to drain.
    return await _measure(analyser, make, lambda chat: chat.connections[0],
                          idle + 2 * seconds + 1.0)


async def _eventsub_phase(analyser: Any, seconds: float, idle: float) -> dict[str, Any]:
    """Bursts of EventSub notifications (:mod:`streamer.bench.eventsub_server`) through the
    shipped policy; the bench's token is kept in a temporary config folder, never the
    user's."""
    from adapters._services import EVENTS_TOKEN_SECRET as TOKEN_SECRET
    from adapters.chat import ChatInput, ChatSettings
    from streamer.chat.targets import parse_target
    from streamer.userconfig import write_secret

    cycle = min(EVENTSUB_CYCLE, max(2.0, seconds))
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "streamer.bench.eventsub_server", "--burst", str(BURST),
        "--cycle", str(cycle), "--seconds", str(seconds), "--idle", str(idle),
        stdout=asyncio.subprocess.PIPE)
    assert proc.stdout is not None
    previous = os.environ.get("KANSEI_CONFIG_DIR")
    try:
        _, ws_port, http_port = (await asyncio.wait_for(proc.stdout.readline(), 60)
                                 ).decode().split()
        with tempfile.TemporaryDirectory() as folder:
            os.environ["KANSEI_CONFIG_DIR"] = folder
            write_secret(TOKEN_SECRET, "bench-token")
            settings = ChatSettings(
                events=(parse_target("twitch:bench", "bench"),), twitch_client_id="bench",
                eventsub_url=f"ws://127.0.0.1:{ws_port}/ws",
                twitch_api=f"http://127.0.0.1:{http_port}/helix/",
                twitch_auth_url=f"http://127.0.0.1:{http_port}/oauth2/")

            def make(engine: Any, ready: asyncio.Event) -> Any:
                return ChatInput((), settings, engine, report=lambda line: ready.set()
                                 if "listening for" in line else None)

            out = await _measure(analyser, make, lambda chat: chat.event_connections[0],
                                 idle + seconds + 1.0)
    finally:
        if previous is None:
            os.environ.pop("KANSEI_CONFIG_DIR", None)
        else:
            os.environ["KANSEI_CONFIG_DIR"] = previous
        proc.terminate()
        await proc.wait()
    out["burst_events"] = BURST
    out["cycle_seconds"] = cycle
    return out


async def _measure(analyser: Any, make: Callable[[Any, asyncio.Event], Any],
                   connection: Callable[[Any], Any], duration: float,
                   feed: Callable[[], Any] | None = None,
                   window: float = 0.25) -> dict[str, Any]:
    """Run the engine with the chat input ``make`` builds for ``duration`` s after it is
    ready (joined, or listening), reading the lines of its ``connection``: lateness and CPU
    silent and flooded, RSS each second; ``feed``: a coroutine that makes the flood (None:
    the server does), a frame counting as flood within ``window`` s of a line."""
    from adapters.ws_server import WebSocketServer, WsConfig
    from streamer.engine.analysis import ThreadWorker
    from streamer.engine.engine import Engine

    engine = Engine(analyser, fps=60, worker=ThreadWorker())
    ready = asyncio.Event()
    chat = make(engine, ready)
    probe = _Probe(engine, lambda: connection(chat).lines if ready.is_set() else 0, window)
    ws = WebSocketServer(WsConfig(port=0, ping_interval=None), control=engine)
    await ws.start(engine.info)
    engine.outputs += [probe, ws]
    task = asyncio.create_task(engine.run())
    await chat.start(engine.submit)
    await asyncio.wait_for(ready.wait(), 30)
    probe.recording = True
    skipped0 = engine.skipped
    rss: list[float] = []
    feeding = asyncio.create_task(feed()) if feed is not None else None
    end = time.monotonic() + duration
    while time.monotonic() < end:
        value = _rss_mb()
        if value is not None:
            rss.append(value)
        await asyncio.sleep(1.0)
    probe.recording = False
    if feeding is not None:
        feeding.cancel()
        await asyncio.gather(feeding, return_exceptions=True)
    conn = connection(chat)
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


async def _report(seconds: float, idle: float) -> dict[str, Any]:
    from streamer.chat.policy import PolicyConfig, Rates

    analyser, mode = _analyser()
    analyser.analyse("hello")
    settle_heap()  # as kansei serve does
    cycle = min(CYCLE, seconds)
    proc, port = await _server(idle, seconds, cycle)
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
            out[name] = await _phase(analyser, port, policy, seconds, idle)
    finally:
        proc.terminate()
        await proc.wait()
    _progress(f"eventsub: bursts of {BURST} events in a second, every {EVENTSUB_CYCLE:g} s, "
              f"for {seconds:g} s")
    out["eventsub"] = await _eventsub_phase(analyser, seconds, idle)
    yt_cycle = max(YOUTUBE_PAGE_SECONDS, min(YOUTUBE_CYCLE, seconds))
    out["youtube"] = {"messages_per_minute": 2000, "page": YOUTUBE_PAGE,
                      "page_seconds": YOUTUBE_PAGE_SECONDS, "cycle_seconds": yt_cycle}
    for name, policy in (("youtube_policy", PolicyConfig()),
                         ("youtube_every_line", PolicyConfig(rates=wide))):
        _progress(f"{name}: {YOUTUBE_PAGE} messages every {YOUTUBE_PAGE_SECONDS:g} s, "
                  f"{yt_cycle:g} s on / {yt_cycle:g} s off, {seconds:g} s of pages")
        out[name] = await _youtube_phase(analyser, policy, seconds, yt_cycle, idle)
    out["load_after"] = _load()
    out["target"] = {"flood_p99_within_ms_of_silent": 2.0}
    return out


async def _youtube_phase(analyser: Any, policy: Any, seconds: float, cycle: float,
                         idle: float) -> dict[str, Any]:
    from adapters.chat import ChatInput, ChatSettings
    from streamer.bench.youtube_peer import KEY, YouTubePeer, message
    from streamer.chat.targets import parse_target

    peer = YouTubePeer()
    peer.interval_ms = round(YOUTUBE_PAGE_SECONDS * 1000)
    peer.start()
    made = 0

    async def feed() -> None:
        nonlocal made
        await asyncio.sleep(idle)
        fed = 0.0
        while fed < seconds:
            for _ in range(round(cycle / YOUTUBE_PAGE_SECONDS)):
                # A page's worth appended at once: the reader's next poll gets it whole.
                peer.chat += [message(f"b{made + i}", _YOUTUBE_LINES[(made + i) % len(
                    _YOUTUBE_LINES)], author=f"UC{(made + i) % USERS}", name=f"viewer{i}")
                    for i in range(YOUTUBE_PAGE)]
                made += YOUTUBE_PAGE
                await asyncio.sleep(YOUTUBE_PAGE_SECONDS)
            fed += cycle
            await asyncio.sleep(cycle)

    settings = ChatSettings(policy=policy, youtube_api=peer.url, youtube_key=KEY,
                            youtube_interval=min(YOUTUBE_PAGE_SECONDS, 6.0))
    try:
        def make(engine: Any, ready: asyncio.Event) -> Any:
            return ChatInput((parse_target("youtube:video1", "bench"),), settings, engine,
                             report=lambda line: ready.set() if "reading youtube:" in line
                             else None)

        # The feed waits `idle` s, then alternates `cycle` s of pages and as many without.
        out = await _measure(analyser, make, lambda chat: chat.connections[0],
                             idle + 2 * seconds + max(1.0, cycle / 2), feed, window=1.0)
    finally:
        peer.stop()
    out["messages_served"] = made
    out["polls"] = peer.polls()
    return out


#: What the YouTube-sized channel says (a mix that moves the face and that does not).
_YOUTUBE_LINES = ("so happy to be here", "lol that was great", "hello from brazil",
                  "this is so scary", "what is this game", "I love this song",
                  "that made me sad", "gg", "first time here!", "no way that happened")


def report(args: argparse.Namespace, *, idle: float = IDLE) -> dict[str, Any]:
    """The figures of ``--seconds`` of flood per phase (``--quick``: 8), each phase after
    ``idle`` seconds of silence (a test's shorter run: less)."""
    seconds = getattr(args, "seconds", None)
    if seconds is None:
        seconds = 8.0 if getattr(args, "quick", False) else 60.0
    return asyncio.run(_report(float(seconds), idle))
