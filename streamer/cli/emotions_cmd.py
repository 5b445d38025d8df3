"""``kansei emotions``: the six correlations of a context (eq. 7), one context or a batch.

::

    kansei emotions joy merry                 # ranked table
    kansei emotions --json cheerful exciting  # one JSON object
    kansei emotions --batch contexts.txt      # one JSON object per input line, in order
    printf 'joy merry\\nsad\\n' | kansei emotions --batch -

Text goes through the same text processing as ``kansei au`` (:class:`streamer.text.TextAnalyzer`:
negation scopes, intensifiers, slang, emoji, elongation). Words the model cannot score are
reported under ``"unknown"``; ``"words"`` shows the display form of each scored term
(``"not happy"``).

Batch contract: every input line yields exactly one output line, in input order. A line
that fails (empty, only unknown words, not UTF-8, over :data:`MAX_CONTEXT_CHARS`) yields
``{"line": n, "context": ..., "error": ...}`` and the batch goes on. Exit status 0 when at
least one line succeeded (or the input was empty), 1 when every line failed. Outside batch
mode an empty or all-unknown context is an error (exit 1).

``--k/--alpha/--removal/--epsilon`` are accepted for symmetry with ``kansei au``: eq. 7's
correlations do not depend on them; they are echoed under ``"params"``. ``--epsilon-s``
(``--mode paper`` only) sets the paper model's subspace threshold ε_s and is echoed as
``"epsilon_s"``; ``--vocabulary NAME|FILE`` (``--mode paper`` only) picks the basic
vocabulary of the paper space (see ``kansei space build --vocabulary``).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Final

from streamer import checks
from streamer.cli.commands import HelpFormatter, summary
from streamer.cli.lines import bounded_lines
from streamer.cli.textflags import add_text_flags, text_setup
from streamer.errors import ConfigError, InputError
from streamer.expression.params import add_synthesis_flags, params_from_args
from streamer.meaning.model import MODES, EmotionModel, load_model
from streamer.meaning.paper import load_paper_model
from streamer.meaning.space import DEFAULT_EPSILON_S
from streamer.meaning.vocabulary import DEFAULT_VOCABULARY
from streamer.pipeline import Pipeline
from streamer.text import TextRules, decode_utf8
from streamer.text.analysis import DEFAULT_MAX_CHARS
from streamer.text.spelling import Speller
from streamer.vocab import EMOTIONS

__all__ = [
    "MAX_CONTEXT_CHARS",
    "RECORD_SCHEMA",
    "BatchSummary",
    "ContextResult",
    "ContextScorer",
    "format_table",
    "register",
    "run",
    "run_batch",
]

#: JSON Schema of one ``--json`` / ``--batch`` record (documentation, checked in tests).
RECORD_SCHEMA: Final[dict[str, Any]] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "kansei emotions record",
    "type": "object",
    "required": ["context", "words", "unknown"],
    "properties": {
        "line": {"type": "integer", "minimum": 1},
        "context": {"type": "string"},
        "error": {"type": "string"},
        "correlations": {
            "type": "object",
            "required": list(EMOTIONS),
            "additionalProperties": False,
            "properties": {name: {"type": "number", "minimum": 0} for name in EMOTIONS},
        },
        "words": {"type": "array", "items": {"type": "string"}},
        "unknown": {"type": "array", "items": {"type": "string"}},
        "mode": {"enum": list(MODES)},
        "params": {"type": "object"},
        "epsilon_s": {"type": "number"},
        "vocabulary": {"type": "string"},
    },
    "oneOf": [
        {"required": ["correlations", "mode"], "not": {"required": ["error"]}},
        {"required": ["error"], "not": {"required": ["correlations"]}},
    ],
}

#: Longest context accepted (characters): the pipeline's limit; longer input is refused
#: with a clear error.
MAX_CONTEXT_CHARS: Final = DEFAULT_MAX_CHARS
_MAX_LINE_BYTES: Final = 4 * MAX_CONTEXT_CHARS


@dataclass(frozen=True, slots=True)
class ContextResult:
    """The outcome for one context: correlations, or an error message."""

    context: str
    correlations: Mapping[str, float] | None = None
    words: tuple[str, ...] = ()
    unknown: tuple[str, ...] = ()
    error: str | None = None
    line: int | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON record of ``kansei emotions --json`` / one ``--batch`` output line."""
        out: dict[str, Any] = {}
        if self.line is not None:
            out["line"] = self.line
        out["context"] = self.context
        if self.error is not None:
            out["error"] = self.error
        if self.correlations is not None:
            out["correlations"] = {name: self.correlations[name] for name in EMOTIONS}
        out["words"] = list(self.words)
        out["unknown"] = list(self.unknown)
        out.update(self.extra)
        return out


