"""``kansei bench outputs``: what the avatar outputs cost per frame (JSON).

* ``per_frame_us``: ``send_frame`` of each output alone, microseconds per frame over a few
  seconds of animated frames (expressions, blinks, speech), best of 3 runs — mapping,
  encoding and the ``send`` system calls to a loopback receiver. VTube Studio's receiver is
  a stand-in VTS in its own process (:mod:`streamer.bench.vts`) that answers every request.
* ``engine_60fps``: the real engine at 60 fps with one WebSocket viewer connected, alone and
  with the avatar outputs added, while texts arrive twice a second: process CPU as a share
  of one core (median of interleaved repeats), and the difference each set of outputs adds
  to WebSocket alone. The machine is shared, so ``loadavg`` (1 min, before and after; None
  where the OS has none) says how busy it was.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import sys
import time
from collections.abc import Callable
from typing import Any, Final

from streamer.bench import vts
from streamer.contract.frame import Frame

__all__ = ["report"]

_TEXTS = ("so happy", "what a surprise", "scared of the dark", "angry and furious",
          "disgusting", "very sad and gloomy", "hello there")


def _frames(count: int, fps: float = 60.0) -> list[Frame]:
    from streamer.animation import AnimationConfig, Animator, Target
    from streamer.vocab import EMOTIONS

    animator = Animator(AnimationConfig(seed=7))
    frames: list[Frame] = []
    for seq in range(count):
        t = seq / fps
        if seq % 30 == 0:  # a new expression twice a second
            emotion = EMOTIONS[(seq // 30) % len(EMOTIONS)]
            animator.trigger(Target.make({"AU12": 0.7, "AU04": 0.4, "AU26": 0.5},
                                         {emotion: 0.8}), t)
        state = animator.sample(t)
        frames.append(Frame(seq, t, state.au, state.emotions, seq // 30, state.head,
                            state.gaze, state.visemes))
    return frames


def _loadavg() -> float | None:
    getloadavg: Callable[[], tuple[float, float, float]] | None = getattr(
        os, "getloadavg", None)
    return round(getloadavg()[0], 2) if getloadavg is not None else None


class _Sink:
    """A loopback UDP receiver that drains what it gets (so sends never meet a full buffer)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = int(self.sock.getsockname()[1])
        self.received = 0

    def drain(self) -> None:
        while True:
            try:
                self.sock.recv(65536)
            except BlockingIOError:
                return
            self.received += 1

    def close(self) -> None:
        self.sock.close()


_UDP: Final = ("osc", "vmc_vrm0", "vmc_arkit", "vrchat")


def _outputs(sinks: dict[str, _Sink], vts_url: str) -> dict[str, Any]:
    from adapters.osc_out import OscOutput
    from adapters.vmc import VmcOutput
    from adapters.vrchat import VrchatOutput
    from streamer.rigs import load_rig

    return {
        "osc": OscOutput("127.0.0.1", sinks["osc"].port),
        "vmc_vrm0": VmcOutput("127.0.0.1", sinks["vmc_vrm0"].port, load_rig("vrm0")),
        "vmc_arkit": VmcOutput("127.0.0.1", sinks["vmc_arkit"].port, load_rig("arkit")),
        "vrchat": VrchatOutput("127.0.0.1", sinks["vrchat"].port, load_rig("vrchat")),
        "vts": vts.vts_output(vts_url),
    }


async def _start(name: str, output: Any, info: Any) -> None:
    await output.start(info)
    if name == "vts":
        await vts.ready(output)


async def _per_frame(frames: list[Frame]) -> dict[str, float]:
    from streamer.contract.ports import EngineInfo

    names = (*_UDP, "vts")
    sinks = {name: _Sink() for name in _UDP}
    best = dict.fromkeys(names, float("inf"))
    try:
        async with vts.standin() as vts_url:
            await _per_frame_runs(frames, sinks, vts_url, best, EngineInfo(fps=60))
    finally:
        for sink in sinks.values():
            sink.close()
    return {name: round(seconds / len(frames) * 1e6, 2) for name, seconds in best.items()}


async def _per_frame_runs(frames: list[Frame], sinks: dict[str, _Sink], vts_url: str,
                          best: dict[str, float], info: Any) -> None:
    for _ in range(3):
        for name, output in _outputs(sinks, vts_url).items():  # fresh state each run
            await _start(name, output, info)
            if name == "vts":
                # A burst outruns VTS's answers; measure the sends, not the in-flight cap.
                output.client.max_in_flight = len(frames) + 1
            start = time.perf_counter()
            for i, frame in enumerate(frames):
                output.send_frame(frame)
                if i % 30 == 29 and name in sinks:
                    sinks[name].drain()
            best[name] = min(best[name], time.perf_counter() - start)
            await output.close()


