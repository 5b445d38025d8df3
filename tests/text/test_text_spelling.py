"""Typo tolerance (symspellpy over its bundled frequency list): what is and is not corrected."""

from __future__ import annotations

import pytest

from streamer.text.spelling import Speller

KNOWN = {"happy", "surprised", "terrified", "disgusting", "hay", "hap", "sad", "said", "cringe"}


@pytest.fixture(scope="module")
def speller() -> Speller:
    return Speller(KNOWN.__contains__, affect={"happy", "surprised", "terrified", "disgusting"})


def test_typos_of_known_words_are_corrected(speller: Speller) -> None:
    assert speller.correct("hapy") == "happy"  # affect word preferred over hay / hap
    assert speller.correct("suprised") == "surprised"
    assert speller.correct("terrifed") == "terrified"
    assert speller.correct("disgustng") == "disgusting"
    assert speller.correct("HAPY") == "happy"


def test_real_words_short_words_and_emote_like_tokens_are_left_alone(speller: Speller) -> None:
    assert speller.correct("kew") is None  # too short, and a real word
    assert speller.correct("creepily") is None  # in the frequency list: a real word
    assert speller.is_real("creepily")
    assert speller.correct("sadd") in (None, *KNOWN)  # only words the model knows
    assert speller.correct("monkaHmm") is None  # inner capitals: a channel emote
    assert speller.correct("hap1y") is None  # digits
    assert speller.correct("zzzzqqqq") is None  # nothing near


def test_affect_words_win_ties_of_distance() -> None:
    words = [("hay", 1000), ("happy", 10)]
    plain = Speller({"hay", "happy"}.__contains__, words=words)
    preferred = Speller({"hay", "happy"}.__contains__, affect={"happy"}, words=words)
    assert plain.correct("hapy") == "hay"
    assert preferred.correct("hapy") == "happy"


def test_words_run_together_are_split_into_known_parts() -> None:
    known = {"best", "day", "ever", "stand", "nervous", "wreck", "cow"}
    speller = Speller(known.__contains__, glue={"cant", "it"})
    assert speller.segment("bestdayever") == (("best", "day", "ever"), pytest.approx(
        speller.segment("bestdayever")[1]))  # type: ignore[index]
    assert speller.segment("cantstandit")[0] == ("cant", "stand", "it")  # type: ignore[index]
    assert speller.segment("nervouswreck")[0] == ("nervous", "wreck")  # type: ignore[index]
    assert speller.segment("xqcow") is None  # "xq" is no word
    assert speller.segment("nervous") is None  # a real word is never split
    assert speller.segment("BestDayEver") is None  # capitals: CamelCase is the tokenizer's
    assert speller.segment("best2day") is None


def test_the_fallbacks_are_bounded_per_line(speller: Speller) -> None:
    from streamer.text.analysis import FALLBACKS_PER_LINE, TextAnalyzer

    analyzer = TextAnalyzer({"happy": "happy"}.get, speller=speller)
    assert analyzer.analyse("hapy").words == ("hapy (happy)",)
    junk = " ".join(f"qx{i}zz" for i in range(FALLBACKS_PER_LINE + 1))
    late = analyzer.analyse(f"{junk} hapy")
    assert late.words == () and "hapy" in late.unknown  # past the budget: only reported


def test_emote_like_words_are_not_split(speller: Speller) -> None:
    from streamer.text.analysis import TextAnalyzer

    known = {"best": "best", "day": "day", "ever": "ever"}
    analyzer = TextAnalyzer(known.get, speller=Speller(known.__contains__))
    assert analyzer.analyse("bestdayever").words == (
        "bestdayever (best)", "bestdayever (day)", "bestdayever (ever)")
    assert analyzer.analyse("bestDayEver").unknown == ("bestdayever",)  # inner capitals


def test_distance_two_is_allowed_from_eight_letters_only() -> None:
    known = {"nervous", "horrible", "fortunate"}
    speller = Speller(known.__contains__, affect=known,
                      words=[("nervous", 10), ("horrible", 10), ("fortunate", 10)])
    assert speller.correct("nervus") == "nervous"  # distance 1
    assert speller.correct("nrvus") is None  # distance 2, five letters: a name as likely
    assert speller.correct("horibel") is None  # distance 2, seven letters
    assert speller.correct("horriblle") == "horrible"  # distance 1
    assert speller.correct("horibble") == "horrible"  # distance 2, eight letters
