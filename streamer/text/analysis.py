"""A chat line -> weighted impression words (:class:`~streamer.meaning.term.Term` s).

A line opening with ``!`` and a letter is a bot command (``!discord``) and reads as nothing.
Per word token, in order (tables in ``streamer/text/data/``):

0. chat phrases (``phrases.toml`` and any multi-word key of a chat lexicon file: ``no way``,
   ``killing me``, ``can't believe``) are matched first, longest first; a phrase is read as a
   whole and never negated. Intensifiers that follow their word (``af``, ``as hell``)
   multiply the item before them. A question word in ALL CAPS (``WHAT``, ``HOW``) is a
   surprise cue (``sentence.toml``);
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
   dictionary (``lemmatize``), with the names table (``names.toml``: games, platforms,
   streaming and internet words, known and neutral: ``fortnite``, ``vtubers``) before it
   for its overriding names (``discord``) and after it for the rest; hyphenated words fall
   back to their parts, accented words to their unaccented spelling;
5. elongated forms (a letter 3+ times: ``sooo``, ``happyyy``) are tried with each such run
   cut to two letters, then to one, fewest cuts first, until one of the lookups in 4 knows
   the form; an elongated word counts x ``ELONGATION``;
6. a form still unknown is read through the word it is derived from
   (:mod:`streamer.text.derive`: ``creepily`` -> creepy, ``unfunny`` -> not funny); then, if a
   :class:`~streamer.text.spelling.Speller` is given, words run together are split and read
   as words (``bestdayever``, ``cantstandit``, ``imdead``), else the form is read as the
   known word it is a typo of (``hapy`` -> happy; a typo of an affect word is read before
   any split: ``discusting`` is disgusting, not "discus ting"); derived, corrected and split
   words show as ``<typed> (<read>)`` in ``words`` (``hapy (happy)``, ``bestdayever
   (best)``), through a chat item as ``<typed> (<item>: <read>)`` (``creepily (creepy:
   afraid)``);
7. anything still unknown is reported in ``unknown`` (never silently dropped).

Line cues (``sentence.toml``): ``?!`` and ``??`` runs add surprise; a line that is mostly
capitals is shouted as a whole. Questions, instructions and game talk that names things
(``the horror update``) without any affect marker have their strength scaled down, so the
face stays calm (:attr:`TextAnalysis.register` says which rule applied).

Emphasis of a content item = product of its modifiers x ``SHOUT`` for an ALL-CAPS word of 3+
letters (not slang, which is habitually capitalised) x ``ELONGATION``. Its term weight is
``±emphasis`` shared evenly by the words it expands to (an emoji, emoticon or slang item
counts like one word, slang scaled by its table ``weight``). Line ``strength`` = mean
emphasis of the scored items (a chat item's scaled by its ``weight``) x (1 +
``EXCLAMATION_STEP`` per ``!``, at most ``EXCLAMATION_CAP``) x the line's shouting and calm
factors, clamped to [0, 2]; 1.0 is neutral.
"""

from __future__ import annotations

import itertools
import re
import unicodedata
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from functools import cache, lru_cache
from typing import Final, Generic, TypeVar

from streamer.errors import InputError
from streamer.meaning.term import Term
from streamer.pieces import PIECE_TOKENS, checkpoint
from streamer.text.derive import DerivationRules, Deriver, load_derivation
from streamer.text.entries import MAX_PHRASE_WORDS, Slang
from streamer.text.memo import CACHED_CHARS
from streamer.text.rules import CalmRules, TextRules, default_rules
from streamer.text.spelling import Spelling
from streamer.text.tokens import Token, TokenKind, tokenize

__all__ = [
    "DEFAULT_MAX_CHARS",
    "ELONGATION",
    "EXCLAMATION_CAP",
    "EXCLAMATION_STEP",
    "FALLBACKS_PER_LINE",
    "REGISTERS",
    "SHOUT",
    "STRENGTH_MAX",
    "Lemmatizer",
    "TextAnalysis",
    "TextAnalyzer",
    "check_text",
]

Lemmatizer = Callable[[str], str | None]

