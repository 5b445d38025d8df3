"""The default emotion model: the MMM over a densified WordNet space with learned items.

Still the Mathematical Model of Meaning — a data matrix over a basic vocabulary, the
eigen-basis of MᵀM, a semantic centre per context, a context-selected subspace and a
correlation per candidate — with five changes, each measured (see the docs):

1. **Rows**: definitions spread along WordNet's relation graph, antonyms as −1, plus a
   damped second step along lexical links, each sense scaled by ``‖F‖^-½``
   (:mod:`streamer.meaning.densify`); the basic
   vocabulary is A's gloss-frequency one, which always contains the core affect words.
2. **Candidates**: each emotion is a composite item of seed words plus the centroid of the
   emotion words learned from licence-clean training files (:data:`TRAINING`: the
   WordNet-derived train split and gloss pseudo-labels, WordNet licence; Empath's train
   split, MIT; one unit centroid per file), minus what all six share
   (:mod:`streamer.meaning.learn`).
3. **Correlation**: signed, ``s_k = Σ_{j∈Λ} G_j ê_kj / (‖G_Λ‖ ‖ê_k‖)`` with
   ``Λ = {j : |G_j| > ε}``. The published η squares the terms and so cannot tell "happy" from
   its opposite; the signed sum can. Dividing by ``‖G_Λ‖`` (the same for all six candidates,
   so rankings are unchanged) puts every ``s_k`` in [−1, 1].
4. **Non-negative output** (eq. 8 divides by the sum): ``c_k = T·ln(1 + exp(s_k / T))``
   (softplus, temperature ``T`` = :data:`TEMPERATURE`). It keeps the order of the ``s_k``
   (so every scorable word gets a ranking), is ≈ ``s_k`` for clearly related emotions and
   ≈ 0 for opposed ones, and gives a word unrelated to every emotion six small, nearly equal
   values (≈ T·ln 2) — a calm, low face rather than a spurious winner. A negated term
   (weight < 0) flips its vector in the centre, so "not happy" makes happiness ≈ 0.

5. **Steering** (round 6, :mod:`streamer.meaning.steering`): Kansei Face's own affect
   lexicon also trains the items (:data:`AFFECT_WEIGHT`), and every headword it lists leans
   toward its emotion's item, ``u + β‖u‖ê_k`` (:data:`STEER_WEIGHT`), with damped pulls
   propagated along WordNet's links; a context still sums its words' (steered) vectors.

6. **Fast path**: with ε = 0 and a full-rank basis the subspace sum equals a sparse dot
   product in feature space (Q is orthogonal); :meth:`DefaultModel.score` uses it unless
   ``fast=False`` (a test checks both agree). Steering pulls are added exactly through the
   items' 6 × 6 Gram matrices.

The space is built once (≈ 10 s on an idle 2-core machine) and cached on disk like the
paper's space (:mod:`streamer.meaning.cache`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, cast

import numpy as np
import numpy.typing as npt

from streamer.errors import ConfigError, InputError, SpaceCacheError
from streamer.meaning.cache import (
    BuiltSpace,
    LoadedSpace,
    content_digest,
    load_or_build,
    read_rows,
)
from streamer.meaning.densify_params import DensifyParams
from streamer.meaning.items import SEED_WORDS
from streamer.meaning.learn import learned_items
from streamer.meaning.lexicon import (
    BUNDLED_SPLITS,
    LexiconEntry,
    bundled_lexicon,
    data_lexicon,
    data_lexicon_bytes,
)
from streamer.meaning.progress import BuildProgress
from streamer.meaning.rows import SparseRows
from streamer.meaning.space import FloatArray, SemanticSpace, build_space, semantic_centre
from streamer.meaning.steering import (
    AFFECT_FILE,
    MIN_SHARE,
    PROPAGATION,
    PROPAGATION_GAMMA,
    PROPAGATION_ROUNDS,
    SYNONYM_WEIGHT,
    Steering,
    affect_entries,
    agreeing,
    propagated,
    steering_targets,
)
from streamer.meaning.term import Term
from streamer.meaning.vocabulary import DEFAULT_VOCABULARY, VOCABULARY_VERSION, make_vocabulary
from streamer.meaning.wordnet import (
    POS_ORDER,
    WordNet,
    apply_morphy,
    find_wordnet_dir,
    load_wordnet,
    parse_exceptions,
    source_fingerprint,
)
from streamer.pieces import PIECE_TOKENS, checkpoint
from streamer.vocab import EMOTIONS

__all__ = [
    "AFFECT_WEIGHT",
    "DEFAULT_SPACE",
    "EPSILON",
    "RELATIONS",
    "SALIENCE_FLOOR",
    "SALIENCE_SPAN",
    "SECOND_HOP",
    "SECOND_RELATIONS",
    "SPACE_VERSION",
    "STEER_WEIGHT",
    "SYNSET_NORM",
    "TEMPERATURE",
    "TOP_K",
    "TRAINING",
    "VOCABULARY_SIZE",
    "DefaultModel",
    "DefaultParams",
    "DefaultScore",
    "default_space_params",
    "load_default",
    "load_default_space",
    "relearn",
    "signed_correlation",
    "softplus",
]

DEFAULT_SPACE: Final = "default"
#: Bump when rows, items or their inputs change (part of the cache key).
SPACE_VERSION: Final = 5
#: Axes kept for a context: |G_j| > EPSILON (G is scaled to max |G_j| = 1).
EPSILON: Final = 0.0
#: Softplus temperature of the non-negative mapping (item 4 of the module docstring).
TEMPERATURE: Final = 0.05
#: Salience (how much emotion a context carries): ``sqrt(clip((max c − floor) / span, 0, 1))``.
#: The floor sits at what unrelated words score (softplus of ≈ 0 is T·ln 2 ≈ 0.035; the
#: median of random WordNet lemmas), so they stay calm; the span puts the median word of the
#: WordNet dev split at full size; the square root keeps weakly emotional words visible. The
#: measurements behind both, for each space version, and why the span is 0.75: "The salience
#: constants" in docs/research/meaning-experiments.md. Re-measure them there when the space
#: changes (tests/test_pipeline_salience.py holds the rule).
SALIENCE_FLOOR: Final = 0.04
SALIENCE_SPAN: Final = 0.75
#: What the emotion items learn from (files in streamer/meaning/data; licences in their
#: headers) and each file's weight: the WordNet-derived train split, the train split of
#: Empath's categories, and gloss pseudo-labels (lemmas whose WordNet definition names one
#: emotion; noisy, so weighted ¼ — round 4 in docs/research/meaning-experiments.md).
TRAINING: Final[tuple[tuple[str, float], ...]] = (
    ("wordnet_emotions_train.tsv", 1.0),
    ("empath_train.tsv", 1.0),
    ("wordnet_gloss_train.tsv", 0.25),
)
#: One step along these pointers densifies a row (see streamer.meaning.densify).
RELATIONS: Final[tuple[tuple[str, float], ...]] = (
    ("&", 1.0),
    ("+", 1.0),
    ("\\", 1.0),
    ("@", 0.5),
    ("@i", 0.5),
    ("~", 0.2),
    ("^", 0.5),
    ("$", 0.5),
    ("!", -1.0),
)
#: The damped second step of the densification (γ and R₂: similar-to, derivation,
#: pertainym, antonym). γ 0.05-0.2 all beat no second step on every dev set's top-1; 0.1
#: measured best (dev balanced accuracy averaged over three sets 67.7 % → 69.1 %).
SECOND_HOP: Final = 0.1
SECOND_RELATIONS: Final[tuple[tuple[str, float], ...]] = (
    ("&", 1.0),
    ("+", 1.0),
    ("\\", 1.0),
    ("!", -1.0),
)
#: Each synset's features are divided by ‖F‖^0.5 before a headword sums its senses, so a
#: sense with a long definition and many neighbours doesn't decide the whole row; and rows
#: keep up to 256 basic words instead of 64 (few rows have more than 64, so M grows only
#: from 2.83 M to 3.36 M non-zeros). Measured together on dev (space version 3): mean dev
#: balanced accuracy 69.1 % → 70.4 %; p 0.4-1.0 with 96-512 entries all gave 69.7-70.4 %.
SYNSET_NORM: Final = 0.5
TOP_K: Final = 256
#: β of the steering (streamer.meaning.steering): how far an authored affect word's vector
#: leans toward its emotion's item, relative to its own length. β 0.75-1.5 measured alike
#: on dev (round 6); at 1 a covered word reads as its label unless its own row strongly
#: says otherwise, and "not <word>" still flips the pull with the word.
STEER_WEIGHT: Final = 1.0
#: The authored affect lexicon (streamer.meaning.steering.AFFECT_FILE) also trains the items,
#: one more unit centroid per emotion at this weight. Round 6 (dev): weight 1 / 1.5 / 2 / 3
#: / 4 gave 74.2 / 74.9 / 75.4 / 75.3 / 75.4 % top-1 on the held-out authored words.
AFFECT_WEIGHT: Final = 2.0
#: Basic words (columns of M), as many as the paper used (3,000 measured the same on dev
#: and needs 40 MB more).
VOCABULARY_SIZE: Final = 2000

#: The build's steps and their shares of its time (measured: seconds of a 14-s build on the
#: idle 2-core test machine), for the progress line; and how long it takes (10-14 s there).
BUILD_STEPS: Final[tuple[tuple[str, float], ...]] = (
    ("parsing WordNet", 2.2), ("basic vocabulary", 1.9), ("densified rows", 3.1),
    ("eigendecomposition", 2.9), ("emotion items and steering", 4.2),
)
BUILD_ESTIMATE: Final = "about 15 s, longer on a busy machine"

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class DefaultParams:
    """Everything the default space and items depend on."""

    densify: DensifyParams = field(
        default_factory=lambda: DensifyParams(
            relations=RELATIONS, top_k=TOP_K, second_hop=SECOND_HOP,
            second_relations=SECOND_RELATIONS, synset_norm=SYNSET_NORM,
        )
    )
    vocabulary: str = DEFAULT_VOCABULARY
    vocabulary_size: int = VOCABULARY_SIZE
    training: tuple[tuple[str, float], ...] = TRAINING
    seed_weight: float = 1.0
    centroid_weight: float = 1.0
    ridge_weight: float = 0.0
    ridge_lambda: float = 0.1
    centre_items: bool = True
    #: The authored affect lexicon, which part of it the model learns from (``all``;
    #: ``train`` leaves its dev part out, for dev figures) and its weight in the items.
    affect: str = AFFECT_FILE
    affect_part: str = "all"
    affect_weight: float = AFFECT_WEIGHT
    propagation: tuple[tuple[str, float], ...] = PROPAGATION
    synonym_weight: float = SYNONYM_WEIGHT
    propagation_gamma: float = PROPAGATION_GAMMA
    min_share: float = MIN_SHARE
    propagation_rounds: int = PROPAGATION_ROUNDS

    def training_digest(self) -> str:
        """SHA-256 over the training files' bytes and the seeds (part of the cache key; the
        authored lexicon's part and the weights are keys of their own in :meth:`to_dict`).
        The files are hashed as they are, not parsed: every start computes this key, and
        parsing them took 35 ms of it."""
        digest = hashlib.sha256()
        for name in (*(name for name, _weight in self.training), self.affect):
            digest.update(f"{name}\n".encode())
            digest.update(data_lexicon_bytes(name))
        seeds = "\n".join(f"{k}:{' '.join(v)}" for k, v in SEED_WORDS.items())
        digest.update(seeds.encode())
        return digest.hexdigest()[:16]

    def affect_entries(self) -> list[LexiconEntry]:
        """The part of the authored affect lexicon the model learns from and steers."""
        return affect_entries(data_lexicon(self.affect).entries, self.affect_part)

    def training_sources(self) -> list[tuple[list[LexiconEntry], float]]:
        """Each training file's entries with its weight, the authored lexicon last."""
        sources = [(list(data_lexicon(name).entries), weight) for name, weight in self.training]
        if self.affect_weight:
            sources.append((self.affect_entries(), self.affect_weight))
        return sources

    def to_dict(self) -> dict[str, Any]:
        return {
            "densify": self.densify.to_dict(),
            "vocabulary": self.vocabulary,
            "vocabulary_size": self.vocabulary_size,
            "seed_weight": self.seed_weight,
            "centroid_weight": self.centroid_weight,
            "ridge": [self.ridge_weight, self.ridge_lambda],
            "centre_items": self.centre_items,
            "training": [[name, weight] for name, weight in self.training],
            "affect": [self.affect, self.affect_part, self.affect_weight],
            "propagation": [[symbol, weight] for symbol, weight in self.propagation],
            "propagation_weights": [self.synonym_weight, self.propagation_gamma, self.min_share,
                                    self.propagation_rounds],
            "training_digest": self.training_digest(),
            "seeds": {k: list(v) for k, v in SEED_WORDS.items()},
        }


