"""The streamer's corrections of a channel, and what they do to the next reading (pure).

A correction says which emotion a line really showed ("that was surprise, not fear"): one of
:data:`~streamer.vocab.EMOTIONS` or ``neutral`` (``calm`` is taken for it). A channel's
corrections (:class:`CorrectionTable`) change how later lines of that channel are read, in
two ways, both in :func:`adjust`:

similar lines
    every corrected line is kept with its word and character-trigram counts; a new line's
    cosine similarity to it (the mean of the two) moves the new line's scores toward the
    corrected emotion with weight ``SIMILAR_WEIGHT x (s - SIMILAR_FLOOR) / (1 -
    SIMILAR_FLOOR)`` — none below :data:`SIMILAR_FLOOR`, growing with similarity. The same
    line (after case, spacing and punctuation are ignored) is read as the corrected emotion.
the channel's words
    each content word of a corrected line (not a stopword, at least :data:`MIN_WORD` letters)
    becomes a lexicon entry of that channel only: a new line moves toward the entries' emotions
    by :data:`WORD_WEIGHT` times the share of its content words that have one.

Scores are seven-class (:data:`SCORE_KEYS`: the six emotions, then ``neutral``), non-negative
and summing to 1 — what a learned sentence reader gives, and what
:func:`streamer.corrections.apply.scores_of` makes of a lexicon reading. The newest correction of a
line wins; where several similar lines were corrected differently, their emotions are mixed
by weight.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType
from typing import Any, Final

import numpy as np

from streamer.errors import ConfigError
from streamer.text.rules import default_rules
from streamer.vocab import EMOTIONS, canonical_emotion

__all__ = [
    "LABELS",
    "MAX_TEXT",
    "MIN_WORD",
    "NEUTRAL",
    "SCORE_KEYS",
    "SIMILAR_FLOOR",
    "SIMILAR_WEIGHT",
    "WORD_WEIGHT",
    "Adjustment",
    "Correction",
    "CorrectionTable",
    "adjust",
    "content_words",
    "label_of",
    "normalised",
    "similarity",
]

NEUTRAL: Final = "neutral"
#: What a correction may name, in the order lists show them.
LABELS: Final[tuple[str, ...]] = (*EMOTIONS, NEUTRAL)
#: The keys of a seven-class score mapping.
SCORE_KEYS: Final[tuple[str, ...]] = LABELS
#: Longest corrected line kept (characters); a longer one is cut there.
MAX_TEXT: Final = 500
#: Below this similarity a corrected line does not move a new one.
SIMILAR_FLOOR: Final = 0.4
#: Largest weight a similar (not the same) line gets.
SIMILAR_WEIGHT: Final = 0.85
#: Weight of the channel's word entries when every content word of a line has one.
WORD_WEIGHT: Final = 0.6
#: Shortest content word that becomes a channel entry (letters).
MIN_WORD: Final = 3

_TOKEN: Final = re.compile(r"[^\W_]+(?:'[^\W_]+)?|[\U0001F300-\U0001FAFF\u2600-\u27BF]")


def label_of(value: Any, what: str = "correction") -> str:
    """The label ``value`` names (an emotion, an alias such as ``joy``, ``neutral`` or
    ``calm``); :class:`ConfigError` listing them otherwise."""
    name = value.strip().casefold() if isinstance(value, str) else ""
    if name in (NEUTRAL, "calm"):
        return NEUTRAL
    emotion = canonical_emotion(name) if name else None
    if emotion is None:
        raise ConfigError(f"{what}: unknown emotion {str(value)[:40]!r}; use one of "
                          f"{', '.join(EMOTIONS)} or calm")
    return emotion


def _tokens(text: str) -> list[str]:
    return _TOKEN.findall(text.casefold())


def normalised(text: str) -> str:
    """``text`` as corrections compare it: lower case, words only, single spaces."""
    return " ".join(_tokens(text))


@cache
def _stopwords() -> frozenset[str]:
    rules = default_rules()
    return frozenset(rules.stopwords) | frozenset(rules.negators) \
        | frozenset(rules.intensifiers)


def content_words(text: str) -> tuple[str, ...]:
    """The words of ``text`` that become channel entries (distinct, in order)."""
    stop = _stopwords()
    seen: dict[str, None] = {}
    for token in _tokens(text):
        if len(token) >= MIN_WORD and token not in stop and not token.isdigit():
            seen.setdefault(token, None)
    return tuple(seen)


@dataclass(frozen=True, slots=True)
class _Profile:
    """A line's counts for the cosine: words and character trigrams, with their norms."""

    key: str
    words: Mapping[str, int]
    grams: Mapping[str, int]
    words_norm: float
    grams_norm: float

    @classmethod
    def of(cls, text: str) -> _Profile:
        key = normalised(text)
        words = Counter(key.split())
        padded = f" {key} "
        grams = Counter(padded[i:i + 3] for i in range(max(0, len(padded) - 2)))
        return cls(key, words, grams, _norm(words), _norm(grams))


