"""Tokeniser rules: words, apostrophes, hashtags, mentions, URLs, emoji, emoticons, breaks."""

from __future__ import annotations

from streamer.text.rules import default_rules
from streamer.text.tokens import Token, TokenKind, tokenize


def _toks(text: str) -> list[tuple[str, str, int]]:
    return [(t.kind, t.text, t.count) for t in tokenize(text, default_rules())]


def _words(text: str) -> list[str]:
    return [t.text for t in tokenize(text, default_rules()) if t.kind == TokenKind.WORD]


def test_words_keep_inner_apostrophes_and_hyphens() -> None:
    assert _words("I don't think it's well-known") == ["I", "don't", "think", "it's", "well-known"]
    # typographic apostrophe is normalised
    assert _words("don’t") == ["don't"]


def test_mentions_urls_and_numbers_are_dropped_hashtags_split() -> None:
    assert _words("@bob look https://x.com/a?b=1 at 42 #SoHappy #blessed") == [
        "look",
        "at",
        "So",
        "Happy",
        "blessed",
    ]


def test_punctuation_breaks_and_exclamations_are_counted() -> None:
    toks = _toks("wow!!! really?! fine.")
    assert toks == [
        (TokenKind.WORD, "wow", 0),
        (TokenKind.BREAK, "!!!", 3),
        (TokenKind.WORD, "really", 0),
        (TokenKind.BREAK, "?!", 1),
        (TokenKind.WORD, "fine", 0),
        (TokenKind.BREAK, ".", 0),
    ]


def test_emoji_become_their_cldr_names_without_skin_tone() -> None:
    toks = tokenize("nice 😂👍🏽", default_rules())
    assert toks[1:] == [
        Token(TokenKind.EMOJI, "face_with_tears_of_joy"),
        Token(TokenKind.EMOJI, "thumbs_up"),
    ]


def test_emoticons_stand_alone_and_repeat() -> None:
    assert _toks("ok :))) <3 XD") == [
        (TokenKind.WORD, "ok", 0),
        (TokenKind.EMOTICON, ":)", 2),
        (TokenKind.EMOTICON, "<3", 0),
        (TokenKind.EMOTICON, "XD", 0),
    ]
    # inside a word or URL-ish text it is not an emoticon
    assert TokenKind.EMOTICON not in {k for k, _, _ in _toks("PhD: done")}


def test_full_width_letters_read_as_ascii() -> None:
    assert _words("ｈａｐｐｙ") == ["happy"]


def test_private_use_fences_in_input_cannot_forge_emoji() -> None:
    assert _toks("\ue000skull\ue001") == [(TokenKind.WORD, "skull", 0)]