def softplus(s: FloatArray, temperature: float = TEMPERATURE) -> FloatArray:
    """``T·ln(1 + exp(s/T))``, computed without overflow."""
    out: FloatArray = temperature * np.logaddexp(0.0, np.asarray(s) / temperature)
    return out


def signed_correlation(
    items: FloatArray, centre: FloatArray, epsilon: float = EPSILON
) -> tuple[FloatArray, int]:
    """``s_k = Σ_{j∈Λ} G_j ê_kj / (‖G_Λ‖ ‖ê_k‖)``, Λ = {j : |G_j| > ε}; and |Λ|."""
    subspace = np.abs(centre) > epsilon
    g = centre[subspace]
    g_norm = float(np.linalg.norm(g))
    x = items[:, subspace]
    norms = np.linalg.norm(items, axis=1)
    out = np.zeros(items.shape[0])
    if g_norm == 0.0:
        return out, int(subspace.sum())
    valid = norms > 0
    out[valid] = (x[valid] @ g) / (norms[valid] * g_norm)
    return out, int(subspace.sum())


def _lemmatizer(
    space: SemanticSpace, exceptions: Mapping[str, Mapping[str, Sequence[str]]]
) -> Callable[[str], str | None]:
    def is_headword(form: str, _pos: str) -> bool:
        return space.has_meaning(form)

    def lemmatize(token: str) -> str | None:
        token = token.strip().lower().replace(" ", "_")
        if not token:
            return None
        for pos in POS_ORDER:
            forms = apply_morphy(token, pos, exceptions, is_headword)
            if forms:
                return forms[0]
        return None

    return lemmatize