#: Longest text read, in characters: the text step's limit, and so the default and ceiling
#: of the engine's ``max_text_chars`` and of every input. Analysis runs beside the frame loop
#: (:mod:`streamer.engine.analysis`), so a long text costs its sender time, not everyone's
#: frames.
DEFAULT_MAX_CHARS: Final = 10_000
SHOUT: Final = 1.5
ELONGATION: Final = 1.2
EXCLAMATION_STEP: Final = 0.15
EXCLAMATION_CAP: Final = 3
STRENGTH_MAX: Final = 2.0
#: Elongated runs beyond this many are cut to two letters without trying one (bounds work).
_MAX_RUNS: Final = 3
#: Distinct unknown forms whose derivation/correction is remembered per analyzer.
FALLBACK_CACHE: Final = 16_384
#: Unknown words per line that get the derivation / segmentation / typo search (about 1 ms
#: each the first time); later ones are only reported unknown, so a flood of junk text costs
#: little more than its tokens.
FALLBACKS_PER_LINE: Final = 48
#: What kind of line it was (:attr:`TextAnalysis.register`).
REGISTERS: Final = ("statement", "command", "question", "instruction", "naming", "fact",
                     "language")
_FOLD: Final = re.compile(r"(\w)\1{2,}")
_COMMAND: Final = re.compile(r"^\s*![^\W\d_]")

_SURROGATE = re.compile("[\ud800-\udfff]")
_RUN = re.compile(r"(\w)\1{2,}")
_CLITIC = re.compile(r"'(?:s|re|ve|ll|d|m)$")
_LAUGHTER: Final[tuple[tuple[re.Pattern[str], str], ...]] = (
    (re.compile(r"^a?(?:h+a+){2,}h*$"), "haha"),
    (re.compile(r"^(?:h+e+){2,}h*$"), "hehe"),
    (re.compile(r"^l+o+l+(?:o+l+)*z?$"), "lol"),
    (re.compile(r"^l+m+f*a+o+$"), "lmao"),
    (re.compile(r"^k+e+k+w*$"), "kek"),
    (re.compile(r"^l+u+l+w*$"), "lul"),
)
_DOUBLE: Final = re.compile(r"(\w)\1+")


@dataclass(frozen=True, slots=True)
class TextAnalysis:
    """What a line says, as the model's words.

    ``words`` is parallel to ``terms``: the display form of each term (``"not happy"``,
    ``"hapy (happy)"``). ``register`` is the calm rule that applied, if any (one of
    :data:`REGISTERS`; ``"statement"`` when none did; ``"language"`` for a line in a
    language without a lexicon, named in ``language``: :mod:`streamer.text.scripts`).
    """

    terms: tuple[Term, ...] = ()
    words: tuple[str, ...] = ()
    unknown: tuple[str, ...] = ()
    strength: float = 1.0
    register: str = "statement"
    language: str = ""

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
    NAME = "name"  # a game, platform or chat word (names.toml): known, no emotion


@dataclass(frozen=True, slots=True)
class _Lookup:
    kind: _Kind
    lemmas: tuple[str, ...] = ()
    multiplier: float = 1.0  # modifier factor, or the slang item's weight
    #: the typed form, shown as "<shown> (<lemma>)" when derived, corrected or split
    shown: str | None = None
    #: the chat item a derived or corrected form was read through, shown as
    #: "<shown> (<via>: <lemma>)" ("creepily (creepy: afraid)")
    via: str | None = None
    #: a negating prefix was stripped ("unfunny")
    negated: bool = False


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


@lru_cache(maxsize=FALLBACK_CACHE)
def _phrase_form(word: str) -> str:
    """How a word is compared with phrase keys: lower case, no apostrophes, runs folded."""
    return _FOLD.sub(r"\1", word.lower().replace("'", ""))


@lru_cache(maxsize=FALLBACK_CACHE)
def _loose_form(word: str) -> str:
    """A phrase word with every doubled letter folded too ("noo way" is "no way")."""
    return _DOUBLE.sub(r"\1", _phrase_form(word))


V = TypeVar("V")


@dataclass(frozen=True, slots=True)
class _Table(Generic[V]):
    """Phrase keys (word forms) -> values, and the most words of a key beginning with each
    first word: most words begin no key, and are then passed over with one look-up."""

    keys: dict[tuple[str, ...], V]
    longest: dict[str, int]

    @classmethod
    def of(cls, keys: dict[tuple[str, ...], V]) -> _Table[V]:
        longest: dict[str, int] = {}
        for key in keys:
            if key:
                longest[key[0]] = max(longest.get(key[0], 0), len(key))
        return cls(keys, longest)


