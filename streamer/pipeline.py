"""Text -> :class:`Expression`: the whole method of the paper for one line.

``text --(streamer.text)--> Terms --(EmotionModel, eq. 7)--> correlations
--(streamer.expression, eq. 8-13, 17)--> mix, em, g, au, 0-1 intensity``

:meth:`Pipeline.analyse` is what the engine calls on every text event: it never raises for
unknown words (the Expression then has no words and all-zero intensity) and raises
:class:`~streamer.errors.InputError` only for text over the size limit or undecodable text.
"""

from __future__ import annotations

import gc
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final, Literal

from streamer.errors import InputError
from streamer.expression.synthesis import (
    FACS_MAX,
    SynthesisParams,
    facs_letter,
    synthesise,
)
from streamer.expression.table import AUTable, default_table
from streamer.meaning.cache import cache_root
from streamer.meaning.fusion import Adjust, Fusion, ReaderTrace, shipped_fusion
from streamer.meaning.lexicon import data_lexicon
from streamer.meaning.model import EmotionModel, load_model
from streamer.meaning.term import Term
from streamer.pieces import PIECE_TOKENS, checkpoint
from streamer.text.analysis import (
    DEFAULT_MAX_CHARS,
    Lemmatizer,
    TextAnalysis,
    TextAnalyzer,
    check_text,
)
from streamer.text.japanese import JapaneseReader, faces_only, is_japanese
from streamer.text.language import variants
from streamer.text.latin import LEXICON_LANGUAGES, LatinReader, shared_identifier
from streamer.text.marks import add_marks, find_marks
from streamer.text.memo import CACHED_CHARS
from streamer.text.rules import TextRules, rules_with
from streamer.text.scripts import looks_chinese, unread_language
from streamer.text.spelling import DeferredSpeller, Speller, Spelling
from streamer.text.spelling_index import index_key, read_index, write_index
from streamer.text.tokens import warm as warm_emoji
from streamer.vocab import AU_NAMES, EMOTIONS

__all__ = [
    "AFFECT_FILES",
    "AFFECT_SALIENCE",
    "AFFECT_VOCABULARY_FILES",
    "LEMMA_CACHE_SIZE",
    "LIFTED_REGISTERS",
    "Expression",
    "ParamsOnly",
    "Pipeline",
    "affect_vocabulary",
    "build_speller",
    "fusion_for",
    "load_pipeline",
]

#: Labelled word lists (streamer/meaning/data) whose words a typo is preferably corrected to:
#: affect words, not their labels.
AFFECT_FILES: Final[tuple[str, ...]] = (
    "wordnet_emotions_train.tsv",
    "wordnet_emotions_dev.tsv",
    "wordnet_emotions_test.tsv",
    "empath_train.tsv",
    "wordnet_gloss_train.tsv",
)

#: Labelled word lists whose words are the affect vocabulary of the ``fact`` calm rule
#: (streamer/text/analysis.py): :data:`AFFECT_FILES` and the authored affect lexicon.
AFFECT_VOCABULARY_FILES: Final[tuple[str, ...]] = (*AFFECT_FILES, "kansei_affect.tsv")

#: A headword the model alone reads at least this salient counts as an affect word for the
#: ``fact`` calm rule ("gone" 0.48 does; "fire" 0.26, "big" 0.34 do not: round 7).
AFFECT_SALIENCE: Final = 0.45

#: The calm rules whose quiet the sentence reader may lift when it is sure of an emotion
#: (streamer.meaning.fusion). Not questions: GoEmotions' Ekman mapping counts curiosity and
#: confusion as surprise, so the reader reads "what game is this?" as surprised.
LIFTED_REGISTERS: Final = frozenset({"instruction", "naming", "fact"})

#: Distinct tokens whose lemma is remembered per model (bounded: chat floods invent words).
LEMMA_CACHE_SIZE: Final = 65_536

