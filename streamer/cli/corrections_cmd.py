"""``kansei corrections list|undo|export``: the streamer's corrections, kept per channel in
the config directory (:mod:`streamer.corrections.files`;
docs/streaming/corrections.md).

::

    kansei corrections list [--channel NAME] [--json]
    kansei corrections undo [--channel NAME] [NUMBER]
    kansei corrections export FILE [--channel NAME]

``export`` writes ``label<TAB>text`` lines, the chat-line format ``kansei evaluate`` reads
(:mod:`streamer.meaning.sentences`), the newest correction of each line only; ``-`` is
standard output. A running ``kansei serve`` reads an undo at its next line of that channel.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from streamer.cli.commands import HelpFormatter, summary
from streamer.corrections.files import user_files
from streamer.corrections.table import Correction, normalised
from streamer.errors import ConfigError

__all__ = ["evaluation_lines", "register", "run_export", "run_list", "run_undo"]


def _channel(parser: argparse.ArgumentParser, default: str | None) -> None:
    parser.add_argument(
        "--channel", default=default, metavar="NAME",
        help="the channel: twitch:#name, youtube:..., irc:HOST:PORT/#channel, or local for "
        "lines from the control page, WebSocket, OSC and stdin (default: "
        + ("every channel)" if default is None else f"{default})"))


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "corrections",
        help=summary("corrections"),
        description="List, take back or export the corrections you (or your moderators) "
        "made: a line the face read wrong, and the emotion it really showed. Each channel "
        "keeps its own in your config folder; they change how that channel's similar lines "
        "are read, at once.",
        epilog="""examples:
  kansei corrections list                        every channel's corrections
  kansei corrections undo --channel twitch:#aki  take back that channel's newest one
  kansei corrections export mine.tsv             a file kansei evaluate reads
""",
        formatter_class=HelpFormatter,
    )
    actions = parser.add_subparsers(dest="corrections_action", metavar="ACTION",
                                    required=True)
    listing = actions.add_parser(
        "list", help="list the corrections",
        description="List the corrections kept, oldest first, with the number an undo "
        "takes.",
        epilog="""examples:
  kansei corrections list
  kansei corrections list --channel local --json
""",
        formatter_class=HelpFormatter,
    )
    _channel(listing, None)
    listing.add_argument("--json", action="store_true", help="print JSON, one list")
    listing.set_defaults(func=run_list)
    undo = actions.add_parser(
        "undo", help="take back a correction",
        description="Take back a channel's newest correction, or the one numbered NUMBER "
        "(see kansei corrections list).",
        epilog="""examples:
  kansei corrections undo
  kansei corrections undo --channel twitch:#aki 3
""",
        formatter_class=HelpFormatter,
    )
    _channel(undo, "local")
    undo.add_argument("number", nargs="?", type=int, default=None, metavar="NUMBER",
                      help="which correction (default: the newest)")
    undo.set_defaults(func=run_undo)
    export = actions.add_parser(
        "export", help="write them as a file kansei evaluate reads",
        description="Write the corrections as label<TAB>text lines, the file kansei "
        "evaluate reads, to see how often the face now reads your lines right.",
        epilog="""examples:
  kansei corrections export mine.tsv
  kansei corrections export - --channel twitch:#aki
""",
        formatter_class=HelpFormatter,
    )
    export.add_argument("file", metavar="FILE", help="where to write (- for standard output)")
    _channel(export, None)
    export.set_defaults(func=run_export)


def _all(channel: str | None) -> list[Correction]:
    files = user_files()
    channels = [channel] if channel is not None else files.channels()
    return [c for name in channels for c in files.table(name).corrections]


def run_list(args: argparse.Namespace) -> int:
    corrections = _all(args.channel)
    if args.json:
        print(json.dumps([c.to_dict() for c in corrections], ensure_ascii=False, indent=2))
        return 0
    if not corrections:
        print("no corrections kept" + (f" for {args.channel}" if args.channel else ""))
        return 0
    for c in corrections:
        shown = f" (shown: {c.shown})" if c.shown else ""
        who = f" by {c.user}" if c.user else ""
        print(f"{c.channel}  {c.number:>4}  {c.label:<9} {c.text[:80]!r}{shown}  "
              f"[{c.source}{who}]")
    return 0


def run_undo(args: argparse.Namespace) -> int:
    gone = user_files().undo(args.channel, args.number)
    print(f"took back correction {gone.number} of {gone.channel}: {gone.text[:80]!r} was "
          f"{gone.label}")
    return 0


def evaluation_lines(corrections: list[Correction]) -> list[str]:
    """``label<TAB>text`` lines, the newest correction of each line (case, spacing and
    punctuation ignored) only, in the order first corrected."""
    newest: dict[tuple[str, str], Correction] = {}
    for c in corrections:
        newest[(c.channel, normalised(c.text))] = c
    return [f"{c.label}\t{' '.join(c.text.split())}" for c in newest.values()]


def run_export(args: argparse.Namespace) -> int:
    lines = evaluation_lines(_all(args.channel))
    if not lines:
        raise ConfigError("no corrections to export" + (
            f" for {args.channel}" if args.channel else "") + "; see kansei corrections list")
    body = "# label<TAB>text: kansei corrections export (kansei evaluate reads it)\n" \
        + "".join(line + "\n" for line in lines)
    if args.file == "-":
        sys.stdout.write(body)
        return 0
    path = Path(args.file)
    try:
        path.write_text(body, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot write {path}: {exc.strerror or exc}") from None
    print(f"wrote {len(lines)} lines to {path}; measure them with: kansei evaluate {path}")
    return 0
