"""Laughter, crying and shock marks of chat in other languages, read in any line.

``jajaja``, ``kkkk``, ``wkwkwk``, ``ㅋㅋㅋ``, ``哈哈``, ``555``, ``mdr`` ... (the table
``data/marks.tsv``, with each mark's emotion and source) are written the same way whatever
language the rest of the line is in — a Korean line of ``ㅋㅋㅋ`` laughs even though Korean
words have no lexicon. :func:`find_marks` takes them out of a line before its reader; the
pipeline adds their words to the reading. The English marks (``haha``, ``lol``, ``xD``) are
the English reader's own (``slang.toml``) and are not repeated here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Final

from streamer.errors import ConfigError
from streamer.meaning.term import Term
from streamer.text.analysis import ELONGATION, Lemmatizer, TextAnalysis

__all__ = ["LONG", "MARKS_PER_LINE", "Mark", "add_marks", "find_marks", "load_marks"]

#: Marks read per line (a flood of ``ㅋ`` is one mark: runs are matched whole).
MARKS_PER_LINE: Final = 16
#: A mark at least this many characters long (``jajajajaja``) counts as elongated.
LONG: Final = 7


@dataclass(frozen=True, slots=True)
class Mark:
    name: str
    words: tuple[str, ...]
    weight: float
    languages: tuple[str, ...]
    source: str


@dataclass(frozen=True, slots=True)
class _Table:
    marks: tuple[Mark, ...]
    pattern: re.Pattern[str]


def _bounded(pattern: str, name: str) -> str:
    # a Latin or digit mark is a whole word ("kkk" not inside "kkkbox", "555" not in "5555x")
    if name[0].isascii():
        return rf"(?<![^\W_])(?:{pattern})(?![^\W_])"
    return f"(?:{pattern})"


@cache
def load_marks() -> _Table:
    """The marks table, one alternation group per mark (ConfigError if it is malformed)."""
    text = resources.files("streamer.text").joinpath("data/marks.tsv").read_text("utf-8")
    marks: list[Mark] = []
    groups: list[str] = []
    for number, raw in enumerate(text.splitlines(), 1):
        if not raw.strip() or raw.startswith("#"):
            continue
        fields = raw.split("\t")
        if len(fields) != 6:
            raise ConfigError(f"kansei: marks.tsv line {number}: expected 6 tab-separated "
                              "fields (name, pattern, words, weight, languages, source)")
        name, pattern, words, weight, languages, source = fields
        try:
            re.compile(pattern)
            value = float(weight)
        except (re.error, ValueError) as exc:
            raise ConfigError(f"kansei: marks.tsv line {number}: {exc}") from None
        marks.append(Mark(name, tuple(words.split()), value, tuple(languages.split()), source))
        groups.append(f"(?P<m{len(groups)}>{_bounded(pattern, name)})")
    return _Table(tuple(marks), re.compile("|".join(groups), re.IGNORECASE))


def find_marks(text: str) -> tuple[list[tuple[str, Mark]], str]:
    """The marks in ``text`` as (the text matched, its mark), and ``text`` without them
    (each replaced by a space). Bounded: at most :data:`MARKS_PER_LINE` are read; the rest
    are still taken out."""
    table = load_marks()
    found: list[tuple[str, Mark]] = []

    def take(match: re.Match[str]) -> str:
        if len(found) < MARKS_PER_LINE and match.lastgroup is not None:
            found.append((match.group(), table.marks[int(match.lastgroup[1:])]))
        return " "

    rest = table.pattern.sub(take, text)
    return found, rest


def add_marks(reading: TextAnalysis, found: list[tuple[str, Mark]],
              lemmatize: Lemmatizer) -> TextAnalysis:
    """``reading`` (of the line without its marks) with the marks' words added. A line with
    a mark is not calm: a laughing question or a laughing line in a language with no
    lexicon (``ㅋㅋㅋ 진짜``) reads as the mark."""
    terms = list(reading.terms)
    words = list(reading.words)
    for shown, mark in found:
        lemmas = [lem for w in mark.words if (lem := lemmatize(w)) is not None]
        emphasis = mark.weight * (ELONGATION if len(shown) >= LONG else 1.0)
        for lemma in lemmas:
            terms.append(Term(lemma, emphasis / len(lemmas)))
            words.append(f"{shown} ({lemma})")
    if len(terms) == len(reading.terms):
        return reading
    calm = reading.register != "statement"
    return TextAnalysis(
        terms=tuple(terms),
        words=tuple(words),
        unknown=reading.unknown,
        strength=1.0 if calm or reading.empty else reading.strength,
    )