#: Which reader read a line: the sentence reader is trained on English and Japanese chat, so
#: only those lines are fused with it (Spanish, Portuguese, Indonesian: the lexicon alone).
Route = Literal["english", "japanese", "other"]
#: What :attr:`Expression.words` shows for a Japanese line only the sentence reader read (its
#: words are in the segmenter's dictionary but not in the affect tables: 後ろ！, 逃げて).
LINE_WORD: Final = "(the line as a whole)"

_ZERO_EMOTIONS: Final = MappingProxyType(dict.fromkeys(EMOTIONS, 0.0))
_ZERO_AUS: Final = MappingProxyType(dict.fromkeys(AU_NAMES, 0.0))
_EMPTY: Final[Mapping[str, Any]] = MappingProxyType({})


@dataclass(frozen=True, eq=False)
class Expression:
    """One line's expression with every intermediate of the method.

    ``correlations`` (eq. 7), ``mix`` (eq. 8, percent), ``em`` (eq. 9), ``g`` (eq. 17) are
    keyed by :data:`~streamer.vocab.EMOTIONS`; ``au`` (eq. 13) and ``intensity`` (0-1) by
    :data:`~streamer.vocab.AU_NAMES`. ``strength`` is the line's emphasis (1.0 neutral,
    above 1 intensified or shouted, below 1 softened; in [0, 2]); ``salience`` is how much
    emotion the model found at all (0 none, 1 clear; :meth:`EmotionModel.salience`). Neither is
    folded into ``intensity`` (the paper's eq. 8 normalises the level away); :attr:`gain`
    combines them and the animator scales the face by it.
    """

    text: str
    words: tuple[str, ...]
    unknown: tuple[str, ...]
    correlations: Mapping[str, float]
    mix: Mapping[str, float]
    em: Mapping[str, float]
    g: Mapping[str, float]
    au: Mapping[str, float]
    intensity: Mapping[str, float]
    strength: float = 1.0
    params: SynthesisParams = field(default_factory=SynthesisParams)
    model: str = ""
    #: the ε of eq. 9 actually applied (percent; 0 for removal "none").
    epsilon: float = 0.0
    weights: tuple[float, ...] = ()
    salience: float = 1.0
    #: which calm rule the text step applied ("statement" when none; see streamer.text)
    register: str = "statement"
    #: a language the text step has no lexicon for ("ko"; "" when the line was read)
    language: str = ""
    #: the channel's corrections that moved this reading (``label``, ``weight`` 0-1,
    #: ``number``; :mod:`streamer.corrections.apply`), None when none did
    corrected: Mapping[str, Any] | None = None
    #: what each reader contributed (``lexicon``, ``model``, ``rules``, ``fused``:
    #: :meth:`streamer.meaning.fusion.ReaderTrace.to_dict`); empty without the sentence reader
    reader: Mapping[str, Any] = field(default_factory=lambda: _EMPTY)

    def __getstate__(self) -> dict[str, Any]:
        # Read-only views do not pickle; a process worker sends expressions back as dicts.
        return {k: dict(v) if isinstance(v, MappingProxyType) else v
                for k, v in self.__dict__.items()}

    def __setstate__(self, state: Mapping[str, Any]) -> None:
        for key, value in state.items():
            object.__setattr__(self, key,
                               MappingProxyType(value) if isinstance(value, dict) else value)

    @property
    def gain(self) -> float:
        """How large the face shows this expression: ``clip(salience x strength, 0, 1)``.

        A line without emotion ("the table is brown") stays calm, "slightly sad" shows less
        than "sad", and emphasis ("very sad", shouting) brings a weak reading up to full size.
        """
        return min(1.0, max(0.0, self.salience * self.strength))

    @property
    def emotions(self) -> Mapping[str, float]:
        """0-1 share per emotion (``em / 100``), as frames carry it."""
        return MappingProxyType({e: self.em[e] / 100.0 for e in EMOTIONS})

    @property
    def facs(self) -> Mapping[str, float]:
        """FACS 0-5 scale: ``5 x intensity``."""
        return MappingProxyType({a: FACS_MAX * self.intensity[a] for a in AU_NAMES})

    @property
    def empty(self) -> bool:
        """No word of the line was understood."""
        return not self.words

    def to_dict(self) -> dict[str, Any]:
        """The JSON record of ``kansei au --json`` (and of the engine's analysis message)."""
        facs = self.facs
        return {
            "text": self.text,
            "model": self.model,
            "words": list(self.words),
            "weights": list(self.weights),
            "unknown": list(self.unknown),
            "strength": self.strength,
            "salience": self.salience,
            "gain": self.gain,
            "register": self.register,
            "language": self.language,
            **({"reader": dict(self.reader)} if self.reader else {}),
            "correlations": dict(self.correlations),
            "mix": dict(self.mix),
            "epsilon": self.epsilon,
            "em": dict(self.em),
            "g": dict(self.g),
            "au": dict(self.au),
            "intensity": dict(self.intensity),
            "facs": dict(facs),
            "facs_letters": {a: facs_letter(v) for a, v in facs.items()},
            "params": self.params.to_dict(),
            **({} if self.corrected is None else {"corrected": dict(self.corrected)}),
        }


