"""The paper-faithful emotion model: MMM over WordNet definitions (paper §2, eq. 7).

Rows of M (see :mod:`streamer.meaning.space` for the space itself):

* **Headwords** are all WordNet lemmas (multiword ones with underscores, ``ice_cream``).
* A headword's row holds the basic words (:mod:`streamer.meaning.vocabulary`) used in the
  *definitions* of all its synsets (all parts of speech; the quoted usage examples are left
  out, as the paper used definitions). Each definition word counts as its
  :func:`~streamer.meaning.vocabulary.canonical_lemma` (morphy).
* **Negation rule** (:func:`gloss_row`): a cue word (:data:`NEGATION_CUES`: not, no, never,
  without, lacking, nor, neither, non, cannot, nothing) puts the next
  :data:`NEGATION_WINDOW` = 3 content words (function words do not count) in a negated
  sense; punctuation and "but" end the scope early. A basic word used only in a negated
  sense gets −1; one used affirmatively anywhere gets +1 (affirmative wins). Prefixed
  negatives ("unhappy") are left alone: they are headwords in their own right.
* A headword that is itself a basic word has +1 in its own column.

The model (:class:`PaperModel`, name ``"paper"``): the six candidates are the rows of the
emotion words (``happiness`` … ``sadness``) mapped into the space (precomputed); a context's
terms are mapped, weighted (:class:`~streamer.meaning.term.Term` weight) into the semantic
centre G⁺, the subspace Λ = {j : G⁺_j > ε_s} is selected, and each candidate's published
correlation η (eq. 7's ``cnᵢ``) is returned.

The space is cached (:mod:`streamer.meaning.cache`) keyed by the dictionary files and these
parameters; the first build shows its progress on stderr (:mod:`streamer.meaning.progress`).
"""

from __future__ import annotations

import json
import logging
from array import array
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt
from scipy import sparse

from streamer.errors import InputError, SpaceCacheError
from streamer.meaning.cache import BuiltSpace, LoadedSpace, content_digest, load_or_build
from streamer.meaning.progress import BuildProgress
from streamer.meaning.space import (
    DEFAULT_EPSILON_S,
    FloatArray,
    SemanticSpace,
    build_space,
    select_subspace,
)
from streamer.meaning.term import Term
from streamer.meaning.vocabulary import (
    DEFAULT_SIZE,
    DEFAULT_VOCABULARY,
    NEGATION_CUES,
    STOPWORDS,
    VOCABULARY_VERSION,
    Vocabulary,
    definition_lemma,
    definition_tokens,
    make_vocabulary,
)
from streamer.meaning.wordnet import (
    POS_ORDER,
    WordNet,
    apply_morphy,
    find_wordnet_dir,
    load_wordnet,
    parse_exceptions,
    source_fingerprint,
)
from streamer.vocab import EMOTIONS

__all__ = [
    "NEGATION_BREAKS",
    "NEGATION_WINDOW",
    "PAPER_SPACE",
    "SPACE_VERSION",
    "ContextScore",
    "GlossRule",
    "PaperModel",
    "build_paper_space",
    "gloss_matrix",
    "gloss_row",
    "load_paper_model",
    "load_paper_space",
    "paper_space_params",
]

PAPER_SPACE: Final = "paper"
#: Bump when the row construction changes (part of the cache key).
SPACE_VERSION: Final = 2
NEGATION_WINDOW: Final = 3
NEGATION_BREAKS: Final[frozenset[str]] = frozenset({",", ";", ":", ".", "(", ")", "but"})

#: The build's steps and their shares of its time, for the progress line.
BUILD_STEPS: Final[tuple[tuple[str, float], ...]] = (
    ("parsing WordNet", 9.0), ("basic vocabulary", 7.0), ("rows and eigendecomposition", 20.0),
)
BUILD_ESTIMATE: Final = "about 15 s, longer on a busy machine"

logger = logging.getLogger(__name__)


# What a definition token is to the row rule: a basic word's column (0 or more), or one of
# these.
_CUE: Final = -1  # a negation cue
_BREAK: Final = -2  # ends a negation's scope
_PASSED: Final = -3  # other punctuation, a function word: passed over
_NOT_BASIC: Final = -4  # a content word that is no basic word: it still uses up the scope


