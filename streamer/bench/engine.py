"""``kansei bench engine``: measured figures of the real-time engine (JSON).

Every figure quoted in the engine notes comes from here; each section says what it ran.
The machine's load average is recorded at the start and the end: on a shared machine read
the spread (``min``/``max`` over the repetitions), not a single run.

* ``idle_serve``: a real ``kansei serve`` (a child process), left alone: CPU (share of one
  core) and resident memory, with no client (the engine rests) and with one WebSocket
  client connected (60 frames a second made and sent), on each event loop.
* ``loops.<loop>``: per event loop (asyncio, uvloop when installed): frame-tick lateness at
  60 fps with one client, text → frame latency (WebSocket text in → first WebSocket frame
  reflecting it), and the cost of 100 and 1,000 WebSocket clients (frames/s each client
  receives, server CPU), the clients living in a separate process.
* ``analysis``: how each place to analyse text keeps the frames on time when 50 senders post
  a 1,000-character line at the same moment (OSC in, one WebSocket viewer watching),
  against the same engine idle, in interleaved slices: frame lateness and stalls (a stall
  counts skipped frames: the wait for the first frame that was due), text → frame latency,
  CPU and memory of the engine process and of a process worker's child. ``saturated``
  sends the bursts back to back (the worker never rests); ``long`` sends 5 senders of
  10,000 characters.
"""

from __future__ import annotations

import argparse
import asyncio
import functools
import json
import os
import random
import statistics
import sys
import time
from collections.abc import Callable, Coroutine, Iterator, Mapping
from contextlib import asynccontextmanager
from dataclasses import dataclass
from typing import Any, Final

from streamer.bench.engine_client import FRAME_MARKER
from streamer.bench.proc import cpu_seconds, descendants, raise_nofile, rss_mb
from streamer.engine import loops
from streamer.engine.engine import settle_heap
from streamer.wire import messages

__all__ = ["WORKER_KINDS", "report"]

FPS: Final = 60
#: Where text is analysed, as compared in ``analysis``.
WORKER_KINDS: Final[Mapping[str, str]] = {
    "inline": "in the event loop (before issue 11)",
    "thread_5ms": "a thread, CPython's 5 ms switch interval, no frame budget",
    "thread_0.5ms": "a thread, 0.5 ms switch interval, no frame budget",
    "thread": "a thread, 0.5 ms switch interval, texts started only in 60 % of each frame "
              "period after the frame (kansei serve's default)",
    "process": "a child process with its own model (kansei serve --analysis process)",
}


def _pcts(values: list[float]) -> dict[str, float]:
    if not values:
        return {}
    ordered = sorted(values)

    def at(q: float) -> float:
        return ordered[min(len(ordered) - 1, int(q * len(ordered)))]

    return {"p50_ms": round(at(0.5) * 1e3, 3), "p99_ms": round(at(0.99) * 1e3, 3),
            "max_ms": round(ordered[-1] * 1e3, 3), "n": len(ordered)}


def _spread(values: list[float], digits: int = 3) -> dict[str, float]:
    """Median and range over repetitions."""
    if not values:
        return {}
    return {"median": round(statistics.median(values), digits),
            "min": round(min(values), digits), "max": round(max(values), digits),
            "runs": len(values)}


def _load() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):  # Windows
        return None


def _analyser() -> tuple[Any, str]:
    from streamer.errors import DictionaryError, KanseiError
    from streamer.pipeline import load_pipeline

    for mode in ("default", "paper"):
        try:
            return load_pipeline(mode, progress=False), mode
        except (KanseiError, ImportError) as exc:
            print(f"kansei bench: mode {mode} unavailable ({exc})", file=sys.stderr)
    # A KanseiError, so `kansei bench engine` prints one line instead of a traceback.
    raise DictionaryError("no meaning model available for the engine benchmark")


def _progress(what: str) -> None:
    print(f"kansei bench: engine: {what}", file=sys.stderr, flush=True)


def _loop_kinds() -> tuple[str, ...]:
    return ("asyncio", "uvloop") if loops.resolve("auto") == "uvloop" else ("asyncio",)


def _on(loop: str, scenario: Coroutine[Any, Any, Any]) -> Any:
    return loops.run(scenario, loop)


