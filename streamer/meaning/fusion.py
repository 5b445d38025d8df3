"""Fusing the lexicon's reading of a line with the sentence reader's (issue 22).

The lexicon and the rules see emotes, slang, typos, negation, shouting and calm lines; the
sentence reader (:mod:`streamer.meaning.reader`) sees situations and context. With
``lexicon`` the model's correlations (eq. 7), ``strength`` the rules' line strength and ``p``
the reader's seven probabilities (:class:`FusionParams` names the constants)::

    weak     = max(lexicon) < STRONG          # a stray word, not an emote or a clear word
    fused_e  = max(0, p_e - FLOOR) x MODEL
               + lexicon_e x (LEXICON x (1 - DAMPING x p_neutral) if weak else 1)
    strength = max(strength x (1 - STRENGTH_DAMPING x p_neutral if weak else 1),
                   LIFT x max(0, max_e p_e - LIFT_FLOOR) / (1 - LIFT_FLOOR) if calmed else 0,
                   comment x LONG_LIFT x max(0, max_e p_e - LONG_LIFT_FLOOR)
                   / (1 - LONG_LIFT_FLOOR))

So the reader adds an emotion only where it is confident (above ``FLOOR``, which its class
priors do not reach), a line it reads as neutral damps a weak lexicon reading (GoEmotions'
neutral comments with one emotional word), a clear lexicon reading (an emote, ``so happy``)
is kept whole, and a situation the reader is sure of lifts the calm factor the rules give an
instruction, a naming line or a statement of fact (``calmed``: "don't open that door"; the
pipeline's ``LIFTED_REGISTERS``); a question and a line the rules softened ("slightly sad")
stay as the rules made them, unless the line reads as a comment rather than a chat line
(``comment``, 0 to 1: the reader's comment gate,
:data:`~streamer.meaning.reader.COMMENT_FLOOR`), where the rules' calm factors for questions
and statements are more often wrong than right (two in three of GoEmotions dev's questions
carry an emotion) and the reader, which reads such a line with its long-line part, decides
whether it shows (``LONG_LIFT``, graded by ``comment``); the gate reads hardly a chat line
as a comment, so the chat sets keep the rules' calm. The lift starts at ``LIFT_FLOOR`` 0.5
and rises steeply because the reader has learned calm chat facts and instructions ("the wolf
pack spawns near the river at night", reader_chat_calm_train.tsv) from felt situations: a
calm one stays below the threshold, a felt one is lifted to full size. The constants were
tuned on dev sets only (GoEmotions dev, the bundled chat dev set and the reader's chat,
styles and situations dev sets; docs/model-card.md, last in step 8 and, for comments, steps
10 and 14, with the reader's logits sharpened by :data:`streamer.meaning.train.SHARPNESS`).
A learned fusion (a logistic regression over these inputs and the rules' cues, trained on
out-of-fold reader probabilities) was measured and not kept (docs/model-card.md, "A learned
fusion").

``adjust`` is the hook for per-channel corrections: a callable given the line and the
reader's seven probabilities (keyed by :data:`~streamer.meaning.reader.READER_LABELS`),
returning the probabilities to fuse instead (same keys, any non-negative values).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import lru_cache
from types import MappingProxyType
from typing import Any, Final

from streamer.meaning.reader import (
    NEUTRAL,
    READER_LABELS,
    ReaderScores,
    SentenceReader,
    shipped_reader,
)
from streamer.vocab import EMOTIONS

__all__ = ["Adjust", "Fusion", "FusionParams", "ReaderTrace", "shipped_fusion"]

#: ``adjust(text, probabilities) -> probabilities`` (see the module docstring).
Adjust = Callable[[str, Mapping[str, float]], Mapping[str, float]]


@dataclass(frozen=True, slots=True)
class FusionParams:
    """The weights of the fusion formula (module docstring)."""

    lexicon: float = 0.3
    model: float = 1.8
    floor: float = 0.3
    damping: float = 1.0
    strong: float = 0.6
    strength_damping: float = 1.0
    lift: float = 8.0
    lift_floor: float = 0.5
    long_lift: float = 4.0
    long_lift_floor: float = 0.5


#: The shipped fusion weights (tuned on the dev sets).
DEFAULT_FUSION: Final = FusionParams()


@dataclass(frozen=True, slots=True)
class ReaderTrace:
    """What each reader contributed to one line: ``kansei au --json`` ``reader``."""

    lexicon: Mapping[str, float]
    model: Mapping[str, float]
    fused: Mapping[str, float]
    #: the line's strength after the fusion (the rules' strength, damped or lifted)
    strength: float = 1.0
    adjusted: bool = False

    def to_dict(self, rules: list[str] | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {
            "lexicon": {e: round(self.lexicon[e], 4) for e in EMOTIONS},
            "model": {label: round(self.model[label], 4) for label in READER_LABELS},
            "rules": rules or [],
            "fused": {e: round(self.fused[e], 4) for e in EMOTIONS},
            "strength": round(self.strength, 4),
        }
        if self.adjusted:
            out["adjusted"] = True
        return out


@dataclass(frozen=True)
class Fusion:
    """The sentence reader, the fusion weights and an optional per-channel ``adjust``."""

    reader: SentenceReader
    params: FusionParams = field(default_factory=FusionParams)
    adjust: Adjust | None = None

    def with_adjust(self, adjust: Adjust | None) -> Fusion:
        return replace(self, adjust=adjust)

    def probabilities(self, text: str) -> Mapping[str, float]:
        """The reader's seven probabilities for ``text``, after ``adjust``."""
        return self._adjusted(text, self.reader.read(text))

    def _adjusted(self, text: str, read: ReaderScores) -> Mapping[str, float]:
        scores: Mapping[str, float] = read.scores
        if self.adjust is not None:
            adjusted = self.adjust(text, scores)
            scores = {label: max(0.0, float(adjusted.get(label, 0.0)))
                      for label in READER_LABELS}
        return scores

    def fuse(self, text: str, lexicon: Mapping[str, float], strength: float = 1.0,
             calmed: bool = False) -> ReaderTrace:
        """Fused correlations and strength for a line the lexicon read as ``lexicon`` (eq. 7
        values) and the rules as ``strength``, ``calmed`` by a calm rule or not (see the
        module docstring)."""
        read = self.reader.read(text)
        p = self._adjusted(text, read)
        k = self.params
        weak = max(float(lexicon[e]) for e in EMOTIONS) < k.strong
        keep = k.lexicon * (1.0 - k.damping * p[NEUTRAL]) if weak else 1.0
        fused = {e: keep * float(lexicon[e]) + k.model * max(0.0, p[e] - k.floor)
                 for e in EMOTIONS}
        damped = strength * (1.0 - k.strength_damping * p[NEUTRAL]) if weak else strength
        sure = max(p[e] for e in EMOTIONS)
        lifted = k.lift * max(0.0, sure - k.lift_floor) / (1.0 - k.lift_floor) if calmed else 0.0
        if k.long_lift > 0.0 and read.comment > 0.0:
            lifted = max(lifted, read.comment * k.long_lift * max(0.0, sure - k.long_lift_floor)
                         / (1.0 - k.long_lift_floor))
        return ReaderTrace(MappingProxyType(dict(lexicon)), MappingProxyType(dict(p)),
                           MappingProxyType(fused), min(2.0, max(damped, lifted, 0.0)),
                           self.adjust is not None)


@lru_cache(maxsize=1)
def shipped_fusion() -> Fusion:
    """The shipped reader with :data:`DEFAULT_FUSION` (the arrays load on first call)."""
    return Fusion(shipped_reader(), DEFAULT_FUSION)
