"""Realistic chat lines through B's text pipeline into the default model, end to end."""

from __future__ import annotations

import pytest

from streamer.meaning.model import EmotionModel
from streamer.pipeline import Pipeline
from streamer.vocab import EMOTIONS


@pytest.fixture(scope="module")
def chat(default_model: EmotionModel) -> Pipeline:
    return Pipeline(default_model)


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


def test_plain_line_correlates_low(chat: Pipeline) -> None:
    plain = chat.analyse("the table is in the kitchen").correlations
    clear = chat.analyse("that was terrifying").correlations
    assert max(plain.values()) < 0.5 * max(clear.values())
