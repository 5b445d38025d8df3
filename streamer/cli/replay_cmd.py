"""``kansei replay FILE``: play a recording back to the same outputs ``serve`` feeds — the
viewer, OSC, VMC, VTube Studio, VRChat, a new recording, the preview — at its original timing
(``--speed`` scales it). With no output named, it plays to the viewer."""

from __future__ import annotations

import argparse
import asyncio
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

from streamer.cli.commands import HelpFormatter, summary
from streamer.contract.ports import Output
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.engine.clock import MonotonicClock
from streamer.engine.replay import Player
from streamer.engine.settings import TOP, ServeSettings, load_settings
from streamer.errors import ConfigError
from streamer.wire.recording import RecordingReader

__all__ = ["register", "run"]

_EXAMPLES = """\
examples:
  kansei replay session.jsonl                       watch it in the viewer
  kansei replay session.jsonl --vmc 127.0.0.1:39539 --speed 0.5
  kansei replay session.jsonl --record copy.jsonl   re-record it
"""


def _specs() -> tuple[AdapterSpec, ...]:
    from adapters.registry import for_command

    return for_command("replay")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "replay", help=summary("replay"),
        description="Play a recording made with `kansei serve --record` back at its original "
                    "timing, to any of the outputs serve has. With none named, it plays to "
                    "the viewer.",
        epilog=_EXAMPLES, formatter_class=HelpFormatter)
    p.add_argument("file", type=Path, metavar="FILE", help="a recording made with --record")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--config", type=Path, metavar="FILE",
                   help="TOML settings: the outputs' sections apply (flags override)")
    # The engine keys a replay and its outputs use.
    TOP.add_flags(p, only=("face", "allow_remote", "loop"))
    for spec in _specs():
        for section in spec.sections:
            section.add_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        raise ConfigError(f"--speed must be > 0, got {args.speed}")
    specs = _specs()
    settings = load_settings(args.config, args, specs, "replay")
    if not settings.adapters:
        ws = next(spec for spec in specs if spec.name == "ws")
        settings = _with(settings, ws)
        print("kansei: no output named: playing to the viewer (add --osc, --vmc, --vts, "
              "--vrchat, --record or --preview for others)", file=sys.stderr, flush=True)
    from streamer.engine import loops

    with RecordingReader(args.file) as recording:  # the header now, each line as played
        loops.run(_replay(settings, specs, recording, args.speed), settings.loop)
        if recording.torn:
            print(f"kansei: {args.file}: last line was cut off (writer killed); ignored it",
                  file=sys.stderr)
    return 0


def _with(settings: ServeSettings, spec: AdapterSpec) -> ServeSettings:
    import dataclasses

    return dataclasses.replace(settings, adapters={spec.name: spec.settings({})})


async def _replay(settings: ServeSettings, specs: Sequence[AdapterSpec],
                  recording: RecordingReader, speed: float) -> None:
    from streamer.cli.serve_cmd import build_adapters, say, show_links
    from streamer.cli.stopping import install_stop_handlers
    from streamer.userconfig import config_dir

    ctx = BuildContext(control=None, fps=recording.info.fps, allow_remote=settings.allow_remote,
                       face=settings.face, config_dir=config_dir(), core=settings.core)
    built = build_adapters(settings, specs, ctx)
    outputs = [cast(Output, adapter) for _, adapter in built]
    player = Player(recording, outputs, MonotonicClock(), speed)
    started: list[tuple[AdapterSpec, Any]] = []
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
    uninstall = install_stop_handlers(asyncio.get_running_loop(), stop)
    try:
        for (spec, _), output in zip(built, outputs, strict=True):
            await output.start(recording.info)
            started.append((spec, output))
            for line in spec.describe(output).splitlines():
                say(line)
        show_links(started)
        playing = asyncio.ensure_future(player.run())
        try:
            await playing
        except asyncio.CancelledError:
            if not interrupted:
                raise
        say(f"replayed {player.sent} frames")
    finally:
        uninstall()
        for _, adapter in reversed(started):
            await adapter.close()
