"""The learned sentence reader: a whole line -> seven class scores (six emotions + neutral).

The lexicon reads words; this reads the line as a whole, so feelings carried by a situation
rather than a word ("don't open that door", "nobody asked for your opinion, leave") get a
reading too. It is a hashed TF-IDF logistic regression (word 1-2-grams and character
2-4-grams inside words), trained by ``kansei train`` (:mod:`streamer.meaning.train`) on
GoEmotions and on English and Japanese chat lines written for Kansei Face. A line that reads
as a Reddit-style comment rather than a chat line (the comment gate: a two-class logistic
regression over the same features and :data:`GATE_FEATURES`, fitted on the GoEmotions
comments against the chat training lines) is also read by a second regression over the same features
fitted on GoEmotions alone, and the two logits are mixed (:data:`LONG_SHARE`, graded from
:data:`COMMENT_FLOOR`). The weights ship as numpy arrays (``data/reader.npz``, sources and
licences in the manual's model card, ``docs/model-card.md``), read by numpy only.

:func:`line_features` is the one definition of the features, used by training and here, so a
rebuilt model reads exactly as the shipped one. Scoring a chat line costs some tens of
microseconds: a few hundred CRC-32 hashes (a word's are remembered, :data:`TOKEN_CACHE`) and
one small matrix product.
"""

from __future__ import annotations

import math
import re
import unicodedata
import zlib
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from types import MappingProxyType
from typing import Final

import numpy as np
import numpy.typing as npt

from streamer.errors import ConfigError
from streamer.pieces import PIECE_TOKENS, checkpoint
from streamer.vocab import EMOTIONS

__all__ = [
    "BUCKETS",
    "CHAR_NGRAMS",
    "COMMENT_FLOOR",
    "GATE_FEATURES",
    "LONG_SHARE",
    "NEUTRAL",
    "READER_FILE",
    "READER_LABELS",
    "ReaderScores",
    "SentenceReader",
    "comment_features",
    "line_features",
    "load_reader_file",
    "reader_from_arrays",
    "shipped_reader",
]

#: The classes the reader scores, in the order of its weight columns.
NEUTRAL: Final = "neutral"
READER_LABELS: Final[tuple[str, ...]] = (*EMOTIONS, NEUTRAL)
#: Hashed feature space (a power of two: a bucket is ``crc32 & (BUCKETS - 1)``).
BUCKETS: Final = 1 << 18
#: Character n-gram lengths, taken inside each word padded with spaces (typos, slang).
CHAR_NGRAMS: Final = (2, 3, 4)
#: The shipped weights (streamer/meaning/data).
READER_FILE: Final = "reader.npz"
#: Characters of a line the reader looks at (a pasted essay costs no more than a chat line).
MAX_READ_CHARS: Final = 600
#: What the comment gate looks at besides the line's hashed features (:func:`comment_features`,
#: in this order): a Reddit comment is longer than a chat line and has more punctuation, and
#: its words are not chat's. A word count alone (16 words or more, step 10) missed most
#: comments: half of GoEmotions' have fewer than 12 words, as many chat lines do. Capitals
#: and a closing full stop are left out on purpose: they told the comments from the chat
#: training lines best, but chat typed with a phone's capital and a full stop then read as
#: comments (docs/model-card.md, step 14).
GATE_FEATURES: Final = ("log(1 + words)", "words / 16, at most 2.5", "punctuation share",
                        "not ASCII")
#: The gate's probability from which a line is read as a comment, the grade rising to 1 at
#: probability 1: the lowest at which no chat dev set lost a line, as written, with a capital
#: first or with a full stop last too (0.75 lost one of the styles dev set's; 0.8 to 0.95
#: read GoEmotions dev 0.7 to 1.8 better than the 16-word rule did: step 14).
COMMENT_FLOOR: Final = 0.8
#: The long-line reader's share of a comment's logits at grade 1 (the rest is the main
#: reader's: the two disagree usefully, and their mix reads GoEmotions dev better than
#: either). With the chat lines of step 16 the main reader leans further from GoEmotions'
#: calm comments, and a larger share keeps them calm (docs/model-card.md, step 16).
LONG_SHARE: Final = 0.85

