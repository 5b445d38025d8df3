"""``kansei evaluate FILE``: how well a meaning model reads labelled words or chat lines.

Two kinds of file, told apart by their first column (``--format`` overrides):

* a word lexicon, ``word<TAB>emotion`` (:mod:`streamer.meaning.lexicon`): coverage, top-1,
  balanced accuracy, mean rank, confusion (:mod:`streamer.meaning.evaluate`);
* chat lines, ``label<TAB>text`` with label an emotion or ``neutral``
  (:mod:`streamer.meaning.sentences`): top-1, balanced accuracy, neutral-calm rate, visible
  rate, 7-class macro-F1, confusion, through the whole pipeline (``gain`` included);
* a GoEmotions file, ``text<TAB>label ids<TAB>comment id`` (``--goemotions FILE``, or told
  by its columns): its single-label lines, scored as chat lines; the label ids are read from
  a ``labels.txt`` beside the file, else in GoEmotions' Ekman order.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

from streamer.cli.commands import HelpFormatter, summary
from streamer.cli.textflags import add_text_flags, text_setup
from streamer.errors import ConfigError, LexiconError
from streamer.meaning.evaluate import confusion_image, evaluate_model, format_report
from streamer.meaning.lexicon import (
    BUNDLED_SPLITS,
    Lexicon,
    bundled_lexicon,
    data_lexicon,
    parse_lexicon,
)
from streamer.meaning.model import MODES, EmotionModel, load_model
from streamer.meaning.sentences import (
    GOEMOTIONS_EKMAN,
    LabelledLine,
    LineReading,
    evaluate_lines,
    format_sentence_report,
    looks_like_goemotions,
    looks_like_sentences,
    parse_goemotions,
    parse_sentences,
    summarise_lines,
)
from streamer.meaning.steering import AFFECT_FILE, affect_entries
from streamer.meaning.term import Term
from streamer.pipeline import Pipeline, fusion_for

__all__ = ["register", "run"]

BUNDLED_PREFIX: Final = "bundled:"
#: bundled:affect-dev, the held-out part of the authored affect lexicon.
AFFECT_DEV: Final = "affect-dev"
FORMATS: Final = ("auto", "words", "sentences", "goemotions")
#: bundled chat line sets: name -> file in streamer/meaning/data (the test sets are not
#: listed: they are looked at rarely, by path).
CHAT_SETS: Final = {"chat-dev": "chat_dev.tsv", "chat-ja-dev": "chat_ja_dev.tsv",
                    "chat-ja-styles-dev": "chat_ja_styles_dev.tsv",
                    "chat-ja-situations-dev": "chat_ja_situations_dev.tsv",
                    "chat-es-dev": "chat_es_dev.tsv", "chat-pt-dev": "chat_pt_dev.tsv",
                    "chat-id-dev": "chat_id_dev.tsv", "reader-chat-dev": "reader_chat_dev.tsv",
                    "reader-chat-styles-dev": "reader_chat_styles_dev.tsv",
                    "reader-chat-situations-dev": "reader_chat_situations_dev.tsv"}


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "evaluate",
        help=summary("evaluate"),
        description=(
            "Measure how well Kansei Face reads emotions, on a file of labelled words "
            "('word<TAB>emotion' lines, emotion one of happiness, surprise, fear, anger, "
            "disgust, sadness; 'joy' means happiness; '#' starts a comment) or of chat lines "
            "('label<TAB>text', label an emotion or 'neutral'): how often its strongest "
            "emotion is the label (top-1, balanced accuracy), how often neutral lines stay "
            "calm and emotional ones show clearly. Use bundled:train|dev|test for the "
            "WordNet-derived word splits, bundled:affect-dev for the held-out part of Kansei "
            "Face's own affect lexicon (with --held-out-affect), bundled:chat-dev for the "
            "chat dev set, bundled:chat-ja-dev, chat-es-dev, chat-pt-dev and chat-id-dev for the "
            "Japanese, Spanish, Portuguese and Indonesian chat dev sets, bundled:"
            "chat-ja-styles-dev for Japanese chat in more styles (2ch, keigo, romaji, "
            "dialect, half-width), bundled:chat-ja-situations-dev for Japanese lines whose "
            "emotion is in the situation (dialects, sports, cooking, alerts), bundled:"
            "reader-chat-dev, reader-chat-styles-dev and reader-chat-situations-dev for the "
            "sentence reader's chat dev sets. A GoEmotions "
            "file ('text<TAB>label ids<TAB>id', plain or .gz) is read directly: its "
            "single-label lines, with 7-class macro-F1."
        ),
        epilog="""examples:
  kansei evaluate bundled:chat-dev              the chat lines shipped with Kansei Face
  kansei evaluate my_lines.tsv --misses         which of your lines it reads wrong
  kansei evaluate words.tsv --confusion-png c.png --json
  kansei evaluate --goemotions tests/data/goemotions/dev.tsv.gz