def _norm(counts: Mapping[str, int]) -> float:
    return math.sqrt(sum(v * v for v in counts.values()))


def _cosine(a: Mapping[str, int], b: Mapping[str, int], na: float, nb: float) -> float:
    if na == 0.0 or nb == 0.0:
        return 0.0
    if len(a) > len(b):
        a, b = b, a
    return sum(v * b.get(k, 0) for k, v in a.items()) / (na * nb)


def _similar(a: _Profile, b: _Profile) -> float:
    if a.key == b.key:
        return 1.0
    return 0.5 * (_cosine(a.words, b.words, a.words_norm, b.words_norm)
                  + _cosine(a.grams, b.grams, a.grams_norm, b.grams_norm))


def similarity(a: str, b: str) -> float:
    """How alike two lines are for corrections, 0-1 (1: the same line)."""
    return _similar(_Profile.of(a), _Profile.of(b))


@dataclass(frozen=True, slots=True)
class Correction:
    """One correction: ``text`` (the line, cut to :data:`MAX_TEXT`) showed ``label``.

    ``number`` is its place in its channel (1, 2, …; unique in the channel's file, so an
    undo names one correction); ``line`` the ``analysis`` id it was made on (0: given by
    text); ``shown`` what the face had shown (the top emotion, or ``neutral``; "" if
    unknown); ``source`` where it was made (``control``, ``ws``, ``chat``, ``cli``),
    ``user`` who; ``at`` when (Unix seconds, for lists).
    """

    number: int
    channel: str
    text: str
    label: str
    shown: str = ""
    line: int = 0
    source: str = ""
    user: str = ""
    at: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"number": self.number, "channel": self.channel, "text": self.text,
                "label": self.label, "shown": self.shown, "line": self.line,
                "source": self.source, "user": self.user, "at": self.at}


@dataclass(frozen=True, slots=True)
class Adjustment:
    """What :func:`adjust` did: the new ``scores``, the ``weight`` moved (0: nothing,
    1: replaced), toward ``label`` (the strongest emotion moved toward; "" for none) and
    the ``number`` of the closest corrected line (0: only word entries, or none)."""

    scores: Mapping[str, float]
    weight: float = 0.0
    label: str = ""
    number: int = 0


#: A feature's rows and their weights (the row's count over its norm), oldest row first.
_Postings = dict[str, tuple[np.ndarray, np.ndarray]]


def _postings(rows: Sequence[Mapping[str, int]], norms: Sequence[float]) -> _Postings:
    collected: dict[str, tuple[list[int], list[float]]] = {}
    for i, (counts, norm) in enumerate(zip(rows, norms, strict=True)):
        if norm == 0.0:
            continue
        for key, n in counts.items():
            at, weights = collected.setdefault(key, ([], []))
            at.append(i)
            weights.append(n / norm)
    return {key: (np.asarray(at, dtype=np.intp), np.asarray(weights, dtype=np.float64))
            for key, (at, weights) in collected.items()}