class Pipeline:
    """A meaning model plus synthesis parameters; cheap to copy with :meth:`with_params`."""

    def __init__(
        self,
        model: EmotionModel,
        params: SynthesisParams | None = None,
        *,
        table: AUTable | None = None,
        rules: TextRules | None = None,
        max_chars: int = DEFAULT_MAX_CHARS,
        speller: Spelling | None = None,
        fusion: Fusion | None = None,
        languages: bool = True,
        _lemmatize: Lemmatizer | None = None,
        _affect: Callable[[str], bool] | None = None,
        _english: Callable[[str], bool] | None = None,
    ) -> None:
        self.model = model
        #: the sentence reader fused with the lexicon (None: the lexicon alone, as ``paper``)
        self.fusion = fusion
        #: tell the language of Latin-script lines (False: every one is read as English)
        self.languages = languages
        self.params = params or SynthesisParams()
        self.table = table
        self.max_chars = max_chars
        # The lemma cache is shared by copies made with with_params (same model).
        self._lemmatize: Lemmatizer = _lemmatize or lru_cache(maxsize=LEMMA_CACHE_SIZE)(
            model.lemmatize
        )
        self.speller = speller
        self._affect = _affect or lru_cache(maxsize=LEMMA_CACHE_SIZE)(self._is_affect)
        self._english = _english or lru_cache(maxsize=LEMMA_CACHE_SIZE)(self._english_word)
        self._analyzer = TextAnalyzer(self._lemmatize, rules, max_chars, speller=speller,
                                      affect=self._affect)
        # The Japanese reader (and its segmenter) is made on the first Japanese line.
        self._japanese: JapaneseReader | None = None
        self._latin: LatinReader | None = None

    def _is_affect(self, lemma: str) -> bool:
        """An affect word: listed in :func:`affect_vocabulary`, or one the model alone reads
        with salience of at least :data:`AFFECT_SALIENCE`."""
        if lemma in affect_vocabulary():
            return True
        try:
            correlations = self.model.correlations((Term(lemma, 1.0),))
        except InputError:
            return False
        return self.model.salience(correlations) >= AFFECT_SALIENCE

    def with_params(self, **changes: Any) -> Pipeline:
        """The same model with changed synthesis parameters (``k``, ``alpha``, ``removal``,
        ``epsilon``); ConfigError for nonsense."""
        return Pipeline(
            self.model,
            self.params.with_changes(**changes),
            table=self.table,
            rules=self._analyzer.rules,
            max_chars=self.max_chars,
            speller=self.speller,
            fusion=self.fusion,
            languages=self.languages,
            _lemmatize=self._lemmatize,
            _affect=self._affect,
            _english=self._english,
        )

    def with_adjust(self, adjust: Adjust | None) -> Pipeline:
        """The same pipeline whose sentence reader's probabilities pass through ``adjust``
        (a per-channel correction: :data:`streamer.meaning.fusion.Adjust`); unchanged
        without a sentence reader."""
        copy = self.with_params()
        if copy.fusion is not None:
            copy.fusion = copy.fusion.with_adjust(adjust)
        return copy

    def warm(self) -> None:
        """Read a line once, build the emoji names' search tree and a deferred speller now,
        so that the first real line (its first emoji, or the first typo) does not pay for
        cold caches. The language identifier is not
        loaded here (``kansei serve`` loads it with the model, in the background; elsewhere
        the first line that needs it does).

        Then everything the process holds so far (the model's tables, the speller's index)
        is moved out of the garbage collector's reach (:func:`gc.freeze`): it lives as long
        as the process, and a full collection walking it stopped the process for 40 ms of
        CPU (hundreds of ms on a loaded machine) every few thousand lines, frame clock
        included."""
        self.analyse("hello")
        warm_emoji()
        if isinstance(self.speller, DeferredSpeller):
            self.speller.built()
        gc.collect()  # what is garbage now is not kept forever
        gc.freeze()

    def check(self, text: str) -> None:
        """:class:`~streamer.errors.InputError` for text :meth:`analyse` refuses (over the
        size limit, undecodable) — cheap, so callers can answer before analysing."""
        check_text(text, self.max_chars)

    def read(self, text: str) -> TextAnalysis:
        """Only the text step (tokens -> weighted dictionary words). Laughter, crying and
        shock marks of any language (:mod:`streamer.text.marks`) are read first; then a
        line with kana or kanji is read by :class:`~streamer.text.japanese.JapaneseReader`,
        a line in a script without a lexicon (:mod:`streamer.text.scripts`) or a
        Latin-script language without one (:mod:`streamer.text.language`) is calm and says
        which, Spanish, Portuguese and Indonesian are read by
        :class:`~streamer.text.latin.LatinReader`, and the rest by the English reader. The
        ``paper`` model reads every line as English, as the paper did."""
        return self._read(text)[0]

    def _read(self, text: str) -> tuple[TextAnalysis, Route]:
        """:meth:`read`, and which reader read the line (:data:`Route`)."""
        if self.model.name == "paper":
            return self._analyzer.analyse(text), "english"
        check_text(text, self.max_chars)
        found, rest = find_marks(text)
        reading, route = self._route(text, rest if found else text)
        if not found:
            return reading, route
        return add_marks(reading, found, self._lemmatize), route

    def _english_word(self, word: str) -> bool:
        """A word the English reader knows (the model's dictionary, or the chat tables),
        elongated or not (``ewww``)."""
        rules = self._analyzer.rules
        return any(form in rules.slang or form in rules.stopwords
                   or self._lemmatize(form) is not None for form, _ in variants(word))

    def _known_english(self, word: str) -> bool:
        """:meth:`_english_word`, remembered for words of chat length (bounded, shared by
        copies like the lemma cache)."""
        return self._english(word) if len(word) <= CACHED_CHARS else (
            self._english_word(word))

    def _route(self, text: str, rest: str) -> tuple[TextAnalysis, Route]:
        """The reading of ``rest`` (``text`` without its marks) by the reader of its
        language, told from the whole ``text``."""
        if is_japanese(rest):
            if self._japanese is None:
                self._japanese = JapaneseReader(self._lemmatize, self._analyzer,
                                                self._analyzer.rules)
            reading = self._japanese.analyse(rest)
            # a Chinese line the Japanese reader found nothing in says why it is calm
            if reading.empty and looks_chinese(rest):
                return TextAnalysis(register="language", language="zh"), "other"
            return reading, "japanese"
        language = unread_language(rest)
        if language is None:
            language = (shared_identifier().identify(text, self._known_english)
                        if self.languages else "en")
            if language == "en":
                return self._analyzer.analyse(rest), "english"
            if language in LEXICON_LANGUAGES:
                if self._latin is None:
                    self._latin = LatinReader(self._lemmatize, self._analyzer,
                                              self._analyzer.rules)
                return self._latin.analyse(rest, language), "other"
        return TextAnalysis(register="language", language=language), "other"

    def analyse(self, text: str) -> Expression:
        """The expression for ``text`` (see the module docstring for what raises)."""
        reading, route = self._read(text)
        # a line of faces alone is the tables' to read (streamer.text.japanese.faces_only)
        fuse = self.fusion is not None and route != "other" and not faces_only(text)
        fused: ReaderTrace | None = None
        if reading.empty and route == "japanese" and fuse and self.fusion is not None:
            # A Japanese word the tables do not hold reads as nothing, where an English one
            # (door, open) reads as a neutral word the sentence reader then adds to: the
            # reader reads such a line too, and shows it only when it finds an emotion.
            fused = self.fusion.fuse(text, _ZERO_EMOTIONS, reading.strength, calmed=False)
            if max(fused.fused.values()) <= 0.0:
                fused = None
        if reading.empty and fused is None:
            return Expression(
                text=text,
                words=(),
                unknown=reading.unknown,
                correlations=_ZERO_EMOTIONS,
                mix=_ZERO_EMOTIONS,
                em=_ZERO_EMOTIONS,
                g=_ZERO_EMOTIONS,
                au=_ZERO_AUS,
                intensity=_ZERO_AUS,
                strength=reading.strength,
                params=self.params,
                model=self.model.name,
                salience=0.0,
                register=reading.register,
                language=reading.language,
            )
        correlations = (self.model.correlations(reading.terms) if reading.terms
                        else _ZERO_EMOTIONS)
        trace: Mapping[str, Any] = _EMPTY
        strength = reading.strength
        if fuse and self.fusion is not None:
            if fused is None:
                fused = self.fusion.fuse(text, correlations, strength,
                                         calmed=reading.register in LIFTED_REGISTERS)
            correlations, strength = fused.fused, fused.strength
            trace = MappingProxyType(fused.to_dict(_rules_applied(reading)))
        synthesis = synthesise(correlations, self.params, self.table or default_table())
        return Expression(
            text=text,
            words=reading.words or (LINE_WORD,),
            unknown=reading.unknown,
            correlations=synthesis.correlations,
            mix=synthesis.mix,
            em=synthesis.em,
            g=synthesis.g,
            au=synthesis.au,
            intensity=synthesis.intensity,
            strength=strength,
            params=self.params,
            model=self.model.name,
            epsilon=synthesis.epsilon,
            weights=tuple(t.weight for t in reading.terms),
            salience=self.model.salience(synthesis.correlations),
            register=reading.register,
            reader=trace,
        )