""",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("file", metavar="FILE", nargs="?",
                        help="TSV file, or bundled:SPLIT")
    parser.add_argument(
        "--goemotions", type=Path, metavar="FILE",
        help="a GoEmotions Ekman TSV (text, label ids, id; labels.txt beside it or Ekman "
        "order): its single-label lines, with 7-class macro-F1",
    )
    parser.add_argument("--mode", choices=MODES, default="default", help="which model (default)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument(
        "--format", choices=FORMATS, default="auto",
        help="words (word<TAB>emotion), sentences (label<TAB>text) or goemotions (text<TAB>"
        "ids<TAB>id); auto: by the columns",
    )
    parser.add_argument(
        "--misses", action="store_true",
        help="chat lines: also list every line read wrong (with --json: every line)",
    )
    parser.add_argument(
        "--confusion-png", type=Path, metavar="FILE", help="also draw the confusion matrix"
    )
    parser.add_argument("--source", type=Path, help="WordNet database directory")
    parser.add_argument(
        "--held-out-affect", action="store_true",
        help="default model that learns without the dev part of its own affect lexicon (for "
        "figures on bundled:affect-dev; its items and steering are learned again, ~10 s)",
    )
    add_text_flags(parser)
    parser.set_defaults(func=run)


def _read_text(path: Path) -> str:
    try:
        if path.suffix == ".gz":
            import gzip

            return gzip.decompress(path.read_bytes()).decode("utf-8")
        return path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise LexiconError(f"{path}: no such file") from exc
    except UnicodeDecodeError as exc:
        raise LexiconError(f"{path}: not UTF-8 text ({exc.reason})") from exc
    except (OSError, EOFError) as exc:  # EOFError, BadGzipFile: a cut or false .gz
        reason = getattr(exc, "strerror", None) or exc
        raise LexiconError(f"{path}: cannot read ({reason})") from exc


def _source(name: str) -> tuple[str, str]:
    """The file's text and its display name."""
    if name.startswith(BUNDLED_PREFIX):
        split = name[len(BUNDLED_PREFIX):]
        chat = CHAT_SETS.get(split)
        if chat is not None:
            from importlib import resources

            data = resources.files("streamer.meaning.data").joinpath(chat)
            return data.read_text("utf-8"), chat
        if split == AFFECT_DEV:
            entries = affect_entries(data_lexicon(AFFECT_FILE).entries, "dev")
            lexicon = Lexicon(tuple(entries), f"{AFFECT_FILE} (dev part)")
        elif split in BUNDLED_SPLITS:
            lexicon = bundled_lexicon(split)
        else:
            names = ", ".join((*BUNDLED_SPLITS, AFFECT_DEV, *CHAT_SETS))
            raise ConfigError(f"unknown bundled lexicon {split!r}; use {names}")
        lines = (f"{e.word}\t{e.emotion}" for e in lexicon.entries)
        return "\n".join(lines), lexicon.name
    return _read_text(Path(name)), name


def _word_reader(pipeline: Pipeline) -> Any:
    def read(word: str) -> tuple[Sequence[Term], str] | None:
        reading = pipeline.read(word)
        if reading.empty:
            return None
        return reading.terms, ", ".join(reading.words)

    return read


def _line_reader(pipeline: Pipeline) -> Any:
    def read(text: str) -> LineReading | None:
        expression = pipeline.analyse(text)
        if expression.empty:
            return None
        return LineReading(expression.correlations, expression.gain, expression.words)

    return read


def _pipeline(args: argparse.Namespace, model: EmotionModel) -> Pipeline:
    rules, speller = text_setup(args, model)
    return Pipeline(model, rules=rules, speller=speller, fusion=fusion_for(model.name))


def _model(args: argparse.Namespace) -> EmotionModel:
    progress = sys.stderr.isatty()
    if not args.held_out_affect:
        return load_model(args.mode, source=args.source, progress=progress)
    if args.mode != "default":
        raise ConfigError("--held-out-affect applies to the default model only")
    from streamer.meaning.default import DefaultModel, DefaultParams, relearn

    model = load_model("default", source=args.source, progress=progress)
    if not isinstance(model, DefaultModel):
        raise ConfigError("--held-out-affect needs the default model")
    return relearn(model, DefaultParams(affect_part="train"), args.source)


def _goemotions_classes(path: Path) -> tuple[str, ...]:
    labels = path.with_name("labels.txt")
    if labels.is_file():
        return tuple(_read_text(labels).split())
    return GOEMOTIONS_EKMAN


def run(args: argparse.Namespace) -> int:
    if (args.file is None) == (args.goemotions is None):
        raise ConfigError("give a FILE or --goemotions FILE (one of them)")
    path = args.goemotions or Path(args.file)
    text, name = _source(str(path) if args.goemotions else args.file)
    goemotions = args.goemotions is not None or args.format == "goemotions" or (
        args.format == "auto" and not args.file.startswith(BUNDLED_PREFIX)
        and looks_like_goemotions(text))
    sentences = goemotions or args.format == "sentences" or (
        args.format == "auto" and looks_like_sentences(text)
    )
    lines: list[LabelledLine] = []
    if goemotions:
        lines = parse_goemotions(text, name, _goemotions_classes(path))
    elif sentences:
        lines = parse_sentences(text, name)
    else:
        lexicon: Lexicon = parse_lexicon(text, name)
    model = _model(args)
    pipeline = _pipeline(args, model)
    if sentences:
        result = summarise_lines(evaluate_lines(lines, _line_reader(pipeline)), name, model.name)
        if args.confusion_png is not None:
            raise ConfigError("--confusion-png draws word lexicons only")
        if args.json:
            json.dump(result.to_dict(lines=args.misses), sys.stdout, indent=2)
            sys.stdout.write("\n")
        else:
            print(format_sentence_report(result, misses=args.misses))
        return 0
    evaluation = evaluate_model(model, lexicon, _word_reader(pipeline))
    if args.confusion_png is not None:
        import cv2

        png: Path = args.confusion_png
        if not cv2.imwrite(str(png), confusion_image(evaluation)):
            raise ConfigError(f"cannot write PNG {png}")
    if args.json:
        json.dump(evaluation.to_dict(), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(format_report(evaluation))
    return 0