def default_space_params(directory: Path, params: DefaultParams | None = None) -> dict[str, Any]:
    """Everything the default space depends on (its cache key), for the dictionary in
    ``directory``."""
    return {
        "space": DEFAULT_SPACE,
        "version": SPACE_VERSION,
        "vocabulary_version": VOCABULARY_VERSION,
        "source": str(directory),
        "files": source_fingerprint(directory),
        **(params or DefaultParams()).to_dict(),
    }


def load_default_space(
    source: Path | str | None = None,
    *,
    progress: bool = True,
    force: bool = False,
    params: DefaultParams | None = None,
) -> LoadedSpace:
    """The cached default space; extras hold the six learned items and morphy's exceptions."""
    params = params or DefaultParams()
    directory = find_wordnet_dir(source)
    key = default_space_params(directory, params)

    def builder() -> BuiltSpace:
        with BuildProgress("default word space", BUILD_STEPS, estimate=BUILD_ESTIMATE,
                           enabled=progress) as bar:
            bar.step("parsing WordNet")
            # Building only: a loaded engine does not import scipy (after the first line:
            # on a busy machine the import alone takes seconds).
            from streamer.meaning.densify import densified_matrix

            wordnet = load_wordnet(directory)
            bar.step("basic vocabulary")
            vocab = make_vocabulary(wordnet, params.vocabulary, params.vocabulary_size)
            bar.step("densified rows")
            headwords = wordnet.lemmas()
            raw = densified_matrix(wordnet, vocab, headwords, params.densify)
            bar.step("eigendecomposition")
            space = build_space(raw, headwords, vocab.words)
            bar.step("emotion items and steering")
            items, counts, steering = _learn(space, wordnet, params)
        exceptions = json.dumps(wordnet.exceptions).encode("utf-8")
        return BuiltSpace(
            space=space,
            extras={
                "items": items,
                "exceptions": np.frombuffer(exceptions, dtype=np.uint8),
                "steer_indices": steering.indices,
                "steer_targets": steering.targets,
            },
            info={
                "vocabulary_source": vocab.source,
                "training_counts": counts,
                "steered": len(steering),
                "license": str(wordnet.license_path) if wordnet.license_path else None,
            },
        )

    # The basis (32 MB) is mapped: the fast scoring path never reads it (DefaultModel).
    return load_or_build(DEFAULT_SPACE, key, builder, force=force, mapped=("basis",),
                         check=_extras)