#: A phrase table indexed twice: by :func:`_phrase_form`, then by :func:`_loose_form` (tried
#: when the first finds nothing, so "good morning" is matched as written before "god").
_Tables = tuple[_Table[V], _Table[V]]


def _tables(table: Mapping[tuple[str, ...], V]) -> _Tables[V]:
    return (_Table.of({tuple(_phrase_form(w) for w in key): v for key, v in table.items()}),
            _Table.of({tuple(_loose_form(w) for w in key): v for key, v in table.items()}))


@cache
def _phrase_index(rules: TextRules) -> _Tables[Slang]:
    return _tables(rules.chat_phrases)


@cache
def _post_index(rules: TextRules) -> _Tables[float]:
    return _tables(rules.post_intensifiers)


@cache
def _default_derivation() -> DerivationRules:
    return load_derivation()


@dataclass(slots=True)
class _Line:
    """The scan's running state for one line."""

    terms: list[Term] = field(default_factory=list)
    words: list[str] = field(default_factory=list)
    unknown: list[str] = field(default_factory=list)
    emphases: list[float] = field(default_factory=list)
    #: first term of the last item (a following "af" multiplies it)
    last_item: int = -1
    bangs: int = 0
    markers: int = 0  # affect markers (see sentence.toml [calm])
    question: bool = False
    fallbacks: int = 0  # unknown words given the fallbacks so far
    #: token indices read as names or neutral phrases (no words: "elden ring", "weak to")
    neutral: set[int] = field(default_factory=set)
    #: token index -> the run-together word it was split from (shown "bestdayever (best)")
    split_from: dict[int, str] = field(default_factory=dict)
    #: token index -> the headwords its content item was read as (for the calm rules)
    read: dict[int, tuple[str, ...]] = field(default_factory=dict)


@dataclass(slots=True)
class _Scan:
    """The cursor over a line's tokens and the state carried from one token to the next."""

    tokens: list[Token]
    line: _Line
    phrases: _Tables[Slang]
    posts: _Tables[float]
    #: the token being read
    at: int = -1
    #: modifier product waiting for the next content item
    pending: float = 1.0
    #: content items still inside the current negation scope
    negation_left: int = 0

    def next(self) -> Token | None:
        """The next token to read (None at the end)."""
        self.at += 1
        return self.tokens[self.at] if self.at < len(self.tokens) else None

    def skip(self, count: int) -> None:
        """The ``count`` tokens after this one were read with it (a phrase)."""
        self.at += count

    def read_next(self, parts: Sequence[str], whole: str) -> None:
        """Read ``parts`` (the words ``whole`` runs together) as the next tokens."""
        start = self.at + 1
        self.tokens[start:start] = [Token(TokenKind.WORD, part) for part in parts]
        self.line.split_from.update(dict.fromkeys(range(start, start + len(parts)), whole))

    def end_clause(self) -> None:
        """Modifiers and negation do not reach past here."""
        self.pending, self.negation_left = 1.0, 0