def _rules_applied(reading: TextAnalysis) -> list[str]:
    """What the rules did to a line, for :attr:`Expression.reader`: its calm rule, its
    emphasis, and the words read through negation, derivation or typo correction."""
    rules = [f"register: {reading.register}"]
    if reading.strength != 1.0:
        rules.append(f"strength: {reading.strength:.2f}")
    for k, word in enumerate(reading.words):
        if k % PIECE_TOKENS == PIECE_TOKENS - 1:
            checkpoint()  # a long text's words in pieces (streamer.pieces)
        if word.startswith("not ") or "(" in word:
            rules.append(word)
            if len(rules) >= _MAX_RULES:
                break
    return rules


#: Rules listed in a reading's trace at most (a 10,000-character text has hundreds).
_MAX_RULES: Final = 24


@lru_cache(maxsize=1)
def affect_vocabulary() -> frozenset[str]:
    """The words of :data:`AFFECT_VOCABULARY_FILES`, whatever their label."""
    words: set[str] = set()
    for name in AFFECT_VOCABULARY_FILES:
        words.update(data_lexicon(name).words)
    return frozenset(words)


def build_speller(model: EmotionModel, rules: TextRules, *,
                  kept_in: Path | None = None) -> Speller:
    """A :class:`Speller` whose candidates are the words ``model`` can score, preferring the
    words of the chat lexicon and of :data:`AFFECT_FILES`; the names table
    (``rules.names``: games, platforms, chat words) counts as real words, never corrected
    or split. Its index is read from the cache folder (``kept_in``, default the space
    cache's) when an earlier start kept one for the same model and words, else built and
    kept there (:mod:`streamer.text.spelling_index`)."""
    affect = {w for item in rules.slang.values() for w in item.words}
    affect |= {w for item in rules.chat_phrases.values() for w in item.words}
    for name in AFFECT_FILES:
        affect.update(data_lexicon(name).words)
    glue = set(rules.stopwords) | set(rules.negators) | set(rules.intensifiers) | set(rules.slang)
    glue |= {w.replace("'", "") for key in rules.chat_phrases for w in key}
    names = rules.names
    digest = model.vocabulary_digest
    key = None if digest is None else index_key(digest, affect, glue)
    folder = kept_in or cache_root()
    kept = None if key is None else read_index(folder, key)
    speller = Speller(lambda word: model.lemmatize(word) is not None, affect, glue=glue,
                      real=lambda word: names.lookup(word, in_dictionary=False), index=kept)
    if key is not None and kept is None:
        write_index(folder, key, speller.index())
    return speller


