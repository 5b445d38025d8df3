"""Typo tolerance: an unknown word at edit distance 1-2 from a known one reads as that word.

Built on `symspellpy <https://github.com/mammothb/symspellpy>`_ (MIT; symmetric-delete
search) and the English frequency list it ships (``frequency_dictionary_en_82_765.txt``:
82,765 words ranked by frequency, from Google Books n-grams intersected with SCOWL; MIT).

Rules (:class:`Speller`):

* **real words are never corrected**: a word in the frequency list, or one ``real`` accepts
  (the names and chat vocabulary of ``streamer/text/data/names.toml``: fortnite, valorant,
  vtuber), is left alone, even if the dictionary has no meaning for it;
* only plain lower-case, Capitalised or ALL-CAPS words of at least :data:`MIN_LENGTH` letters
  are tried; words with digits or inner capitals (``monkaHmm``, a channel's emote) are not;
* the allowed distance grows with length (:data:`MAX_DISTANCE`: 1 up to 7 letters, 2 from
  8), because short words have many neighbours: measured on random one- and two-edit typos
  of the WordNet dev lexicon's words, a distance-2 correction of a 4-7 letter word found the
  intended word 34 % of the time and another word 45 % (of 8+ letters: 57 % and 8 %), and it
  turned unlisted chat names into emotion words (philza -> pizza, shylily -> shyly; see
  docs/research/meaning-experiments.md);
* candidates are the frequency list's words that ``known`` accepts (the model can score
  them); among the nearest, affect words (``affect``) are preferred, then frequent words.

:meth:`Speller.segment` splits words run together (``bestdayever``, ``cantstandit``,
``sohappy``: lower-case hashtags and chat) with symspellpy's word segmentation, without
correcting anything and never a real word (roblox, warzone): every part must be a candidate
or one of the :data:`GLUE_WORDS` most frequent words or of ``glue`` (the chat tables'
function words and keys: ``im``, ``lol``), at least two letters long (``i`` and ``a``
aside); the caller picks the likeliest split. :meth:`Speller.prefers` says whether a
correction is an affect word (the caller reads such a typo before trying a split).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any, Final, Protocol

from symspellpy import SymSpell, Verbosity

__all__ = [
    "AFFECT_BOOST",
    "GLUE_WORDS",
    "MAX_CANDIDATES",
    "MAX_DISTANCE",
    "MAX_SEGMENTS",
    "MIN_LENGTH",
    "MIN_SEGMENTED",
    "DeferredSpeller",
    "Speller",
    "Spelling",
    "SpellingIndex",
    "frequency_words",
    "index_settings",
]

#: Shortest word tried (three-letter chat tokens are mostly abbreviations or names).
MIN_LENGTH: Final = 4
#: (shortest length, distance): the largest distance allowed for a word of that length.
MAX_DISTANCE: Final[tuple[tuple[int, int], ...]] = ((4, 1), (8, 2))
#: Most frequent words of the list that become candidates (rarer ones are mostly names).
MAX_CANDIDATES: Final = 60_000
#: An affect word's count is multiplied by this, so it wins ties of distance.
AFFECT_BOOST: Final = 1_000
_DICTIONARY: Final = "frequency_dictionary_en_82_765.txt"
#: symspellpy's prefix length: 4 holds the index of 52,000 candidates in ~30 MB (5: 40 MB, the
#: same corrections for 3,000 random typos of the list's words; 7: ~50 MB for 30,000 words).
_PREFIX: Final = 4
#: The most frequent words of the list, kept as segmentation parts whether or not the model
#: scores them (function words glue run-together chat: "cant stand it", "tired of it").
GLUE_WORDS: Final = 300
#: Shortest run-together word split, and most parts.
MIN_SEGMENTED: Final = 6
MAX_SEGMENTS: Final = 4
_ONE_LETTER: Final = frozenset({"i", "a"})
#: Distinct words whose segmentation (and, separately, correction) is remembered.
_SEGMENT_CACHE: Final = 16_384


def frequency_words() -> list[tuple[str, int]]:
    """symspellpy's bundled list: (word, count), most frequent first."""
    text = resources.files("symspellpy").joinpath(_DICTIONARY).read_text("utf-8")
    out = []
    for line in text.splitlines():
        word, _, count = line.partition(" ")
        if word and count.strip().isdigit():
            out.append((word, int(count)))
    return out