class ContextScorer:
    """Text -> :class:`ContextResult` with one model (the ``emotions`` code path)."""

    def __init__(
        self,
        model: EmotionModel,
        params: Mapping[str, Any] | None = None,
        *,
        rules: TextRules | None = None,
        speller: Speller | None = None,
    ) -> None:
        self.model = model
        # The pipeline's own text step and lemma memo, as `kansei au` reads a line.
        self.pipeline = Pipeline(model, max_chars=MAX_CONTEXT_CHARS, rules=rules,
                                 speller=speller)
        self.extra: dict[str, Any] = {"mode": model.name}
        if params is not None:
            self.extra["params"] = dict(params)

    def score(self, text: str, line: int | None = None) -> ContextResult:
        context = text.strip()
        if len(context) > MAX_CONTEXT_CHARS:
            return ContextResult(
                context=context[:80] + "…",
                error=f"context longer than {MAX_CONTEXT_CHARS} characters",
                line=line,
            )
        if not context:
            return ContextResult(context="", error="empty context", line=line)
        try:
            reading = self.pipeline.read(context)
        except InputError as exc:
            return ContextResult(context=context, error=str(exc), line=line)
        if reading.empty:
            return ContextResult(
                context=context,
                unknown=reading.unknown,
                error="no known words" if reading.unknown else "no words",
                line=line,
            )
        correlations = self.model.correlations(reading.terms)
        return ContextResult(
            context=context,
            correlations=correlations,
            words=reading.words,
            unknown=reading.unknown,
            line=line,
            extra=self.extra,
        )


@dataclass(frozen=True, slots=True)
class BatchSummary:
    ok: int
    failed: int


def _dump(record: Mapping[str, Any]) -> str:
    return json.dumps(record, ensure_ascii=False)


def run_batch(scorer: ContextScorer, stream: IO[bytes], out: IO[str]) -> BatchSummary:
    """One JSON line per input line, in order; failures become ``"error"`` records."""
    ok = failed = 0
    for number, raw in enumerate(bounded_lines(stream, _MAX_LINE_BYTES), start=1):
        if raw is None:
            result = ContextResult(
                context="", error=f"line longer than {MAX_CONTEXT_CHARS} characters", line=number
            )
        else:
            try:
                text = decode_utf8(raw, what=f"line {number}")
            except InputError as exc:
                result = ContextResult(
                    context=raw.decode("utf-8", errors="replace"), error=str(exc), line=number
                )
            else:
                result = scorer.score(text, line=number)
        if result.error is None:
            ok += 1
        else:
            failed += 1
        out.write(_dump(result.to_dict()))
        out.write("\n")
        out.flush()  # answer each line as it comes (a pipe kept open by a chat bridge)
    return BatchSummary(ok=ok, failed=failed)