# -- an engine with the WebSocket server, in this process ---------------------------------
class _Probe:
    """An output noting, per frame, its wall time, lateness and stall (skipped included)."""

    def __init__(self, engine: Any) -> None:
        self._engine = engine
        self._seq = -1
        self.times: list[float] = []
        self.lateness: list[float] = []
        self.stalls: list[float] = []

    async def start(self, info: Any) -> None:
        return None

    def send_frame(self, frame: Any) -> None:
        late = self._engine.lateness[-1]
        skipped = frame.seq - self._seq - 1 if self._seq >= 0 else 0
        self._seq = frame.seq
        self.times.append(time.perf_counter())
        self.lateness.append(late)
        self.stalls.append(late + skipped / FPS)

    def send_event(self, event: Any) -> None:
        return None

    def send_params(self, event: Any) -> None:
        return None

    async def close(self) -> None:
        return None

    def since(self, t0: float, t1: float = float("inf")) -> tuple[list[float], list[float]]:
        pick = [i for i, t in enumerate(self.times) if t0 <= t < t1]
        return [self.lateness[i] for i in pick], [self.stalls[i] for i in pick]


@dataclass
class _Running:
    engine: Any
    server: Any
    probe: _Probe
    osc: Any


@asynccontextmanager
async def _running(analyser: Any, *, strategy: str = "broadcast", worker: Any = None,
                   osc: bool = False) -> Any:
    from adapters.osc_in import OscInput
    from adapters.ws_server import WebSocketServer, WsConfig
    from streamer.contract.ratelimit import RateConfig
    from streamer.engine.analysis import InlineWorker
    from streamer.engine.engine import Engine

    engine = Engine(analyser, fps=FPS, rate=RateConfig(rate=1000, burst=1000),
                    worker=worker or InlineWorker())
    server = WebSocketServer(WsConfig(port=0, strategy=strategy, ping_interval=None),
                             control=engine)
    await server.start(engine.info)
    probe = _Probe(engine)
    engine.outputs.extend([server, probe])
    source = None
    if osc:
        source = OscInput("127.0.0.1", 0)
        await source.start(engine.submit)
    task = asyncio.create_task(engine.run())
    try:
        yield _Running(engine, server, probe, source)
    finally:
        engine.stop()
        await task
        if source is not None:
            await source.close()
        await server.close()


@asynccontextmanager
async def _viewer(url: str) -> Any:
    """One WebSocket client reading every message (a browser viewer)."""
    from websockets.asyncio.client import connect

    async with connect(url, compression=None, max_size=None) as ws:
        await ws.recv()

        async def drain() -> None:
            async for _ in ws:
                pass

        reader = asyncio.create_task(drain())
        try:
            yield ws
        finally:
            reader.cancel()


# -- loops: tick, latency, fan-out --------------------------------------------------------
async def _tick(analyser: Any, seconds: float) -> dict[str, Any]:
    async with _running(analyser) as run, _viewer(run.server.ws_url):
        await asyncio.sleep(0.5)
        t0 = time.perf_counter()
        await asyncio.sleep(seconds)
        lateness, stalls = run.probe.since(t0)
        skipped = run.engine.skipped
    return {"fps": FPS, "seconds": seconds, "skipped": skipped, **_pcts(lateness),
            "stall": _pcts(stalls)}


