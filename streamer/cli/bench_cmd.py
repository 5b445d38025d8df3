"""``kansei bench``: measured figures as JSON (never asserted in tests).

Each report is a module of :mod:`streamer.bench` returning a JSON-ready dict; see
:data:`REPORTS` for the module of each.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import Any

from streamer.cli.commands import HelpFormatter, summary
from streamer.errors import ConfigError

__all__ = ["register"]

REPORTS: dict[str, str] = {
    "meaning": "streamer.bench.meaning",
    "pipeline": "streamer.bench.pipeline",
    "engine": "streamer.bench.engine",
    "face": "streamer.bench.face",
    "outputs": "streamer.bench.outputs",
    "doctor": "streamer.bench.doctor",
    "chat": "streamer.bench.chat",
    "control": "streamer.bench.control",
    "triggers": "streamer.bench.triggers",
    "startup": "streamer.bench.startup",
}


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "bench",
        help=summary("bench"),
        description="Measure speed and memory — the meaning model, the text step, the "
        "engine, the faces, the avatar outputs, the doctor — and print the figures as JSON "
        "(the manual's Benchmarks page quotes them beside this command).",
        epilog="""examples:
  kansei bench engine            frame-clock lateness, text->frame latency, 1,000 viewers
  kansei bench outputs --quick   each avatar output's cost per frame, a short run
  kansei bench > figures.json    everything (several minutes)
""",
        formatter_class=HelpFormatter,
    )
    parser.add_argument(
        "reports",
        nargs="*",
        metavar="REPORT",
        help=f"which reports to run ({', '.join(REPORTS)}); default all",
    )
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (smoke run)")
    parser.add_argument("--seconds", type=float, metavar="N",
                        help="how long timed reports run (chat: the flood, default 60)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    names = args.reports or list(REPORTS)
    if "attack" in names:
        raise ConfigError("the attack battery is not a bench report (it attacks a running "
                          "server): run it from a checkout, python3 -m tests.attack.battery "
                          "[--quick]")
    unknown = [name for name in names if name not in REPORTS]
    if unknown:
        raise ConfigError(f"unknown bench report {unknown[0]!r}; choose from {', '.join(REPORTS)}")
    out: dict[str, Any] = {}
    for name in names:
        module = importlib.import_module(REPORTS[name])
        print(f"kansei bench: running {name} ...", file=sys.stderr)
        out[name] = module.report(args)
    json.dump(out, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0