_TOKEN: Final = re.compile(r"[^\W_]+(?:'[^\W_]+)*|[^\w\s]")
_RUN: Final = re.compile(r"(.)\1{2,}")
#: Half-width and full-width forms (ｺﾜｲ, ｗｗ, ！？): read as their usual width (NFKC), so
#: Japanese chat typed either way gives the same features; other characters are kept.
_WIDTH_FORMS: Final = re.compile("[\uff00-\uffef]+")


def _width(match: re.Match[str]) -> str:
    return unicodedata.normalize("NFKC", match.group())


#: Japanese is written without spaces, so a line is one long token; its runs of one script
#: (kanji, hiragana, katakana) stand in for words (このホラーゲーム怖すぎる: この, ホラーゲーム,
#: 怖, すぎる), so 怖 is one feature in 怖い, 怖すぎ and 怖かった alike.
_SCRIPT_PIECE: Final = re.compile(
    "[\u3400-\u4dbf\u4e00-\u9fff\uf900-\ufaff\u3005\u3006]+|[\u3041-\u309f]+"
    "|[\u30a0-\u30ff]+")

FloatArray = npt.NDArray[np.float32]


def _tokens(text: str) -> list[str]:
    # lower case, letter runs folded to two ("sooooo" -> "soo"), apostrophes kept in words
    text = text[:MAX_READ_CHARS]
    if not text.isascii():
        text = _WIDTH_FORMS.sub(_width, text)
    folded = _RUN.sub(r"\1\1", text.lower().replace("\u2019", "'"))
    return _TOKEN.findall(folded)


#: Words whose hashed features are remembered (chat repeats its words): at most this many
#: entries of at most :data:`_CACHED_LENGTH` characters, a few MB in all.
TOKEN_CACHE: Final = 4096
_CACHED_LENGTH: Final = 24


def _hash_token(token: str) -> tuple[int, ...]:
    # the word feature and, for a letter word, its character n-grams padded with spaces
    mask = BUCKETS - 1
    crc32 = zlib.crc32
    out = [crc32(("w" + token).encode("utf-8")) & mask]
    if token[0].isalpha():
        padded = f" {token} "
        if padded.isascii():  # bytes slice as characters do, without a str per n-gram
            raw = padded.encode()
            for n in CHAR_NGRAMS:
                out.extend([crc32(b"c" + raw[i : i + n]) & mask
                            for i in range(len(raw) - n + 1)])
        else:
            for n in CHAR_NGRAMS:
                out.extend([crc32(("c" + padded[i : i + n]).encode("utf-8")) & mask
                            for i in range(len(padded) - n + 1)])
            pieces = _SCRIPT_PIECE.findall(token)
            if len(pieces) > 1:
                out.extend([crc32(("w" + piece).encode("utf-8")) & mask for piece in pieces])
    return tuple(out)


_cached_token = lru_cache(maxsize=TOKEN_CACHE)(_hash_token)


def line_features(text: str) -> dict[int, int]:
    """The hashed features of a line: bucket -> count (word unigrams ``w``, bigrams ``b``,
    character n-grams ``c`` of :data:`CHAR_NGRAMS` inside letter words; a Japanese word's
    runs of one script count as words too)."""
    return _features(_tokens(text))


def _word_count(tokens: list[str]) -> int:
    return sum(1 for token in tokens if token[0].isalnum())


def comment_features(text: str, tokens: list[str] | None = None) -> tuple[float, ...]:
    """The :data:`GATE_FEATURES` of a line (``tokens``: its reader tokens, if at hand). Words
    are counted as the reader tokenises (punctuation is not a word; Japanese written without
    spaces is one word a run)."""
    if tokens is None:
        tokens = _tokens(text)
    words = _word_count(tokens)
    return (math.log1p(words), min(words, 40) / 16.0,
            (len(tokens) - words) / max(1, len(tokens)),
            float(not text[:MAX_READ_CHARS].isascii()))


