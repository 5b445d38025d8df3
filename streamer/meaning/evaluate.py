"""Quantitative evaluation of an emotion model on a labelled lexicon (pure functions).

For each lexicon word the model is asked for the headword (:meth:`EmotionModel.lemmatize`)
and, if it has one, for the six correlations of the one-word context. A word without a
headword may be given to ``read`` (the text step: chat lexicon, derivation, typo tolerance),
whose terms are then scored instead; its "headword" is then the reading's display form
(``creepily (creepy)``). Words the dictionary knows are always scored as themselves, so a
``read`` can only add coverage. Definitions:

scored
    the model has a headword for the word *and* its six correlations are not all equal (an
    all-equal answer carries no ranking, so it cannot be right or wrong).
prediction
    the emotion with the largest correlation; ties go to the earlier emotion in
    :data:`~streamer.vocab.EMOTIONS` order, so the result is deterministic.
rank
    1-based position of the true emotion in that same order (1 = top-1 hit).
coverage
    scored words / all words.
top-1, balanced accuracy, per-emotion recall
    reported twice: *over scored* words, and *over all* words, where an unscored word is a
    miss. Balanced accuracy is the mean per-class recall over the classes present.
mean rank
    over scored words; *over all* gives unscored words the chance rank 3.5.
confusion
    rows = true emotion, columns = predicted emotion plus ``unscored``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from streamer.meaning.lexicon import Lexicon
from streamer.meaning.model import EmotionModel
from streamer.meaning.term import Term
from streamer.vocab import EMOTIONS

__all__ = [
    "CHANCE_RANK",
    "UNSCORED",
    "Evaluation",
    "WordReader",
    "WordResult",
    "confusion_image",
    "evaluate_model",
    "format_report",
    "judge",
    "score_lexicon",
    "summarise",
]

#: Column name for words the model could not score.
UNSCORED = "unscored"
#: Expected rank of the true class when guessing among six: (1 + 6) / 2.
CHANCE_RANK = (1 + len(EMOTIONS)) / 2


@dataclass(frozen=True, slots=True)
class WordResult:
    """The model's answer for one lexicon word."""

    word: str
    truth: str
    headword: str | None
    predicted: str | None  # None when unscored
    rank: int | None  # None when unscored
    correlations: Mapping[str, float] = field(default_factory=dict)

    @property
    def scored(self) -> bool:
        return self.predicted is not None


def judge(
    word: str, truth: str, headword: str | None, scores: Mapping[str, float] | None
) -> WordResult:
    """Turn one model answer into a :class:`WordResult` (prediction and rank as defined above)."""
    if headword is None or scores is None:
        return WordResult(word, truth, headword, None, None, {})
    values = [float(scores[name]) for name in EMOTIONS]
    if max(values) == min(values):
        flat = dict(zip(EMOTIONS, values, strict=True))
        return WordResult(word, truth, headword, None, None, flat)
    order = sorted(range(len(EMOTIONS)), key=lambda i: (-values[i], i))
    ranked = [EMOTIONS[i] for i in order]
    return WordResult(
        word,
        truth,
        headword,
        ranked[0],
        ranked.index(truth) + 1,
        dict(zip(EMOTIONS, values, strict=True)),
    )


#: The text step for one unknown word: its terms and their display, or None.
WordReader = Callable[[str], tuple[Sequence[Term], str] | None]


def score_lexicon(
    model: EmotionModel, lexicon: Lexicon, read: WordReader | None = None
) -> list[WordResult]:
    """Ask ``model`` about every word of ``lexicon`` (``read``: see the module docstring)."""
    results: list[WordResult] = []
    for entry in lexicon.entries:
        headword = model.lemmatize(entry.word)
        scores = None if headword is None else model.correlations([Term(headword)])
        if headword is None and read is not None:
            reading = read(entry.word)
            if reading is not None and reading[0]:
                headword = reading[1]
                scores = model.correlations(reading[0])
        results.append(judge(entry.word, entry.emotion, headword, scores))
    return results


@dataclass(frozen=True, slots=True)
class Evaluation:
    """Summary figures of one model on one lexicon (see the module docstring)."""

    model: str
    lexicon: str
    n: int
    n_scored: int
    coverage: float
    top1_scored: float
    top1_all: float
    balanced_scored: float
    balanced_all: float
    mean_rank_scored: float
    mean_rank_all: float
    recall_scored: Mapping[str, float]
    recall_all: Mapping[str, float]
    support: Mapping[str, int]
    confusion: Mapping[str, Mapping[str, int]]

    def to_dict(self) -> dict[str, Any]:
        """The JSON record of ``kansei evaluate --json``."""
        return {
            "model": self.model,
            "lexicon": self.lexicon,
            "n": self.n,
            "n_scored": self.n_scored,
            "coverage": self.coverage,
            "over_scored": {
                "top1": self.top1_scored,
                "balanced_accuracy": self.balanced_scored,
                "mean_rank": self.mean_rank_scored,
                "recall": dict(self.recall_scored),
            },
            "over_all": {
                "top1": self.top1_all,
                "balanced_accuracy": self.balanced_all,
                "mean_rank": self.mean_rank_all,
                "recall": dict(self.recall_all),
            },
            "support": dict(self.support),
            "confusion": {
                "rows": "true emotion",
                "columns": [*EMOTIONS, UNSCORED],
                "counts": {t: dict(row) for t, row in self.confusion.items()},
            },
        }


def _ratio(num: float, den: float) -> float:
    return num / den if den else 0.0


