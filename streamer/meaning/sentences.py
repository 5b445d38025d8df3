"""Evaluating whole chat lines: ``label<TAB>text`` files, judged on what the face shows.

Format, one line each (``#`` comments and blank lines skipped, UTF-8, BOM and CRLF fine)::

    surprise<TAB>WAIT WHAT
    neutral<TAB>what game is this?

The label is one of :data:`~streamer.vocab.EMOTIONS` (or an alias such as ``joy``) or
``neutral`` (a line that should leave the face calm). A malformed line is a
:class:`~streamer.errors.LexiconError` naming the file and line, as for word lexicons.

Each line is read by a callable returning its :class:`LineReading` (the pipeline's six
correlations and its ``gain``), so this module needs no model. Figures:

top-1
    emotional lines whose largest correlation is the label (ties: earlier emotion in
    :data:`~streamer.vocab.EMOTIONS` order); a line with no known word is a miss.
balanced accuracy
    the mean per-emotion recall of that top-1 over the emotions present.
neutral calm
    neutral lines whose ``gain`` is at most :data:`CALM_GAIN` (the face barely moves).
visible
    emotional lines that are a top-1 hit *and* have ``gain`` of at least
    :data:`VISIBLE_GAIN` (the right emotion, clearly shown).
shown accuracy
    all lines, with the shown reading as prediction: ``neutral`` when ``gain`` is at most
    :data:`CALM_GAIN`, else the top emotion.
macro-F1
    the mean over the seven classes (six emotions and ``neutral``) of the F1 of the shown
    reading (``calm`` is the prediction ``neutral``), as GoEmotions' Ekman benchmark is scored.
confusion
    rows: the label (six emotions, then ``neutral``); columns: the shown reading (six
    emotions, then ``calm``).

A GoEmotions file (``text<TAB>label ids<TAB>comment id``, ids into ``labels.txt``, by
default the Ekman order :data:`GOEMOTIONS_EKMAN`) is read by :func:`parse_goemotions`: its
lines with exactly one label, as the benchmark's single-label figures are made.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from streamer.errors import LexiconError
from streamer.meaning.lexicon import read_text
from streamer.vocab import EMOTIONS, canonical_emotion

__all__ = [
    "CALM",
    "CALM_GAIN",
    "GOEMOTIONS_EKMAN",
    "NEUTRAL",
    "VISIBLE_GAIN",
    "LabelledLine",
    "LineReading",
    "LineResult",
    "SentenceEvaluation",
    "evaluate_lines",
    "f1_scores",
    "format_sentence_report",
    "looks_like_goemotions",
    "looks_like_sentences",
    "parse_goemotions",
    "parse_sentences",
    "read_sentences",
    "summarise_lines",
]

NEUTRAL: Final = "neutral"
#: Column of the confusion matrix for lines the face shows as calm.
CALM: Final = "calm"
#: A face at this gain or below counts as calm (issue 10: "move the face little").
CALM_GAIN: Final = 0.25
#: A face at this gain or above counts as clearly showing its emotion.
VISIBLE_GAIN: Final = 0.5
LABELS: Final[tuple[str, ...]] = (*EMOTIONS, NEUTRAL)
#: GoEmotions' data/ekman/labels.txt: the class of each label id, in order.
GOEMOTIONS_EKMAN: Final = ("anger", "disgust", "fear", "joy", "neutral", "sadness", "surprise")
_GOEMOTIONS_IDS: Final = re.compile(r"^\d+(?:,\d+)*$")


@dataclass(frozen=True, slots=True)
class LabelledLine:
    label: str  # one of LABELS
    text: str


@dataclass(frozen=True, slots=True)
class LineReading:
    """What the pipeline made of one line."""

    correlations: Mapping[str, float]
    gain: float
    words: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class LineResult:
    line: LabelledLine
    top: str | None  # None: no word known, or all six equal
    gain: float
    words: tuple[str, ...] = ()
    correlations: Mapping[str, float] = field(default_factory=dict)

    @property
    def shown(self) -> str:
        """What the face shows: ``neutral`` when calm, else the top emotion."""
        if self.top is None or self.gain <= CALM_GAIN:
            return NEUTRAL
        return self.top

    @property
    def hit(self) -> bool:
        return self.top == self.line.label

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.line.label,
            "text": self.line.text,
            "top": self.top,
            "shown": self.shown,
            "gain": self.gain,
            "words": list(self.words),
        }


def _label(field_text: str) -> str | None:
    name = field_text.strip().lower()
    if name == NEUTRAL:
        return NEUTRAL
    return canonical_emotion(name)


def parse_sentences(text: str, name: str = "<sentences>") -> list[LabelledLine]:
    """Parse ``label<TAB>text`` lines; see the module docstring."""
    out: list[LabelledLine] = []
    for number, raw in enumerate(text.removeprefix("\ufeff").splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if "\t" not in line:
            raise LexiconError(f"{name}:{number}: expected 'label<TAB>text', got {raw!r}")
        head, _, body = line.partition("\t")
        label = _label(head)
        if label is None:
            raise LexiconError(
                f"{name}:{number}: unknown label {head.strip()!r}; use one of "
                f"{', '.join(LABELS)}"
            )
        if not body.strip():
            raise LexiconError(f"{name}:{number}: empty text")
        out.append(LabelledLine(label, body.strip()))
    if not out:
        raise LexiconError(f"{name}: no 'label<TAB>text' lines")
    return out


def read_sentences(path: Path) -> list[LabelledLine]:
    return parse_sentences(read_text(path, "file"), str(path))


def looks_like_goemotions(text: str) -> bool:
    """True when the first line is ``text<TAB>label ids<TAB>id`` (a GoEmotions file)."""
    for raw in text.removeprefix("\ufeff").splitlines():
        if not raw.strip():
            continue
        fields = raw.split("\t")
        return len(fields) == 3 and bool(_GOEMOTIONS_IDS.match(fields[1].strip()))
    return False


def parse_goemotions(text: str, name: str = "<goemotions>",
                     classes: Sequence[str] = GOEMOTIONS_EKMAN) -> list[LabelledLine]:
    """The single-label lines of a GoEmotions file (``classes``: its labels.txt)."""
    labels = []
    for position, cls in enumerate(classes):
        label = _label(cls)
        if label is None:
            raise LexiconError(f"{name}: label id {position} is {cls!r}, not an Ekman emotion "
                               "or neutral; give the Ekman labels.txt")
        labels.append(label)
    out: list[LabelledLine] = []
    for number, raw in enumerate(text.removeprefix("\ufeff").splitlines(), start=1):
        if not raw.strip():
            continue
        fields = raw.split("\t")
        if len(fields) < 2 or not _GOEMOTIONS_IDS.match(fields[1].strip()):
            raise LexiconError(f"{name}:{number}: expected 'text<TAB>label ids<TAB>id'")
        ids = {int(i) for i in fields[1].split(",")}
        if len(ids) != 1 or not fields[0].strip():
            continue
        (index,) = ids
        if index >= len(labels):
            raise LexiconError(f"{name}:{number}: label id {index}; labels.txt has "
                               f"{len(labels)}")
        out.append(LabelledLine(labels[index], fields[0].strip()))
    if not out:
        raise LexiconError(f"{name}: no single-label GoEmotions lines")
    return out


def looks_like_sentences(text: str) -> bool:
    """True when the first entry's first field is a label and its second is not (a
    ``label<TAB>text`` file).

    A word lexicon puts the word first (``cheerful<TAB>happiness``), so its first field is
    not a label. Only the first entry decides: a sentence file with a misspelt label further
    down (``suprise<TAB>no way``) is still read as sentences, and its parser names the bad
    label and its line rather than the file being mistaken for a word lexicon.
    """
    for raw in text.removeprefix("\ufeff").splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        head, tab, body = line.partition("\t")
        # "joy<TAB>happiness" is a word lexicon whose word happens to be an alias
        return bool(tab) and _label(head) is not None and _label(body) is None
    return False


def _top(correlations: Mapping[str, float]) -> str | None:
    values = [float(correlations.get(e, 0.0)) for e in EMOTIONS]
    if not values or max(values) == min(values):
        return None
    return EMOTIONS[max(range(len(EMOTIONS)), key=lambda i: (values[i], -i))]


def evaluate_lines(
    lines: Iterable[LabelledLine], read: Callable[[str], LineReading | None]
) -> list[LineResult]:
    """Read every line (``read`` returns None for a line with no known word)."""
    results = []
    for line in lines:
        reading = read(line.text)
        if reading is None:
            results.append(LineResult(line, None, 0.0))
            continue
        results.append(
            LineResult(line, _top(reading.correlations), reading.gain, reading.words,
                       dict(reading.correlations))
        )
    return results


@dataclass(frozen=True, slots=True)
class SentenceEvaluation:
    name: str
    model: str
    n: int
    n_emotional: int
    n_neutral: int
    top1: float
    balanced: float
    neutral_calm: float
    visible: float
    shown_accuracy: float
    recall: Mapping[str, float]
    support: Mapping[str, int]
    confusion: Mapping[str, Mapping[str, int]]
    results: tuple[LineResult, ...] = ()
    #: per-class F1 of the shown reading over :data:`LABELS`
    f1: Mapping[str, float] = field(default_factory=dict)

    @property
    def macro_f1(self) -> float:
        return sum(self.f1.values()) / len(self.f1) if self.f1 else 0.0

    def to_dict(self, lines: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "kind": "sentences",
            "model": self.model,
            "file": self.name,
            "n": self.n,
            "n_emotional": self.n_emotional,
            "n_neutral": self.n_neutral,
            "top1": self.top1,
            "balanced_accuracy": self.balanced,
            "neutral_calm": self.neutral_calm,
            "visible": self.visible,
            "shown_accuracy": self.shown_accuracy,
            "macro_f1": self.macro_f1,
            "f1": dict(self.f1),
            "recall": dict(self.recall),
            "support": dict(self.support),
            "thresholds": {"calm_gain": CALM_GAIN, "visible_gain": VISIBLE_GAIN},
            "confusion": {
                "rows": "label",
                "columns": [*EMOTIONS, CALM],
                "counts": {k: dict(v) for k, v in self.confusion.items()},
            },
        }
        if lines:
            out["lines"] = [r.to_dict() for r in self.results]
        return out


def _ratio(num: float, den: float) -> float:
    return num / den if den else 0.0


def f1_scores(truth: Sequence[str], predicted: Sequence[str],
              labels: Sequence[str] = LABELS) -> dict[str, float]:
    """Per-class F1 over ``labels`` (0 for a class never right)."""
    out: dict[str, float] = {}
    for label in labels:
        tp = sum(1 for t, p in zip(truth, predicted, strict=True) if t == p == label)
        wrong = sum(1 for t, p in zip(truth, predicted, strict=True)
                    if (t == label) != (p == label))
        out[label] = 2 * tp / (2 * tp + wrong) if tp else 0.0
    return out


def summarise_lines(
    results: Sequence[LineResult], name: str = "", model: str = ""
) -> SentenceEvaluation:
    emotional = [r for r in results if r.line.label != NEUTRAL]
    neutral = [r for r in results if r.line.label == NEUTRAL]
    support = {e: sum(1 for r in emotional if r.line.label == e) for e in EMOTIONS}
    hits = {e: sum(1 for r in emotional if r.line.label == e and r.hit) for e in EMOTIONS}
    recall = {e: _ratio(hits[e], support[e]) for e in EMOTIONS}
    present = [e for e in EMOTIONS if support[e]]
    columns = [*EMOTIONS, CALM]
    confusion = {label: dict.fromkeys(columns, 0) for label in LABELS}
    for r in results:
        shown = r.shown
        confusion[r.line.label][CALM if shown == NEUTRAL else shown] += 1
    return SentenceEvaluation(
        name=name,
        model=model,
        n=len(results),
        n_emotional=len(emotional),
        n_neutral=len(neutral),
        top1=_ratio(sum(hits.values()), len(emotional)),
        balanced=_ratio(sum(recall[e] for e in present), len(present)),
        neutral_calm=_ratio(sum(1 for r in neutral if r.gain <= CALM_GAIN), len(neutral)),
        visible=_ratio(sum(1 for r in emotional if r.hit and r.gain >= VISIBLE_GAIN),
                       len(emotional)),
        shown_accuracy=_ratio(sum(1 for r in results if r.shown == r.line.label), len(results)),
        recall=recall,
        support={**support, NEUTRAL: len(neutral)},
        confusion=confusion,
        results=tuple(results),
        f1=f1_scores([r.line.label for r in results], [r.shown for r in results]),
    )


def _pct(value: float) -> str:
    return f"{100 * value:5.1f}%"


def format_sentence_report(e: SentenceEvaluation, misses: bool = False) -> str:
    """A table for people; ``misses`` appends every line read wrong."""
    out = [
        f"model {e.model} on {e.name}: {e.n} lines ({e.n_emotional} emotional, "
        f"{e.n_neutral} neutral)",
        "",
        f"{'top-1 (emotional lines)':32}{_pct(e.top1):>8}",
        f"{'balanced accuracy':32}{_pct(e.balanced):>8}",
        f"{f'neutral calm (gain <= {CALM_GAIN:.2f})':32}{_pct(e.neutral_calm):>8}",
        f"{f'visible (hit, gain >= {VISIBLE_GAIN:.2f})':32}{_pct(e.visible):>8}",
        f"{'shown accuracy (all lines)':32}{_pct(e.shown_accuracy):>8}",
        f"{'macro-F1 (7 classes, shown)':32}{_pct(e.macro_f1):>8}",
        "",
        f"{'recall':12}{'top-1':>8}{'F1':>8}{'lines':>7}",
    ]
    for emotion in EMOTIONS:
        out.append(f"{emotion:12}{_pct(e.recall[emotion]):>8}{_pct(e.f1.get(emotion, 0)):>8}"
                   f"{e.support[emotion]:>7}")
    out.append(f"{NEUTRAL:12}{_pct(e.neutral_calm):>8}{_pct(e.f1.get(NEUTRAL, 0)):>8}"
               f"{e.support[NEUTRAL]:>7}  (calm)")
    columns = [*EMOTIONS, CALM]
    out += ["", "confusion (rows: label, columns: what the face shows)"]
    out.append(f"{'':11}" + "".join(f"{c[:8]:>9}" for c in columns))
    for label in LABELS:
        out.append(f"{label:11}" + "".join(f"{e.confusion[label][c]:>9}" for c in columns))
    if misses:
        out += ["", "lines read wrong (label -> shown, gain, words)"]
        for r in e.results:
            wrong = r.shown != r.line.label or (r.line.label != NEUTRAL and not r.hit)
            if wrong:
                out.append(
                    f"  {r.line.label:>9} -> {r.shown:<9} top={r.top or '-':<9} "
                    f"gain {r.gain:4.2f}  {r.line.text!r}  [{', '.join(r.words)}]"
                )
    return "\n".join(out)
