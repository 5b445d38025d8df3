"""Japanese lines and the learned sentence reader (issue 23): the reader, trained on the
Japanese chat lines of streamer/meaning/data/reader_chat_ja_train.tsv too, is fused with the
tables' reading of a Japanese line as it is with the English reader's, and reads a line
whose emotion is in the situation (no word the tables hold) on its own."""

from __future__ import annotations

import json
from typing import Any

import pytest

from streamer.cli import main
from streamer.meaning.reader import READER_LABELS, shipped_reader
from streamer.meaning.sentences import CALM_GAIN
from streamer.pipeline import LINE_WORD, Pipeline
from streamer.vocab import EMOTIONS

#: Situations without a word of the affect tables (none of them a training line).
SITUATIONS = [
    ("fear", "うしろに何かいるって！"),
    ("fear", "その押し入れ開けないで"),
    ("fear", "足音がどんどん近づいてくる"),
    ("anger", "荒らしまた来た、いい加減にしろよ"),
    ("anger", "人の配信でネタバレすんな"),
    ("sadness", "推しの卒業配信、最後まで見れない"),
    ("surprise", "え、今の一発で当てたの！？"),
]

#: Calm lines: greetings, stream logistics, questions.
CALM = ["こんばんは", "初見です", "今日は何のゲームですか？", "次の配信いつ？",
        "マイク何使ってる？", "おつかれさまでした", "セーブした？"]


def _au(capsys: pytest.CaptureFixture[str], line: str) -> dict[str, Any]:
    assert main(["au", "--json", line]) == 0
    record: dict[str, Any] = json.loads(capsys.readouterr().out)
    return record


def _top(scores: dict[str, float]) -> str:
    return max(scores, key=lambda label: scores[label])


@pytest.mark.parametrize(("label", "line"), SITUATIONS)
def test_a_japanese_situation_reads_as_its_emotion_through_kansei_au(
        capsys: pytest.CaptureFixture[str], label: str, line: str) -> None:
    record = _au(capsys, line)
    assert _top(record["em"]) == label, record["words"]
    reader = record["reader"]  # the sentence reader's part is shown, as for English lines
    assert set(reader["model"]) == set(READER_LABELS)
    assert _top(reader["model"]) == label
    assert record["gain"] > CALM_GAIN  # shown, not calm


def test_a_line_only_the_reader_reads_says_so(pipeline: Pipeline) -> None:
    line = "その押し入れ開けないで"
    assert pipeline.read(line).empty  # the tables hold none of its words
    expression = pipeline.analyse(line)
    assert expression.words == (LINE_WORD,)
    assert expression.reader["lexicon"] == dict.fromkeys(EMOTIONS, 0.0)
    assert max(expression.correlations, key=lambda e: expression.correlations[e]) == "fear"


def test_a_table_reading_is_fused_with_the_reader(pipeline: Pipeline) -> None:
    expression = pipeline.analyse("このホラーゲーム怖すぎる")
    assert expression.words == ("怖すぎる (afraid)",)
    assert expression.reader["model"]["fear"] > 0.5
    assert max(expression.correlations, key=lambda e: expression.correlations[e]) == "fear"


@pytest.mark.parametrize("line", CALM)
def test_calm_japanese_lines_stay_calm(pipeline: Pipeline, line: str) -> None:
    expression = pipeline.analyse(line)
    assert expression.empty or expression.gain <= CALM_GAIN, (expression.words,
                                                              expression.reader)


def test_the_reader_reads_japanese_typed_in_either_width() -> None:
    reader = shipped_reader()
    assert reader.read("ｺﾜｲｺﾜｲ！！").scores == reader.read("コワイコワイ!!").scores
    assert reader.read("後ろ！").top == "fear"


def test_paper_mode_reads_japanese_as_before(paper_pipeline: Pipeline) -> None:
    # the paper's method reads English words only (a line's "!?" at most): no Japanese
    # table, no sentence reader
    for _, line in SITUATIONS:
        expression = paper_pipeline.analyse(line)
        assert "reader" not in expression.to_dict()
        assert all(word.startswith("?!") for word in expression.words), expression.words


def test_a_language_without_the_reader_is_not_fused(pipeline: Pipeline) -> None:
    expression = pipeline.analyse("estoy muy feliz hoy")  # Spanish: the lexicon alone
    assert expression.words and not expression.reader


def test_a_line_of_faces_alone_is_read_by_the_tables(pipeline: Pipeline) -> None:
    from streamer.text.japanese import faces_only

    assert faces_only("( ﾟ∀ﾟ)") and faces_only("ヽ(´▽`)ノ ！") and faces_only("(≧▽≦) (´；ω；｀)")
    assert not faces_only("so happy ( ﾟ∀ﾟ)") and not faces_only("怖い (´；ω；｀)")
    assert not faces_only("hello") and not faces_only("")
    # the reader knows faces only by their characters (( ﾟ∀ﾟ) shares ﾟ with Σ(ﾟДﾟ)): the
    # table's reading of the face is the line's
    face = pipeline.analyse("( ﾟ∀ﾟ)")
    assert not face.reader and max(face.correlations, key=face.correlations.__getitem__) == (
        "happiness")
    assert pipeline.analyse("so happy ( ﾟ∀ﾟ)").reader  # words beside it: fused as before


def test_a_face_the_tables_do_not_know_is_not_read_by_the_reader_either(
        pipeline: Pipeline) -> None:
    # a face alone, of no part the face table holds: no reading, and no "(the line as a
    # whole)" word standing for a reading the face does not show
    line = "(ﾟ∇ﾟ)"
    assert pipeline.read(line).empty
    face = pipeline.analyse(line)
    assert face.words == () and not face.reader and face.gain == 0.0
