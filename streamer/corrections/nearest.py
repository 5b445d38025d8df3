"""A channel's corrections as a nudge of the sentence reader (issue 22): lines *like* a
corrected one, not only its words, read more as the emotion the streamer gave.

Each corrected line becomes the reader's own vector of it (its hashed, L2-normalised TF-IDF:
:func:`streamer.meaning.reader.line_features` and :func:`~streamer.meaning.reader.tfidf`,
word 1-2-grams and character n-grams), and a new line's cosine ``s`` to every corrected line
is one sparse product. A corrected line with ``s`` at least :data:`THRESHOLD` pulls with
weight ``CAP x min(1, (s - THRESHOLD) / (FULL - THRESHOLD))`` (of several corrections of the
same line, the newest). Several lines combine: their emotions mixed by weight, the total
weight ``1 - prod(1 - w)``, at most :data:`CAP`. The reader's seven probabilities ``p``
become ``(1 - weight) x p + weight x toward``, and the fusion (:mod:`streamer.meaning.fusion`)
reads them as it reads the reader's own, so the lexicon and the rules keep what they see.

Pure and deterministic: the same corrections and line give the same probabilities. Bounded:
a channel holds at most :data:`~streamer.corrections.files.MAX_ENTRIES` corrections of at
most :data:`MAX_FEATURES` features each (vectors and index at most 28 bytes a feature:
under 4 MB for a full channel of long lines); the vectors are built once per correction
(a channel's new table reuses those of its previous one), and a line costs its own features
and one gather over the postings of the buckets it shares with corrected lines
(``kansei bench pipeline``: ``corrected_line_us``).
"""

from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from streamer.corrections.files import MAX_CHANNELS, CorrectionFiles
from streamer.corrections.table import CorrectionTable, normalised
from streamer.logs import RateLimitedLog
from streamer.meaning.reader import (
    READER_LABELS,
    SentenceReader,
    line_features,
    shipped_reader,
    tfidf,
)

__all__ = ["CAP", "FULL", "MAX_FEATURES", "THRESHOLD", "Nudge", "ReaderCorrections",
           "from_file", "kept_vector", "reader_vector"]

#: A corrected line less alike than this (the reader's cosine) moves nothing.
THRESHOLD: Final = 0.45
#: A corrected line at least this alike pulls with the full :data:`CAP`.
FULL: Final = 0.8
#: The most the reader's probabilities are moved (the reader keeps a say).
CAP: Final = 0.9
#: Largest features kept of a corrected line (a chat line has fewer; a pasted paragraph's
#: strongest): a channel's vectors stay within a few megabytes.
MAX_FEATURES: Final = 256
#: Lines whose nudge is remembered (the engine asks again for the trace of a line it read).
REMEMBERED: Final = 256

_failed: Final = RateLimitedLog(logging.getLogger(__name__),
                               "corrections not applied to the sentence reader", first=3)

_Vector = tuple[npt.NDArray[np.int32], npt.NDArray[np.float32]]
_EMPTY_INDEX: Final = np.zeros(0, dtype=np.int32)
_EMPTY_VALUES: Final = np.zeros(0, dtype=np.float32)


def reader_vector(reader: SentenceReader, text: str) -> _Vector:
    """``text`` as ``reader`` sees it: sorted buckets and their unit TF-IDF values."""
    counts = line_features(text)
    if not counts:
        return _EMPTY_INDEX, _EMPTY_VALUES
    index, values = tfidf(counts, reader.idf)
    order = np.argsort(index, kind="stable")
    return index[order].astype(np.int32), values[order]


def kept_vector(reader: SentenceReader, text: str) -> _Vector:
    """A corrected line's vector as it is kept: :func:`reader_vector` cut to its
    :data:`MAX_FEATURES` largest values (a long line's; ties by bucket), again of length 1."""
    index, values = reader_vector(reader, text)
    if len(index) <= MAX_FEATURES:
        return index, values
    keep = np.sort(np.argsort(-values, kind="stable")[:MAX_FEATURES])
    index, values = index[keep], values[keep]
    norm = float(np.sqrt(values @ values))
    return index, (values / norm if norm > 0.0 else values).astype(np.float32)


