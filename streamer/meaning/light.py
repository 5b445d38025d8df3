"""The light reader: the bundled affect lexicons alone, an emotion model that loads at once.

``kansei serve`` answers with it while the full model loads in the background (a first
start builds the word space: tens of seconds), so the face reacts to "so happy" from the
first second. A word the lexicons label (Kansei Face's authored affect lexicon first, then
the WordNet-derived and Empath word lists; inflections through WordNet's detachment rules,
"smiling" -> "smile") counts one for its emotion; a negated or softened term counts with
its weight, and what falls below zero is dropped. Words the lexicons do not list are
unknown to it: the full model reads many more.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Final

from streamer.errors import InputError
from streamer.meaning.lexicon import data_lexicon
from streamer.meaning.term import Term
from streamer.meaning.wordnet import POS_ORDER, apply_morphy
from streamer.vocab import EMOTIONS

__all__ = ["LEXICON_FILES", "LightModel", "load_light"]

#: The word lists read, first label of a word wins (files in streamer/meaning/data).
LEXICON_FILES: Final[tuple[str, ...]] = (
    "kansei_affect.tsv",
    "wordnet_emotions_train.tsv",
    "wordnet_emotions_dev.tsv",
    "wordnet_emotions_test.tsv",
    "empath_train.tsv",
)
_NO_EXCEPTIONS: Final[Mapping[str, Mapping[str, Sequence[str]]]] = MappingProxyType({})


class LightModel:
    """An :class:`~streamer.meaning.model.EmotionModel` over labelled words only."""

    def __init__(self, labels: Mapping[str, str], name: str = "light") -> None:
        self._labels = dict(labels)
        self._name = name

    @property
    def name(self) -> str:
        return self._name

    @property
    def vocabulary_digest(self) -> str | None:
        return None  # built in milliseconds: nothing built from it is kept

    def _is_word(self, form: str, _pos: str) -> bool:
        return form in self._labels

    def lemmatize(self, token: str) -> str | None:
        for pos in POS_ORDER:
            forms = apply_morphy(token, pos, _NO_EXCEPTIONS, self._is_word)
            if forms:
                return forms[0]
        return None

    def correlations(self, terms: Sequence[Term]) -> Mapping[str, float]:
        if not terms:
            raise InputError("a context needs at least one known word")
        totals = dict.fromkeys(EMOTIONS, 0.0)
        for term in terms:
            emotion = self._labels.get(term.lemma)
            if emotion is None:
                raise InputError(f"{term.lemma!r} is not a word of the light reader")
            totals[emotion] += term.weight
        count = float(len(terms))
        return {emotion: max(0.0, value) / count for emotion, value in totals.items()}

    def salience(self, correlations: Mapping[str, float]) -> float:
        return min(1.0, max(correlations.values(), default=0.0))


def load_light(name: str = "light") -> LightModel:
    """The light reader over :data:`LEXICON_FILES`."""
    labels: dict[str, str] = {}
    for filename in LEXICON_FILES:
        for entry in data_lexicon(filename).entries:
            labels.setdefault(entry.word, entry.emotion)
    return LightModel(labels, name)
