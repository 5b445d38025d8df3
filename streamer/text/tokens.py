"""Splitting a chat line into tokens: words, emoji, emoticons, breaks.

Rules (in this order, the first that matches at a position wins):

* emoji -> one ``emoji`` token holding its CLDR name (``emoji.demojize``), skin tones removed;
* URLs and ``@mentions`` -> dropped (they name things, not feelings);
* ``#hashtags`` -> their words, CamelCase split (``#SoHappy`` -> ``So``, ``Happy``);
* emoticons from ``emoticons.toml``, standing alone, case-sensitive, mouth repeatable
  (``:)))``);
* words: Unicode letters/digits with inner apostrophes or hyphens (``don't``, ``well-known``);
  apostrophes are normalised to ``'``; pure numbers are dropped;
* ``!`` runs -> a ``break`` token carrying the number of ``!`` (shouting);
* other sentence punctuation (``. , ; : ? … ( ) [ ] { } / — –`` and newlines) -> ``break``;
* anything else (quotes, ``*``, ``&`` ...) is skipped without ending a phrase.

Text is NFKC-normalised after emoji are taken out, so full-width letters read as ASCII.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass
from enum import StrEnum
from functools import lru_cache
from typing import Final

import emoji

from streamer.pieces import PIECE_TOKENS, checkpoint
from streamer.text.memo import CACHED_CHARS
from streamer.text.rules import TextRules

__all__ = ["Token", "TokenKind", "demojize", "tokenize", "warm"]


class TokenKind(StrEnum):
    WORD = "word"
    EMOJI = "emoji"
    EMOTICON = "emoticon"
    BREAK = "break"


@dataclass(frozen=True, slots=True)
class Token:
    kind: TokenKind
    text: str
    #: "!" count for breaks; mouth repeats for emoticons.
    count: int = 0


# Private-use code points fence the emoji names demojize writes into the text.
_OPEN, _CLOSE = "\ue000", "\ue001"
_SKIN_TONE = re.compile(r"_(?:medium-light|medium-dark|light|medium|dark)_skin_tone")
_CAMEL = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+")
_APOSTROPHES = str.maketrans({"\u2019": "'", "\u2018": "'", "\u02bc": "'", "`": "'"})


@lru_cache(maxsize=8)
def _scanner(rules: TextRules) -> tuple[re.Pattern[str], tuple[str, ...]]:
    """The token regex for ``rules`` and its emoticons, longest first."""
    faces = tuple(sorted(rules.emoticons, key=len, reverse=True))
    emoticon = "|".join(f"{re.escape(f)}(?:{re.escape(f[-1])})*" for f in faces)
    pattern = re.compile(
        rf"{_OPEN}(?P<emoji>[^{_CLOSE}]*){_CLOSE}"
        r"|(?P<url>(?:https?://|www\.)\S+)"
        r"|(?P<mention>@\w+)"
        r"|#(?P<hashtag>\w+)"
        rf"|(?<!\S)(?P<emoticon>{emoticon})(?=[\s.,;!?]|$)"
        r"|(?P<word>[^\W_]+(?:['\-][^\W_]+)*)"
        r"|(?P<bang>[!?]*![!?¡]*)"
        r"|(?P<punct>[.,;:?…()\[\]{}/—–\n]+)"
    )
    return pattern, faces


_SPACES = re.compile(r"(\s+)")
#: Pieces between spaces whose emoji names are remembered: at most this many, of at most
#: :data:`CACHED_CHARS` characters (chat repeats its emoji and emotes).
PIECE_CACHE: Final = 4096


def _demojize_piece(piece: str) -> str:
    return emoji.demojize(piece, delimiters=(f" {_OPEN}", f"{_CLOSE} "))


_demojized = lru_cache(maxsize=PIECE_CACHE)(_demojize_piece)


def demojize(text: str) -> str:
    """``emoji.demojize`` of ``text`` with this module's delimiters, a piece between spaces
    at a time: no emoji holds a space, so each piece reads as it does in the whole text,
    and an ASCII piece (no emoji has only ASCII characters) is left as it is. The package
    walks a text character by character in Python; a chat line's pieces repeat."""
    return "".join(
        piece if piece.isascii()
        else _demojized(piece) if len(piece) <= CACHED_CHARS
        else _demojize_piece(piece)
        for piece in _SPACES.split(text)
    )


def warm() -> None:
    """Build the emoji package's search tree now (~10 ms, on its first emoji otherwise),
    so that the first line with an emoji or other non-ASCII text does not pay for it."""
    _demojize_piece("\U0001f642")


def _prepare(text: str) -> str:
    text = text.replace(_OPEN, " ").replace(_CLOSE, " ")
    if not text.isascii():
        text = demojize(text)
        text = unicodedata.normalize("NFKC", text)
    return text.translate(_APOSTROPHES)


def tokenize(text: str, rules: TextRules) -> list[Token]:
    """Split ``text`` into :class:`Token` s (see the module docstring for the rules)."""
    pattern, faces = _scanner(rules)
    out: list[Token] = []
    for n, m in enumerate(pattern.finditer(_prepare(text))):
        if n % PIECE_TOKENS == 0:
            checkpoint()
        kind = m.lastgroup
        if kind == "word":
            word = m.group()
            if any(ch.isalpha() for ch in word):
                out.append(Token(TokenKind.WORD, word))
        elif kind == "emoji":
            out.append(Token(TokenKind.EMOJI, _SKIN_TONE.sub("", m.group("emoji"))))
        elif kind == "emoticon":
            face = m.group()
            base = next(f for f in faces if face.startswith(f))
            out.append(Token(TokenKind.EMOTICON, base, count=len(face) - len(base)))
        elif kind == "hashtag":
            out.extend(Token(TokenKind.WORD, w) for w in _CAMEL.findall(m.group("hashtag"))
                       if any(ch.isalpha() for ch in w))
        elif kind == "bang":
            out.append(Token(TokenKind.BREAK, m.group(), count=m.group().count("!")))
        elif kind == "punct":
            out.append(Token(TokenKind.BREAK, m.group()))
        # url / mention: dropped on purpose
    return out