def summarise(results: Sequence[WordResult], model: str = "", lexicon: str = "") -> Evaluation:
    """Figures for a list of :class:`WordResult` s."""
    columns = [*EMOTIONS, UNSCORED]
    confusion = {t: dict.fromkeys(columns, 0) for t in EMOTIONS}
    for r in results:
        confusion[r.truth][r.predicted or UNSCORED] += 1
    support = {t: sum(confusion[t].values()) for t in EMOTIONS}
    scored_support = {t: support[t] - confusion[t][UNSCORED] for t in EMOTIONS}
    present = [t for t in EMOTIONS if support[t]]
    present_scored = [t for t in EMOTIONS if scored_support[t]]
    recall_all = {t: _ratio(confusion[t][t], support[t]) for t in EMOTIONS}
    recall_scored = {t: _ratio(confusion[t][t], scored_support[t]) for t in EMOTIONS}
    scored = [r for r in results if r.rank is not None]
    hits = sum(1 for r in scored if r.rank == 1)
    ranks = [float(r.rank) for r in scored if r.rank is not None]
    n = len(results)
    return Evaluation(
        model=model,
        lexicon=lexicon,
        n=n,
        n_scored=len(scored),
        coverage=_ratio(len(scored), n),
        top1_scored=_ratio(hits, len(scored)),
        top1_all=_ratio(hits, n),
        balanced_scored=_ratio(sum(recall_scored[t] for t in present_scored), len(present_scored)),
        balanced_all=_ratio(sum(recall_all[t] for t in present), len(present)),
        mean_rank_scored=_ratio(sum(ranks), len(ranks)),
        mean_rank_all=_ratio(sum(ranks) + CHANCE_RANK * (n - len(scored)), n),
        recall_scored=recall_scored,
        recall_all=recall_all,
        support=support,
        confusion=confusion,
    )


def evaluate_model(
    model: EmotionModel, lexicon: Lexicon, read: WordReader | None = None
) -> Evaluation:
    """Score ``lexicon`` with ``model`` and summarise."""
    return summarise(score_lexicon(model, lexicon, read), model.name, lexicon.name)


def _pct(value: float) -> str:
    return f"{100 * value:5.1f}%"


def format_report(evaluation: Evaluation) -> str:
    """A table for people: headline figures, per-emotion recall, confusion matrix."""
    e = evaluation
    lines = [
        f"model {e.model} on {e.lexicon}: {e.n} words, {e.n_scored} scored "
        f"(coverage {_pct(e.coverage).strip()})",
        "",
        f"{'':20}{'over scored':>12}{'over all':>12}",
        f"{'top-1 accuracy':20}{_pct(e.top1_scored):>12}{_pct(e.top1_all):>12}",
        f"{'balanced accuracy':20}{_pct(e.balanced_scored):>12}{_pct(e.balanced_all):>12}",
        f"{'mean rank (1-6)':20}{e.mean_rank_scored:>12.2f}{e.mean_rank_all:>12.2f}",
        "",
        f"{'recall':20}{'over scored':>12}{'over all':>12}{'words':>8}",
    ]
    for t in EMOTIONS:
        lines.append(
            f"{t:20}{_pct(e.recall_scored[t]):>12}{_pct(e.recall_all[t]):>12}{e.support[t]:>8}"
        )
    columns = [*EMOTIONS, UNSCORED]
    lines += ["", "confusion (rows: true, columns: predicted)"]
    lines.append(f"{'':11}" + "".join(f"{c[:8]:>9}" for c in columns))
    for t in EMOTIONS:
        lines.append(f"{t:11}" + "".join(f"{e.confusion[t][c]:>9}" for c in columns))
    return "\n".join(lines)


def confusion_image(evaluation: Evaluation, cell: int = 64) -> np.ndarray:
    """The confusion matrix as a BGR picture (rows normalised to recall; counts in cells)."""
    import cv2

    columns = [*EMOTIONS, UNSCORED]
    label_w, label_h, margin = 150, 110, 16
    rows = len(EMOTIONS)
    height = label_h + rows * cell + margin + 34
    width = label_w + len(columns) * cell + margin
    image = np.full((height, width, 3), 255, np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    title = f"{evaluation.model} on {evaluation.lexicon}"[:60]
    cv2.putText(image, title, (margin, 26), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    subtitle = (
        f"top-1 {100 * evaluation.top1_all:.1f}%  balanced {100 * evaluation.balanced_all:.1f}%"
        f"  coverage {100 * evaluation.coverage:.1f}%  (over all)"
    )
    cv2.putText(image, subtitle, (margin, 50), font, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    cv2.putText(image, "rows: true emotion   columns: predicted", (margin, 72), font, 0.42,
                (90, 90, 90), 1, cv2.LINE_AA)
    for i, t in enumerate(EMOTIONS):
        total = max(1, evaluation.support[t])
        y0 = label_h + i * cell
        cv2.putText(image, t, (margin, y0 + cell // 2 + 5), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        for j, c in enumerate(columns):
            count = evaluation.confusion[t][c]
            share = count / total
            x0 = label_w + j * cell
            shade = int(255 * (1 - share))
            colour = (255, shade, shade) if c != t else (shade, 255, shade)
            cv2.rectangle(image, (x0, y0), (x0 + cell - 2, y0 + cell - 2), colour, -1)
            ink = (255, 255, 255) if share > 0.6 else (0, 0, 0)
            cv2.putText(image, str(count), (x0 + 8, y0 + cell // 2 + 5), font, 0.5, ink, 1,
                        cv2.LINE_AA)
    for j, c in enumerate(columns):
        x0 = label_w + j * cell + cell // 2
        cv2.putText(image, c[:8], (x0 - 28, label_h - 10), font, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    return image