class _Kinds(dict[str, int]):
    """Token -> what it is to the row rule, worked out the first time the token is seen."""

    def __init__(self, vocabulary: Vocabulary, lemma_of: Callable[[str], str | None]) -> None:
        super().__init__()
        self._vocabulary = vocabulary
        self._lemma_of = lemma_of

    def __missing__(self, token: str) -> int:
        if token in NEGATION_CUES:
            kind = _CUE
        elif token in NEGATION_BREAKS:
            kind = _BREAK
        elif not token[0].isalpha() or token in STOPWORDS:
            kind = _PASSED
        else:
            lemma = self._lemma_of(token)
            column = None if lemma is None else self._vocabulary.get(lemma)
            kind = _NOT_BASIC if column is None else column
        self[token] = kind
        return kind


class GlossRule:
    """The row rule of the module docstring over one vocabulary (:meth:`row` is
    :func:`gloss_row`). What each token is to the rule is worked out once, not at each of
    its uses (a build reads every definition), so ``lemma_of`` must give a token the same
    lemma every time."""

    __slots__ = ("_kinds", "_window")

    def __init__(
        self,
        vocabulary: Vocabulary,
        lemma_of: Callable[[str], str | None],
        window: int = NEGATION_WINDOW,
    ) -> None:
        self._kinds = _Kinds(vocabulary, lemma_of)
        self._window = window

    def row(self, tokens: Iterable[str]) -> dict[int, float]:
        """Basic-word column -> +1 / −1 for one definition."""
        kinds = self._kinds
        row: dict[int, float] = {}
        scope = 0
        for token in tokens:
            kind = kinds[token]
            if kind == _CUE:
                scope = self._window
            elif kind == _BREAK:
                scope = 0
            elif kind != _PASSED:
                negated = scope > 0
                if negated:  # the word uses up one place of the scope
                    scope -= 1
                if kind == _NOT_BASIC:
                    continue
                if negated:
                    row.setdefault(kind, -1.0)
                else:
                    row[kind] = 1.0
        return row


def gloss_row(
    tokens: Iterable[str],
    vocabulary: Vocabulary,
    lemma_of: Callable[[str], str | None],
    window: int = NEGATION_WINDOW,
) -> dict[int, float]:
    """Basic-word column -> +1 / −1 for one definition (see the module docstring's rule)."""
    return GlossRule(vocabulary, lemma_of, window).row(tokens)


def _merge(into: dict[int, float], row: Mapping[int, float]) -> None:
    for column, value in row.items():
        if value > 0 or column not in into:
            into[column] = value


def gloss_matrix(
    wordnet: WordNet,
    vocabulary: Vocabulary,
    headwords: Sequence[str] | None = None,
    *,
    progress: bool = False,
) -> tuple[sparse.csr_matrix, tuple[str, ...]]:
    """The raw data matrix M (±1/0) of WordNet definitions over ``vocabulary``.

    ``headwords`` default to every lemma of ``wordnet``.
    """
    from tqdm import tqdm  # a build's progress bar: a loaded engine never imports it

    names = tuple(headwords) if headwords is not None else tuple(wordnet.lemmas())

    def lemma_of(token: str) -> str | None:
        # A basic word counts as itself even where the dictionary lacks it as a lemma.
        return token if token in vocabulary else definition_lemma(wordnet, token)

    rule = GlossRule(vocabulary, lemma_of)
    tokens = definition_tokens(wordnet)
    synset_rows: dict[str, dict[int, float]] = {}
    for synset in tqdm(
        wordnet.synsets.values(), desc="definitions", unit="synset", disable=not progress,
        leave=False,
    ):
        synset_rows[synset.id] = rule.row(tokens[synset.id])
    indptr = [0]
    indices: list[int] = []
    data: list[float] = []
    for headword in tqdm(names, desc="rows", unit="word", disable=not progress, leave=False):
        row: dict[int, float] = {}
        for synset in wordnet.synsets_of(headword):
            _merge(row, synset_rows[synset.id])
        own = vocabulary.get(headword)
        if own is not None:
            row[own] = 1.0
        columns = sorted(row)
        indices.extend(columns)
        data.extend([row[column] for column in columns])
        indptr.append(len(indices))
    matrix = sparse.csr_matrix(
        (np.asarray(data), np.asarray(indices, dtype=np.int32), np.asarray(indptr)),
        shape=(len(names), len(vocabulary)),
    )
    return matrix, names


def build_paper_space(wordnet: WordNet, vocabulary: Vocabulary, *,
                      progress: bool = False) -> SemanticSpace:
    """The paper's metadata space over WordNet definitions."""
    matrix, names = gloss_matrix(wordnet, vocabulary, progress=progress)
    return build_space(matrix, names, vocabulary.words)