async def _engine_run(analyser: Any, extra: list[str], seconds: float,
                      vts_url: str) -> dict[str, Any]:
    from websockets.asyncio.client import connect

    from adapters.ws_server import WebSocketServer, WsConfig
    from streamer.contract.frame import TextEvent
    from streamer.contract.ratelimit import RateConfig
    from streamer.engine.engine import Engine

    sinks = {name: _Sink() for name in _UDP}
    engine = Engine(analyser, fps=60, rate=RateConfig(rate=1000, burst=1000))
    server = WebSocketServer(WsConfig(port=0, ping_interval=None), control=engine)
    await server.start(engine.info)
    engine.outputs.append(server)
    outputs = _outputs(sinks, vts_url)
    for name in extra:
        await _start(name, outputs[name], engine.info)
        engine.outputs.append(outputs[name])
    task = asyncio.create_task(engine.run())
    received = 0
    try:
        async with connect(server.ws_url, compression=None) as ws:
            async def viewer() -> None:
                nonlocal received
                async for _ in ws:
                    received += 1

            reading = asyncio.create_task(viewer())
            await asyncio.sleep(0.5)  # warm-up
            cpu0, wall0, frames0 = time.process_time(), time.monotonic(), engine.frame_count
            lateness0 = len(engine.lateness)
            n = 0
            while time.monotonic() - wall0 < seconds:
                engine.submit(TextEvent(_TEXTS[n % len(_TEXTS)], source="bench"))
                n += 1
                for _ in range(5):
                    await asyncio.sleep(0.1)
                    for sink in sinks.values():
                        sink.drain()
            wall = time.monotonic() - wall0
            cpu = (time.process_time() - cpu0) / wall
            frames = engine.frame_count - frames0
            lateness = sorted(list(engine.lateness)[lateness0:])
            reading.cancel()
    finally:
        engine.stop()
        await task
        for name in extra:
            await outputs[name].close()
        await server.close()
        for sink in sinks.values():
            sink.close()
    p99 = lateness[min(len(lateness) - 1, int(0.99 * len(lateness)))] if lateness else 0.0
    return {"outputs": ["ws", *extra], "core_fraction": round(cpu, 4),
            "frames_per_s": round(frames / wall, 1), "viewer_messages": received,
            "tick_late_p99_ms": round(p99 * 1e3, 3)}


async def _engine(seconds: float, repeats: int) -> dict[str, Any]:
    from streamer.bench.engine import _analyser

    analyser, mode = _analyser()
    scenarios = {
        "ws": [],
        "ws+vmc": ["vmc_vrm0"],
        "ws+vrchat": ["vrchat"],
        "ws+vmc+vrchat": ["vmc_vrm0", "vrchat"],
        "ws+vts": ["vts"],
        "ws+vmc+vrchat+vts": ["vmc_vrm0", "vrchat", "vts"],
        "ws+vmc_arkit+vrchat+osc": ["vmc_arkit", "vrchat", "osc"],
    }
    load_before = _loadavg()
    samples: dict[str, list[dict[str, Any]]] = {name: [] for name in scenarios}
    # Interleaved repeats: a neighbour's burst on the shared machine hits every scenario
    # alike instead of one of them.
    for round_ in range(repeats):
        for name, extra in scenarios.items():
            print(f"kansei bench: outputs: engine with {name} ({round_ + 1}/{repeats}) ...",
                  file=sys.stderr, flush=True)
            async with vts.standin() as vts_url:
                samples[name].append(await _engine_run(analyser, extra, seconds, vts_url))
    runs: dict[str, Any] = {}
    for name, got in samples.items():
        fractions = sorted(run["core_fraction"] for run in got)
        runs[name] = {**got[len(got) // 2], "core_fraction": fractions[len(fractions) // 2],
                      "core_fraction_all": [run["core_fraction"] for run in got]}
    base = runs["ws"]["core_fraction"]
    for run in runs.values():
        run["more_than_ws_alone"] = round(run["core_fraction"] - base, 4)
    return {"model": mode, "seconds": seconds, "repeats": repeats,
            "loadavg_before": load_before, "loadavg_after": _loadavg(), "runs": runs}


def report(args: argparse.Namespace) -> dict[str, Any]:
    quick = bool(getattr(args, "quick", False))
    frames = _frames(120 if quick else 600)
    per_frame = asyncio.run(_per_frame(frames))
    engine = asyncio.run(_engine(1.0 if quick else 5.0, 1 if quick else 3))
    return {"per_frame_us": per_frame, "frames": len(frames), "engine_60fps": engine,
            "cpu_count": os.cpu_count()}
