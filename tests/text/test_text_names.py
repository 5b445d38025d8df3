"""The names table (games, platforms, streaming and internet words): known, no emotion."""

from __future__ import annotations

from pathlib import Path

import pytest

from streamer.errors import ConfigError
from streamer.text.analysis import TextAnalyzer
from streamer.text.names import NAMES_PATH, read_names
from streamer.text.rules import default_rules
from streamer.text.spelling import Speller

# a dictionary that, like WordNet, knows "discord", "kick", "raid" and "dead"
LEXICON = {w: w for w in ("love", "scary", "discord", "kick", "raid", "dead", "join", "ring",
                          "happy", "fortunate", "valiant", "tuber", "meet", "rob", "war",
                          "zone", "hollow", "knight")}


def read(text: str, speller: Speller | None = None) -> tuple[tuple[str, ...], tuple[str, ...]]:
    found = TextAnalyzer(LEXICON.get, speller=speller).analyse(text)
    return found.words, found.unknown


def test_the_shipped_table_lists_a_few_hundred_names_of_every_kind() -> None:
    names = read_names()
    total = len(names.tokens) + len(names.phrases)
    assert total >= 300
    for word in ("fortnite", "valorant", "roblox", "warzone", "minecraft", "tiktok", "youtube",
                 "obs", "vtuber", "vod", "emote", "yeet", "rizz", "delulu", "elden"):
        assert word in names.tokens, word
    assert ("elden", "ring") in names.phrases and ("dead", "by", "daylight") in names.phrases
    assert names.tokens["discord"] and not names.tokens["kick"]  # override vs not


def test_names_are_known_and_neutral_and_never_unknown() -> None:
    assert read("fortnite") == ((), ())
    assert read("i love fortnite") == (("love",), ())
    assert read("vtubers") == ((), ())  # a plural "s"
    assert read("FORTNITEEE") == ((), ())  # case and elongation as for any word
    assert read("dead by daylight is scary") == (("scary",), ())  # a phrase, before its words
    assert read("hollow knight") == ((), ())


def test_a_name_beats_the_dictionary_only_where_its_section_overrides() -> None:
    assert read("join the discord") == (("join",), ())
    assert read("kick") == (("kick",), ())  # an ordinary word, read as such
    assert read("the raid") == ((), ())  # the dictionary's "raid"; chat means Twitch's


def test_the_speller_never_corrects_or_splits_a_name() -> None:
    rules = default_rules()
    words = [("fortunate", 900), ("valiant", 800), ("tuber", 700), ("meet", 950), ("rob", 990),
             ("war", 990), ("zone", 980), ("elder", 900), ("ritz", 500)]
    real = Speller(LEXICON.__contains__, words=words,
                   real=lambda w: rules.names.lookup(w, in_dictionary=False))
    blind = Speller(LEXICON.__contains__, words=words)
    assert blind.correct("vtuber") == "tuber"  # what happened without the table
    for name in ("fortnite", "valorant", "vtuber", "vtubers", "yeet", "roblox", "warzone"):
        assert real.correct(name) is None, name
        assert real.segment(name) is None, name
        assert real.is_real(name)
    assert read("vtuber", real) == ((), ())


def test_a_malformed_table_names_the_file_and_section(tmp_path: Path) -> None:
    bad = tmp_path / "names.toml"
    bad.write_text('[games]\nwords = ["ok", 3]\n')
    with pytest.raises(ConfigError, match=r"names.toml \[games\] words"):
        read_names(bad)
    bad.write_text('[games]\nwords = ["ok"]\noverride = "yes"\n')
    with pytest.raises(ConfigError, match="override: expected true or false"):
        read_names(bad)
    bad.write_text('[games]\nwords = ["ok"]\ncolour = 1\n')
    with pytest.raises(ConfigError, match="unknown field"):
        read_names(bad)
    assert NAMES_PATH.is_file()


def test_elongated_emotes_and_folded_phrases_read_as_chat() -> None:
    lexicon = {w: w for w in ("lull", "laugh", "amused", "hilarious", "sad", "sorrow", "way",
                              "amazed", "astonished", "dismay", "fight")}
    analyzer = TextAnalyzer(lexicon.get)
    laugh = analyzer.analyse("LUL").words
    assert analyzer.analyse("LULL").words == laugh  # capitals: the emote, not "lull"
    assert analyzer.analyse("LULLLL").words == laugh  # chat items first among elongations
    assert analyzer.analyse("lulll").words == laugh
    assert analyzer.analyse("a lull in the fight").words == ("lull", "fight")
    assert analyzer.analyse("Sadgee").words == analyzer.analyse("Sadge").words
    assert analyzer.analyse("noo way").words == analyzer.analyse("no way").words


def test_derived_and_split_words_show_what_they_were_read_as() -> None:
    lexicon = {w: w for w in ("afraid", "uneasy", "best", "day", "ever")}
    speller = Speller(lexicon.__contains__, words=[("best", 9), ("day", 8), ("ever", 7)])
    analyzer = TextAnalyzer(lexicon.get, speller=speller)
    assert analyzer.analyse("creepily").words == ("creepily (creepy: afraid)",
                                                  "creepily (creepy: uneasy)")
    assert analyzer.analyse("bestdayever").words == (
        "bestdayever (best)", "bestdayever (day)", "bestdayever (ever)")