@dataclass(frozen=True, slots=True)
class Nudge:
    """What a channel's corrections do to one line's reading: move it by ``weight`` toward
    ``toward`` (label -> share, summing 1), ``label`` the strongest of them, ``number`` the
    closest corrected line (its ``similarity``, the reader's cosine)."""

    toward: Mapping[str, float]
    weight: float
    label: str
    number: int
    similarity: float

    def apply(self, probabilities: Mapping[str, float]) -> dict[str, float]:
        """``probabilities`` (seven, :data:`READER_LABELS`) moved by this nudge."""
        keep = 1.0 - self.weight
        return {k: keep * max(0.0, float(probabilities.get(k, 0.0)))
                + self.weight * self.toward.get(k, 0.0) for k in READER_LABELS}

    def to_dict(self) -> dict[str, Any]:
        """``reader.adjusted`` of an analysis."""
        return {"label": self.label, "weight": round(self.weight, 4), "number": self.number,
                "similarity": round(self.similarity, 4)}


@dataclass(frozen=True, slots=True)
class _Built:
    """The corrected lines' vectors and their entries grouped by bucket (postings: ``keys``
    sorted, a key's entries ``starts[i]:starts[i + 1]`` of ``owner`` (row) and ``values``)."""

    reader: SentenceReader
    vectors: tuple[_Vector, ...]
    #: rows no newer correction of the same line (:func:`~.table.normalised`) replaced
    live: npt.NDArray[np.bool_]
    keys: npt.NDArray[np.int32]
    starts: npt.NDArray[np.int64]
    owner: npt.NDArray[np.int32]
    values: npt.NDArray[np.float32]

    @classmethod
    def of(cls, reader: SentenceReader, vectors: tuple[_Vector, ...],
           texts: tuple[str, ...]) -> _Built:
        newest = {normalised(text): row for row, text in enumerate(texts)}
        live = np.zeros(len(texts), dtype=np.bool_)
        live[list(newest.values())] = True
        if vectors:
            buckets = np.concatenate([v[0] for v in vectors])
            values = np.concatenate([v[1] for v in vectors])
            owner = np.repeat(np.arange(len(vectors), dtype=np.int32),
                              [len(v[0]) for v in vectors])
        else:
            buckets, values, owner = _EMPTY_INDEX, _EMPTY_VALUES, _EMPTY_INDEX
        order = np.argsort(buckets, kind="stable")
        keys, starts = np.unique(buckets[order], return_index=True)
        return cls(reader, vectors, live, keys,
                   np.append(starts, len(order)).astype(np.int64),
                   owner[order], values[order])