def _grade(z: float) -> float:
    # the gate's logit -> 0 below COMMENT_FLOOR, rising to 1 at probability 1
    probability = 1.0 / (1.0 + math.exp(-z)) if z > -700.0 else 0.0
    return max(0.0, (probability - COMMENT_FLOOR) / (1.0 - COMMENT_FLOOR))


def _features(tokens: list[str]) -> dict[int, int]:
    if not tokens:
        return {}
    mask = BUCKETS - 1
    crc32 = zlib.crc32
    buckets: list[int] = []
    previous = "<s>"
    for k, token in enumerate(tokens):
        if k % PIECE_TOKENS == PIECE_TOKENS - 1:
            checkpoint()  # a long text is hashed in pieces (streamer.pieces)
        buckets.extend(_cached_token(token) if len(token) <= _CACHED_LENGTH
                       else _hash_token(token))
        buckets.append(crc32(("b" + previous + " " + token).encode("utf-8")) & mask)
        previous = token
    buckets.append(crc32(("b" + previous + " </s>").encode("utf-8")) & mask)
    return dict(Counter(buckets))


def tfidf(counts: Mapping[int, int], idf: npt.NDArray[np.floating]) -> tuple[
        npt.NDArray[np.int64], FloatArray]:
    """Buckets and their L2-normalised sublinear TF-IDF values (``(1 + ln tf) x idf``)."""
    index = np.fromiter(counts, dtype=np.int64, count=len(counts))
    tf = 1.0 + np.log(np.fromiter(counts.values(), dtype=np.float64, count=len(counts)))
    values = tf.astype(np.float32) * idf.take(index).astype(np.float32)
    norm = float(np.sqrt(values @ values))
    if norm > 0.0:
        values /= norm
    return index, values


@dataclass(frozen=True, slots=True)
class ReaderScores:
    """The reader's probabilities for one line, keyed by :data:`READER_LABELS` (sum 1), and
    how surely the line is a comment rather than a chat line (0 to 1: the comment gate's
    grade from :data:`COMMENT_FLOOR`)."""

    scores: Mapping[str, float]
    comment: float = 0.0

    @property
    def neutral(self) -> float:
        return self.scores[NEUTRAL]

    @property
    def top(self) -> str:
        return max(READER_LABELS, key=lambda label: self.scores[label])

    def to_dict(self) -> dict[str, float]:
        return {label: round(self.scores[label], 4) for label in READER_LABELS}