async def _latency(analyser: Any, samples: int) -> dict[str, Any]:
    from websockets.asyncio.client import connect

    texts = ["so happy", "very sad", "angry and furious", "what a surprise", "scared",
             "disgusting", "joy merry", "sorrow dark"]
    out: list[float] = []
    rng = random.Random(0)
    async with _running(analyser) as run, connect(run.server.ws_url, compression=None) as ws:
        await ws.recv()
        last_event = 0
        # The first len(texts) samples meet cold lemma caches; reported apart as "cold".
        for i in range(samples + len(texts)):
            await asyncio.sleep(rng.uniform(0.02, 0.06))  # random phase against the frame grid
            sent = time.perf_counter()
            await ws.send(messages.encode_text(texts[i % len(texts)]))
            while True:
                msg = json.loads(await ws.recv())
                if msg["type"] == "frame" and msg["event"] > last_event:
                    out.append(time.perf_counter() - sent)
                    last_event = msg["event"]
                    break
    cold = out[: len(texts)]
    return {**_pcts(out[len(texts):]), "cold_p50_ms": round(sorted(cold)[len(cold) // 2] * 1e3, 3),
            "cold_max_ms": round(max(cold) * 1e3, 3)}


async def _clients(port: int, count: int, warmup: float, seconds: float,
                   run: _Running | None) -> dict[str, Any]:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "streamer.bench.engine_client", "127.0.0.1", str(port),
        str(count), str(warmup), str(seconds), stdout=asyncio.subprocess.PIPE)
    assert proc.stdout is not None
    connect0 = time.monotonic()
    ready = json.loads(await asyncio.wait_for(proc.stdout.readline(), 300))
    connect_s = time.monotonic() - connect0
    await asyncio.sleep(warmup + 0.1)
    cpu0, wall0, t0 = time.process_time(), time.monotonic(), time.perf_counter()
    skipped0 = run.engine.skipped if run is not None else 0
    await asyncio.sleep(seconds - 0.2)
    cpu = (time.process_time() - cpu0) / (time.monotonic() - wall0)
    stdout, _ = await proc.communicate()
    result = json.loads(stdout.decode().strip().splitlines()[-1])
    out: dict[str, Any] = {"clients": ready["ready"], "connect_s": round(connect_s, 2),
                           "frames_per_s_per_client": round(result["per_client_fps"], 2),
                           "server_cpu_core_fraction": round(cpu, 3)}
    if run is not None:
        lateness, stalls = run.probe.since(t0)
        out["tick_lateness"] = _pcts(lateness)
        out["stall"] = _pcts(stalls)
        out["ticks_skipped"] = run.engine.skipped - skipped0
        out["skipped_client_frames"] = run.server.frames_skipped
    return out


async def _fanout(analyser: Any, count: int, strategy: str, seconds: float) -> dict[str, Any]:
    async with _running(analyser, strategy=strategy) as run:
        return await _clients(run.server.port, count, 1.0, seconds, run)


async def _bare(count: int, seconds: float) -> dict[str, Any]:
    """websockets.broadcast of a fixed 300-byte text at 60 Hz, no engine: the yardstick."""
    assert FRAME_MARKER.decode() in '{"type":"frame"}'
    from websockets.asyncio.server import broadcast, serve

    clients: set[Any] = set()

    async def handler(ws: Any) -> None:
        clients.add(ws)
        try:
            await ws.wait_closed()
        finally:
            clients.discard(ws)

    message = ('{"type":"frame",' + '"x":' + '"' + "x" * 300 + '"}')[:299] + "}"
    async with serve(handler, "127.0.0.1", 0, compression=None, ping_interval=None) as srv:
        port = next(iter(srv.sockets)).getsockname()[1]
        stop = asyncio.Event()

        async def ticker() -> None:
            loop = asyncio.get_running_loop()
            start = loop.time()
            n = 0
            while not stop.is_set():
                n += 1
                await asyncio.sleep(max(0.0, start + n / FPS - loop.time()))
                broadcast(clients, message)

        tick = asyncio.create_task(ticker())
        out = await _clients(port, count, 1.0, seconds, None)
        stop.set()
        await tick
    return out


async def _bounded(scenario: Coroutine[Any, Any, dict[str, Any]]) -> dict[str, Any]:
    try:
        return await asyncio.wait_for(scenario, 180)
    except TimeoutError:
        return {"error": "did not finish within 180 s"}


async def _loop_report(analyser: Any, quick: bool) -> dict[str, Any]:
    load = 2.5 if quick else 6.0
    out: dict[str, Any] = {"loop": loops.current()}
    _progress(f"{out['loop']}: tick lateness, one viewer")
    out["tick"] = await _tick(analyser, 3.0 if quick else 10.0)
    _progress(f"{out['loop']}: text -> frame latency")
    out["text_to_frame"] = await _latency(analyser, 40 if quick else 150)
    fan: dict[str, Any] = {}
    _progress(f"{out['loop']}: bare websockets.broadcast, 1000 clients")
    fan["bare_broadcast_300B_1000"] = await _bounded(_bare(1000, load))
    strategies = ("broadcast", "tasks") if out["loop"] == "asyncio" else ("broadcast",)
    for strategy in strategies:
        for count in (100, 1000):
            _progress(f"{out['loop']}: {strategy}, {count} clients")
            fan[f"{strategy}_{count}"] = await _bounded(
                _fanout(analyser, count, strategy, load))
    out["fanout"] = fan
    return out


# -- analysis: where text is analysed, under a burst of senders ---------------------------
def _worker(kind: str, process: Any) -> Any:
    from streamer.engine.analysis import BUDGET_SHARE, InlineWorker, ThreadWorker

    makers: dict[str, Callable[[], Any]] = {
        "inline": InlineWorker,
        "thread_5ms": lambda: ThreadWorker(switch_interval=None, frame_share=None),
        "thread_0.5ms": lambda: ThreadWorker(frame_share=None),
        "thread": lambda: ThreadWorker(frame_share=BUDGET_SHARE),
        "process": lambda: process,
    }
    return makers[kind]()


class _Kept:
    """A process worker kept alive across slices (its children load the model once)."""

    def __init__(self, worker: Any) -> None:
        self.inner = worker
        self.capacity = worker.capacity
        self.frame_share = worker.frame_share

    def start(self) -> None:
        self.inner.start()

    def run(self, analyser: Any, text: str, done: Any) -> None:
        self.inner.run(analyser, text, done)

    def hold(self) -> None:
        self.inner.hold()

    def release(self, seconds: float) -> None:
        self.inner.release(seconds)

    def close(self) -> None:
        return None


@dataclass(frozen=True)
class _Burst:
    senders: int
    chars: int
    period: float
    viewers: int = 0  # WebSocket clients besides the watching one (a separate process)


async def _slice(analyser: Any, worker: Any, burst: _Burst, idle: float,
                 busy: float) -> dict[str, Any]:
    async with _running(analyser, worker=worker, osc=True) as run, \
            _viewer(run.server.ws_url):
        crowd = None
        if burst.viewers:
            crowd = await asyncio.create_subprocess_exec(
                sys.executable, "-m", "streamer.bench.engine_client", "127.0.0.1",
                str(run.server.port), str(burst.viewers), "0", str(idle + busy + 30),
                stdout=asyncio.subprocess.PIPE)
            assert crowd.stdout is not None
            await asyncio.wait_for(crowd.stdout.readline(), 300)  # all connected
        await asyncio.sleep(0.5)
        t0 = time.perf_counter()
        await asyncio.sleep(idle)
        t1 = time.perf_counter()
        child = getattr(worker, "inner", None)
        child_cpu0 = await _child(child, time.process_time)
        cpu0 = time.process_time()
        gen = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "streamer.bench.engine_senders", run.server.ws_url,
            str(run.osc.port), str(burst.senders), str(burst.chars), str(busy),
            str(burst.period), stdout=asyncio.subprocess.PIPE)
        stdout, _ = await gen.communicate()
        t2 = time.perf_counter()
        cpu = (time.process_time() - cpu0) / (t2 - t1)
        child_cpu1 = await _child(child, time.process_time)
        child_rss = await _child(child, rss_mb)
        result = json.loads(stdout.decode().strip().splitlines()[-1])
        if crowd is not None:
            crowd.kill()
            await crowd.wait()
        idle_late, idle_stall = run.probe.since(t0, t1)
        busy_late, busy_stall = run.probe.since(t1, t2)
        return {
            "idle": (idle_late, idle_stall), "busy": (busy_late, busy_stall),
            "cpu": cpu, "child_cpu": None if child_cpu0 is None or child_cpu1 is None
            else (child_cpu1 - child_cpu0) / (t2 - t1),
            "rss": rss_mb(), "child_rss": child_rss,
            "texts": result["texts"], "reflected": result["reflected"],
            "dropped": run.engine.dropped, "coalesced": run.engine.coalesced,
            "text_to_frame": result["text_to_frame"], "drain": result["burst_last_frame"],
        }


