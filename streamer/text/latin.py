"""A Spanish, Portuguese or Indonesian chat line -> weighted impression words.

The languages :mod:`streamer.text.language` names that have a lexicon here
(:data:`LEXICON_LANGUAGES`; the tables ``data/lang_es.tsv``, ``lang_pt.tsv``, ``lang_id.tsv``:
a few hundred affect words and chat slang each, authored for Kansei Face, and the
language's negators and intensifiers). Steps, on words folded to lower case without accents:

1. **elongation**: a letter written 3+ times in a row is cut to two, then one, until a form
   is in the table (``triisteee`` -> ``triste``; x ``ELONGATION``);
2. the longest phrase of up to :data:`SPAN` words in the table (``que miedo``,
   ``no manches``, ``ya ampun``) — a set phrase wins over a negator in it;
3. **degree**: ``more``/``less`` words before (``muy``, ``muito``, ``sangat``) and
   ``after`` words after (``takut banget``, ``medo demais``) multiply the affect word;
4. **negation**: a negator (``no``, ``não``, ``tidak``/``gak``/``nggak``) negates the
   affect words of the next :data:`NEGATION_SCOPE` words (``no me gusta``); an elongated
   negator (``nooo``) is dismay, not a negation, and reads as English does;
5. the rest — emoji, emoticons, ``!``/``?!``, and the English chat words among the line
   (emotes, ``lol``, ``pog``) — is read by the English analyzer, so mixed lines work. Other
   words of the line are reported ``unknown``; a line with no affect word is calm.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Final

from streamer.errors import ConfigError
from streamer.meaning.term import Term
from streamer.text.analysis import (
    ELONGATION,
    STRENGTH_MAX,
    Lemmatizer,
    TextAnalysis,
    TextAnalyzer,
)
from streamer.text.language import Identifier, fold, variants
from streamer.text.rules import TextRules

__all__ = [
    "LEXICON_LANGUAGES",
    "NEGATION_SCOPE",
    "SPAN",
    "WORDS_PER_LINE",
    "LatinReader",
    "Lexicon",
    "load_lexicon",
    "shared_identifier",
]

#: Latin-script languages with a lexicon (the others are calm: ``language: fr, no lexicon``).
LEXICON_LANGUAGES: Final = ("es", "pt", "id")
#: Longest phrase looked up, in words.
SPAN: Final = 4
#: Words after a negator whose affect words it negates.
NEGATION_SCOPE: Final = 2
#: Words read per line (a chat line has a few dozen; a flood line costs no more than this).
WORDS_PER_LINE: Final = 200

_KINDS: Final = ("affect", "neg", "more", "less", "after")
_WORD: Final = re.compile(r"[^\W\d_]+(?:'[^\W\d_]+)?")
_RUN: Final = re.compile(r"([^\W\d_])\1{2,}")


@dataclass(frozen=True, slots=True)
class Lexicon:
    """One language's table: affect phrase -> English words; negators; degree words."""

    affect: Mapping[tuple[str, ...], tuple[str, ...]]
    negators: frozenset[str]
    before: Mapping[str, float]
    after: Mapping[str, float]

    @property
    def words(self) -> frozenset[str]:
        """Every single word of the table (the language's confirming words)."""
        out = {w for key in self.affect for w in key}
        return frozenset(out | self.negators | set(self.before) | set(self.after))


@cache
def load_lexicon(language: str) -> Lexicon:
    """``data/lang_<language>.tsv`` (ConfigError if it is malformed)."""
    name = f"lang_{language}.tsv"
    text = resources.files("streamer.text").joinpath(f"data/{name}").read_text("utf-8")
    affect: dict[tuple[str, ...], tuple[str, ...]] = {}
    negators: set[str] = set()
    before: dict[str, float] = {}
    after: dict[str, float] = {}
    for number, raw in enumerate(text.splitlines(), 1):
        if not raw.strip() or raw.startswith("#"):
            continue
        fields = raw.split("\t")
        if len(fields) != 3 or fields[1] not in _KINDS:
            raise ConfigError(f"kansei: {name} line {number}: expected form<TAB>kind<TAB>value "
                              f"with kind one of {', '.join(_KINDS)}")
        form, kind, value = fields
        if kind == "affect":
            affect[tuple(form.split())] = tuple(value.split())
        elif kind == "neg":
            negators.add(form)
        else:
            try:
                factor = float(value)
            except ValueError:
                raise ConfigError(f"kansei: {name} line {number}: {value!r} is not a "
                                  "number") from None
            (after if kind == "after" else before)[form] = factor
    return Lexicon(affect, frozenset(negators), before, after)


@cache
def shared_identifier() -> Identifier:
    """One identifier per process, the lexicons' words confirming their languages (the
    model is read-only and shared by every pipeline)."""
    return Identifier({lang: load_lexicon(lang).words for lang in LEXICON_LANGUAGES},
                      phrases={lang: frozenset(load_lexicon(lang).affect)
                               for lang in LEXICON_LANGUAGES})