@dataclass(frozen=True)
class ParamsOnly:
    """A pipeline's parameters and text check without its model: what the engine keeps
    when a process worker analyses (:class:`streamer.engine.analysis.ProcessWorker`), so the
    model is loaded once, in the child, not twice."""

    params: SynthesisParams = field(default_factory=SynthesisParams)
    max_chars: int = DEFAULT_MAX_CHARS
    #: what the child's sentence reader passes through (:meth:`Pipeline.with_adjust`; the
    #: worker sends it with each text, so it must pickle)
    adjust: Adjust | None = None

    def check(self, text: str) -> None:
        check_text(text, self.max_chars)

    def with_params(self, **changes: Any) -> ParamsOnly:
        return ParamsOnly(self.params.with_changes(**changes), self.max_chars, self.adjust)

    def with_adjust(self, adjust: Adjust | None) -> ParamsOnly:
        return ParamsOnly(self.params, self.max_chars, adjust)

    def analyse(self, text: str) -> Expression:
        raise RuntimeError("ParamsOnly does not analyse: its process worker does")


def load_pipeline(
    mode: str = "default",
    params: SynthesisParams | None = None,
    progress: bool = True,
    *,
    source: Path | None = None,
    max_chars: int = DEFAULT_MAX_CHARS,
    lexicons: Sequence[Path | str] = (),
    spelling: bool = True,
    languages: bool = True,
) -> Pipeline:
    """Load the meaning model ``mode`` (building its space on first use) into a Pipeline.

    ``lexicons`` are the user's chat lexicon files (a channel's emotes; format in
    :mod:`streamer.text.entries`), read after the shipped ones; ``spelling`` turns on typo
    tolerance (a :class:`~streamer.text.spelling.Speller` over the model's words, a second
    or more to build: deferred until a word the model does not know needs it, or
    :meth:`Pipeline.warm`); ``languages`` turns on per-line language identification
    (:mod:`streamer.text.language`; off, every Latin-script line is read as English).
    """
    model = load_model(mode, source=source, progress=progress)
    rules = rules_with(lexicons)
    speller = DeferredSpeller(lambda: build_speller(model, rules)) if spelling else None
    return Pipeline(model, params, rules=rules, max_chars=max_chars, speller=speller,
                    fusion=fusion_for(mode), languages=languages)


def fusion_for(mode: str) -> Fusion | None:
    """The sentence reader a model ``mode`` reads with: the shipped one, except for
    ``paper``, which reads words exactly as the paper did."""
    return None if mode == "paper" else shipped_fusion()
