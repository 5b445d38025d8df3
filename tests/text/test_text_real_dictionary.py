"""Text rules against the real dictionary (WordNet via the paper model's lemmatiser)."""

from __future__ import annotations

import pytest

from streamer.meaning.model import EmotionModel
from streamer.meaning.term import Term
from streamer.text.analysis import TextAnalyzer
from streamer.text.rules import default_rules


@pytest.fixture(scope="module")
def analyzer(paper_model: EmotionModel) -> TextAnalyzer:
    return TextAnalyzer(paper_model.lemmatize)


def test_every_word_our_tables_expand_to_is_in_the_dictionary(paper_model: EmotionModel) -> None:
    rules = default_rules()
    expansions = {w for s in rules.slang.values() for w in s.words}
    expansions |= {w for words in rules.emoticons.values() for w in words}
    expansions |= {w for words in rules.emoji_overrides.values() for w in words}
    missing = sorted(w for w in expansions if paper_model.lemmatize(w) is None)
    assert missing == []


def test_stop_words_do_not_hide_emotion_words(paper_model: EmotionModel) -> None:
    emotion_words = {"happy", "sad", "fear", "angry", "like", "love", "hate", "good", "bad"}
    assert not emotion_words & default_rules().stopwords


def test_realistic_chat_lines(analyzer: TextAnalyzer) -> None:
    r = analyzer.analyse("sooo happyyy 😂")
    assert r.words == ("happy", "joy", "laugh") and r.unknown == ()
    assert r.strength > 1.0

    r = analyzer.analyse("that was TERRIFYING!!!")
    assert len(r.words) == 1 and r.words[0].startswith("terrif")
    assert r.strength == 2.0

    r = analyzer.analyse("not happy at all")
    assert r.words == ("not happy (unhappy)",) and r.terms == (Term("unhappy", 1.0),)
    r = analyzer.analyse("i don't like mondays")
    assert r.words[0] == "not like (dislike)"

    r = analyzer.analyse("lol i'm so sad")
    weights = {t.lemma: t.weight for t in r.terms}
    assert weights["sad"] == 1.5
    assert sum(w for lemma, w in weights.items() if lemma != "sad") == pytest.approx(0.5)

    r = analyzer.analyse("omg the ending made me cry :'( ugh")
    assert "cry" in r.words
    assert {"ending", "end"} & set(r.words)
    assert {"surprise", "annoyed"} <= set(r.words)  # omg, ugh
    assert r.unknown == ()


def test_unknown_words_with_real_dictionary(analyzer: TextAnalyzer) -> None:
    r = analyzer.analyse("xyzzy qwrt")
    assert r.empty and r.unknown == ("xyzzy", "qwrt")


#: The face emoji most used in chat; each must say something the model can score.
CHAT_EMOJI = (
    "😀😃😄😁😆😅🤣😂🙂🙃😉😊😇🥰😍🤩😘😋😜🤪🤗🤭🤔😐😏😒🙄😬😌😔😴🤢🤮🤯🥳😎😕😟🙁"
    "😮😲😳🥺😨😰😢😭😱😞😩😫😤😡😠🤬💀💩💔💕💯🙏👏🔥🎉👍👎❤️"
)


def test_common_chat_emoji_all_carry_known_words(analyzer: TextAnalyzer) -> None:
    silent = []
    for glyph in CHAT_EMOJI:
        if glyph == "\ufe0f":  # the variation selector that follows ❤
            continue
        result = analyzer.analyse(glyph)
        if result.empty or result.unknown:
            silent.append((glyph, result.words, result.unknown))
    assert silent == []