def index_settings() -> dict[str, Any]:
    """The settings a :class:`SpellingIndex` is built with (part of its key on disk)."""
    return {"dictionary": _DICTIONARY, "prefix": _PREFIX, "distance": MAX_DISTANCE,
            "candidates": MAX_CANDIDATES, "min_length": MIN_LENGTH, "boost": AFFECT_BOOST,
            "glue_words": GLUE_WORDS}


@dataclass(frozen=True)
class SpellingIndex:
    """What building a :class:`Speller` computes, the costly part (asking the model about
    every listed word, symspellpy's deletes): kept on disk by
    :mod:`streamer.text.spelling_index`. The tables are the speller's own, not copies."""

    #: the listed words the model can score (the corrections)
    candidates: frozenset[str]
    #: the segmentation parts that are not candidates
    glue: frozenset[str]
    #: the listed words outside the index (real words, never corrected)
    unindexed: frozenset[str]
    #: symspellpy's tables: indexed word -> count, delete -> words (a dict, or a table read
    #: from disk that makes each delete's list when asked), longest word
    words: dict[str, int]
    deletes: Mapping[str, list[str]]
    max_length: int


def _allowed(length: int) -> int:
    allowed = 0
    for shortest, distance in MAX_DISTANCE:
        if length >= shortest:
            allowed = distance
    return allowed


def _plain(word: str) -> bool:
    return word.isalpha() and (word.islower() or word.isupper() or word.istitle())


