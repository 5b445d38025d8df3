"""The ``kansei`` command: one sub-command per module in this package.

Each ``streamer.cli.<name>_cmd`` module defines ``register(subparsers)``, which adds its
parser and sets ``func`` (called with the parsed namespace, returning an exit code).
Errors the user can cause are :class:`~streamer.errors.KanseiError`; they are printed as
one line on stderr, never as a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Callable, Sequence

from streamer import __version__
from streamer.errors import KanseiError

__all__ = ["build_parser", "main"]

#: Sub-command modules, in the order ``kansei --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "space",
    "emotions",
    "au",
    "evaluate",
    "serve",
    "replay",
    "render",
    "bench",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="kansei",
        description="Turn impression words into facial expressions (FACS Action Units).",
    )
    parser.add_argument("--version", action="version", version=f"kansei-face {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"streamer.cli.{name}_cmd").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return func(args)
    except KanseiError as exc:
        print(f"kansei: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # Output piped into `head` and closed: not an error worth a traceback.
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