def paper_space_params(
    directory: Path, vocabulary: str = DEFAULT_VOCABULARY, size: int = DEFAULT_SIZE
) -> dict[str, Any]:
    """Everything the paper space depends on (its cache key)."""
    vocab_key: Any = vocabulary
    vocab_path = Path(vocabulary)
    if vocab_path.is_file():
        stat = vocab_path.stat()
        vocab_key = [str(vocab_path.resolve()), stat.st_size, stat.st_mtime_ns]
    return {
        "space": PAPER_SPACE,
        "version": SPACE_VERSION,
        "source": str(directory),
        "files": source_fingerprint(directory),
        "vocabulary": vocab_key,
        "vocabulary_size": size,
        "vocabulary_version": VOCABULARY_VERSION,
        "negation": {
            "cues": sorted(NEGATION_CUES),
            "window": NEGATION_WINDOW,
            "breaks": sorted(NEGATION_BREAKS),
        },
        "rows": "definitions of all synsets, morphy-lemmatised",
    }


def load_paper_space(
    source: Path | str | None = None,
    *,
    progress: bool = True,
    force: bool = False,
    vocabulary: str = DEFAULT_VOCABULARY,
    size: int = DEFAULT_SIZE,
    cache_root: Path | None = None,
) -> LoadedSpace:
    """The cached paper space (built on first use). Extras hold the morphy exception lists.

    ``cache_root`` overrides the cache directory (default: :func:`cache.cache_root`).
    """
    directory = find_wordnet_dir(source)
    params = paper_space_params(directory, vocabulary, size)

    def builder() -> BuiltSpace:
        with BuildProgress("paper's word space", BUILD_STEPS, estimate=BUILD_ESTIMATE,
                           enabled=progress) as bar:
            bar.step("parsing WordNet")
            wordnet = load_wordnet(directory)
            bar.step("basic vocabulary")
            vocab = make_vocabulary(wordnet, vocabulary, size)
            bar.step("rows and eigendecomposition")
            space = build_paper_space(wordnet, vocab)
        exceptions = json.dumps(wordnet.exceptions).encode("utf-8")
        license_path = wordnet.license_path
        return BuiltSpace(
            space=space,
            extras={"exceptions": np.frombuffer(exceptions, dtype=np.uint8)},
            info={
                "vocabulary_source": vocab.source,
                "license": str(license_path) if license_path else None,
            },
        )

    return load_or_build(PAPER_SPACE, params, builder, force=force, root=cache_root)


@dataclass(frozen=True, slots=True)
class ContextScore:
    """The correlations of one context and how they came about."""

    correlations: Mapping[str, float]
    centre: FloatArray
    subspace: int


