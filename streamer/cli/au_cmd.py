"""``kansei au``: text -> Action Units through the whole method (paper §3.2).

::

    kansei au joy merry                        # readable tables
    echo "sooo happyyy" | kansei au --json -   # one text from stdin
    kansei au --json sorrow dark               # one JSON record (Expression.to_dict)
    kansei au --k 14 --alpha 16 --removal none cheerful exciting
    kansei au --batch lines.txt                # one JSON record per input line, in order
    kansei au --json --channel twitch:#you …   # with the corrections kept for a channel
    printf 'joy merry\\nsorrow dark\\n' | kansei au --batch -

Batch contract: every input line yields exactly one output line, in input order, with its
1-based ``line`` number. A line that fails (empty, no dictionary word, not UTF-8, over the
size limit) yields ``{"line": n, "text": ..., "error": ...}`` and the batch goes on. Exit
status 0 when at least one line succeeded (or the input was empty), 1 when every line
failed. Input that looks binary (a NUL byte in its first block) is refused before any
output. Outside batch mode an empty text or one without any dictionary word is an error.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any, Final

from streamer.cli.commands import HelpFormatter, summary
from streamer.cli.lines import bounded_lines
from streamer.cli.textflags import add_text_flags
from streamer.errors import InputError
from streamer.expression.params import add_synthesis_flags, params_from_args
from streamer.expression.synthesis import SynthesisParams, facs_letter
from streamer.expression.table import default_table
from streamer.meaning.model import MODES
from streamer.pipeline import Expression, Pipeline, load_pipeline
from streamer.text.analysis import DEFAULT_MAX_CHARS, check_text
from streamer.text.decode import decode_utf8
from streamer.vocab import AU_NAMES, EMOTIONS

__all__ = ["dump_record", "explain_empty", "format_table", "register", "run", "run_batch"]

_SNIFF_BYTES: Final = 8192
_QUOTE_CHARS: Final = 60


def dump_record(record: Mapping[str, Any], indent: int | None = None) -> str:
    """The one JSON encoding of ``kansei au`` output."""
    return json.dumps(record, ensure_ascii=False, allow_nan=False, indent=indent)


def _quote(text: str) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= _QUOTE_CHARS else flat[: _QUOTE_CHARS - 1] + "…"


def explain_empty(expr: Expression) -> str:
    """Why an Expression has no words, as the one-line error message."""
    if expr.language:
        return (f"'{_quote(expr.text)}': language: {expr.language}, no lexicon "
                "(Kansei Face reads English and Japanese chat; the face stays calm)")
    if expr.unknown:
        return (
            f"no word in '{_quote(expr.text)}' is in the dictionary "
            f"(unknown: {', '.join(expr.unknown)})"
        )
    return (f"no impression word in '{_quote(expr.text)}' "
            "(only function words, names or neutral chat words)")


def _weighted_words(expr: Expression) -> str:
    # The sign is already in the word ("not happy"); show only weights that differ from 1.
    return ", ".join(
        word if abs(w) == 1.0 else f"{word} ×{abs(w):.2f}"
        for word, w in zip(expr.words, expr.weights, strict=True)
    )


def format_table(expr: Expression) -> str:
    """The readable form: emotions, AUs, words understood / unknown."""
    table = default_table()
    p = expr.params
    eps = f", ε={expr.epsilon:.2f} %" if p.removal != "none" else ""
    lines = [
        f"text:    {expr.text}",
        f"model:   {expr.model}   k={p.k:g}  alpha={p.alpha:g}  removal={p.removal}{eps}",
        f"words:   {_weighted_words(expr) or '-'}   (strength {expr.strength:.2f})",
        f"unknown: {', '.join(expr.unknown) or '-'}",
        "",
        f"{'emotion':<10} {'correlation':>11} {'mix %':>7} {'em':>7} {'g':>7}",
    ]
    for e in EMOTIONS:
        lines.append(
            f"{e:<10} {expr.correlations[e]:>11.4f} {expr.mix[e]:>7.2f} "
            f"{expr.em[e]:>7.2f} {expr.g[e]:>7.3f}"
        )
    lines += ["", f"{'AU':<5} {'name':<21} {'au':>7} {'intensity':>9} {'FACS':>5}"]
    facs = expr.facs
    for a in AU_NAMES:
        letter = facs_letter(facs[a]) or "-"
        lines.append(
            f"{a:<5} {table.au_labels[a]:<21} {expr.au[a]:>7.3f} "
            f"{expr.intensity[a]:>9.3f} {letter:>5}"
        )
    return "\n".join(lines)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "au",
        help=summary("au"),
        description="Show what the face does for a text: the emotions found in it, how much "
        "the face moves (gain), and each Action Unit's intensity, 0-1 and on the FACS A-E "
        "scale. (The paper's steps: correlations eq. 7, mix eq. 8, weak-emotion removal "
        "eq. 9-10, Fechner's law eq. 17, au = T.g(em) eq. 13.)",
        epilog="""examples:
  kansei au "that was terrifying"
  kansei au --json "KEKW that was so good"       one JSON record (what the engine sends)
  kansei au --batch chat.txt > out.jsonl          one record per line of a file
  kansei au --mode paper "joy merry"              the paper's method, faithfully
  kansei au --json --channel twitch:#you "please don't open the door"
                                                  with that channel's corrections
