"""A chat line -> weighted impression words (:class:`~streamer.meaning.model.Term` s).

Per word token, in order (tables in ``streamer/text/data/``):

1. two-word modifier phrases (``a bit``, ``kind of``) multiply the next content word;
2. ``...n't`` and the negators open a negation scope over the next ``negation_window`` (3)
   content words (unknown words count, stop words don't); the scope ends early at
   punctuation, an emoji/emoticon, a contrast word (``but``) or a new negator (which
   restarts it). A negated dictionary word is replaced by its WordNet antonym when the model
   knows one (``not happy`` -> ``unhappy``, displayed ``not happy (unhappy)``, rule
   ``antonym``); otherwise it gets weight x ``negation_factor`` (-1), displayed
   ``not <word>``;
3. clitics are cut (``i'm`` -> ``i``, ``mom's`` -> ``mom``);
4. the form is looked up as: negator, contrast word, intensifier/diminisher (multiplies the
   next content word; dropped if a stop word follows), stop word (ignored), chat slang
   (``lol`` -> ``laugh amused``, laughter like ``hahaha`` -> ``haha``), then the model's
   dictionary (``lemmatize``); hyphenated words fall back to their parts, accented words to
   their unaccented spelling;
5. elongated forms (a letter 3+ times: ``sooo``, ``happyyy``) are tried with each such run
   cut to two letters, then to one, fewest cuts first, until one of the lookups in 4 knows
   the form; an elongated word counts x ``ELONGATION``;
6. anything still unknown is reported in ``unknown`` (never silently dropped).

Emphasis of a content item = product of its modifiers x ``SHOUT`` for an ALL-CAPS word of 3+
letters (not slang, which is habitually capitalised) x ``ELONGATION``. Its term weight is
``±emphasis`` shared evenly by the words it expands to (an emoji, emoticon or slang item
counts like one word, slang scaled by its table ``weight``). Line ``strength`` = mean
emphasis of the scored items x (1 + ``EXCLAMATION_STEP`` per ``!``, at most
``EXCLAMATION_CAP``), clamped to [0, 2]; 1.0 is neutral.
"""

from __future__ import annotations

import itertools
import re
import unicodedata
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import StrEnum
from typing import Final

from streamer.errors import InputError
from streamer.meaning.model import Term
from streamer.text.rules import TextRules, default_rules
from streamer.text.tokens import Token, TokenKind, tokenize

__all__ = [
    "DEFAULT_MAX_CHARS",
    "ELONGATION",
    "EXCLAMATION_CAP",
    "EXCLAMATION_STEP",
    "SHOUT",
    "STRENGTH_MAX",
    "Lemmatizer",
    "TextAnalysis",
    "TextAnalyzer",
    "check_text",
]

Lemmatizer = Callable[[str], str | None]

DEFAULT_MAX_CHARS: Final = 10_000
SHOUT: Final = 1.5
ELONGATION: Final = 1.2
EXCLAMATION_STEP: Final = 0.15
EXCLAMATION_CAP: Final = 3
STRENGTH_MAX: Final = 2.0
#: Elongated runs beyond this many are cut to two letters without trying one (bounds work).
_MAX_RUNS: Final = 3

_SURROGATE = re.compile("[\ud800-\udfff]")
_RUN = re.compile(r"(\w)\1{2,}")
_CLITIC = re.compile(r"'(?:s|re|ve|ll|d|m)$")
_LAUGHTER: Final[tuple[tuple[re.Pattern[str], str], ...]] = (
    (re.compile(r"^a?(?:h+a+){2,}h*$"), "haha"),
    (re.compile(r"^(?:h+e+){2,}h*$"), "hehe"),
    (re.compile(r"^l+o+l+(?:o+l+)*z?$"), "lol"),
    (re.compile(r"^l+m+f*a+o+$"), "lmao"),
)


@dataclass(frozen=True, slots=True)
class TextAnalysis:
    """What a line says, as the model's words.

    ``words`` is parallel to ``terms``: the display form of each term (``"not happy"``).
    """

    terms: tuple[Term, ...] = ()
    words: tuple[str, ...] = ()
    unknown: tuple[str, ...] = ()
    strength: float = 1.0

    @property
    def empty(self) -> bool:
        return not self.terms