class PaperModel:
    """The paper-faithful :class:`~streamer.meaning.model.EmotionModel` (name ``"paper"``)."""

    def __init__(
        self,
        space: SemanticSpace,
        exceptions: Mapping[str, Mapping[str, Sequence[str]]],
        *,
        epsilon: float = DEFAULT_EPSILON_S,
        candidates: Sequence[str] = EMOTIONS,
        vocabulary_digest: str | None = None,
    ) -> None:
        self.space = space
        self.exceptions = exceptions
        self._vocabulary_digest = vocabulary_digest
        self.epsilon = epsilon
        self.candidate_words = tuple(candidates)
        missing = [w for w in self.candidate_words if not space.has_meaning(w)]
        if missing:
            raise SpaceCacheError(f"the space has no row for the emotion words {missing}")
        self.candidates: FloatArray = np.stack(
            [space.map_headword(word) for word in self.candidate_words]
        )
        matrix = space.matrix
        # A machine-int array: Python-int indexing (fast) without 147k int objects (memory).
        self._indptr = array("q", np.ascontiguousarray(matrix.indptr, dtype=np.int64).tobytes())
        self._indices: npt.NDArray[np.int32] = matrix.indices
        self._data: FloatArray = np.asarray(matrix.data, dtype=np.float64)
        # η's numerator is sqrt(Σ_Λ G_j² x̂_j²) = sqrt(x̂² · (G·1_Λ)²): one 6 × ν product.
        self._squares: FloatArray = self.candidates**2
        norms = np.linalg.norm(self.candidates, axis=1)
        self._inverse_norms: FloatArray = np.divide(
            1.0, norms, out=np.zeros_like(norms), where=norms > 0
        )

    @property
    def name(self) -> str:
        return "paper"

    def lemmatize(self, token: str) -> str | None:
        """The first morphy base form of ``token`` that has a row (nouns, verbs, adj, adv)."""
        for pos in POS_ORDER:
            forms = apply_morphy(token, pos, self.exceptions, self._is_headword)
            if forms:
                return forms[0]
        return None

    def _is_headword(self, form: str, _pos: str) -> bool:
        return self.space.has_meaning(form)

    @property
    def vocabulary_digest(self) -> str | None:
        return self._vocabulary_digest

    def _centre(self, terms: Sequence[Term]) -> FloatArray:
        """G⁺ of the context. Mapping is linear, so Σ wᵢ ûᵢ = (Σ wᵢ xᵢ) Q: one gather and
        one product over all the rows' entries (the hot path of every query)."""
        if not terms:
            raise InputError("a context needs at least one known word")
        indptr, index_of = self._indptr, self.space.index_of
        cols: list[npt.NDArray[np.int32]] = []
        vals: list[FloatArray] = []
        for term in terms:
            index = index_of(term.lemma)
            if index is None or indptr[index] == indptr[index + 1]:
                raise InputError(f"{term.lemma!r} is not a headword of the space")
            start, stop = indptr[index], indptr[index + 1]
            cols.append(self._indices[start:stop])
            vals.append(self._data[start:stop] * term.weight)
        if len(cols) == 1:
            total: FloatArray = vals[0] @ self.space.basis[cols[0]]
        else:
            total = np.concatenate(vals) @ self.space.basis[np.concatenate(cols)]
        peak = float(np.max(np.abs(total)))
        if peak == 0.0:  # e.g. "happy" and "not happy": no direction, no correlation
            return np.zeros_like(total)
        centre: FloatArray = total / peak
        return centre

    def _eta(self, centre: FloatArray) -> dict[str, float]:
        # η = sqrt(Σ_Λ (G⁺_j x̂_j)²)/‖x̂‖ = sqrt(x̂² · (G⁺ 1_Λ)²)/‖x̂‖ for all six at once.
        selected = centre * (centre > self.epsilon)
        values = np.sqrt(self._squares @ (selected * selected)) * self._inverse_norms
        return dict(zip(EMOTIONS, values.tolist(), strict=True))

    def score(self, terms: Sequence[Term]) -> ContextScore:
        """Eq. 7 for one context, with the centre G⁺ and the subspace size |Λ|."""
        centre = self._centre(terms)
        return ContextScore(
            correlations=self._eta(centre),
            centre=centre,
            subspace=int(np.count_nonzero(select_subspace(centre, self.epsilon))),
        )

    def correlations(self, terms: Sequence[Term]) -> Mapping[str, float]:
        return self._eta(self._centre(terms))

    def salience(self, correlations: Mapping[str, float]) -> float:
        """Always 1: the paper shows every context at full size (eq. 8 drops the level),
        and its sign-blind η has no level that would separate emotion from no emotion."""
        return 1.0


def _exceptions_from(extras: Mapping[str, np.ndarray]) -> dict[str, dict[str, list[str]]]:
    try:
        table = parse_exceptions(extras["exceptions"].tobytes())
    except (KeyError, ValueError, UnicodeDecodeError) as exc:
        raise SpaceCacheError(f"cached exception lists are unreadable: {exc}") from exc
    return table


def load_paper_model(
    source: Path | str | None = None,
    progress: bool = True,
    *,
    epsilon: float = DEFAULT_EPSILON_S,
    force: bool = False,
    cache_root: Path | None = None,
    vocabulary: str = DEFAULT_VOCABULARY,
    size: int = DEFAULT_SIZE,
) -> PaperModel:
    """The paper model over the (cached) WordNet-definition space.

    A cache entry that verifies but cannot make a model (no exception lists, no emotion
    rows) is rebuilt once, with a warning; a fresh build that still fails raises.
    """
    def space(force: bool) -> LoadedSpace:
        return load_paper_space(source, progress=progress, force=force,
                                cache_root=cache_root, vocabulary=vocabulary, size=size)

    loaded = space(force)
    try:
        model = PaperModel(loaded.space, _exceptions_from(loaded.extras), epsilon=epsilon,
                           vocabulary_digest=f"paper-{content_digest(loaded.meta)}")
    except SpaceCacheError as exc:
        if loaded.built:
            raise
        logger.warning("%s; rebuilding the space", exc)
        loaded = space(True)
        model = PaperModel(loaded.space, _exceptions_from(loaded.extras), epsilon=epsilon,
                           vocabulary_digest=f"paper-{content_digest(loaded.meta)}")
    logger.info("paper model loaded from %s in %.3f s", loaded.path, loaded.load_seconds)
    return model
