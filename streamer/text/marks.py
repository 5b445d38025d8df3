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
from streamer.pieces import PIECE_TOKENS, checkpoint
from streamer.text.analysis import ELONGATION, Lemmatizer, TextAnalysis

__all__ = ["LONG", "MARKS_PER_LINE", "WORDS_CHECKED", "WORD_CHARS", "Mark", "add_marks",
           "find_marks", "load_marks"]

#: Marks read per line (a flood of ``ㅋ`` is one mark: runs are matched whole).
MARKS_PER_LINE: Final = 16
#: A mark at least this many characters long (``jajajajaja``) counts as elongated.
LONG: Final = 7
#: Characters of a word matched against the Latin marks.
WORD_CHARS: Final = 64
#: Words of a line tried as Latin marks (a chat line has a few dozen; bounds a flood).
WORDS_CHECKED: Final = 256
#: The words of a line (letters and digits; CJK letters too, which the Latin marks never
#: match, so a Latin mark glued to CJK text, ``草jaja``, is not one).
_WORDS: Final = re.compile(r"[^\W_]+")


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
    words: re.Pattern[str]  # the Latin and digit marks, matched against one whole word
    runs: re.Pattern[str]  # the others (Hangul jamo, hanzi), found anywhere
    starts: re.Pattern[str]  # the first characters of ``runs`` (where to try them)


def _group(index: int, pattern: str) -> str:
    return f"(?P<m{index}>{pattern})"


@cache
def load_marks() -> _Table:
    """The marks table, one alternation group per mark (ConfigError if it is malformed)."""
    text = resources.files("streamer.text").joinpath("data/marks.tsv").read_text("utf-8")
    marks: list[Mark] = []
    words: list[str] = []
    runs: list[str] = []
    for number, raw in enumerate(text.splitlines(), 1):
        if not raw.strip() or raw.startswith("#"):
            continue
        fields = raw.split("\t")
        if len(fields) != 6:
            raise ConfigError(f"marks.tsv line {number}: expected 6 tab-separated fields "
                              "(name, pattern, words, weight, languages, source)")
        name, pattern, targets, weight, languages, source = fields
        try:
            re.compile(pattern)
            value = float(weight)
        except (re.error, ValueError) as exc:
            raise ConfigError(f"marks.tsv line {number}: {exc}") from None
        # a Latin or digit mark is a whole word ("kkk" not inside "kkkbox")
        (words if name[0].isascii() else runs).append(_group(len(marks), pattern))
        marks.append(Mark(name, tuple(targets.split()), value, tuple(languages.split()),
                          source))
    # every character of the other marks' patterns: a superset of where one can start
    chars = sorted({ch for group in runs for ch in group if not ch.isascii()})
    return _Table(tuple(marks), re.compile("|".join(words), re.IGNORECASE),
                  re.compile("|".join(runs)), re.compile(f"[{re.escape(''.join(chars))}]"))


def find_marks(text: str) -> tuple[list[tuple[str, Mark]], str]:
    """The marks in ``text`` as (the text matched, its mark), and ``text`` without them
    (each replaced by a space). Bounded: at most :data:`MARKS_PER_LINE` are read (the rest
    are still taken out), and a word is matched on its first :data:`WORD_CHARS` characters
    (a 10,000-letter ``jajaja…`` costs no more than a short one); the first
    :data:`WORDS_CHECKED` words are tried."""
    table = load_marks()
    found: list[tuple[str, Mark]] = []

    def mark(match: re.Match[str] | None, shown: str) -> bool:
        if match is None or match.lastgroup is None:
            return False
        if len(found) < MARKS_PER_LINE:
            found.append((shown, table.marks[int(match.lastgroup[1:])]))
        return True

    checked = 0

    def word(match: re.Match[str]) -> str:
        nonlocal checked
        checked += 1
        if checked % PIECE_TOKENS == 0:
            checkpoint()  # a long line is searched in pieces (streamer.pieces)
        if checked > WORDS_CHECKED:
            return match.group()
        token = match.group()[:WORD_CHARS]
        return " " if mark(table.words.fullmatch(token), token) else match.group()

    rest = _WORDS.sub(word, text)
    pieces: list[str] = []
    at = 0
    for start in table.starts.finditer(rest):
        if start.start() < at:
            continue
        found_run = table.runs.match(rest, start.start())
        if found_run is None:
            continue
        mark(found_run, found_run.group()[:WORD_CHARS])
        pieces += [rest[at : found_run.start()], " "]
        at = found_run.end()
    pieces.append(rest[at:])
    return found, "".join(pieces)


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
