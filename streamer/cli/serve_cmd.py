"""``kansei serve``: the live engine — text in (WebSocket, stdin, OSC), frames out
(WebSocket + the web viewer, OSC, a recording, the MJPEG preview).

Settings come from ``--config FILE`` (TOML, see :mod:`streamer.engine.settings`), then
flags override. Ctrl-C / SIGTERM stop it cleanly: the recording is closed with its end line,
sockets are closed, exit status 0.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import logging
import signal
import sys
from pathlib import Path
from typing import Any, TextIO

from streamer.engine.engine import Analyser, Engine, settle_heap
from streamer.engine.ports import Input, Output
from streamer.engine.ratelimit import RateConfig
from streamer.engine.settings import (
    DEFAULT_MAX_TEXT_CHARS,
    DEFAULT_PREVIEW,
    Endpoint,
    ServeSettings,
    load_toml,
)
from streamer.errors import ConfigError

__all__ = ["register", "run", "serve", "settings_from_args"]

log = logging.getLogger(__name__)


def register(subparsers: Any) -> None:
    from streamer.expression.params import add_synthesis_flags

    p = subparsers.add_parser(
        "serve",
        help="run the live engine (WebSocket viewer, OSC, stdin, recording)",
        description="Run the real-time engine: text in, animated Action Units out.",
    )
    p.add_argument("--config", type=Path, metavar="FILE", help="TOML settings (flags override)")
    p.add_argument("--mode", choices=("default", "paper"), help="meaning model (default: default)")
    p.add_argument("--fps", type=float, help="frame rate (default 60)")
    p.add_argument("--ws", metavar="HOST:PORT",
                   help="WebSocket + viewer HTTP address (default 127.0.0.1:8765; port 0 = any)")
    p.add_argument("--allow-origin", action="append", dest="allow_origin", metavar="ORIGIN",
                   help="also accept WebSocket input from this browser Origin (repeatable)")
    p.add_argument("--allow-remote", action="store_true", default=None,
                   help="allow listening on non-loopback addresses")
    p.add_argument("--max-message-bytes", type=int, metavar="N",
                   help="largest WebSocket message accepted (default 65536)")
    p.add_argument("--rate", type=float, metavar="N",
                   help="text events per second per sender before coalescing (default 5)")
    p.add_argument("--burst", type=int, metavar="N", help="token-bucket burst (default 10)")
    p.add_argument("--max-text-chars", type=int, metavar="N",
                   help=f"longest text event accepted (default {DEFAULT_MAX_TEXT_CHARS})")
    p.add_argument("--ws-strategy", choices=("broadcast", "tasks"),
                   help="how frames reach WebSocket clients (default broadcast)")
    p.add_argument("--stdin", action="store_true", default=None,
                   help="read one text event per line from standard input")
    p.add_argument("--osc-in", metavar="HOST:PORT", help="listen for /kansei/text over UDP")
    p.add_argument("--osc", metavar="HOST:PORT", help="send frames as OSC bundles over UDP")
    p.add_argument("--record", type=Path, metavar="FILE", help="record the AU timeline (JSONL)")
    p.add_argument("--preview", nargs="?", const=str(DEFAULT_PREVIEW), metavar="HOST:PORT",
                   help=f"MJPEG preview server (default address {DEFAULT_PREVIEW})")
    p.add_argument("--seed", type=int, help="seed of the idle layer (blinks, micro-movement)")
    add_synthesis_flags(p)
    p.set_defaults(func=run)


def settings_from_args(args: argparse.Namespace) -> tuple[ServeSettings, Any]:
    """The effective settings and synthesis parameters (file, then flags)."""
    from streamer.expression.params import params_from_args
    from streamer.expression.synthesis import SynthesisParams

    values: dict[str, Any] = load_toml(args.config) if args.config is not None else {}
    flags = {
        "mode": args.mode,
        "fps": args.fps,
        "ws": None if args.ws is None else Endpoint.parse(args.ws, "--ws"),
        "allow_remote": args.allow_remote,
        "max_message_bytes": args.max_message_bytes,
        "rate": args.rate,
        "burst": args.burst,
        "max_text_chars": args.max_text_chars,
        "strategy": args.ws_strategy,
        "stdin": args.stdin,
        "osc_in": None if args.osc_in is None else Endpoint.parse(args.osc_in, "--osc-in"),
        "osc_out": None if args.osc is None else Endpoint.parse(args.osc, "--osc"),
        "record": args.record,
        "preview": None if args.preview is None else Endpoint.parse(args.preview, "--preview"),
    }
    values.update({k: v for k, v in flags.items() if v is not None})
    if args.allow_origin:
        values["allow_origins"] = tuple(values.get("allow_origins", ())) + tuple(args.allow_origin)
    if args.seed is not None:
        values["animation"] = dataclasses.replace(
            values.get("animation") or ServeSettings().animation, seed=args.seed)
    try:
        base = SynthesisParams(**values.get("synthesis", {}))
    except TypeError as exc:
        raise ConfigError(f"config [synthesis]: {exc}") from None
    params = params_from_args(args, base)
    settings = ServeSettings(**values).check()
    return settings, params


def run(args: argparse.Namespace) -> int:
    from streamer.pipeline import load_pipeline

    settings, params = settings_from_args(args)
    pipeline = load_pipeline(settings.mode, params, progress=sys.stderr.isatty(),
                             max_chars=settings.max_text_chars)
    asyncio.run(serve(settings, pipeline))
    return 0


def _say(line: str) -> None:
    print(f"kansei: {line}", file=sys.stderr, flush=True)


async def serve(settings: ServeSettings, analyser: Analyser, *,
                stdin: TextIO | None = None) -> None:
    """Run until SIGINT/SIGTERM (or :meth:`Engine.stop`)."""
    from adapters.ws_server import WebSocketServer, WsConfig

    engine = Engine(analyser, fps=settings.fps, animation=settings.animation,
                    rate=RateConfig(settings.rate, settings.burst))
    ws = WebSocketServer(
        WsConfig(settings.ws.host, settings.ws.port, settings.allow_origins,
                 settings.max_message_bytes, strategy=settings.strategy),
        control=engine,
    )
    outputs: list[Output] = [ws]
    inputs: list[Input] = []
    if settings.osc_out is not None:
        from adapters.osc_out import OscOutput

        outputs.append(OscOutput(settings.osc_out.host, settings.osc_out.port))
    if settings.record is not None:
        from adapters.recorder import Recorder

        outputs.append(Recorder(settings.record))
    if settings.osc_in is not None:
        from adapters.osc_in import OscInput

        inputs.append(OscInput(settings.osc_in.host, settings.osc_in.port))
    if settings.stdin:
        from adapters.stdin_in import StdinInput

        inputs.append(StdinInput(stdin))
    # Touch the model once so the first real text does not pay for cold caches in a tick.
    analyser.analyse("hello")
    settle_heap()
    preview: Any = None
    running = False
    started: list[Output] = []
    started_inputs: list[Input] = []
    loop = asyncio.get_running_loop()
    try:
        for output in outputs:
            await output.start(engine.info)
            started.append(output)
        engine.outputs.extend(outputs)
        for source in inputs:
            await source.start(engine.submit)
            started_inputs.append(source)
        _say(f"listening: {ws.ws_url}  {ws.http_url}")
        if settings.preview is not None:
            from adapters.mjpeg import PreviewServer

            preview = PreviewServer(engine.frames, settings.preview.host, settings.preview.port)
            await preview.start()
            _say(f"preview: {preview.url}")
        for source in started_inputs:
            _describe_input(source)
        for output in outputs:
            _describe_output(output)
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, engine.stop)
        running = True
        await engine.run()
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
        for source in started_inputs:
            await source.close()
        if preview is not None:
            await preview.close()
        for output in reversed(started):
            await output.close()
        if running:
            _say(f"stopped after {engine.frame_count} frames ({engine.skipped} skipped)")


def _describe_input(source: Input) -> None:
    from adapters.osc_in import OscInput

    if isinstance(source, OscInput):
        _say(f"osc in: udp://{source.host}:{source.port} /kansei/text")
    else:
        _say("stdin: one text per line")


def _describe_output(output: Output) -> None:
    from adapters.osc_out import OscOutput
    from adapters.recorder import Recorder

    if isinstance(output, OscOutput):
        _say(f"osc out: udp://{output.host}:{output.port}")
    elif isinstance(output, Recorder):
        _say(f"recording: {output.path}")

