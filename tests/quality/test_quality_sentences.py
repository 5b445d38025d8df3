"""Chat-line evaluation: the file format, the figures' definitions and the CLI (the dev sets'
floors are in test_quality_floors.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from streamer.cli import main
from streamer.errors import LexiconError
from streamer.meaning.sentences import (
    CALM,
    LineReading,
    evaluate_lines,
    looks_like_sentences,
    parse_sentences,
    summarise_lines,
)
from streamer.vocab import EMOTIONS


def reading(top: str, gain: float) -> LineReading:
    return LineReading({e: (0.5 if e == top else 0.1) for e in EMOTIONS}, gain)


def test_parse_labels_aliases_neutral_and_errors() -> None:
    lines = parse_sentences("# c\nJoy\thi there\nneutral\twhat game is this?\n\n")
    assert [(x.label, x.text) for x in lines] == [
        ("happiness", "hi there"), ("neutral", "what game is this?"),
    ]
    with pytest.raises(LexiconError, match=":1: unknown label 'bored'"):
        parse_sentences("bored\tmeh")
    with pytest.raises(LexiconError, match=":2: expected 'label<TAB>text'"):
        parse_sentences("sad\tso sad\nno tab")
    with pytest.raises(LexiconError, match="no 'label<TAB>text' lines"):
        parse_sentences("# only a comment\n")
    assert looks_like_sentences("sad\tso sad\nneutral\thi")
    assert not looks_like_sentences("cheerful\thappiness\n")
    assert not looks_like_sentences("joy\thappiness\n")  # a word that is a label's alias
    # the first entry decides: a later bad label is the parser's to report
    assert looks_like_sentences("# c\nsurprise\tWAIT WHAT\nsuprise\tno way\n")
    assert not looks_like_sentences("cheerful\thappiness\nsad\tso sad\n")


def test_figures_follow_their_definitions() -> None:
    text = (
        "happiness\ta\nhappiness\tb\nsurprise\tc\nneutral\td\nneutral\te\n"
    )
    answers = {
        "a": reading("happiness", 0.9),  # hit, visible
        "b": reading("happiness", 0.3),  # hit, not visible (shown though: 0.3 > calm)
        "c": reading("fear", 0.8),  # miss
        "d": reading("anger", 0.1),  # calm
        "e": None,  # nothing known: calm
    }
    result = summarise_lines(evaluate_lines(parse_sentences(text), answers.__getitem__))
    assert result.top1 == pytest.approx(2 / 3)
    assert result.balanced == pytest.approx((1.0 + 0.0) / 2)
    assert result.neutral_calm == 1.0
    assert result.visible == pytest.approx(1 / 3)
    assert result.shown_accuracy == pytest.approx(4 / 5)
    assert result.confusion["surprise"]["fear"] == 1
    assert result.confusion["neutral"][CALM] == 2


def test_cli_evaluates_a_sentence_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "chat.tsv"
    path.write_text("happiness\tKEKW\nsadness\tSadge\nneutral\t!uptime\nneutral\thello chat\n")
    assert main(["evaluate", str(path), "--json", "--misses"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["kind"] == "sentences" and out["n"] == 4 and out["n_neutral"] == 2
    assert out["top1"] == 1.0 and out["neutral_calm"] == 1.0
    assert [line["shown"] for line in out["lines"]] == ["happiness", "sadness", "neutral",
                                                       "neutral"]
    assert main(["evaluate", str(path)]) == 0
    assert "neutral calm" in capsys.readouterr().out


def test_cli_names_a_bad_label_and_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "chat.tsv"
    path.write_text("# chat\nsurprise\tWAIT WHAT\nsuprise\tno way\nneutral\thi\n")
    assert main(["evaluate", str(path)]) != 0
    err = capsys.readouterr().err
    assert f"{path}:3: unknown label 'suprise'" in err
    assert "lexicon" not in err.replace("LexiconError", "")