def _with_row(postings: _Postings, row: int, counts: Mapping[str, int],
              norm: float) -> _Postings:
    out = dict(postings)
    if norm == 0.0:
        return out
    for key, n in counts.items():
        at, weights = out.get(key, (_NO_ROWS, _NO_WEIGHTS))
        out[key] = (np.append(at, row), np.append(weights, n / norm))
    return out


_NO_ROWS: Final = np.zeros(0, dtype=np.intp)
_NO_WEIGHTS: Final = np.zeros(0, dtype=np.float64)


def _cosines(postings: _Postings, rows: int, counts: Mapping[str, int],
             norm: float) -> np.ndarray:
    at: list[np.ndarray] = []
    weights: list[np.ndarray] = []
    for key, n in counts.items():
        found = postings.get(key)
        if found is not None:
            at.append(found[0])
            weights.append(found[1] * (n / norm))
    if not at:
        return np.zeros(rows)
    out: np.ndarray = np.bincount(np.concatenate(at), weights=np.concatenate(weights),
                                  minlength=rows)
    return out


@dataclass(frozen=True, slots=True)
class _Index:
    """Every corrected line's words and trigrams as postings (feature -> rows, weights), so
    a new line's cosine to every row is one sum over its own features (a scan of 500 lines
    took 10 ms a line; this a fraction of one), and a correction added appends its own."""

    rows: int
    same: Mapping[str, int]  # normalised text -> its newest correction's row
    words: _Postings
    grams: _Postings

    @classmethod
    def of(cls, profiles: Sequence[_Profile]) -> _Index:
        return cls(len(profiles), {p.key: i for i, p in enumerate(profiles)},
                   _postings([p.words for p in profiles], [p.words_norm for p in profiles]),
                   _postings([p.grams for p in profiles], [p.grams_norm for p in profiles]))

    def added(self, profile: _Profile) -> _Index:
        row = self.rows
        return _Index(row + 1, {**self.same, profile.key: row},
                      _with_row(self.words, row, profile.words, profile.words_norm),
                      _with_row(self.grams, row, profile.grams, profile.grams_norm))

    def similarities(self, profile: _Profile) -> np.ndarray:
        """:func:`similarity` of ``profile``'s line to every row."""
        out: np.ndarray = 0.5 * (
            _cosines(self.words, self.rows, profile.words, profile.words_norm)
            + _cosines(self.grams, self.rows, profile.grams, profile.grams_norm))
        return out


def _votes(items: Iterable[Correction]) -> dict[str, dict[str, float]]:
    words: dict[str, dict[str, float]] = {}
    for c in items:
        for word in content_words(c.text):
            votes = words.setdefault(word, {})
            votes[c.label] = votes.get(c.label, 0.0) + 1.0
    return words


@dataclass(frozen=True)
class CorrectionTable:
    """One channel's corrections, oldest first, with what :func:`adjust` needs of them."""

    corrections: tuple[Correction, ...] = ()
    _profiles: tuple[_Profile, ...] = field(default=(), repr=False, compare=False)
    _words: Mapping[str, Mapping[str, float]] = field(
        default_factory=lambda: MappingProxyType({}), repr=False, compare=False)
    _index: _Index | None = field(default=None, repr=False, compare=False)

    @classmethod
    def of(cls, corrections: Iterable[Correction],
           profiles: Sequence[_Profile] | None = None) -> CorrectionTable:
        items = tuple(corrections)
        made = tuple(profiles) if profiles is not None else tuple(
            _Profile.of(c.text) for c in items)
        return cls(items, made, _frozen(_votes(items)), _Index.of(made) if items else None)

    def __len__(self) -> int:
        return len(self.corrections)

    @property
    def words(self) -> Mapping[str, Mapping[str, float]]:
        """The channel's word entries: word -> label -> corrections naming it."""
        return self._words

    def with_added(self, correction: Correction) -> CorrectionTable:
        """This table and ``correction``: its own rows and entries added, not rebuilt."""
        profile = _Profile.of(correction.text)
        words = {w: dict(v) for w, v in self._words.items()}
        for word, votes in _votes((correction,)).items():
            mine = words.setdefault(word, {})
            for label, n in votes.items():
                mine[label] = mine.get(label, 0.0) + n
        index = self._index.added(profile) if self._index is not None else _Index.of((profile,))
        return CorrectionTable((*self.corrections, correction), (*self._profiles, profile),
                               _frozen(words), index)

    def without(self, number: int) -> CorrectionTable:
        kept = [(c, p) for c, p in zip(self.corrections, self._profiles, strict=True)
                if c.number != number]
        return CorrectionTable.of((c for c, _ in kept), [p for _, p in kept])

    def adjust(self, text: str, scores: Mapping[str, float]) -> Adjustment:
        """See :func:`adjust`."""
        return _adjust(self, text, scores)


