"""Lines in a language without a lexicon (streamer/text/scripts.py): told by their script,
read as nothing (a calm face) and said why, never a misfire from a stray word or emoji."""

from __future__ import annotations

import pytest

from streamer.cli import main
from streamer.pipeline import Pipeline
from streamer.text.scripts import unread_language


@pytest.mark.parametrize(
    ("text", "language"),
    [("정말 무서워", "ko"), ("진짜 웃겨 lol", "ko"), ("это ужасно", "Cyrillic"),
     ("ขำมาก", "th"), ("هذا مخيف", "Arabic"), ("Τι έγινε", "el"), ("so happy", None),
     ("jajaja qué miedo", None), ("かわいい", None), ("lol 정말 so funny haha", None),
     ("😭😭", None), ("", None), ("정", None)],
)
def test_the_script_names_the_language(text: str, language: str | None) -> None:
    assert unread_language(text) == language


@pytest.mark.parametrize("line", ["정말 무서워 😭", "это ужасно!!", "ขำมาก"])
def test_a_line_without_lexicon_is_calm_and_says_why(pipeline: Pipeline, line: str) -> None:
    expression = pipeline.analyse(line)
    assert expression.gain == 0.0 and not expression.words
    assert expression.register == "language"
    assert expression.to_dict()["language"] == expression.language != ""


def test_a_read_line_has_no_language_note(pipeline: Pipeline) -> None:
    assert pipeline.analyse("so happy").to_dict()["language"] == ""
    assert pipeline.analyse("かわいい").language == ""


def test_kansei_au_says_language_no_lexicon(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["au", "정말 무서워"]) != 0
    err = capsys.readouterr().err
    assert "language: ko, no lexicon" in err and len(err.strip().splitlines()) == 1