def check_text(text: str, max_chars: int = DEFAULT_MAX_CHARS) -> None:
    """Refuse text over ``max_chars`` characters or with undecodable (surrogate) characters."""
    if len(text) > max_chars:
        raise InputError(
            f"text is {len(text):,} characters long; the limit is {max_chars:,}"
        )
    bad = _SURROGATE.search(text)
    if bad is not None:
        raise InputError(
            f"text is not valid UTF-8 (undecodable character at position {bad.start()})"
        )


class _Kind(StrEnum):
    """What a word form turned out to be."""

    NEGATOR = "negator"
    CONTRAST = "contrast"
    MODIFIER = "modifier"
    STOP = "stop"
    SLANG = "slang"
    LEMMA = "lemma"


@dataclass(frozen=True, slots=True)
class _Lookup:
    kind: _Kind
    lemmas: tuple[str, ...] = ()
    multiplier: float = 1.0  # modifier factor, or the slang item's weight


def _strip_accents(word: str) -> str:
    decomposed = unicodedata.normalize("NFKD", word)
    return "".join(ch for ch in decomposed if not unicodedata.combining(ch))


def _elongation_candidates(word: str) -> Iterator[str]:
    runs = list(_RUN.finditer(word))
    if not runs:
        return
    tried = runs[:_MAX_RUNS]
    for cuts in range(len(tried) + 1):
        for chosen in itertools.combinations(range(len(tried)), cuts):
            parts: list[str] = []
            last = 0
            for index, run in enumerate(runs):
                parts.append(word[last : run.start()])
                parts.append(run.group(1) * (1 if index in chosen else 2))
                last = run.end()
            parts.append(word[last:])
            yield "".join(parts)


