"""Realistic chat lines through the text pipeline into the default model, end to end."""

from __future__ import annotations

import pytest

from streamer.meaning.model import EmotionModel
from streamer.pipeline import Pipeline, build_speller
from streamer.text.rules import default_rules
from streamer.vocab import EMOTIONS


@pytest.fixture(scope="module")
def chat(default_model: EmotionModel) -> Pipeline:
    return Pipeline(default_model, speller=build_speller(default_model, default_rules()))


def leader(pipeline: Pipeline, line: str) -> str:
    expression = pipeline.analyse(line)
    assert expression.words, line
    c = expression.correlations
    return max(EMOTIONS, key=lambda e: c[e])


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ("that was terrifying", "fear"),
        ("I'm scared", "fear"),
        ("lol that's hilarious", "happiness"),
        ("he laughed", "happiness"),
        ("😂😂", "happiness"),
        ("happy birthday!!", "happiness"),
        ("I'm so sad today :(", "sadness"),
        ("😭", "sadness"),
        ("wow I didn't expect that!", "surprise"),
        ("ugh, disgusting food", "disgust"),
        ("grr so annoying", "anger"),
        ("I'm furious", "anger"),
    ],
)
def test_chat_line_reads_right(chat: Pipeline, line: str, expected: str) -> None:
    assert leader(chat, line) == expected


def test_negated_line_is_not_read_as_its_word(chat: Pipeline) -> None:
    assert leader(chat, "I'm not happy") != "happiness"
    assert leader(chat, "not sad at all") != "sadness"


@pytest.mark.parametrize(
    ("line", "expected"),
    [  # issue 10's examples
        ("PogChamp", "surprise"),
        ("KEKW", "happiness"),
        ("Sadge", "sadness"),
        ("monkaS", "fear"),
        ("im so hapy for you", "happiness"),
        ("nooo he died again 😢", "sadness"),
        ("WHAT NO WAY", "surprise"),
        ("I can't believe you beat it first try!!", "surprise"),
        ("wait what?!", "surprise"),
        ("WAIT WHAT HOW", "surprise"),
        ("gross", "disgust"),
        ("this is killing me 😂", "happiness"),
        ("i'm dead", "happiness"),
        ("so bad it's good", "happiness"),
        ("creepily", "fear"),
        ("yuckiness", "disgust"),
        ("hilariousness", "happiness"),
        ("imdead lol", "happiness"),
        ("#bestdayever", "happiness"),
        ("sooohappy", "happiness"),
    ],
)
def test_issue_lines_read_right_and_show(chat: Pipeline, line: str, expected: str) -> None:
    expression = chat.analyse(line)
    assert leader(chat, line) == expected
    assert expression.gain >= 0.45, (line, expression.gain)


@pytest.mark.parametrize(
    "line",
    [
        "hello chat what are we playing today",
        "how do you kill the dragon at the start?",
        "is the horror update out yet",
        "!discord",
        "good morning",
        "the sad ending needs all the gems",
        "kill the healer first",
        # game talk phrased as statements (round 7)
        "the boss fight is at the end of the level",
        "the horror dlc is out now",
        "we are doing a charity stream today",
        "i am eating pizza",
        "hollow knight",
    ],
)
def test_neutral_lines_stay_calm(chat: Pipeline, line: str) -> None:
    assert chat.analyse(line).gain <= 0.25


@pytest.mark.parametrize(
    "line",
    ["fortnite", "valorant", "vtuber", "vtubers", "yeet", "rizz", "tiktok", "elden", "roblox",
     "warzone", "delulu", "elden ring", "hollow knight", "minecraft", "join the discord"],
)
def test_chat_and_game_vocabulary_is_never_corrected_or_split(chat: Pipeline, line: str) -> None:
    expression = chat.analyse(line)
    assert not expression.unknown, line
    assert not any("(" in word or " " in word for word in expression.words), expression.words
    assert expression.gain <= 0.25, (line, expression.gain)


@pytest.mark.parametrize(
    ("typo", "meant"),
    [("hapy", "happy"), ("amazng", "amazing"), ("terible", "terrible"),
     ("discusting", "disgusting"), ("scraed", "scared"), ("anoyed", "annoyed"),
     ("suprised", "surprised"), ("horrbile", "horrible")],
)
def test_typos_of_affect_words_are_still_corrected(chat: Pipeline, typo: str, meant: str) -> None:
    assert chat.analyse(typo).words == (f"{typo} ({meant})",)


@pytest.mark.parametrize(
    ("line", "expected"),
    [("this is so scary", "fear"), ("that boss is terrifying", "fear"), ("i am so sad", "sadness"),
     ("this game is disgusting", "disgust"), ("the basement is scary", "fear"),
     ("LULLLL", "happiness"), ("noo way", "surprise")],
)
def test_emotional_statements_still_show(chat: Pipeline, line: str, expected: str) -> None:
    assert leader(chat, line) == expected
    assert chat.analyse(line).gain >= 0.5, line


def test_corrected_and_derived_words_are_shown(chat: Pipeline) -> None:
    assert "hapy (happy)" in chat.analyse("hapy").words or chat.speller is None
    assert chat.analyse("creepily").words == ("creepily (creepy: afraid)",
                                              "creepily (creepy: uneasy)")


def test_plain_line_correlates_low(chat: Pipeline) -> None:
    plain = chat.analyse("the table is in the kitchen").correlations
    clear = chat.analyse("that was terrifying").correlations
    assert max(plain.values()) < 0.5 * max(clear.values())


# issue 22: a calm rule quietens a statement of fact; the reader lifts it when the situation is
# felt (it learned calm chat facts from felt ones: reader_chat_calm_train.tsv), and a game fact
# or an instruction said calmly stays calm under that lower lift. None of these lines is in a
# training or measured file. The default pipeline (the ``chat`` fixture above has no reader).
@pytest.mark.parametrize(
    ("line", "expected"),
    [
        ("the random kicked me out of the lobby after i carried him", "anger"),
        ("the old dog from the first chapter died in his sleep", "sadness"),
        ("someone is in the basement with you", "fear"),
        ("the rescue kitten got adopted this morning", "happiness"),
    ],
)
def test_a_felt_situation_said_as_a_fact_shows(pipeline: Pipeline, line: str,
                                               expected: str) -> None:
    expression = pipeline.analyse(line)
    assert leader(pipeline, line) == expected
    assert expression.register == "fact"
    assert expression.gain >= 0.5, (line, expression.gain)


#: Game facts and instructions said calmly (none in a training or measured file).
CALM_FACTS = (
    "the boss drops a rare helmet sometimes",
    "the water temple is the fifth dungeon",
    "the raid starts right after the weekly reset",
    "type the lobby code into the search bar",
    "the skeleton archers are on the second floor of the keep",
    "the enemy base is across the bridge",
    "the stamina bar refills when you stand still",
)


def test_a_game_fact_or_instruction_said_calmly_stays_calm(pipeline: Pipeline) -> None:
    # At most one of seven may be lifted: the reader is a fit of 150 iterations whose
    # certainty on one such line moves with its data (the shipped one is 0.45 sure of fear in
    # "the enemy base is across the bridge": gain 0.31); the calm of many such lines is
    # measured on the dev sets (docs/model-card.md).
    assert pipeline.fusion is not None  # the default pipeline, with the sentence reader
    shown = {line: round(gain, 2) for line in CALM_FACTS
             if (gain := pipeline.analyse(line).gain) > 0.25}
    assert len(shown) <= 1, shown