def format_table(result: ContextResult) -> str:
    """The readable ranked table of one context."""
    ranked = sorted((result.correlations or {}).items(), key=lambda item: -item[1])
    top = max((value for _, value in ranked), default=0.0) or 1.0
    lines = [f"context: {result.context}", f"words:   {', '.join(result.words)}"]
    if result.unknown:
        lines.append(f"unknown: {', '.join(result.unknown)}")
    lines.append(f"model:   {result.extra.get('mode', '?')}")
    lines.append("")
    for rank, (name, value) in enumerate(ranked, start=1):
        bar = "█" * round(20 * value / top)
        lines.append(f"{rank}. {name:<10} {value:.6f}  {bar}")
    return "\n".join(lines)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "emotions",
        help=summary("emotions"),
        description="Show how strongly some words relate to each of the six basic emotions "
        "(happiness, surprise, fear, anger, disgust, sadness), strongest first — what Kansei "
        "Face reads in them before it makes a face (`kansei au` shows the face). As a table, "
        "as JSON, or one JSON line per line of a file. (In the paper's terms: the "
        "correlations of a context with the six emotion words in the semantic space, eq. 7.)",
        epilog="""examples:
  kansei emotions joy merry                        a ranked table
  kansei emotions --json cheerful exciting         one JSON object
  kansei emotions --batch lines.txt > out.jsonl    one JSON line per line of a file
  printf 'joy merry\\nsad\\n' | kansei emotions --batch -
  kansei emotions --mode paper joy merry           the paper's method, faithfully
""",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("words", nargs="*", metavar="WORD",
                        help="the words to read, e.g. joy merry (the paper's context)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--batch",
        metavar="FILE",
        help="read one text per line from FILE ('-' = stdin); one JSON object per line",
    )
    parser.add_argument(
        "--mode", choices=MODES, default="default", help="meaning model (default: default)"
    )
    parser.add_argument(
        "--source", type=Path, default=None, metavar="DIR", help="WordNet database directory"
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar while the space is built"
    )
    parser.add_argument(
        "--epsilon-s", type=float, default=None, metavar="EPS",
        help=f"with --mode paper: how strongly a meaning must fit the words to count "
        f"(default {DEFAULT_EPSILON_S:g}; the paper's subspace threshold ε_s: axes with "
        f"G⁺_j > ε_s form the context's subspace)",
    )
    parser.add_argument(
        "--vocabulary", default=None, metavar="NAME|FILE",
        help="with --mode paper: the word list the paper space is built on (default "
        f"{DEFAULT_VOCABULARY}; built and cached on first use; the paper's basic vocabulary)",
    )
    add_text_flags(parser)
    add_synthesis_flags(parser)
    parser.set_defaults(func=run)


def _check_argv(words: Sequence[str]) -> str:
    text = " ".join(words)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise InputError("the words are not valid UTF-8") from None
    return text


def _open_batch(name: str) -> IO[bytes]:
    if name == "-":
        return sys.stdin.buffer
    try:
        return Path(name).open("rb")
    except OSError as exc:
        raise InputError(f"cannot read batch file {name}: {exc.strerror}") from exc


def _load(args: argparse.Namespace) -> EmotionModel:
    paper_only = {"--epsilon-s": args.epsilon_s, "--vocabulary": args.vocabulary}
    given = [flag for flag, value in paper_only.items() if value is not None]
    if not given:
        return load_model(args.mode, source=args.source, progress=not args.no_progress)
    if args.mode != "paper":
        raise ConfigError(f"{given[0]} applies to the paper model only; add --mode paper")
    epsilon = DEFAULT_EPSILON_S if args.epsilon_s is None else args.epsilon_s
    epsilon = checks.number(epsilon, "--epsilon-s")
    return load_paper_model(
        args.source,
        not args.no_progress,
        epsilon=epsilon,
        vocabulary=args.vocabulary or DEFAULT_VOCABULARY,
    )


def run(args: argparse.Namespace) -> int:
    params = params_from_args(args)
    if args.batch is not None and args.words:
        raise InputError("give either --batch FILE or WORDs, not both")
    text = None if args.batch is not None else _check_argv(args.words)
    if text is not None and not text.strip():
        raise InputError("no words given; try `kansei emotions joy merry`")
    model = _load(args)
    rules, speller = text_setup(args, model)
    scorer = ContextScorer(model, params.to_dict(), rules=rules, speller=speller)
    if args.epsilon_s is not None:
        scorer.extra["epsilon_s"] = args.epsilon_s
    if args.vocabulary is not None:
        scorer.extra["vocabulary"] = args.vocabulary
    if args.batch is not None:
        stream = _open_batch(args.batch)
        try:
            summary = run_batch(scorer, stream, sys.stdout)
        finally:
            if stream is not sys.stdin.buffer:
                stream.close()
        return 1 if summary.failed and not summary.ok else 0
    assert text is not None
    result = scorer.score(text)
    if result.error is not None:
        detail = f" (unknown: {', '.join(result.unknown)})" if result.unknown else ""
        raise InputError(f"{result.error}{detail}")
    if args.json:
        print(_dump(result.to_dict()))
    else:
        print(format_table(result))
    return 0