class Speller:
    """Corrects unknown words to known ones (see the module docstring)."""

    def __init__(
        self,
        known: Callable[[str], bool],
        affect: Iterable[str] = (),
        words: Iterable[tuple[str, int]] | None = None,
        max_candidates: int = MAX_CANDIDATES,
        glue: Iterable[str] = (),
        real: Callable[[str], bool] | None = None,
        index: SpellingIndex | None = None,
    ) -> None:
        """``index``: what an earlier speller of the same words computed
        (:meth:`index`); ``known``, ``words``, ``max_candidates`` and ``glue`` are then
        not read."""
        self._also_real = real
        affect_words = frozenset(affect)
        self._index = SymSpell(max_dictionary_edit_distance=_allowed(99), prefix_length=_PREFIX)
        self.candidates: int
        self._glue: frozenset[str]
        self._candidates: set[str]
        self._unindexed: frozenset[str]
        if index is not None:
            # As symspellpy's own load_pickle restores them (a file of ours is data, not code).
            # Its lookups only test and read the deletes (``in``, ``[]``); only adding words
            # needs the defaultdict it builds, and nothing is added to a kept index.
            self._index._words = index.words
            self._index._deletes = index.deletes
            self._index._max_length = index.max_length
            self._glue = index.glue
            self._candidates = set(index.candidates)
            self.candidates = len(self._candidates)
            self._unindexed = index.unindexed
        else:
            self._build(known, affect_words, words, max_candidates, glue)
        self._affect = frozenset(w for w in affect_words if w in self._candidates)
        self.segment = lru_cache(maxsize=_SEGMENT_CACHE)(self._segment)
        self.correct = lru_cache(maxsize=_SEGMENT_CACHE)(self._correct)

    def _build(self, known: Callable[[str], bool], affect_words: frozenset[str],
               words: Iterable[tuple[str, int]] | None, max_candidates: int,
               glue: Iterable[str]) -> None:
        listed = list(words) if words is not None else frequency_words()
        self.candidates = 0
        glue_words = {w for w, _ in listed[:GLUE_WORDS] if w.isalpha()} | set(glue)
        # A segmentation part is a candidate or a glue word (two sets, not a third of both).
        self._glue = frozenset(glue_words)
        self._candidates = set()
        for word, count in listed[:max_candidates]:
            if not word.isalpha():
                continue
            candidate = len(word) >= MIN_LENGTH - 1 and known(word)
            if not candidate and word not in glue_words:
                continue
            boost = AFFECT_BOOST if word in affect_words else 1
            self._index.create_dictionary_entry(word, count * boost)
            if candidate:
                self._candidates.add(word)
                self.candidates += 1
        # Real words: the index's and the rest of the list (not a third set of all of them).
        indexed = self._index.words
        self._unindexed = frozenset(w for w, _ in listed if w not in indexed)

    def index(self) -> SpellingIndex:
        """What this speller computed, for another of the same words (``index=``)."""
        return SpellingIndex(
            candidates=frozenset(self._candidates), glue=self._glue, unindexed=self._unindexed,
            words=self._index._words, deletes=dict(self._index._deletes),
            max_length=self._index._max_length)

    def prefers(self, word: str) -> bool:
        """Whether ``word`` is a candidate preferred as an affect word."""
        return word in self._affect

    def is_real(self, word: str) -> bool:
        return self._real(word.lower())

    def _real(self, lower: str) -> bool:
        return (lower in self._index.words or lower in self._unindexed
                or (self._also_real is not None and self._also_real(lower)))

    def _correct(self, word: str) -> str | None:
        """The known word ``word`` was probably meant as, or None."""
        if len(word) < MIN_LENGTH or not _plain(word):
            return None
        lower = word.lower()
        if self._real(lower):
            return None
        distance = _allowed(len(lower))
        found = self._index.lookup(lower, Verbosity.CLOSEST, max_edit_distance=distance)
        # glue words are in the index for segmentation only, never a correction
        best = next((f.term for f in found if f.term in self._candidates), None)
        return best if best != lower else None

    def _segment(self, word: str) -> tuple[tuple[str, ...], float] | None:
        """The words ``word`` runs together and the split's log probability, or None (see
        the module docstring)."""
        if len(word) < MIN_SEGMENTED or not word.isalpha() or not word.islower():
            return None
        if self._real(word):
            return None
        found = self._index.word_segmentation(word, max_edit_distance=0)
        parts = tuple(found.corrected_string.split())
        if not 2 <= len(parts) <= MAX_SEGMENTS or "".join(parts) != word:
            return None
        for part in parts:
            if part not in self._candidates and part not in self._glue:
                return None
            if len(part) < 2 and part not in _ONE_LETTER:
                return None
        return parts, float(found.log_prob_sum)


class Spelling(Protocol):
    """What the text step asks of a speller (:class:`Speller` or :class:`DeferredSpeller`)."""

    def correct(self, word: str) -> str | None: ...
    def segment(self, word: str) -> tuple[tuple[str, ...], float] | None: ...
    def prefers(self, word: str) -> bool: ...
    def is_real(self, word: str) -> bool: ...


class DeferredSpeller:
    """A :class:`Speller` built by ``build`` when first asked (or by :meth:`built`).

    Building one takes a second or more (52,000 words indexed, each lemmatised by the
    model) and only a word the model does not know needs it: ``kansei au "so happy"`` never
    waits for it, ``kansei serve`` builds it in the background after the model.
    """

    def __init__(self, build: Callable[[], Speller]) -> None:
        self._build = build
        self._speller: Speller | None = None
        self._lock = threading.Lock()

    def built(self) -> Speller:
        """The speller, built now if it was not yet (once, whichever thread asks)."""
        speller = self._speller
        if speller is None:
            with self._lock:
                if self._speller is None:
                    self._speller = self._build()
                speller = self._speller
        return speller

    def correct(self, word: str) -> str | None:
        return self.built().correct(word)

    def segment(self, word: str) -> tuple[tuple[str, ...], float] | None:
        return self.built().segment(word)

    def prefers(self, word: str) -> bool:
        return self.built().prefers(word)

    def is_real(self, word: str) -> bool:
        return self.built().is_real(word)