async def _child(worker: Any, job: Callable[[], Any]) -> Any:
    if worker is None:
        return None
    return await asyncio.wrap_future(worker.submit(job))


def _summary(slices: list[dict[str, Any]]) -> dict[str, Any]:
    def pooled(phase: str, which: int) -> list[float]:
        return [v for s in slices for v in s[phase][which]]

    def p99(values: list[float]) -> float:
        return _pcts(values).get("p99_ms", 0.0)

    out: dict[str, Any] = {
        "lateness_idle": _pcts(pooled("idle", 0)), "lateness_busy": _pcts(pooled("busy", 0)),
        "stall_idle": _pcts(pooled("idle", 1)), "stall_busy": _pcts(pooled("busy", 1)),
        # The target: busy p99 within 2 ms of idle, slice by slice (idle and busy of one
        # slice are seconds apart, so they share the machine's load of the moment).
        "lateness_p99_busy_minus_idle_ms": _spread(
            [p99(s["busy"][0]) - p99(s["idle"][0]) for s in slices]),
        "stall_p99_busy_minus_idle_ms": _spread(
            [p99(s["busy"][1]) - p99(s["idle"][1]) for s in slices]),
        "text_to_frame": _pcts([v for s in slices for v in s["text_to_frame"]]),
        "burst_drained": _pcts([v for s in slices for v in s["drain"]]),
        "texts": sum(s["texts"] for s in slices),
        "reflected": sum(s["reflected"] for s in slices),
        "dropped": sum(s["dropped"] for s in slices),
        "coalesced": sum(s["coalesced"] for s in slices),
        "engine_cpu_core_fraction": _spread([s["cpu"] for s in slices]),
        "engine_rss_mb": round(max(s["rss"] or 0.0 for s in slices), 1),
    }
    if slices[0]["child_cpu"] is not None:
        out["child_cpu_core_fraction"] = _spread([s["child_cpu"] for s in slices])
        out["child_rss_mb"] = round(max(s["child_rss"] or 0.0 for s in slices), 1)
    return out