class ReaderCorrections:
    """One channel's corrections as ``reader`` sees them (None: the shipped reader); an
    ``adjust`` for :meth:`streamer.pipeline.Pipeline.with_adjust` (see the module
    docstring). Made at once on the event loop; the vectors and their index are built on
    first use, in the worker that reads the line, reusing those ``previous`` (the channel's
    earlier table) already made."""

    def __init__(self, table: CorrectionTable, reader: SentenceReader | None = None,
                 previous: ReaderCorrections | None = None,
                 source: tuple[str, str] | None = None) -> None:
        self.table = table
        #: the corrections folder and channel the table is read from: what a pickle sends
        #: (a child process reads the file itself, :func:`from_file`)
        self.source = source
        self._given = reader
        self._previous: ReaderCorrections | None
        while previous is not None and previous._built is None:
            previous = previous._previous  # one never used: keep no chain of them
        self._previous = previous
        self._numbers = tuple(c.number for c in table.corrections)
        self._label_at = np.array([READER_LABELS.index(c.label) for c in table.corrections],
                                  dtype=np.int64)
        self._built: _Built | None = None
        self._lock = threading.Lock()
        self.nudge = lru_cache(maxsize=REMEMBERED)(self._nudge)

    def __reduce__(self) -> tuple[Any, tuple[str, str]]:
        if self.source is None or self._given is not None:
            raise TypeError("only the shipped reader's corrections of a file are sent to "
                            "another process")
        return from_file, self.source

    @property
    def reader(self) -> SentenceReader:
        return self._given if self._given is not None else shipped_reader()

    def _index(self) -> _Built:
        built = self._built
        if built is None:
            with self._lock:
                if self._built is None:
                    self._built = self._build()
                    self._previous = None  # its vectors are ours now
                built = self._built
        return built

    def _build(self) -> _Built:
        reader = self.reader
        known: dict[int, _Vector] = {}
        previous = self._previous
        if previous is not None and previous._built is not None \
                and previous._built.reader is reader:
            known = dict(zip(previous._numbers, previous._built.vectors, strict=True))
        vectors = tuple(known.get(c.number) or kept_vector(reader, c.text)
                        for c in self.table.corrections)
        return _Built.of(reader, vectors, tuple(c.text for c in self.table.corrections))

    def __len__(self) -> int:
        return len(self._numbers)

    def similarities(self, text: str) -> npt.NDArray[np.float64]:
        """The reader's cosine of ``text`` to every corrected line, oldest first."""
        rows = len(self._numbers)
        built = self._index() if rows else None
        if built is None or not len(built.keys):
            return np.zeros(rows)
        index, values = reader_vector(built.reader, text)
        if not len(index):
            return np.zeros(rows)
        at = np.minimum(np.searchsorted(built.keys, index), len(built.keys) - 1)
        hit = built.keys[at] == index
        at, weights = at[hit], values[hit].astype(np.float64)
        begin, end = built.starts[at], built.starts[at + 1]
        lengths = end - begin
        total = int(lengths.sum())
        if not total:
            return np.zeros(rows)
        # every posting of every shared bucket, gathered in one go
        offsets = np.cumsum(lengths) - lengths
        entries = np.repeat(begin - offsets, lengths) + np.arange(total)
        products = built.values[entries].astype(np.float64) * np.repeat(weights, lengths)
        out = np.bincount(built.owner[entries], weights=products, minlength=rows)
        return out.astype(np.float64, copy=False)

    def _nudge(self, text: str) -> Nudge | None:
        sims = self.similarities(text)
        if self._built is not None:
            sims[~self._built.live] = 0.0  # the newest correction of a line wins
        near = np.flatnonzero(sims >= THRESHOLD)
        if not near.size:
            return None
        pull = CAP * np.minimum(1.0, (sims[near] - THRESHOLD) / (FULL - THRESHOLD))
        toward = np.bincount(self._label_at[near], weights=pull, minlength=len(READER_LABELS))
        mass = float(toward.sum())
        weight = min(CAP, 1.0 - float(np.prod(1.0 - pull)))
        if mass <= 0.0 or weight <= 0.0:
            return None
        closest = int(near[np.argmax(sims[near])])
        shares = MappingProxyType({k: float(v) / mass
                                   for k, v in zip(READER_LABELS, toward, strict=True)})
        return Nudge(shares, weight, READER_LABELS[int(np.argmax(toward))],
                     self._numbers[closest], min(1.0, float(sims[closest])))

    def __call__(self, text: str, probabilities: Mapping[str, float]) -> Mapping[str, float]:
        """The reader's ``probabilities`` of ``text`` moved by the corrections (the
        :data:`streamer.meaning.fusion.Adjust` hook)."""
        try:
            nudge = self.nudge(text)
        except Exception:  # the reader's own reading beats no reading of the line
            _failed("reader nudge of %r", text[:40], exc_info=True)
            return probabilities
        return probabilities if nudge is None else nudge.apply(probabilities)


#: This process's corrections read by :func:`from_file`: folder -> its files, and
#: (folder, channel) -> the channel's newest :class:`ReaderCorrections`.
_FILES: Final[OrderedDict[str, CorrectionFiles]] = OrderedDict()
_READ: Final[OrderedDict[tuple[str, str], ReaderCorrections]] = OrderedDict()
_READ_LOCK: Final = threading.Lock()


def from_file(folder: str, channel: str) -> ReaderCorrections:
    """``channel``'s corrections as its file in ``folder`` holds them now, for the shipped
    reader: how a :class:`ReaderCorrections` arrives in a process worker's child, which then
    keeps the vectors it built while the file is unchanged."""
    with _READ_LOCK:
        files = _FILES.get(folder)
        if files is None:
            files = _FILES[folder] = CorrectionFiles(Path(folder))
            while len(_FILES) > 4:
                _FILES.popitem(last=False)
        table = files.table(channel)
        key = (folder, channel)
        known = _READ.get(key)
        if known is None or known.table is not table:
            known = _READ[key] = ReaderCorrections(table, previous=known, source=key)
        _READ.move_to_end(key)
        while len(_READ) > MAX_CHANNELS:
            _READ.popitem(last=False)
        return known