def _frozen(words: Mapping[str, Mapping[str, float]]) -> Mapping[str, Mapping[str, float]]:
    return MappingProxyType({w: MappingProxyType(dict(v)) for w, v in words.items()})


def _checked(scores: Mapping[str, float]) -> dict[str, float]:
    values = {k: float(scores.get(k, 0.0)) for k in SCORE_KEYS}
    values = {k: v if math.isfinite(v) and v > 0.0 else 0.0 for k, v in values.items()}
    total = sum(values.values())
    if total <= 0.0:
        return {k: 1.0 if k == NEUTRAL else 0.0 for k in SCORE_KEYS}
    return {k: v / total for k, v in values.items()}


def _adjust(table: CorrectionTable, text: str, scores: Mapping[str, float]) -> Adjustment:
    base = _checked(scores)
    if not table.corrections:
        return Adjustment(MappingProxyType(base))
    profile = _Profile.of(text)
    index = table._index
    assert index is not None
    row = index.same.get(profile.key)
    if row is not None:  # the newest correction of the same line wins
        same = table.corrections[row]
        out = {k: 1.0 if k == same.label else 0.0 for k in SCORE_KEYS}
        return Adjustment(MappingProxyType(out), 1.0, same.label, same.number)
    toward: dict[str, float] = dict.fromkeys(SCORE_KEYS, 0.0)
    weight, closest = 0.0, 0
    sims = index.similarities(profile)
    near = np.flatnonzero(sims >= SIMILAR_FLOOR)
    if near.size:
        for i in near.tolist():
            s = min(float(sims[i]), 1.0 - 1e-9)  # another line: never the full weight
            w = SIMILAR_WEIGHT * (s - SIMILAR_FLOOR) / (1.0 - SIMILAR_FLOOR)
            toward[table.corrections[i].label] += w
            weight = max(weight, w)
        closest = table.corrections[int(near[np.argmax(sims[near])])].number
    words = content_words(text)
    hits = [table.words[w] for w in words if w in table.words]
    if hits:
        share = WORD_WEIGHT * len(hits) / len(words)
        for votes in hits:
            total = sum(votes.values())
            for label, n in votes.items():
                toward[label] += share * n / total / len(hits)
        weight = max(weight, share)
    mass = sum(toward.values())
    if weight <= 0.0 or mass <= 0.0:
        return Adjustment(MappingProxyType(base))
    out = {k: (1.0 - weight) * base[k] + weight * toward[k] / mass for k in SCORE_KEYS}
    label = max(SCORE_KEYS, key=lambda k: toward[k])
    return Adjustment(MappingProxyType(out), weight, label, closest)


def adjust(table: CorrectionTable, text: str, scores: Mapping[str, float]) -> Adjustment:
    """``scores`` (seven-class, :data:`SCORE_KEYS`; missing keys are 0, they are
    normalised to sum 1) of ``text`` moved toward what ``table``'s corrections say of lines
    like it (see the module docstring). Pure: the same inputs give the same scores."""
    return _adjust(table, text, scores)