def _interleaved(kinds: tuple[str, ...], repeats: int) -> Iterator[str]:
    """Each kind once per round, the order rotated so no kind always follows another."""
    for r in range(repeats):
        yield from kinds[r % len(kinds):] + kinds[: r % len(kinds)]


async def _analysis(analyser: Any, mode: str, burst: _Burst, kinds: tuple[str, ...],
                    repeats: int, idle: float, busy: float) -> dict[str, Any]:
    from streamer.engine.analysis import ProcessWorker
    from streamer.pipeline import load_pipeline

    # Measured warm, as serve runs (its loader warms the pipeline; so does a process
    # worker's child): a cold speller's build on the first typo is not the analysis's cost.
    warm = getattr(analyser, "warm", None)
    if callable(warm):
        warm()
    process = None
    if "process" in kinds:
        process = ProcessWorker(functools.partial(load_pipeline, mode, progress=False))
        process.start()
        assert process.ready is not None
        await asyncio.wrap_future(process.ready)
    slices: dict[str, list[dict[str, Any]]] = {kind: [] for kind in kinds}
    try:
        for kind in _interleaved(kinds, repeats):
            _progress(f"analysis: {kind}, {burst.senders} x {burst.chars} characters")
            worker = _Kept(process) if kind == "process" else _worker(kind, process)
            slices[kind].append(await _slice(analyser, worker, burst, idle, busy))
    finally:
        if process is not None:
            process.close()
    return {"senders": burst.senders, "chars": burst.chars, "every_s": burst.period,
            "viewers": burst.viewers + 1,
            "slices_per_kind": repeats, "idle_s": idle, "busy_s": busy,
            "workers": {kind: {"what": WORKER_KINDS[kind], **_summary(slices[kind])}
                        for kind in kinds}}


# -- idle serve: a real kansei serve process ----------------------------------------------
def _total(values: list[float | None]) -> float | None:
    return None if any(v is None for v in values) else sum(v for v in values if v is not None)