def _extras(space: SemanticSpace, extras: Mapping[str, np.ndarray]) -> tuple[
        FloatArray, dict[str, dict[str, list[str]]], Steering]:
    """The items, exception lists and steering a cache entry holds, checked against its
    space (shapes, finite values, steered rows within it): ``ValueError`` if they are not."""
    items = np.asarray(extras["items"], dtype=np.float64)
    if items.shape != (len(EMOTIONS), space.rank) or not np.all(np.isfinite(items)):
        raise ValueError(f"emotion items of shape {items.shape}, expected "
                         f"{(len(EMOTIONS), space.rank)}, finite")
    exceptions = parse_exceptions(extras["exceptions"].tobytes())
    steering = Steering(np.asarray(extras["steer_indices"], dtype=np.int64),
                        np.asarray(extras["steer_targets"], dtype=np.float64))
    rows = space.matrix.shape[0]
    if len(steering) and not (int(steering.indices[0]) >= 0
                              and int(steering.indices[-1]) < rows):
        raise ValueError(f"steered rows outside the space's {rows}")
    if not np.all(np.isfinite(steering.targets)):
        raise ValueError("steering targets are not finite")
    return items, exceptions, steering


def _learn(
    space: SemanticSpace, wordnet: WordNet, params: DefaultParams
) -> tuple[FloatArray, dict[str, int], Steering]:
    """The six items, how many words each learned from, and the steering, for ``space``."""
    lemmatize = _lemmatizer(space, wordnet.exceptions)
    items, counts = learned_items(
        space, params.training_sources(), SEED_WORDS, lemmatize,
        seed_weight=params.seed_weight, centroid_weight=params.centroid_weight,
        ridge_weight=params.ridge_weight, ridge_lambda=params.ridge_lambda,
        centre=params.centre_items,
    )
    return items, counts, _steering(space, wordnet, items, lemmatize, params)


