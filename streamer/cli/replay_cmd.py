"""``kansei replay FILE``: play a recording back to WebSocket / OSC / a new recording at its
original timing (``--speed`` scales it)."""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from pathlib import Path
from typing import Any

from streamer.engine.clock import MonotonicClock
from streamer.engine.ports import Output
from streamer.engine.replay import Player
from streamer.engine.settings import Endpoint
from streamer.errors import ConfigError
from streamer.wire.recording import read_recording

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("replay", help="play a recording back to outputs",
                              description="Play a kansei recording back at its original timing.")
    p.add_argument("file", type=Path, metavar="FILE", help="a recording made with --record")
    p.add_argument("--ws", metavar="HOST:PORT", help="serve it over WebSocket + the viewer")
    p.add_argument("--osc", metavar="HOST:PORT", help="send it as OSC bundles")
    p.add_argument("--record", type=Path, metavar="FILE", help="record it again")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow listening on non-loopback addresses")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        raise ConfigError(f"--speed must be > 0, got {args.speed}")
    recording = read_recording(args.file)
    if recording.torn:
        print(f"kansei: {args.file}: last line was cut off (writer killed); ignored it",
              file=sys.stderr)
    asyncio.run(_replay(args, recording))
    return 0


async def _replay(args: argparse.Namespace, recording: Any) -> None:
    from adapters.ws_server import WebSocketServer, WsConfig

    outputs: list[Output] = []
    if args.ws is not None:
        endpoint = Endpoint.parse(args.ws, "--ws")
        if not endpoint.is_loopback and not args.allow_remote:
            raise ConfigError(f"--ws {endpoint} is not loopback; pass --allow-remote")
        outputs.append(WebSocketServer(WsConfig(endpoint.host, endpoint.port,
                                                tuple(args.allow_origin))))
    if args.osc is not None:
        from adapters.osc_out import OscOutput

        endpoint = Endpoint.parse(args.osc, "--osc")
        outputs.append(OscOutput(endpoint.host, endpoint.port))
    if args.record is not None:
        from adapters.recorder import Recorder

        outputs.append(Recorder(args.record))
    player = Player(recording, outputs, MonotonicClock(), args.speed)
    loop = asyncio.get_running_loop()
    started: list[Output] = []
    playing: asyncio.Future[int] | None = None
    interrupted = False

    def stop() -> None:
        nonlocal interrupted
        interrupted = True
        player.stop()
        # The player may be asleep until a far-off frame (a long pause, a tiny --speed):
        # stopping must not wait for it.
        if playing is not None:
            playing.cancel()

    # Before the listening line: a client that reads it may signal us at once.
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop)
    try:
        for output in outputs:
            await output.start(recording.info)
            started.append(output)
            if isinstance(output, WebSocketServer):
                print(f"kansei: listening: {output.ws_url}  {output.http_url}",
                      file=sys.stderr, flush=True)
        playing = asyncio.ensure_future(player.run())
        try:
            await playing
        except asyncio.CancelledError:
            if not interrupted:
                raise
        print(f"kansei: replayed {player.sent} frames", file=sys.stderr, flush=True)
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
        for output in reversed(started):
            await output.close()