class SentenceReader:
    """Scores lines with a weight matrix ``(BUCKETS, 7)``, biases ``(7,)`` and IDF
    ``(BUCKETS,)`` (see the module docstring), and, when given, a long-line reader's weights
    and biases of the same shapes over the same features and the comment gate that decides
    which lines it reads: ``gate_weights`` ``(BUCKETS,)`` over the same features and
    ``gate`` ``(len(GATE_FEATURES) + 1,)``, a weight a :data:`GATE_FEATURES` feature, then the
    bias."""

    def __init__(self, weights: npt.NDArray[np.floating], bias: npt.NDArray[np.floating],
                 idf: npt.NDArray[np.floating],
                 long_weights: npt.NDArray[np.floating] | None = None,
                 long_bias: npt.NDArray[np.floating] | None = None,
                 gate_weights: npt.NDArray[np.floating] | None = None,
                 gate: npt.NDArray[np.floating] | None = None) -> None:
        shapes = [weights.shape, bias.shape, idf.shape]
        expected = [(BUCKETS, len(READER_LABELS)), (len(READER_LABELS),), (BUCKETS,)]
        parts = (long_weights, long_bias, gate_weights, gate)
        if any(part is None for part in parts) and any(part is not None for part in parts):
            raise ConfigError("the sentence reader's file has part of the long-line reader; "
                              "rebuild it with `kansei train`")
        if (long_weights is not None and long_bias is not None and gate_weights is not None
                and gate is not None):
            shapes += [long_weights.shape, long_bias.shape, gate_weights.shape, gate.shape]
            expected += [*expected[:2], (BUCKETS,), (len(GATE_FEATURES) + 1,)]
        if shapes != expected:
            raise ConfigError(
                f"the sentence reader's arrays have shapes {', '.join(map(str, shapes))}; "
                "rebuild them with `kansei train`"
            )
        self.weights = weights
        self.bias = bias.astype(np.float32)
        self.idf = idf
        self.long_weights = long_weights
        self.long_bias = None if long_bias is None else long_bias.astype(np.float32)
        self.gate_weights = gate_weights
        self.gate = None if gate is None else [float(v) for v in gate]

    def logits(self, text: str) -> FloatArray:
        return self._logits(text, _tokens(text))[0]

    def comment(self, text: str) -> float:
        """How surely ``text`` is a comment rather than a chat line: the comment gate's grade
        (0 below :data:`COMMENT_FLOOR`, 1 at probability 1; 0 without a long-line reader)."""
        return self._logits(text, _tokens(text))[1]

    def _comment(self, text: str, tokens: list[str], index: npt.NDArray[np.int64] | None,
                 values: FloatArray | None) -> float:
        if self.gate is None or self.gate_weights is None:
            return 0.0
        features = comment_features(text, tokens)
        z = self.gate[-1] + sum(w * f for w, f in zip(self.gate[:-1], features, strict=True))
        if index is not None and values is not None:
            z += float(values @ self.gate_weights.take(index).astype(np.float32))
        return _grade(z)

    def _logits(self, text: str, tokens: list[str]) -> tuple[FloatArray, float]:
        counts = _features(tokens)
        if not counts:
            return self.bias.copy(), self._comment(text, tokens, None, None)
        index, values = tfidf(counts, self.idf)
        comment = self._comment(text, tokens, index, values)
        # take: the rows fancy indexing gives, in a fraction of the time
        out: FloatArray = values @ self.weights.take(index, axis=0).astype(np.float32) + self.bias
        if self.long_weights is not None and self.long_bias is not None and comment > 0.0:
            long: FloatArray = (values @ self.long_weights.take(index, axis=0).astype(np.float32)
                                + self.long_bias)
            share = np.float32(LONG_SHARE * comment)
            out = (np.float32(1.0) - share) * out + share * long
        return out, comment

    def read(self, text: str) -> ReaderScores:
        """The seven probabilities for ``text`` (a softmax of :meth:`logits`)."""
        raw, comment = self._logits(text, _tokens(text))
        logits = raw.astype(np.float64)
        exp = np.exp(logits - logits.max())
        probs = exp / exp.sum()
        return ReaderScores(MappingProxyType(dict(zip(READER_LABELS, probs.tolist(), strict=True))),
                            comment)


def reader_from_arrays(arrays: Mapping[str, npt.NDArray[np.floating]]) -> SentenceReader:
    try:
        return SentenceReader(arrays["weights"], arrays["bias"], arrays["idf"],
                              arrays.get("long_weights"), arrays.get("long_bias"),
                              arrays.get("gate_weights"), arrays.get("comment_gate"))
    except KeyError as exc:
        raise ConfigError(
            f"the sentence reader's file lacks {exc.args[0]!r}; rebuild it with "
            "`kansei train`"
        ) from exc


def load_reader_file() -> SentenceReader:
    """The shipped arrays, read afresh (:func:`shipped_reader` keeps one copy)."""
    data = resources.files("streamer.meaning.data").joinpath(READER_FILE)
    try:
        with data.open("rb") as handle, np.load(handle) as arrays:
            return reader_from_arrays({name: arrays[name] for name in arrays.files})
    except (OSError, ValueError) as exc:
        raise ConfigError(f"cannot read the sentence reader's weights ({exc}); "
                          "reinstall kansei-face") from exc


@lru_cache(maxsize=1)
def shipped_reader() -> SentenceReader:
    """The reader whose weights ship in the package (loaded once, tens of ms)."""
    return load_reader_file()