def relearn(
    model: DefaultModel, params: DefaultParams, source: Path | str | None = None,
    *, wordnet: WordNet | None = None,
) -> DefaultModel:
    """``model``'s space with items and steering learned again for ``params``, in memory.

    For variants that differ only in what the items learn from (``affect_part="train"``:
    the dev figures on the authored lexicon's held-out part), without building and caching
    a second space. ``params`` must describe the same space (rows, vocabulary). ``wordnet``:
    the dictionary of ``source`` already parsed, if the caller holds it (else it is parsed)."""
    if params.vocabulary_size != len(model.space.basic_words):
        raise ConfigError("relearn keeps the space: only training and affect settings may change")
    if wordnet is None:
        wordnet = load_wordnet(find_wordnet_dir(source))
    items, _counts, steering = _learn(model.space, wordnet, params)
    return DefaultModel(
        model.space, items, wordnet.exceptions, epsilon=model.epsilon,
        temperature=model.temperature, steering=steering, steer_weight=model.steer_weight,
    )


def _steering(
    space: SemanticSpace,
    wordnet: WordNet,
    items: FloatArray,
    lemmatize: Callable[[str], str | None],
    params: DefaultParams,
) -> Steering:
    """The authored words' targets (the dictionary's own emotion words only where the two
    agree), then propagated along WordNet's links (streamer.meaning.steering)."""
    reader = DefaultModel(space, items, wordnet.exceptions)

    def reading(word: str) -> str | None:
        headword = lemmatize(word)
        if headword is None:
            return None
        values = reader.correlations([Term(headword)])
        return max(EMOTIONS, key=lambda e: values[e])

    protected = {word for split in BUNDLED_SPLITS for word in bundled_lexicon(split).words}
    entries = agreeing(params.affect_entries(), protected, reading)
    direct = steering_targets(space, entries)
    return propagated(
        space, direct, wordnet.edges(s for s, _w in params.propagation),
        (synset.lemmas for synset in wordnet.synsets.values()),
        relations=params.propagation, synonym_weight=params.synonym_weight,
        gamma=params.propagation_gamma, min_share=params.min_share,
        rounds=params.propagation_rounds,
    )


