"""Evaluation metrics, lexicon parsing and the ``kansei evaluate`` command."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import cv2
import pytest

from streamer.errors import InputError, LexiconError
from streamer.meaning.evaluate import (
    CHANCE_RANK,
    UNSCORED,
    confusion_image,
    evaluate_model,
    format_report,
    score_lexicon,
)
from streamer.meaning.lexicon import bundled_lexicon, parse_lexicon, read_lexicon
from streamer.meaning.term import Term
from streamer.vocab import EMOTIONS


class TableModel:
    """A complete (tiny) EmotionModel: each known word has a fixed correlation vector."""

    name = "table"
    vocabulary_digest = None

    def __init__(self, table: Mapping[str, Sequence[float]]) -> None:
        self._table = {w: dict(zip(EMOTIONS, v, strict=True)) for w, v in table.items()}

    def lemmatize(self, token: str) -> str | None:
        token = token.lower()
        if token in self._table:
            return token
        if token.endswith("s") and token[:-1] in self._table:
            return token[:-1]
        return None

    def correlations(self, terms: Sequence[Term]) -> Mapping[str, float]:
        if not terms:
            raise InputError("no terms")
        out = dict.fromkeys(EMOTIONS, 0.0)
        for term in terms:
            for name, value in self._table[term.lemma].items():
                out[name] += term.weight * value
        return out


#                 happiness surprise fear anger disgust sadness
TABLE = {
    "glee": (0.9, 0.1, 0.0, 0.0, 0.0, 0.0),  # happiness -> happiness
    "gasp": (0.2, 0.5, 0.6, 0.0, 0.0, 0.0),  # surprise  -> fear (rank 2)
    "dread": (0.0, 0.0, 0.8, 0.1, 0.0, 0.3),  # fear -> fear
    "fury": (0.0, 0.0, 0.0, 0.4, 0.4, 0.1),  # anger: tie with disgust, anger first -> hit
    "yuck": (0.0, 0.0, 0.0, 0.5, 0.4, 0.0),  # disgust -> anger (rank 2)
    "blank": (0.3, 0.3, 0.3, 0.3, 0.3, 0.3),  # all equal -> unscored
}

LEXICON_TEXT = """\
# hand-made: 7 words, one the model does not know
glee\tjoy
gasp\tsurprise
dread\tfear

fury\tanger
yuck\tdisgust
blank\tsadness
weeps\tsadness
"""


def test_metrics_match_hand_computation() -> None:
    lexicon = parse_lexicon(LEXICON_TEXT.replace("weeps", "nope"), "hand")
    ev = evaluate_model(TableModel(TABLE), lexicon)
    assert ev.n == 7
    assert ev.n_scored == 5  # blank (all equal) and nope (unknown) are unscored
    assert ev.coverage == pytest.approx(5 / 7)
    assert ev.top1_scored == pytest.approx(3 / 5)  # glee, dread, fury
    assert ev.top1_all == pytest.approx(3 / 7)
    # recall over all: happiness 1, surprise 0, fear 1, anger 1, disgust 0, sadness 0/2
    assert ev.balanced_all == pytest.approx(3 / 6)
    # over scored: sadness has no scored word, so five classes count
    assert ev.balanced_scored == pytest.approx(3 / 5)
    # ranks: glee 1, gasp 2, dread 1, fury 1, yuck 2
    assert ev.mean_rank_scored == pytest.approx(7 / 5)
    assert ev.mean_rank_all == pytest.approx((7 + 2 * CHANCE_RANK) / 7)
    assert ev.confusion["surprise"]["fear"] == 1
    assert ev.confusion["disgust"]["anger"] == 1
    assert ev.confusion["sadness"][UNSCORED] == 2
    assert ev.recall_all["sadness"] == 0.0
    assert ev.support == {"happiness": 1, "surprise": 1, "fear": 1, "anger": 1,
                          "disgust": 1, "sadness": 2}


def test_lemmatize_is_used() -> None:
    lexicon = parse_lexicon("glees\thappiness\n", "x")
    (result,) = score_lexicon(TableModel(TABLE), lexicon)
    assert result.headword == "glee"
    assert result.predicted == "happiness" and result.rank == 1


def test_parse_aliases_comments_duplicates() -> None:
    lexicon = parse_lexicon("# c\n\nJoy\tjoy\nsad\tSADNESS\nsad\tsadness\nx\tangry\textra\n")
    assert [(e.word, e.emotion) for e in lexicon.entries] == [
        ("joy", "happiness"), ("sad", "sadness"), ("x", "anger")
    ]
    assert lexicon.counts()["happiness"] == 1


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("ok\tfear\nbroken line\n", ":2: expected 'word<TAB>emotion'"),
        ("ok\tfear\nword\tboredom\n", ":2: unknown emotion 'boredom'"),
        ("\tfear\n", ":1: empty word"),
        ("w\tfear\nw\tanger\n", ":2: 'w' labelled anger here but fear earlier"),
        ("# only a comment\n\n", "no 'word<TAB>emotion' lines"),
    ],
)
def test_parse_errors_name_the_line(text: str, message: str) -> None:
    with pytest.raises(LexiconError, match=message.replace("(", r"\(")):
        parse_lexicon(text, "f.tsv")


def test_bom_and_crlf_are_accepted() -> None:
    lexicon = parse_lexicon("\ufeffglee\tjoy\r\ndread\tfear\r\n")
    assert lexicon.words == ("glee", "dread")


def test_read_errors(tmp_path: Path) -> None:
    with pytest.raises(LexiconError, match="no such lexicon"):
        read_lexicon(tmp_path / "missing.tsv")
    bad = tmp_path / "bad.tsv"
    bad.write_bytes(b"caf\xe9\tjoy\n")
    with pytest.raises(LexiconError, match="not UTF-8"):
        read_lexicon(bad)


def test_bundled_splits_are_disjoint_and_labelled() -> None:
    splits = {name: bundled_lexicon(name) for name in ("train", "dev", "test")}
    words = {name: set(lex.words) for name, lex in splits.items()}
    assert not words["train"] & words["test"]
    assert not words["train"] & words["dev"]
    assert not words["dev"] & words["test"]
    for lex in splits.values():
        assert len(lex) > 100
        assert all(count > 0 for count in lex.counts().values())


def test_report_and_picture() -> None:
    ev = evaluate_model(TableModel(TABLE), parse_lexicon(LEXICON_TEXT, "hand"))
    text = format_report(ev)
    assert "top-1 accuracy" in text and "confusion" in text
    image = confusion_image(ev)
    assert image.ndim == 3 and image.shape[2] == 3
    # the diagonal cell of a perfectly recalled class is tinted, not white
    assert (image < 250).any()
    ok, png = cv2.imencode(".png", image)
    assert ok and len(png) > 1000
