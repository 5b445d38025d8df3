"""The ``kansei`` command: one sub-command per module in this package.

Each ``streamer.cli.<name>_cmd`` module defines ``register(subparsers)``, which adds its
parser and sets ``func`` (called with the parsed namespace, returning an exit code). Only the
sub-command being run is imported and registered in full; the others appear by their summary
(:mod:`streamer.cli.commands`), so ``kansei au`` never pays for loading the adapters.
Errors the user can cause are :class:`~streamer.errors.KanseiError`; they are printed as
one line on stderr, never as a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Callable, Sequence
from typing import Any, Final, NoReturn

from streamer import __version__
from streamer.cli.commands import COMMANDS
from streamer.collector import collector_paused
from streamer.errors import KanseiError
from streamer.logs import REDACTED_LOGGERS, STATUS_LOGGER, RedactSecrets
from streamer.suggest import closest

__all__ = ["COMMANDS", "START_HERE", "build_parser", "main"]

#: What ``kansei`` alone prints.
START_HERE: Final = """\
Kansei Face turns words into a moving face and streams it to avatars.

Start here:
  kansei serve                       then open http://127.0.0.1:8765/ and type a few words
  kansei au "that was terrifying"    what the face does for a text
  kansei render "joy merry" -o face.png

Streaming: kansei serve --vts (VTube Studio), --vmc 127.0.0.1:39539 (VSeeFace, Warudo...),
--vrchat 127.0.0.1:9000, --chat twitch:CHANNEL.  All commands: kansei --help
Something not working?  kansei doctor  checks the set-up and says how to fix it.
"""


def _chosen(argv: Sequence[str]) -> str | None:
    """The sub-command named in ``argv`` (the first word that is one), if any."""
    for word in argv:
        if word in COMMANDS:
            return word
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; with ``argv``, only the sub-command it names is loaded in full."""
    parser = argparse.ArgumentParser(
        prog="kansei",
        description="Turn any words into a live facial expression and stream it to avatars.",
    )
    parser.add_argument("--version", action="version", version=f"kansei-face {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    chosen = None if argv is None else _chosen(argv)
    for name, summary in COMMANDS.items():
        if argv is None or name == chosen:
            importlib.import_module(f"streamer.cli.{name}_cmd").register(subparsers)
        else:
            subparsers.add_parser(name, help=summary)
    return parser


class _StderrHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """Writes to whatever ``sys.stderr`` is at the time (tests swap it), never a stale one."""

    @property
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, value: Any) -> None:
        pass


def _not_status(record: logging.LogRecord) -> bool:
    return record.name != STATUS_LOGGER


class _LineFormatter(logging.Formatter):
    """Warnings and errors as the command's own lines (``kansei: warning: ...``, one style
    with ``kansei: error: ...``); the records ``-v`` adds with a time stamp and their module,
    for whoever reads a log."""

    def __init__(self) -> None:
        super().__init__("%(asctime)s %(levelname)s %(name)s: %(message)s")

    def format(self, record: logging.LogRecord) -> str:
        if record.levelno < logging.WARNING:
            return super().format(record)
        level = "warning" if record.levelno < logging.ERROR else "error"
        line = f"kansei: {level}: {record.getMessage()}"
        if record.exc_info:
            line += "\n" + self.formatException(record.exc_info)
        return line


def _configure_logging(level: int) -> None:
    """Log records to stderr (:class:`_LineFormatter`); adapters' status lines
    (``streamer.logs``) as ``kansei: ...`` like the start-up lines, printed once. Both
    handlers are ours and are replaced, not stacked, when ``main`` runs again in one process;
    other handlers (a test's log capture) still see every record."""
    root = logging.getLogger()
    root.setLevel(level)
    redacting = RedactSecrets()
    for name in REDACTED_LOGGERS:  # also for handlers that are not ours (a test's capture)
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactSecrets) for f in logger.filters):
            logger.addFilter(redacting)
    records = _StderrHandler()
    records.addFilter(redacting)
    records.setFormatter(_LineFormatter())
    records.addFilter(_not_status)
    root.handlers[:] = [h for h in root.handlers if not isinstance(h, _StderrHandler)]
    root.addHandler(records)
    lines = _StderrHandler()
    lines.setFormatter(logging.Formatter("kansei: %(message)s"))
    lines.addFilter(redacting)
    status = logging.getLogger(STATUS_LOGGER)
    status.handlers[:] = [lines]
    status.setLevel(logging.INFO)


def _unrecognized(parser: argparse.ArgumentParser, args: argparse.Namespace,
                  extra: Sequence[str]) -> NoReturn:
    """Exit as argparse does for words it does not know, but with the sub-command's own
    usage (``kansei serve``'s, not ``kansei``'s) and the closest flag it has."""
    command = getattr(args, "command", None)
    sub = parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            sub = action.choices[command]
    flags = [flag for flag in sub._option_string_actions if flag.startswith("--")]
    hint = next((f" (did you mean {close}?)" for word in extra if word.startswith("-")
                 for close in [closest(word.split("=", 1)[0], flags)] if close), "")
    sub.error(f"unrecognized arguments: {' '.join(extra)}{hint}")


def _process_parser(words: Sequence[str]) -> argparse.ArgumentParser:
    """:func:`build_parser` (which imports the command's modules) with the collector off.

    The imports make some 90,000 objects that live as long as the process
    (:mod:`streamer.collector`); after them, they are frozen out of its reach (what little
    garbage they left, some 700 objects, is kept). Only for the process's own command line:
    a caller of :func:`main` with arguments (the tests) keeps its collector as it is."""
    with collector_paused(freeze=True):
        return build_parser(words)


def main(argv: Sequence[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    if not words:
        print(START_HERE, end="")
        return 0
    parser = _process_parser(words) if argv is None else build_parser(words)
    args, extra = parser.parse_known_args(words)
    if extra:
        _unrecognized(parser, args, extra)
    _configure_logging([logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)])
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
        # Ctrl-C before the command's own stop handling (loading the model, reading a file).
        print("kansei: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into `head` and closed: not an error worth a traceback.
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