@dataclass(frozen=True, slots=True)
class DefaultScore:
    """One context's scores: signed correlations, their non-negative form, |Λ|."""

    signed: Mapping[str, float]
    correlations: Mapping[str, float]
    subspace: int


class DefaultModel:
    """The default :class:`~streamer.meaning.model.EmotionModel` (name ``"default"``)."""

    def __init__(
        self,
        space: SemanticSpace,
        items: FloatArray,
        exceptions: Mapping[str, Mapping[str, Sequence[str]]],
        *,
        epsilon: float = EPSILON,
        temperature: float = TEMPERATURE,
        steering: Steering | None = None,
        steer_weight: float = STEER_WEIGHT,
        vocabulary_digest: str | None = None,
    ) -> None:
        if items.shape != (len(EMOTIONS), space.rank):
            raise SpaceCacheError(f"emotion items have shape {items.shape}, expected "
                                  f"{(len(EMOTIONS), space.rank)}")
        self.space = space
        self.items = items
        self._vocabulary_digest = vocabulary_digest
        self.epsilon = epsilon
        self.temperature = temperature
        self._lemmatize = _lemmatizer(space, exceptions)
        # Fast path: with ε = 0 and a full-rank basis, Λ holds every non-zero axis and Q is
        # orthogonal, so Σ_j G_j ê_kj = f·(Q ê_k) and ‖G‖ = ‖f‖ for the context's feature
        # vector f. Scoring then needs only the few non-zero basic words of each row.
        self._full_rank = space.rank == len(space.basic_words)
        self._item_norms = np.linalg.norm(items, axis=1)
        # n × 6, read from the basis in row blocks: a mapped basis (load_default) is then
        # never brought into the process unless the slow path runs.
        blocks = [block @ items.T for block in read_rows(space.basis)]
        self._items_in_features: FloatArray = (
            np.vstack(blocks) if blocks else np.zeros((0, len(EMOTIONS)))
        )
        # Steering (streamer.meaning.steering): a steered headword's vector is its row plus
        # β·‖row‖·Σ_k t_k ê_k. The pull of each steered row is kept as six numbers; the
        # fast path adds it through the items' 6 × 6 Gram matrices instead of dense rows.
        self.steering = steering or Steering.empty()
        self.steer_weight = steer_weight
        norms = _row_norms(space.matrix, self.steering.indices)
        self._pull = Steering(
            self.steering.indices, steer_weight * norms[:, None] * self.steering.targets
        )
        safe = np.where(self._item_norms > 0, self._item_norms, 1.0)
        self._unit_items: FloatArray = items / safe[:, None]
        unit_features = self._items_in_features / safe[None, :]
        self._pull_dots: FloatArray = unit_features.T @ self._items_in_features  # 6 × 6
        self._pull_gram: FloatArray = unit_features.T @ unit_features  # 6 × 6
        self._safe_norms: FloatArray = safe
        self._valid = self._item_norms > 0
        self._all_valid = bool(self._valid.all())
        # Each headword's row of pulls (the last, all zero, for one not steered): one gather
        # per line instead of a binary search over the tens of thousands of steered rows.
        steered = len(self._pull.indices)
        self._pull_rows = np.full(space.matrix.shape[0], steered, dtype=np.int32)
        self._pull_rows[self._pull.indices] = np.arange(steered, dtype=np.int32)
        self._pull_table: FloatArray = np.vstack(
            [self._pull.targets, np.zeros((1, len(EMOTIONS)))])
        self._no_pull = np.zeros(len(EMOTIONS))
        self._distinct_rows = _distinct_rows(space.matrix)

    @property
    def name(self) -> str:
        return "default"

    def lemmatize(self, token: str) -> str | None:
        """The first morphy base form of ``token`` with a non-empty row."""
        return self._lemmatize(token)

    @property
    def vocabulary_digest(self) -> str | None:
        return self._vocabulary_digest

    def _indices(self, terms: Sequence[Term]) -> list[int]:
        if not terms:
            raise InputError("a context needs at least one known word")
        indices = []
        for n, term in enumerate(terms):
            if n % PIECE_TOKENS == 0:
                checkpoint()
            index = self.space.index_of(term.lemma)
            if index is None or self.space.row_size(index) == 0:
                raise InputError(f"{term.lemma!r} is not a headword of the space")
            indices.append(index)
        return indices

    def score(self, terms: Sequence[Term], *, fast: bool = True) -> DefaultScore:
        """The context's scores; ``fast=False`` forces the literal MMM computation (the
        semantic centre in the space, then the subspace) even where the fast path is exact."""
        indices = self._indices(terms)
        if fast and self.epsilon == 0.0 and self._full_rank:
            signed, size = self._fast_signed(indices, [t.weight for t in terms])
        else:
            mapped = np.stack([self.space.map_index(i) for i in indices])
            mapped = mapped + self._pull.lookup(indices) @ self._unit_items
            centre = semantic_centre(mapped, [term.weight for term in terms])
            signed, size = signed_correlation(self.items, centre, self.epsilon)
        values = softplus(signed, self.temperature)
        return DefaultScore(
            signed=dict(zip(EMOTIONS, signed.tolist(), strict=True)),
            correlations=dict(zip(EMOTIONS, values.tolist(), strict=True)),
            subspace=size,
        )

    def correlations(self, terms: Sequence[Term]) -> Mapping[str, float]:
        return self.score(terms).correlations

    def salience(self, correlations: Mapping[str, float]) -> float:
        """See :data:`SALIENCE_FLOOR`."""
        top = max(correlations.values(), default=0.0)
        level = (top - SALIENCE_FLOOR) / SALIENCE_SPAN
        return math.sqrt(min(1.0, max(0.0, level)))  # correctly rounded, as np.sqrt

    def _fast_signed(
        self, indices: Sequence[int], weights: Sequence[float]
    ) -> tuple[FloatArray, int]:
        matrix = self.space.matrix
        spans: list[tuple[int, int]] = []
        for n, i in enumerate(indices):
            if n % PIECE_TOKENS == 0:
                checkpoint()  # a long text's context is hundreds of rows
            spans.append(matrix.span(i))
        checkpoint()
        # The rows' entries one after the other, each times its word's weight (one product
        # per entry, as row by row, in three numpy calls instead of two per row).
        columns: npt.NDArray[np.signedinteger[Any]]
        values: FloatArray
        if len(spans) == 1:
            a, b = spans[0]
            columns = matrix.indices[a:b]
            weighted = weights[0] * matrix.data[a:b].astype(np.float64)
        else:
            columns = np.concatenate([matrix.indices[a:b] for a, b in spans])
            data = np.concatenate([matrix.data[a:b] for a, b in spans]).astype(np.float64)
            weighted = data * np.repeat(np.asarray(weights, dtype=np.float64),
                                        [b - a for a, b in spans])
        # The context's summed feature vector over the union of its rows' basic words
        # (rows hold up to 256 entries, so this is done in numpy, not per entry). Summed
        # into a dense vector over the basic words in the words' order, then read at the
        # sorted union: the same sums, in the same order, as a sort-based union would give,
        # without the sort (tests/quality/test_quality_default.py holds it to that form).
        width = matrix.shape[1]
        if len(spans) > 1 or not self._distinct_rows:
            touched = np.zeros(width, dtype=bool)
            touched[columns] = True
            dense = cast(FloatArray, np.bincount(columns, weights=weighted, minlength=width))
            columns = np.flatnonzero(touched)
            values = dense.take(columns)
        else:  # one row: its columns are sorted and distinct already
            values = weighted + 0.0  # as a sum into zeros: -0.0 entries become 0.0
        # take: the rows fancy indexing gives, in a fifth of the time
        dots = values @ self._items_in_features.take(columns, axis=0)
        squared = float(values @ values)
        rows = self._pull_rows.take(indices)
        if (rows < len(self._pull.indices)).any():  # a steered word
            pull = np.asarray(weights, dtype=np.float64) @ self._pull_table.take(rows, axis=0)
        else:
            pull = self._no_pull
        if pull.any():
            along = dots / self._safe_norms
            squared += 2.0 * float(pull @ along) + float(pull @ self._pull_gram @ pull)
            dots = dots + pull @ self._pull_dots
        norm = math.sqrt(max(squared, 0.0))
        out = np.zeros(len(EMOTIONS))
        if norm <= 1e-12:
            return out, 0
        if self._all_valid:  # every item has a direction: the same quotients, no masks
            out = dots / (norm * self._item_norms)
        else:
            valid = self._valid
            out[valid] = dots[valid] / (norm * self._item_norms[valid])
        return out, self.space.rank