class TextAnalyzer:
    """Turns lines into :class:`TextAnalysis` using ``lemmatize`` (the model's dictionary)."""

    def __init__(
        self,
        lemmatize: Lemmatizer,
        rules: TextRules | None = None,
        max_chars: int = DEFAULT_MAX_CHARS,
    ) -> None:
        self._lemmatize = lemmatize
        self._rules = rules
        self.max_chars = max_chars

    @property
    def rules(self) -> TextRules:
        if self._rules is None:
            self._rules = default_rules()
        return self._rules

    # -- lookups -------------------------------------------------------------------------

    def _lemmas(self, words: tuple[str, ...], unknown: list[str]) -> tuple[str, ...]:
        found: list[str] = []
        for word in words:
            lemma = self._lemmatize(word)
            if lemma is None:
                unknown.append(word)
            else:
                found.append(lemma)
        return tuple(found)

    def _classify(self, form: str, unknown: list[str]) -> _Lookup | None:
        rules = self.rules
        if form in rules.negators:
            return _Lookup(_Kind.NEGATOR)
        if form in rules.contrast:
            return _Lookup(_Kind.CONTRAST)
        factor = rules.intensifiers.get(form)
        if factor is not None:
            return _Lookup(_Kind.MODIFIER, multiplier=factor)
        if form in rules.stopwords:
            return _Lookup(_Kind.STOP)
        slang = rules.slang.get(form)
        if slang is None:
            for pattern, key in _LAUGHTER:
                if pattern.match(form):
                    slang = rules.slang.get(key)
                    break
        if slang is not None:
            return _Lookup(_Kind.SLANG, self._lemmas(slang.words, unknown), slang.weight)
        lemma = self._lemmatize(form)
        if lemma is not None:
            return _Lookup(_Kind.LEMMA, (lemma,))
        if "-" in form:
            parts = tuple(p for p in form.split("-") if p and p not in rules.stopwords)
            lemmas = [self._lemmatize(p) for p in parts]
            if parts and all(lemmas):
                return _Lookup(_Kind.LEMMA, tuple(lem for lem in lemmas if lem))
        if not form.isascii():
            plain = _strip_accents(form)
            if plain != form:
                return self._classify(plain, unknown)
        return None

    def _resolve(self, form: str, unknown: list[str]) -> tuple[_Lookup | None, bool]:
        found = self._classify(form, unknown)
        if found is not None:
            return found, False
        for candidate in _elongation_candidates(form):
            found = self._classify(candidate, unknown)
            if found is not None:
                return found, True
        return None, False

    def _antonym(self, found: _Lookup) -> str | None:
        """The headword replacing a negated single dictionary word, or None."""
        rules = self.rules
        if rules.negation_rule != "antonym" or found.kind != _Kind.LEMMA:
            return None
        if len(found.lemmas) != 1:
            return None
        opposite = rules.antonyms.get(found.lemmas[0])
        return None if opposite is None else self._lemmatize(opposite)

    def _emoji_words(self, name: str) -> tuple[str, ...]:
        rules = self.rules
        override = rules.emoji_overrides.get(name)
        if override is not None:
            return override
        words = re.split(r"[_\s]+", name.lower())
        return tuple(
            w for w in words if w and w not in rules.emoji_filler and not rules.is_function_word(w)
        )

    # -- the scan --------------------------------------------------------------------------

    def analyse(self, text: str) -> TextAnalysis:
        """Analyse one line. Empty text gives an empty analysis; see :func:`check_text`."""
        check_text(text, self.max_chars)
        if not text.strip():
            return TextAnalysis()
        rules = self.rules
        tokens = tokenize(text, rules)
        terms: list[Term] = []
        words: list[str] = []
        unknown: list[str] = []
        emphases: list[float] = []
        pending = 1.0  # modifier product waiting for the next content item
        negation_left = 0  # content items still inside the current negation scope
        bangs = 0

        def add(lemmas: tuple[str, ...], emphasis: float, share: float, negated: bool) -> None:
            sign = rules.negation_factor if negated else 1.0
            weight = sign * emphasis * share / len(lemmas) if lemmas else 0.0
            if weight == 0.0:  # scores nothing; an all-zero context is empty to the model
                return
            for lemma in lemmas:
                terms.append(Term(lemma, weight))
                words.append(f"not {lemma}" if negated else lemma)
            emphases.append(emphasis)

        skip_next = False
        for index, token in enumerate(tokens):
            if skip_next:
                skip_next = False
                continue
            if token.kind == TokenKind.BREAK:
                bangs += token.count
                pending, negation_left = 1.0, 0
                continue
            if token.kind == TokenKind.EMOJI:
                lemmas = self._lemmas(self._emoji_words(token.text), unknown)
                add(lemmas, pending, 1.0, negated=False)
                pending, negation_left = 1.0, 0
                continue
            if token.kind == TokenKind.EMOTICON:
                lemmas = self._lemmas(rules.emoticons[token.text], unknown)
                emphasis = pending * (rules.emoticon_repeat if token.count else 1.0)
                add(lemmas, emphasis, 1.0, negated=False)
                pending, negation_left = 1.0, 0
                continue

            raw = token.text
            lower = raw.lower()
            nxt = _next_word(tokens, index)
            if nxt is not None:
                phrase = rules.phrases.get((lower, nxt.lower()))
                if phrase is not None:
                    pending *= phrase
                    skip_next = True
                    continue
            if lower.endswith("n't"):
                negation_left = rules.negation_window
                continue
            lower = _CLITIC.sub("", lower)
            found, elongated = self._resolve(lower, unknown)
            if found is None:
                unknown.append(lower)
                pending = 1.0
                negation_left = max(negation_left - 1, 0)
                continue
            stretch = ELONGATION if elongated else 1.0
            if found.kind == _Kind.NEGATOR:
                negation_left = rules.negation_window
            elif found.kind == _Kind.CONTRAST:
                pending, negation_left = 1.0, 0
            elif found.kind == _Kind.MODIFIER:
                pending *= found.multiplier * stretch
            elif found.kind == _Kind.STOP:
                pending = 1.0
            else:
                letters = sum(ch.isalpha() for ch in raw)
                shout = found.kind == _Kind.LEMMA and raw.isupper() and letters >= 3
                emphasis = pending * stretch * (SHOUT if shout else 1.0)
                share = found.multiplier if found.kind == _Kind.SLANG else 1.0
                negated = negation_left > 0
                opposite = self._antonym(found) if negated else None
                if opposite is not None:
                    terms.append(Term(opposite, emphasis))
                    words.append(f"not {found.lemmas[0]} ({opposite})")
                    emphases.append(emphasis)
                else:
                    add(found.lemmas, emphasis, share, negated)
                negation_left = max(negation_left - 1, 0)
                pending = 1.0

        base = sum(emphases) / len(emphases) if emphases else 1.0
        boost = 1.0 + EXCLAMATION_STEP * min(bangs, EXCLAMATION_CAP)
        strength = min(max(base * boost, 0.0), STRENGTH_MAX)
        return TextAnalysis(
            terms=tuple(terms),
            words=tuple(words),
            unknown=tuple(dict.fromkeys(unknown)),
            strength=strength,
        )


def _next_word(tokens: list[Token], index: int) -> str | None:
    if index + 1 < len(tokens) and tokens[index + 1].kind == TokenKind.WORD:
        return tokens[index + 1].text
    return None