async def _idle_serve(loop: str, viewer: bool, seconds: float,
                      analysis: str = "thread") -> dict[str, Any]:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "streamer", "serve", "--ws", "127.0.0.1:0", "--loop", loop,
        "--analysis", analysis, stderr=asyncio.subprocess.PIPE)
    assert proc.stderr is not None
    try:
        url = ""
        # A thread worker's serve loads its model after listening (and then the speller, in
        # the background): idle is measured after that, not during it.
        ready = analysis == "process"
        while not (url and ready):
            line = (await asyncio.wait_for(proc.stderr.readline(), 300)).decode()
            if not line:
                raise RuntimeError("kansei serve exited before listening")
            if "listening:" in line:
                url = line.split()[2]
            ready = ready or "meaning model ready" in line

        async def measure() -> dict[str, Any]:
            await asyncio.sleep(4.0)  # settle after start (a process worker, the speller)
            # The process and its children (a process worker's), as one.
            pids = [proc.pid, *descendants(proc.pid)]
            cpu0, t0 = _total([cpu_seconds(p) for p in pids]), time.monotonic()
            await asyncio.sleep(seconds)
            cpu1, t1 = _total([cpu_seconds(p) for p in pids]), time.monotonic()
            share = None if cpu0 is None or cpu1 is None else (cpu1 - cpu0) / (t1 - t0)
            return {"cpu_core_percent": None if share is None else 100 * share,
                    "rss_mb": _total([rss_mb(p) for p in pids]), "processes": len(pids)}

        if viewer:
            async with _viewer(url):
                return await measure()
        return await measure()
    finally:
        proc.terminate()
        await proc.wait()


def _idle_report(quick: bool) -> dict[str, Any]:
    seconds = 4.0 if quick else 15.0
    repeats = 1 if quick else 3
    runs: dict[str, list[dict[str, Any]]] = {}
    configs = [(loop, viewer, "thread") for loop in _loop_kinds() for viewer in (False, True)]
    configs.append((loops.resolve("auto"), False, "process"))
    for _ in range(repeats):
        for loop, viewer, analysis in configs:
            key = f"{loop}_{'one_viewer' if viewer else 'no_client'}"
            key += "_analysis_process" if analysis == "process" else ""
            _progress(f"idle serve: {key}, {seconds:g} s")
            runs.setdefault(key, []).append(
                asyncio.run(_idle_serve(loop, viewer, seconds, analysis)))
    out: dict[str, Any] = {"seconds": seconds, "fps": FPS}
    for key, values in runs.items():
        cpu = [v["cpu_core_percent"] for v in values if v["cpu_core_percent"] is not None]
        rss = [v["rss_mb"] for v in values if v["rss_mb"] is not None]
        out[key] = {"cpu_core_percent": _spread(cpu, 2) or None,
                    "rss_mb": _spread(rss, 1) or None, "processes": values[0]["processes"]}
    out["targets"] = {"cpu_core_percent": 1.0, "rss_mb": 150.0}
    return out


# -- the report ---------------------------------------------------------------------------
def _report(quick: bool) -> dict[str, Any]:
    raise_nofile(4096)
    out: dict[str, Any] = {"load_average_start": _load()}
    out["idle_serve"] = _idle_report(quick)
    analyser, mode = _analyser()
    analyser.analyse("hello")
    settle_heap()  # as kansei serve does
    out["mode"] = mode
    out["loops"] = {loop: _on(loop, _loop_report(analyser, quick)) for loop in _loop_kinds()}
    repeats = 1 if quick else 4
    idle, busy = (1.5, 3.0) if quick else (3.0, 6.0)
    kinds = tuple(WORKER_KINDS)
    # On kansei serve's own loop: the figures are the default's.
    out["analysis"] = _on(loops.DEFAULT, _analysis(analyser, mode, _Burst(50, 1000, 0.5),
                                                   kinds, repeats, idle, busy))
    out["analysis"]["loop"] = loops.DEFAULT
    # Bursts back to back (the next one 50 ms after the last text is shown): the worker
    # is busy nearly all the time, the worst case for a lock shared with the frame loop.
    out["analysis"]["saturated"] = _on(loops.DEFAULT, _analysis(
        analyser, mode, _Burst(50, 1000, 0.05), ("thread_0.5ms", "thread", "process"),
        max(1, repeats // 2), idle, busy))
    out["analysis"]["long"] = _on(loops.DEFAULT, _analysis(
        analyser, mode, _Burst(5, 10_000, 1.0), ("thread_0.5ms", "thread", "process"),
        max(1, repeats // 2), idle, busy))
    out["targets"] = {"tick_p99_ms": 2.0, "text_to_frame_p99_ms": 20.0,
                      "cpu_1000_clients_core_fraction": 1.0,
                      "analysis_lateness_p99_busy_minus_idle_ms": 2.0}
    out["load_average_end"] = _load()
    return out


def report(args: argparse.Namespace) -> dict[str, Any]:
    return _report(bool(getattr(args, "quick", False)))