def _distinct_rows(matrix: SparseRows) -> bool:
    """Whether every row's columns are strictly increasing (scipy's canonical CSR form):
    a one-word context's columns are then its union already."""
    indices, indptr = matrix.indices, matrix.indptr
    if len(indices) < 2:
        return True
    increasing = np.diff(indices) > 0
    starts = indptr[1:-1]
    starts = starts[(starts > 0) & (starts < len(indices))]
    increasing[starts - 1] = True  # a row may start below where the last one ended
    return bool(increasing.all())


def _row_norms(matrix: SparseRows, rows: np.ndarray) -> FloatArray:
    """The 2-norm of each of ``rows`` of ``matrix``, at once (a loop over the tens of
    thousands of steered rows took a third of a second of every start)."""
    rows = np.asarray(rows, dtype=np.int64)
    starts = matrix.indptr[rows]
    lengths = matrix.indptr[rows + 1] - starts
    out = np.zeros(len(rows))
    filled = lengths > 0
    if not filled.any():
        return out
    starts, lengths = starts[filled], lengths[filled]
    # Every filled row's entries one after the other, then summed row by row.
    offsets = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    values = matrix.data[np.arange(int(lengths.sum())) + np.repeat(starts - offsets, lengths)]
    out[filled] = np.sqrt(np.add.reduceat(values * values, offsets).astype(np.float64))
    return out


def _compact(space: SemanticSpace) -> SemanticSpace:
    """The space with M's values held as float32 (13 MB less at run time).

    M's entries are column-normalised values in [-1, 1]; float32 keeps them to ~6e-8
    relative, far below any score difference that changes a ranking, and both scoring paths
    read the same values, so they still agree to float64 precision.
    """
    compact = space.matrix.with_data(space.matrix.data.astype(np.float32))
    return dataclasses.replace(space, matrix=compact)


def load_default(
    source: Path | str | None = None,
    progress: bool = True,
    *,
    force: bool = False,
    params: DefaultParams | None = None,
) -> DefaultModel:
    """The default model over its (cached) densified space."""
    loaded = load_default_space(source, progress=progress, force=force, params=params)
    items, exceptions, steering = loaded.checked  # vetted by the load
    model = DefaultModel(_compact(loaded.space), items, exceptions, steering=steering,
                         vocabulary_digest=f"default-{content_digest(loaded.meta)}")
    logger.info("default model loaded from %s in %.3f s", loaded.path, loaded.load_seconds)
    return model

