"""Which writing system a line is in, for the languages Kansei Face has no lexicon for.

A line whose letters are mostly (:data:`MAJORITY`) of one script in :data:`SCRIPTS` is in a
language the text step cannot read: the pipeline reads it as nothing (a calm face) and says
so (``language: ko, no lexicon``) instead of guessing from the few Latin words or emoji in
it. This is script identification only — Latin-script languages (Spanish, Indonesian, ...)
are not told apart here and go through the English reader; kana/kanji lines go to the
Japanese one (:mod:`streamer.text.japanese`).
"""

from __future__ import annotations

from typing import Final

__all__ = ["CHINESE_ONLY", "MAJORITY", "SCRIPTS", "looks_chinese", "unread_language"]

#: (first, last code point, what a line in it is called). A script used by one language is
#: named by its ISO 639-1 code; one used by many by the script's name.
SCRIPTS: Final[tuple[tuple[int, int, str], ...]] = (
    (0xAC00, 0xD7A3, "ko"),          # Hangul syllables
    (0x0E00, 0x0E7F, "th"),          # Thai
    (0x0590, 0x05FF, "he"),          # Hebrew
    (0x0370, 0x03FF, "el"),          # Greek
    (0x0400, 0x052F, "Cyrillic"),    # Russian, Ukrainian, ...
    (0x0600, 0x06FF, "Arabic"),      # Arabic, Persian, Urdu
    (0x0900, 0x097F, "Devanagari"),  # Hindi, Marathi, ...
    (0x0980, 0x09FF, "Bengali"),
    (0x0B80, 0x0BFF, "ta"),          # Tamil
)
#: Characters of Chinese that Japanese does not write: particles and pronouns (你 这 吗 呢
#: 们 么 很 啊 吧 嘛 呀 哦) and simplified forms whose Japanese form differs (开 開, 爱 愛,
#: 气 気, 说 説, 时 時, 对 対, 为 為, 过 過, 还 還, 个 個, 戏 戯, 发 発, 现 現, 样 様, 让 譲, 欢 歓,
#: 乐 楽, 难 難, 觉 覚, 怀 懐, 伤 傷, 惊 驚, 吓 嚇). A kana-less line with one is Chinese.
CHINESE_ONLY: Final = frozenset("你这吗呢们么很啊吧嘛呀哦"
                                "开爱气说时对为过还个戏发现样让欢乐难觉怀伤惊吓")
#: Share of a line's letters in one script for the line to count as in that language.
MAJORITY: Final = 0.5
#: Lines are judged on their first this many letters (bounded work for long text).
_LETTERS: Final = 200


def unread_language(text: str) -> str | None:
    """The language (or script) of ``text`` when it is one Kansei Face has no lexicon for."""
    if text.isascii():
        return None
    counts: dict[str, int] = {}
    letters = 0
    for ch in text:
        if not ch.isalpha():
            continue
        letters += 1
        code = ord(ch)
        for first, last, name in SCRIPTS:
            if first <= code <= last:
                counts[name] = counts.get(name, 0) + 1
                break
        if letters >= _LETTERS:
            break
    if not counts:
        return None
    name, count = max(counts.items(), key=lambda item: item[1])
    return name if count >= 2 and count >= MAJORITY * letters else None


def looks_chinese(text: str) -> bool:
    """A line of hanzi without kana that holds a character only Chinese writes
    (:data:`CHINESE_ONLY`): Chinese, which the Japanese reader must not be trusted with."""
    head = text[: _LETTERS * 2]
    if any("\u3041" <= ch <= "\u30ff" for ch in head):
        return False
    return any(ch in CHINESE_ONLY for ch in head)