""",
        formatter_class=HelpFormatter,
    )
    parser.add_argument(
        "text", nargs="*", metavar="TEXT", help="impression words / a chat line ('-' = stdin)"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON record")
    parser.add_argument(
        "--batch",
        metavar="FILE",
        help="one text per line from FILE ('-' = stdin); one JSON record per line out",
    )
    parser.add_argument(
        "--mode", choices=MODES, default="default", help="meaning model (default: default)"
    )
    parser.add_argument(
        "--max-chars",
        type=int,
        default=DEFAULT_MAX_CHARS,
        metavar="N",
        help=f"longest text accepted (default {DEFAULT_MAX_CHARS:,})",
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar while a space is built"
    )
    parser.add_argument(
        "--channel", metavar="NAME",
        help="read as kansei serve reads that channel's lines: with the corrections kept "
        "for it (twitch:#name, local; see kansei corrections list)",
    )
    add_text_flags(parser)
    add_synthesis_flags(parser)
    parser.set_defaults(func=run)


def _argv_text(words: Sequence[str], max_chars: int) -> str:
    text = " ".join(words)
    check_text(text, max_chars)  # argv undecodable as UTF-8 arrives as lone surrogates
    if not text.strip():
        raise InputError("empty text: give impression words, e.g. `kansei au joy merry`")
    return text


def _stdin_text(max_chars: int) -> str:
    """``kansei au -``: the whole of standard input is one text."""
    data = sys.stdin.buffer.read(4 * max_chars + 1)
    if len(data) > 4 * max_chars:
        raise InputError(f"standard input is over the limit of {max_chars:,} characters")
    text = decode_utf8(data, "standard input").strip()
    check_text(text, max_chars)
    if not text:
        raise InputError("empty text on standard input")
    return text


def run_batch(pipeline: Pipeline, stream: IO[bytes], out: IO[str], what: str,
              analyse: Callable[[str], Expression] | None = None) -> tuple[int, int]:
    """Process ``stream`` line by line (each read by ``analyse``, default the pipeline's);
    returns (lines, failed)."""
    analyse = analyse or pipeline.analyse
    peek = getattr(stream, "peek", None)
    head: bytes = peek(_SNIFF_BYTES)[:_SNIFF_BYTES] if callable(peek) else b""
    nul = head.find(b"\x00")
    if nul >= 0:
        raise InputError(f"{what} looks binary (NUL byte at offset {nul}); expected UTF-8 text")
    # A character is at most 4 UTF-8 bytes; the character limit is checked after decoding.
    max_bytes = 4 * pipeline.max_chars
    total = failed = 0
    for number, raw in enumerate(bounded_lines(stream, max_bytes), start=1):
        total += 1
        record: dict[str, Any] = {"line": number}
        try:
            if raw is None:
                raise InputError(f"line is over {max_bytes:,} bytes; the limit is "
                                 f"{pipeline.max_chars:,} characters")
            text = decode_utf8(raw, f"line {number}")
            record["text"] = text
            if not text.strip():
                raise InputError("empty text")
            expr = analyse(text)
            if expr.empty:
                record["unknown"] = list(expr.unknown)
                raise InputError(explain_empty(expr))
            record.update(expr.to_dict())
        except InputError as exc:
            failed += 1
            record.setdefault("text", None)
            record["error"] = str(exc)
        out.write(dump_record(record) + "\n")
        out.flush()  # a live feed (`tail -f chat | kansei au --batch -`) sees each line now
    return total, failed


def _open_batch(name: str) -> IO[bytes]:
    if name == "-":
        return sys.stdin.buffer
    path = Path(name)
    if path.is_dir():
        raise InputError(f"cannot read {name}: it is a directory")
    try:
        return path.open("rb")
    except OSError as exc:
        raise InputError(f"cannot open {name}: {exc.strerror or exc}") from exc


def _pipeline(args: argparse.Namespace, params: SynthesisParams) -> Pipeline:
    return load_pipeline(
        args.mode, params, progress=not args.no_progress, max_chars=args.max_chars,
        lexicons=args.lexicon, spelling=not args.no_spelling,
    )


def _reader(args: argparse.Namespace, pipeline: Pipeline) -> Callable[[str], Expression]:
    """How a text is read: by ``pipeline``, or, with ``--channel``, with that channel's
    corrections as ``kansei serve`` applies them (:mod:`streamer.corrections.desk`)."""
    if args.channel is None:
        return pipeline.analyse
    from streamer.corrections.apply import read_corrected, with_nudge
    from streamer.corrections.files import user_files
    from streamer.corrections.nearest import ReaderCorrections

    table = user_files().table(args.channel)
    if not len(table):
        print(f"kansei au: no corrections kept for {args.channel} "
              "(see kansei corrections list)", file=sys.stderr)
        return pipeline.analyse
    nearest = ReaderCorrections(table)
    nudged = pipeline.with_adjust(nearest)
    return lambda text: read_corrected(table, with_nudge(nudged.analyse(text), nearest))


def run(args: argparse.Namespace) -> int:
    params = params_from_args(args)  # flag errors before any expensive work
    if args.max_chars < 1:
        raise InputError("--max-chars must be at least 1")
    if args.channel is not None and args.mode == "paper":
        raise InputError("--mode paper takes no corrections (it reads words as the paper "
                         "did); leave out --channel")
    if args.batch is not None:
        if args.text:
            raise InputError("give either TEXT or --batch FILE, not both")
        stream = _open_batch(args.batch)
        what = "standard input" if args.batch == "-" else args.batch
        try:
            pipeline = _pipeline(args, params)
            total, failed = run_batch(pipeline, stream, sys.stdout, what,
                                      _reader(args, pipeline))
        finally:
            if stream is not sys.stdin.buffer:
                stream.close()
        if failed:
            print(f"kansei au: {failed} of {total} lines failed", file=sys.stderr)
        return 1 if total and failed == total else 0
    if args.text == ["-"]:
        text = _stdin_text(args.max_chars)
    else:
        text = _argv_text(args.text, args.max_chars)
    pipeline = _pipeline(args, params)
    expr = _reader(args, pipeline)(text)
    if expr.empty:
        raise InputError(explain_empty(expr))
    if args.json:
        print(dump_record(expr.to_dict(), indent=2))
    else:
        print(format_table(expr))
    return 0