@dataclass(slots=True)
class _Read:
    terms: list[Term] = field(default_factory=list)
    words: list[str] = field(default_factory=list)
    unknown: list[str] = field(default_factory=list)
    emphases: list[float] = field(default_factory=list)


class LatinReader:
    """Reads lines in one of :data:`LEXICON_LANGUAGES` for a model's ``lemmatize``;
    ``english`` reads their emoji, punctuation and English chat words."""

    def __init__(self, lemmatize: Lemmatizer, english: TextAnalyzer, rules: TextRules) -> None:
        self._lemmatize = lemmatize
        self._english = english
        self._rules = rules

    def _add(self, read: _Read, shown: str, words: tuple[str, ...], emphasis: float,
             negated: bool) -> int | None:
        lemmas = [lem for w in words if (lem := self._lemmatize(w)) is not None]
        if not lemmas:
            return None
        sign = self._rules.negation_factor if negated else 1.0
        weight = sign * emphasis / len(lemmas)
        first = len(read.terms)
        for lemma in lemmas:
            read.terms.append(Term(lemma, weight))
            read.words.append(f"{shown} (not {lemma})" if negated else f"{shown} ({lemma})")
        read.emphases.append(emphasis)
        return first

    def _match(self, lexicon: Lexicon, words: list[str], i: int
               ) -> tuple[int, tuple[str, ...], bool] | None:
        """The longest table phrase at ``i``: (its length, English words, elongated)."""
        for size in range(min(SPAN, len(words) - i), 0, -1):
            part = words[i : i + size]
            if size == 1:
                for form, elongated in variants(part[0]):
                    found = lexicon.affect.get((form,))
                    if found is not None:
                        return 1, found, elongated
                continue
            found = lexicon.affect.get(tuple(part))
            if found is not None:
                return size, found, False
        return None

    def analyse(self, text: str, language: str) -> TextAnalysis:
        """Read one line in ``language`` (one of :data:`LEXICON_LANGUAGES`)."""
        lexicon = load_lexicon(language)
        english = self._rules.slang
        read = _Read()
        matches = list(_WORD.finditer(text))
        if len(matches) > WORDS_PER_LINE:  # a flood line: the rest is not read at all
            matches = matches[:WORDS_PER_LINE]
            text = text[: matches[-1].end()]
        words = [fold(m.group()) for m in matches]
        cut = [False] * len(matches)
        pending, negation_left = 1.0, 0
        last: tuple[int, int] | None = None  # (first term, count) of the last affect item
        i = 0
        while i < len(words):
            found = self._match(lexicon, words, i)
            if found is not None:
                size, targets, elongated = found
                shown = " ".join(m.group() for m in matches[i : i + size])
                for k in range(i, i + size):
                    cut[k] = True
                i += size
                factor = pending * (ELONGATION if elongated else 1.0)
                while i < len(words) and words[i] in lexicon.after:
                    factor *= lexicon.after[words[i]]
                    shown += " " + matches[i].group()
                    cut[i] = True
                    i += 1
                before = len(read.terms)
                first = self._add(read, shown, targets, factor, negation_left > 0)
                last = None if first is None else (first, len(read.terms) - before)
                pending, negation_left = 1.0, max(0, negation_left - size)
                continue
            word = words[i]
            cut[i] = True
            if word in lexicon.negators:
                negation_left = NEGATION_SCOPE + 1
            elif word in lexicon.before:
                pending *= lexicon.before[word]
            elif word in lexicon.after and last is not None:
                self._boost(read, last, lexicon.after[word])
            elif word in english or matches[i].group().lower() in english:
                cut[i] = False  # an emote or English chat word: the English reader's
            elif _RUN.search(word) and _RUN.sub(r"\1", word) in lexicon.negators:
                cut[i] = False  # "nooo": dismay, as English reads it
            else:
                read.unknown.append(matches[i].group())
            negation_left = max(0, negation_left - 1)
            i += 1
        rest = text
        for match, gone in zip(reversed(matches), reversed(cut), strict=True):
            if gone:
                rest = rest[: match.start()] + " " + rest[match.end():]
        strength = 1.0
        if rest.strip():
            latin = self._english.analyse(rest)
            read.terms.extend(latin.terms)
            read.words.extend(latin.words)
            read.unknown.extend(latin.unknown)
            strength = latin.strength
            if latin.terms:
                read.emphases.append(latin.strength)
        base = sum(read.emphases) / len(read.emphases) if read.emphases else 1.0
        return TextAnalysis(
            terms=tuple(read.terms),
            words=tuple(read.words),
            unknown=tuple(dict.fromkeys(read.unknown)),
            strength=min(max(max(base, strength), 0.0), STRENGTH_MAX),
        )

    @staticmethod
    def _boost(read: _Read, last: tuple[int, int], factor: float) -> None:
        first, count = last
        for k in range(first, first + count):
            term = read.terms[k]
            read.terms[k] = Term(term.lemma, term.weight * factor)
        read.emphases[-1] *= factor