class TextAnalyzer:
    """Turns lines into :class:`TextAnalysis` using ``lemmatize`` (the model's dictionary).

    ``speller`` (optional) corrects typos of unknown words; ``derivation`` replaces the
    shipped derivation rules; ``affect`` (optional) says whether a headword is an affect word
    (the ``fact`` calm rule needs it and is off without it).
    """

    def __init__(
        self,
        lemmatize: Lemmatizer,
        rules: TextRules | None = None,
        max_chars: int = DEFAULT_MAX_CHARS,
        *,
        speller: Spelling | None = None,
        derivation: DerivationRules | None = None,
        affect: Callable[[str], bool] | None = None,
    ) -> None:
        self._lemmatize = lemmatize
        self._affect = affect
        self._rules = rules
        self.max_chars = max_chars
        self.speller = speller
        self._deriver: Deriver[_Lookup] = Deriver(
            derivation or _default_derivation(), self._base
        )
        self._fallback = lru_cache(maxsize=FALLBACK_CACHE)(self._fallback_uncached)
        self._classified = lru_cache(maxsize=FALLBACK_CACHE)(self._classify_once)
        # Each token goes through these in order until one reads it (the last reads any).
        self._steps: tuple[Callable[[_Scan, Token], bool], ...] = (
            self._read_break,
            self._read_symbol,
            self._read_chat_phrase,
            self._read_post_modifier,
            self._read_modifier_phrase,
            self._read_shouted_cue,
            self._read_contraction,
            self._read_word,
        )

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

    def _slang(self, form: str, caps: bool = False) -> Slang | None:
        """A chat item: a key, or laughter ("hahaha", "LULLL"); a dictionary word in lower
        case ("lull") is not taken for laughter, in capitals ("LULL") it is."""
        rules = self.rules
        slang = rules.slang.get(form)
        if slang is None:
            for pattern, key in _LAUGHTER:
                if pattern.match(form) and (caps or self._lemmatize(form) is None):
                    return rules.slang.get(key)
        return slang

    def _classify(self, form: str, unknown: list[str], caps: bool = False) -> _Lookup | None:
        """What ``form`` is (None: not a known word or item as written); the words of a chat
        item the model does not know are added to ``unknown``. Remembered per form (a pure
        function of the form and the analyser's tables)."""
        if len(form) > CACHED_CHARS:
            return self._classify_uncached(form, unknown, caps)
        found, missing = self._classified(form, caps)
        unknown.extend(missing)
        return found

    def _classify_once(self, form: str, caps: bool) -> tuple[_Lookup | None, tuple[str, ...]]:
        missing: list[str] = []
        found = self._classify_uncached(form, missing, caps)
        return found, tuple(missing)

    def _classify_uncached(self, form: str, unknown: list[str], caps: bool = False
                           ) -> _Lookup | None:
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
        slang = self._slang(form, caps)
        if slang is not None:
            return _Lookup(_Kind.SLANG, self._lemmas(slang.words, unknown), slang.weight)
        if rules.names.lookup(form, in_dictionary=True):  # "discord", "twitch"
            return _Lookup(_Kind.NAME)
        lemma = self._lemmatize(form)
        if lemma is not None:
            return _Lookup(_Kind.LEMMA, (lemma,))
        if rules.names.lookup(form, in_dictionary=False):  # "fortnite", "vtubers"
            return _Lookup(_Kind.NAME)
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

    def _base(self, stem: str) -> _Lookup | None:
        """A stem a derivation may end on: a dictionary word or a chat item with words."""
        found = self._classify(stem, [])
        if found is None or found.kind not in (_Kind.LEMMA, _Kind.SLANG) or not found.lemmas:
            return None
        return found

    def _fallback_uncached(self, form: str) -> _Lookup | None:
        """The derivation of an unknown ``form``, if any."""
        derived = self._deriver.derive(form)
        if derived is None:
            return None
        found = derived.found
        return _Lookup(found.kind, found.lemmas, found.multiplier, shown=form,
                       via=derived.stem if found.kind == _Kind.SLANG else None,
                       negated=derived.negated)

    def _segmented(self, form: str) -> tuple[str, ...] | None:
        """The words an unknown ``form`` runs together ("bestdayever"), runs folded."""
        if self.speller is None:
            return None
        splits = [self.speller.segment(folded) for folded in dict.fromkeys(
            (form, _FOLD.sub(r"\1\1", form), _FOLD.sub(r"\1", form))
        )]
        best = max((found for found in splits if found), key=lambda f: f[1], default=None)
        return None if best is None else best[0]

    def _corrected(self, form: str, affect_only: bool = False) -> _Lookup | None:
        """The known word an unknown ``form`` is a typo of (needs a speller); with
        ``affect_only``, only if that word is one the speller prefers (an affect word)."""
        if self.speller is None:
            return None
        corrected = self.speller.correct(form)
        if affect_only and (corrected is None or not self.speller.prefers(corrected)):
            return None
        found = None if corrected is None else self._base(corrected)
        if found is None:
            return None
        return _Lookup(found.kind, found.lemmas, found.multiplier, shown=form,
                       via=corrected if found.kind == _Kind.SLANG else None)

    def _resolve(
        self, form: str, unknown: list[str], line: _Line | None = None, caps: bool = False
    ) -> tuple[_Lookup | None, bool]:
        found = self._classify(form, unknown, caps)
        if found is not None:
            return found, False
        candidates = list(_elongation_candidates(form))
        # chat items first ("LULLLL" is LUL, not lull), then any reading, fewest cuts first
        for chat_only in (True, False):
            for candidate in candidates:
                if chat_only and self._slang(candidate, caps) is None:
                    continue
                found = self._classify(candidate, unknown, caps)
                # an elongated negator is an interjection of dismay ("nooo"), never a negation
                if found is not None and found.kind != _Kind.NEGATOR:
                    return found, True
        # doubled letters of an unknown word folded onto a chat key ("Sadgee", "KEKWW")
        folded = _DOUBLE.sub(r"\1", form)
        if folded != form and folded in self.rules.slang:
            return self._classify(folded, unknown, caps), True
        if line is not None:
            line.fallbacks += 1
            if line.fallbacks > FALLBACKS_PER_LINE:
                return None, False
        found = self._fallback(form) if not candidates else None
        if found is not None:
            return found, False
        for candidate in candidates[:1]:  # every run cut to two letters
            found = self._fallback(candidate)
            if found is not None:
                return found, True
        return None, False

    def _antonym(self, found: _Lookup) -> str | None:
        """The headword replacing a negated single dictionary word, or None."""
        rules = self.rules
        if rules.negation_rule != "antonym" or found.kind != _Kind.LEMMA:
            return None
        if len(found.lemmas) != 1 or found.shown is not None:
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

    def _match(
        self, tokens: Sequence[Token], index: int,
        tables: _Tables[V],
    ) -> tuple[int, V | None]:
        """The longest key of ``tables`` at ``index`` (consecutive words): its length and
        value, or (0, None)."""
        first = tokens[index]
        if first.kind != TokenKind.WORD:
            return 0, None
        for table, form in zip(tables, (_phrase_form, _loose_form), strict=True):
            longest = table.longest.get(form(first.text))
            if longest is None:  # no key begins with this word
                continue
            forms = []
            for token in tokens[index : index + min(longest, MAX_PHRASE_WORDS)]:
                if token.kind != TokenKind.WORD:
                    break
                forms.append(form(token.text))
            for size in range(len(forms), 0, -1):
                value = table.keys.get(tuple(forms[:size]))
                if value is not None:
                    return size, value
        return 0, None

    # -- the scan --------------------------------------------------------------------------

    def _add(
        self, line: _Line, lemmas: tuple[str, ...], emphasis: float, share: float,
        negated: bool, shown: str | None = None, via: str | None = None,
    ) -> None:
        sign = self.rules.negation_factor if negated else 1.0
        weight = sign * emphasis * share / len(lemmas) if lemmas else 0.0
        if weight == 0.0:  # scores nothing; an all-zero context is empty to the model
            return
        line.last_item = len(line.terms)
        for lemma in lemmas:
            line.terms.append(Term(lemma, weight))
            shown_lemma = f"not {lemma}" if negated else lemma
            if via is not None and via != lemma:
                shown_lemma = f"{via}: {shown_lemma}"
            line.words.append(shown_lemma if shown is None else f"{shown} ({shown_lemma})")
        line.emphases.append(emphasis * share)

    def _cue(self, line: _Line, shown: str, weight: float) -> None:
        surprise = self.rules.surprise
        if surprise is None or weight <= 0:
            return
        self._add(line, self._lemmas(surprise.words, line.unknown), weight, 1.0, False, shown)
        line.markers += 1

    def _boost_last(self, line: _Line, factor: float) -> None:
        if line.last_item < 0:
            return
        for k in range(line.last_item, len(line.terms)):
            term = line.terms[k]
            line.terms[k] = Term(term.lemma, term.weight * factor)
        line.emphases[-1] *= factor
        line.markers += 1

    def _break(self, line: _Line, token: Token) -> None:
        line.bangs += token.count
        text = token.text
        if "?" in text:
            line.question = True
        surprise = self.rules.surprise
        if surprise is None:
            return
        if "?" in text and "!" in text:
            self._cue(line, "?!", surprise.interrobang)
        elif text.count("?") >= 2:
            self._cue(line, text, surprise.question_run)

    def analyse(self, text: str) -> TextAnalysis:
        """Analyse one line. Empty text gives an empty analysis; see :func:`check_text`."""
        check_text(text, self.max_chars)
        if not text.strip():
            return TextAnalysis()
        if _COMMAND.match(text):
            return TextAnalysis(register="command")
        rules = self.rules
        scan = _Scan(tokenize(text, rules), _Line(), _phrase_index(rules), _post_index(rules))
        steps = self._steps
        while (token := scan.next()) is not None:
            if scan.at % PIECE_TOKENS == 0:
                checkpoint()  # a long line is read in pieces (streamer.pieces)
            for step in steps:
                if step(scan, token):
                    break
        return self._summary(scan)

    # -- the steps: each reads the token at scan.at (or not: False) -------------------------

    def _read_break(self, scan: _Scan, token: Token) -> bool:
        """Punctuation that ends a clause: counts its marks, ends modifiers and negation."""
        if token.kind != TokenKind.BREAK:
            return False
        self._break(scan.line, token)
        scan.end_clause()
        return True

    def _read_symbol(self, scan: _Scan, token: Token) -> bool:
        """An emoji (its name's words) or an emoticon (its lexicon words)."""
        if token.kind not in (TokenKind.EMOJI, TokenKind.EMOTICON):
            return False
        line, rules = scan.line, self.rules
        if token.kind == TokenKind.EMOJI:
            lemmas = self._lemmas(self._emoji_words(token.text), line.unknown)
            emphasis = scan.pending
        else:
            lemmas = self._lemmas(rules.emoticons[token.text], line.unknown)
            emphasis = scan.pending * (rules.emoticon_repeat if token.count else 1.0)
        self._add(line, lemmas, emphasis, 1.0, negated=False)
        line.markers += bool(lemmas)
        scan.end_clause()
        return True

    def _read_chat_phrase(self, scan: _Scan, token: Token) -> bool:
        """A chat lexicon phrase starting here ("elden ring", "no way"): its words."""
        size, entry = self._match(scan.tokens, scan.at, scan.phrases)
        if entry is None:
            return False
        line = scan.line
        lemmas = self._lemmas(entry.words, line.unknown)
        self._add(line, lemmas, scan.pending, entry.weight, negated=False,
                  shown=line.split_from.get(scan.at))
        line.markers += bool(lemmas)
        if not entry.words:
            line.neutral.update(range(scan.at, scan.at + size))
        scan.skip(size - 1)
        scan.end_clause()
        return True

    def _read_post_modifier(self, scan: _Scan, token: Token) -> bool:
        """An intensifier that follows what it intensifies ("af"): boosts the last item."""
        size, factor = self._match(scan.tokens, scan.at, scan.posts)
        if factor is None:
            return False
        self._boost_last(scan.line, factor)
        scan.skip(size - 1)
        return True

    def _read_modifier_phrase(self, scan: _Scan, token: Token) -> bool:
        """A two-word intensifier ("so much"): multiplies the next content item."""
        nxt = _next_word(scan.tokens, scan.at)
        if nxt is None:
            return False
        phrase = self.rules.phrases.get((token.text.lower(), nxt.lower()))
        if phrase is None:
            return False
        scan.pending *= phrase
        scan.line.markers += 1
        scan.skip(1)
        return True

    def _read_shouted_cue(self, scan: _Scan, token: Token) -> bool:
        """A shouted surprise cue ("WHAT"): the surprise words."""
        raw, surprise = token.text, self.rules.surprise
        if (surprise is None or raw.lower() not in surprise.shouted or not raw.isupper()
                or _letters(raw) < 3):
            return False
        self._cue(scan.line, raw, surprise.shouted_weight * scan.pending)
        scan.end_clause()
        return True

    def _read_contraction(self, scan: _Scan, token: Token) -> bool:
        """A negative contraction ("don't"): opens a negation scope."""
        if not token.text.lower().endswith("n't"):
            return False
        scan.negation_left = self.rules.negation_window
        return True

    def _read_word(self, scan: _Scan, token: Token) -> bool:
        """Any other word: looked up (elongation, derivation, a typo, words run together);
        read as what it turned out to be, or counted unknown."""
        raw = token.text
        lower = _CLITIC.sub("", raw.lower())
        line = scan.line
        found, elongated = self._resolve(lower, line.unknown, line, raw.isupper())
        # a word with inner capitals is a channel's emote ("ourHype"), never split
        plain_case = raw.islower() or raw.isupper() or raw.istitle()
        if found is None and line.fallbacks <= FALLBACKS_PER_LINE and plain_case:
            # a typo of an affect word is likelier than rarer words run together
            # ("discusting" is disgusting, not "discus ting")
            found = self._corrected(lower, affect_only=True)
            parts = self._segmented(lower) if found is None else None
            if parts:  # words run together ("bestdayever"): read them as words, next
                scan.read_next(parts, lower)
                return True
            found = found or self._corrected(lower)
        if found is None:
            line.unknown.append(lower)
            scan.pending = 1.0
            scan.negation_left = max(scan.negation_left - 1, 0)
            return True
        self._read_found(scan, raw, found, elongated)
        return True

    def _read_found(self, scan: _Scan, raw: str, found: _Lookup, elongated: bool) -> None:
        """A word that was found: a function word changes the scan's state, a content item
        (a dictionary word, a chat item, a name) adds its terms."""
        stretch = ELONGATION if elongated else 1.0
        if found.kind == _Kind.NAME:
            scan.line.neutral.add(scan.at)
        if found.kind == _Kind.NEGATOR:
            scan.negation_left = self.rules.negation_window
        elif found.kind == _Kind.CONTRAST:
            scan.end_clause()
        elif found.kind == _Kind.MODIFIER:
            scan.pending *= found.multiplier * stretch
            scan.line.markers += 1
        elif found.kind == _Kind.STOP:
            scan.pending = 1.0
        else:
            self._read_content(scan, raw, found, elongated, stretch)

    def _read_content(self, scan: _Scan, raw: str, found: _Lookup, elongated: bool,
                      stretch: float) -> None:
        """A content item's terms: emphasised (modifiers, elongation, a shouted word),
        negated inside a negation scope (an antonym where there is one)."""
        line = scan.line
        line.read[scan.at] = found.lemmas
        shout = found.kind == _Kind.LEMMA and raw.isupper() and _letters(raw) >= 3
        emphasis = scan.pending * stretch * (SHOUT if shout else 1.0)
        share = found.multiplier if found.kind == _Kind.SLANG else 1.0
        negated = (scan.negation_left > 0) ^ found.negated
        opposite = self._antonym(found) if negated else None
        line.markers += elongated or shout or (found.kind == _Kind.SLANG and bool(found.lemmas))
        if opposite is not None:
            line.last_item = len(line.terms)
            line.terms.append(Term(opposite, emphasis))
            line.words.append(f"not {found.lemmas[0]} ({opposite})")
            line.emphases.append(emphasis)
        else:
            self._add(line, found.lemmas, emphasis, share, negated,
                      found.shown or line.split_from.get(scan.at), found.via)
        scan.negation_left = max(scan.negation_left - 1, 0)
        scan.pending = 1.0

    def _summary(self, scan: _Scan) -> TextAnalysis:
        """The line's terms, and its strength: mean emphasis, exclamation marks, the calm
        rules and shouting."""
        line = scan.line
        base = sum(line.emphases) / len(line.emphases) if line.emphases else 1.0
        boost = 1.0 + EXCLAMATION_STEP * min(line.bangs, EXCLAMATION_CAP)
        register, calm = self._register(scan.tokens, line)
        strength = base * boost * calm * self._line_shout(scan.tokens)
        return TextAnalysis(
            terms=tuple(line.terms),
            words=tuple(line.words),
            unknown=tuple(dict.fromkeys(line.unknown)),
            strength=min(max(strength, 0.0), STRENGTH_MAX),
            register=register,
        )

    def _line_shout(self, tokens: Sequence[Token]) -> float:
        """The shouting factor of a line whose letters are mostly capitals."""
        shouting = self.rules.shouting
        if shouting is None:
            return 1.0
        letters = upper = 0
        for i, token in enumerate(tokens):
            if i % PIECE_TOKENS == 0:
                checkpoint()
            # habitually capitalised chat items and names ("LOL", "KEKW", "GTA") are not
            # shouting
            lower = token.text.lower()
            if token.kind != TokenKind.WORD or lower in self.rules.slang or (
                    lower in self.rules.names.tokens):
                continue
            text = token.text
            counts = (_case_counts(text) if len(text) <= CACHED_CHARS
                      else _case_counts.__wrapped__(text))
            letters += counts[0]
            upper += counts[1]
        if letters >= shouting.min_letters and upper >= shouting.min_share * letters:
            return shouting.line_factor
        return 1.0

    def _register(self, tokens: Sequence[Token], line: _Line) -> tuple[str, float]:
        """Which calm rule applies to the line, and its strength factor (1 for none)."""
        calm = self.rules.calm
        if calm is None or line.markers or line.bangs:
            return "statement", 1.0
        words = [t.text.lower() for t in tokens if t.kind == TokenKind.WORD]
        if not words:
            return "statement", 1.0
        # greetings and other neutral chat items may come first ("hello chat what ...")
        slang = self.rules.slang
        opener = next((w for w in words if w not in slang or slang[w].words), words[0])
        exclamative = opener == "what" and any(w in ("a", "an") for w in words[1:2])
        if (line.question or opener in calm.question_openers) and not exclamative:
            return "question", calm.question
        if not exclamative and self._fact(tokens, line, calm):
            return "fact", calm.fact
        if exclamative or any(w in calm.first_person or w in calm.evaluative for w in words):
            return "statement", 1.0
        if words[0] in calm.instruction_verbs or (
            words[0] == "you" and len(words) > 1
            and (words[1] in calm.modals or words[1] in calm.instruction_verbs)
        ):
            return "instruction", calm.instruction
        if self._naming(words, calm):
            return "naming", calm.naming
        return "statement", 1.0

    def _fact(self, tokens: Sequence[Token], line: _Line, calm: CalmRules) -> bool:
        """Every clause reports facts (``sentence.toml [calm] fact``): its affect words are
        named things before the predicate, and nothing affective is predicated of them."""
        if self._affect is None:
            return False
        clauses: list[list[tuple[str, bool] | None]] = [[]]  # None: a name, neutral phrase
        for i, token in enumerate(tokens):
            if i % PIECE_TOKENS == 0:
                checkpoint()
            word = token.text.lower()
            if token.kind != TokenKind.WORD or word in calm.clause_breaks:
                clauses.append([])
            elif i in line.neutral:
                clauses[-1].append(None)
            else:
                lemmas = line.read.get(i, ())
                clauses[-1].append((word, any(self._affect(lemma) for lemma in lemmas)))
        return any(clauses) and all(self._fact_clause(c, calm) for c in clauses if c)

    def _fact_clause(self, words: Sequence[tuple[str, bool] | None], calm: CalmRules) -> bool:
        rules = self.rules
        read = [w for w in words if w is not None]
        verb = next((i for i, (w, _) in enumerate(read)
                     if w in calm.linking or w in calm.predicates), len(read))
        names = next((i for i, w in enumerate(words) if w is None), len(words))
        named_first = names < len(words) and sum(w is not None for w in words[:names]) <= verb
        named = False  # inside a phrase opened by a naming determiner
        for word, affect in read[:verb]:
            if word in calm.naming_determiners:
                named = True
            elif rules.is_function_word(word):
                named = False
            elif affect and not named:
                return False
        complement = read[verb + 1:]
        head = next(((w, a) for w, a in complement
                     if w.endswith("ing") or not rules.is_function_word(w)), None)
        if head is not None and self._activity(*head, calm):
            return True  # "eating pizza", "doing a charity stream": the activity's object
        subject = [w for w, _ in read[:verb]
                   if not rules.is_function_word(w) and w not in calm.evaluative]
        if (not subject and not named_first and complement
                and not rules.is_function_word(complement[0][0])):
            return False  # "that's crazy": a judgement of the moment; the model decides
        return not any(affect for _, affect in complement)

    @staticmethod
    def _activity(word: str, affect: bool, calm: CalmRules) -> bool:
        return (word.endswith("ing") and not affect and word not in calm.linking
                and word not in calm.predicates)

    def _naming(self, words: Sequence[str], calm: CalmRules) -> bool:
        """A determiner + word + content word, with no linking verb after it."""
        for i, word in enumerate(words[:-2]):
            if word not in calm.determiners:
                continue
            first, second = words[i + 1], words[i + 2]
            if self.rules.is_function_word(first) or self.rules.is_function_word(second):
                continue
            if not any(w in calm.linking for w in words[i + 1 :]):
                return True
        return False


@lru_cache(maxsize=FALLBACK_CACHE)
def _case_counts(word: str) -> tuple[int, int]:
    """A word's letters and capitals (remembered, :data:`CACHED_CHARS`: chat repeats its
    words)."""
    return sum(ch.isalpha() for ch in word), sum(ch.isupper() for ch in word)


def _letters(text: str) -> int:
    return sum(ch.isalpha() for ch in text)


def _next_word(tokens: Sequence[Token], index: int) -> str | None:
    if index + 1 < len(tokens) and tokens[index + 1].kind == TokenKind.WORD:
        return tokens[index + 1].text
    return None
