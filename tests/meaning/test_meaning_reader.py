"""The learned sentence reader, its fusion with the lexicon, and GoEmotions evaluation."""

from __future__ import annotations

import json
import sys
import zlib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest

from streamer.cli import main
from streamer.errors import ConfigError, LexiconError
from streamer.meaning.fusion import DEFAULT_FUSION, Fusion, FusionParams, shipped_fusion
from streamer.meaning.reader import (
    BUCKETS,
    COMMENT_FLOOR,
    GATE_FEATURES,
    LONG_SHARE,
    READER_LABELS,
    SentenceReader,
    comment_features,
    line_features,
    reader_from_arrays,
    shipped_reader,
)
from streamer.meaning.sentences import (
    f1_scores,
    looks_like_goemotions,
    parse_goemotions,
)
from streamer.pipeline import Pipeline, fusion_for
from streamer.vocab import EMOTIONS


def _bucket(feature: str) -> int:
    return zlib.crc32(feature.encode()) & (BUCKETS - 1)


def test_features_are_hashed_words_bigrams_and_character_ngrams() -> None:
    counts = line_features("Sooooo scary")
    # runs folded to two letters, lower case; a word, its bigrams, its padded n-grams
    assert counts[_bucket("wsoo")] >= 1
    assert counts[_bucket("wscary")] >= 1
    assert counts[_bucket("bsoo scary")] >= 1
    assert counts[_bucket("b<s> soo")] >= 1
    assert counts[_bucket("bscary </s>")] >= 1
    assert counts[_bucket("c sc")] >= 1
    assert _bucket("wsooooo") not in counts
    assert line_features("") == {}


def test_non_ascii_words_are_hashed_by_characters_not_bytes() -> None:
    counts = line_features("café")
    assert counts[_bucket("cfé ")] == 1 and counts[_bucket("ccafé")] == 1
    assert _bucket("cé") not in counts  # what slicing the UTF-8 bytes would give


def test_the_word_cache_is_bounded_and_reads_as_uncached() -> None:
    from streamer.meaning import reader as module

    module._cached_token.cache_clear()
    first = line_features("so scared so scared of the dark")
    info = module._cached_token.cache_info()
    assert info.maxsize == module.TOKEN_CACHE and info.currsize == 5  # one entry a word
    assert line_features("so scared so scared of the dark") == first
    long_word = "antidisestablishmentarianism"  # longer than a word worth remembering
    assert line_features(long_word)[_bucket("w" + long_word)] == 1
    assert module._cached_token.cache_info().currsize == 5
    for n in range(module.TOKEN_CACHE + 100):
        line_features(f"word{n}")
    assert module._cached_token.cache_info().currsize == module.TOKEN_CACHE


def _one_hot_reader(feature: str, label: str, strength: float = 40.0) -> SentenceReader:
    weights = np.zeros((BUCKETS, len(READER_LABELS)), np.float16)
    weights[_bucket(feature), READER_LABELS.index(label)] = strength
    return SentenceReader(weights, np.zeros(len(READER_LABELS), np.float32),
                          np.ones(BUCKETS, np.float16))


def test_a_reader_scores_its_features() -> None:
    reader = _one_hot_reader("wdoor", "fear")
    assert reader.read("the door").top == "fear"
    assert sum(reader.read("the door").scores.values()) == pytest.approx(1.0)
    flat = reader.read("the table")
    assert flat.scores["fear"] == pytest.approx(1 / 7)


def test_wrong_shapes_say_how_to_rebuild() -> None:
    with pytest.raises(ConfigError, match="kansei train"):
        SentenceReader(np.zeros((3, 7)), np.zeros(7), np.zeros(3))
    good = _one_hot_reader("wdoor", "fear")
    arrays = {"weights": good.weights, "bias": good.bias, "idf": good.idf}
    with pytest.raises(ConfigError, match=r"part of the long-line reader.*kansei train"):
        reader_from_arrays({**arrays, "long_weights": good.weights})
    with pytest.raises(ConfigError, match=r"part of the long-line reader.*kansei train"):
        reader_from_arrays({**arrays, "long_weights": good.weights, "long_bias": good.bias})
    gate = {"gate_weights": good.idf, "comment_gate": np.zeros(len(GATE_FEATURES) + 1)}
    reader_from_arrays({**arrays, "long_weights": good.weights, "long_bias": good.bias, **gate})
    with pytest.raises(ConfigError, match="kansei train"):
        reader_from_arrays({**arrays, "long_weights": np.zeros((3, 7)), "long_bias": good.bias,
                            **gate})
    with pytest.raises(ConfigError, match="kansei train"):
        reader_from_arrays({**arrays, "long_weights": good.weights, "long_bias": good.bias,
                            **gate, "comment_gate": np.zeros(3)})


def _gated(main: SentenceReader, other: SentenceReader, feature: str,
           logit: float = 300.0) -> SentenceReader:
    # ``other`` as the long-line reader, and a comment gate sure of a line with ``feature``
    # (its hashed weight; TF-IDF values are L2-normalised, so a line of one feature gets it
    # whole) and sure of the others being chat
    gate_weights = np.zeros(BUCKETS, np.float16)
    gate_weights[_bucket(feature)] = logit
    gate = np.zeros(len(GATE_FEATURES) + 1)
    gate[-1] = -10.0
    return SentenceReader(main.weights, main.bias, main.idf, other.weights, other.bias,
                          gate_weights, gate)


def test_a_comment_is_read_partly_by_the_long_line_reader_as_the_gate_grades_it() -> None:
    # issue 22, steps 10 and 14: a line the comment gate calls a comment mixes in the reader
    # fitted on GoEmotions alone, by LONG_SHARE x its grade; a chat line is the main reader's
    main = _one_hot_reader("wdoor", "neutral", 8.0)
    other = _one_hot_reader("wdoor", "fear", 8.0)
    both = _gated(main, other, "wreddit")
    chat, comment = "the door", "reddit"
    assert both.comment(chat) == 0.0 and both.comment(comment) == pytest.approx(1.0)
    assert list(both.logits(chat)) == list(main.logits(chat))
    assert both.read(chat).comment == 0.0 and both.read(chat).top == "neutral"
    # a grade between 0 and 1: the gate's probability halfway from COMMENT_FLOOR to 1
    halfway = (1.0 + COMMENT_FLOOR) / 2.0
    # "the door reddit": three words and their bigrams, "reddit" one of some 30 features
    index = line_features("the door reddit")
    values = np.asarray([1.0 + np.log(c) for c in index.values()])
    weight = float(values[list(index).index(_bucket("wreddit"))] / np.sqrt(values @ values))
    target = np.log(halfway / (1.0 - halfway))
    partial = _gated(main, other, "wreddit", float(np.float16((target + 10.0) / weight)))
    grade = partial.comment("the door reddit")
    assert 0.3 < grade < 0.7
    share = np.float32(LONG_SHARE * grade)
    mixed = ((np.float32(1) - share) * main.logits("the door reddit")
             + share * other.logits("the door reddit"))
    assert partial.logits("the door reddit") == pytest.approx(mixed, rel=1e-6)
    assert partial.read("the door reddit").comment == grade


def test_the_shipped_gate_tells_a_short_comment_from_a_chat_line() -> None:
    # issue 22, step 14: the 16-word rule read these comments as chat; the gate reads them as
    # comments, and chat as chat though typed with a capital and a full stop
    reader = shipped_reader()
    comments = ["Sorry for your loss, he sounds like a great guy.",
                "Wow, that is a really good point.",
                "I honestly don't understand why people keep defending this."]
    chat = ["lmao chat is wild today", "that boss fight was insane",
            "That boss fight was insane.", "Who else is here from the raid?", "gg ez",
            "このボス強すぎる"]
    assert all(len(line.split()) < 16 for line in comments)
    assert all(reader.comment(line) > 0.5 for line in comments)
    assert all(reader.comment(line) == 0.0 for line in chat)
    assert comment_features("Wow, that is a really good point.") == pytest.approx(
        (np.log(8.0), 7 / 16, 2 / 9, 0.0))  # seven words, a comma and a full stop


LEXICON = {"happiness": 0.5, "surprise": 0.0, "fear": 0.0, "anger": 0.0, "disgust": 0.0,
           "sadness": 0.0}


def test_fusion_adds_what_the_reader_is_sure_of_and_keeps_the_lexicon() -> None:
    fusion = Fusion(_one_hot_reader("wdoor", "fear"), FusionParams(1.0, 1.0, 0.15, 0.5))
    sure = fusion.fuse("open the door", LEXICON)
    assert sure.model["fear"] > 0.9
    assert sure.fused["fear"] == pytest.approx(sure.model["fear"] - 0.15)
    assert sure.fused["happiness"] == pytest.approx(0.5 * (1 - 0.5 * sure.model["neutral"]))
    unsure = fusion.fuse("the table", LEXICON)  # the reader's flat answer adds nothing
    assert unsure.fused["fear"] == 0.0
    assert unsure.fused["happiness"] == pytest.approx(0.5 * (1 - 0.5 / 7))


def test_a_neutral_reading_damps_the_lexicon() -> None:
    fusion = Fusion(_one_hot_reader("wgame", "neutral"), FusionParams(1.0, 1.0, 0.15, 0.5))
    trace = fusion.fuse("what game", LEXICON)
    assert trace.model["neutral"] > 0.9
    assert trace.fused["happiness"] < 0.5 * 0.6


def test_the_adjust_hook_changes_the_probabilities_fused() -> None:
    seen: list[tuple[str, Mapping[str, float]]] = []

    def adjust(text: str, scores: Mapping[str, float]) -> Mapping[str, float]:
        seen.append((text, dict(scores)))
        return {**scores, "surprise": 1.0, "fear": 0.0}

    fusion = Fusion(_one_hot_reader("wdoor", "fear")).with_adjust(adjust)
    trace = fusion.fuse("the door", LEXICON)
    assert seen and seen[0][0] == "the door" and seen[0][1]["fear"] > 0.5
    assert trace.fused["surprise"] > trace.fused["fear"] == 0.0
    assert trace.to_dict()["adjusted"] is True


def test_the_shipped_reader_reads_situations() -> None:
    reader = shipped_reader()
    assert reader.read("don't open that door, something is behind it").top == "fear"
    assert reader.read("nobody asked for your opinion, leave").top == "anger"
    assert reader.read("what game is this").top == "neutral"


def test_the_default_pipeline_shows_what_each_reader_contributed(pipeline: Pipeline) -> None:
    record = pipeline.analyse("something is following you in the dark, turn around").to_dict()
    reader = record["reader"]
    assert set(reader) == {"lexicon", "model", "rules", "fused", "strength"}
    assert set(reader["model"]) == set(READER_LABELS)
    assert set(reader["fused"]) == set(EMOTIONS)
    # the rules call it a calm statement of fact; the reader sees the threat and lifts it
    assert reader["rules"] == ["register: fact", "strength: 0.20"]
    assert reader["model"]["fear"] > 0.5
    assert max(record["correlations"], key=record["correlations"].get) == "fear"
    assert record["strength"] > 0.2 and record["gain"] > 0.5
    json.dumps(record)


def test_the_pipeline_passes_the_reader_through_an_adjustment(pipeline: Pipeline) -> None:
    def to_sadness(text: str, scores: Mapping[str, float]) -> Mapping[str, float]:
        return dict.fromkeys(READER_LABELS, 0.0) | {"sadness": 1.0}

    line = "don't open that door"
    adjusted = pipeline.with_adjust(to_sadness).analyse(line)
    assert max(adjusted.correlations, key=lambda e: adjusted.correlations[e]) == "sadness"
    assert pipeline.analyse(line).reader["model"]["sadness"] < 0.5  # the original is kept


def test_paper_mode_reads_words_as_before(paper_pipeline: Pipeline) -> None:
    assert fusion_for("paper") is None
    assert fusion_for("default") is shipped_fusion()
    line = "i am so happy and a little scared"
    expression = paper_pipeline.analyse(line)
    reading = paper_pipeline.read(line)
    assert "reader" not in expression.to_dict()
    assert dict(expression.correlations) == pytest.approx(
        dict(paper_pipeline.model.correlations(reading.terms)))


GOEMOTIONS = (
    "I am so happy for you\t3\teaaa1\n"
    "This is terrifying\t2\teaaa2\n"
    "Two labels here\t3,6\teaaa3\n"
    "what time is it\t4\teaaa4\n"
)


def test_goemotions_files_are_told_and_read_single_label() -> None:
    assert looks_like_goemotions(GOEMOTIONS)
    assert not looks_like_goemotions("fear\tdon't go in there\n")
    lines = parse_goemotions(GOEMOTIONS)
    assert [(x.label, x.text) for x in lines] == [
        ("happiness", "I am so happy for you"), ("fear", "This is terrifying"),
        ("neutral", "what time is it")]
    with pytest.raises(LexiconError, match=":2: expected"):
        parse_goemotions("ok\t1\tid\nbroken line\n")
    with pytest.raises(LexiconError, match="not an Ekman emotion"):
        parse_goemotions(GOEMOTIONS, classes=("admiration",))


def test_f1_is_per_class() -> None:
    f1 = f1_scores(["fear", "fear", "neutral"], ["fear", "neutral", "neutral"],
                   ("fear", "neutral"))
    assert f1 == {"fear": pytest.approx(2 / 3), "neutral": pytest.approx(2 / 3)}


def test_evaluate_reads_a_goemotions_file_with_macro_f1(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "dev.tsv"
    path.write_text(GOEMOTIONS, encoding="utf-8")
    assert main(["evaluate", "--goemotions", str(path), "--json", "--no-spelling"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["n"] == 3
    assert set(figures["f1"]) == {*EMOTIONS, "neutral"}
    assert 0.0 <= figures["macro_f1"] <= 1.0
    assert main(["evaluate", str(path), "--no-spelling"]) == 0  # told by its columns
    assert "macro-F1" in capsys.readouterr().out
    import gzip

    packed = tmp_path / "dev.tsv.gz"
    packed.write_bytes(gzip.compress(GOEMOTIONS.encode()))
    assert main(["evaluate", "--goemotions", str(packed), "--json", "--no-spelling"]) == 0
    assert json.loads(capsys.readouterr().out)["n"] == 3
    packed.write_bytes(b"not gzip")
    assert main(["evaluate", "--goemotions", str(packed), "--no-spelling"]) == 1
    assert "dev.tsv.gz: cannot read" in capsys.readouterr().err


def test_training_needs_no_scikit_learn_and_learns_its_lines(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from streamer.meaning.reader import reader_from_arrays
    from streamer.meaning.train import Example, train_arrays

    monkeypatch.setitem(sys.modules, "sklearn", None)
    lines = [Example("so scared of the dark", "fear"), Example("i love this", "happiness"),
             Example("what game is this", "neutral"), Example("go away now", "anger")]
    reader = reader_from_arrays(train_arrays(lines * 3, max_iter=60))
    assert [reader.read(e.text).top for e in lines] == [e.label for e in lines]


def test_a_clear_lexicon_reading_is_kept_and_a_sure_situation_lifts_the_calm_rules() -> None:
    fusion = Fusion(_one_hot_reader("wdoor", "fear"))
    clear = dict(LEXICON, happiness=0.7)  # an emote or a clear word: not damped
    trace = fusion.fuse("what game", clear, strength=1.0)
    assert trace.fused["happiness"] == pytest.approx(0.7)
    assert trace.strength == pytest.approx(1.0)
    calm = fusion.fuse("don't open the door", LEXICON, strength=0.2, calmed=True)
    assert calm.model["fear"] > 0.9
    assert calm.strength > 0.5  # an "instruction" the reader reads as a threat
    soft = fusion.fuse("slightly open the door", LEXICON, strength=0.5)  # softened, no calm
    damping = DEFAULT_FUSION.strength_damping
    assert soft.strength == pytest.approx(0.5 * (1 - damping * soft.model["neutral"]))
    flat = fusion.fuse("the table", LEXICON, strength=0.2, calmed=True)  # the reader unsure
    assert flat.strength == pytest.approx(0.2 * (1 - damping / 7))


def test_a_comment_the_reader_is_sure_of_shows_though_the_rules_calm_it() -> None:
    # issue 22, steps 10 and 14: a comment's question or statement shows when the reader is
    # sure of an emotion (GoEmotions' questions mostly carry one), lifted by the gate's grade;
    # a chat line keeps the rules' calm factor
    sure_reader = _one_hot_reader("wdoor", "fear", 100.0)
    fusion = Fusion(_gated(sure_reader, sure_reader, "wreddit"))
    chat, comment = "the door?", "the door reddit?"
    k = DEFAULT_FUSION
    calm_chat = fusion.fuse(chat, LEXICON, strength=0.2)
    calm_comment = fusion.fuse(comment, LEXICON, strength=0.2)
    assert calm_chat.strength == pytest.approx(0.2 * (1 - calm_chat.model["neutral"]))
    assert fusion.reader.comment(comment) == pytest.approx(1.0)
    sure = max(calm_comment.model[e] for e in EMOTIONS)
    assert sure > 0.9
    assert calm_comment.strength == pytest.approx(
        min(2.0, k.long_lift * (sure - k.long_lift_floor) / (1 - k.long_lift_floor)))
    assert calm_comment.strength > 1.0
    unsure = fusion.fuse("the table reddit?", LEXICON, strength=0.2)
    assert unsure.strength < 0.2  # the reader flat: no lift, comment or not
    off = Fusion(fusion.reader, FusionParams(long_lift=0.0)).fuse(comment, LEXICON,
                                                                 strength=0.2)
    assert off.strength < 0.2


def test_an_expression_with_its_reader_survives_a_process_worker(pipeline: Pipeline) -> None:
    import pickle

    expression = pipeline.analyse("don't open that door")
    back = pickle.loads(pickle.dumps(expression))
    assert back.to_dict() == expression.to_dict()
    assert back.reader["model"] == expression.reader["model"]


def test_a_question_is_not_lifted_by_the_reader(pipeline: Pipeline) -> None:
    # GoEmotions' Ekman surprise includes curiosity: the reader alone finds this surprised
    expression = pipeline.analyse("what game is this?")
    assert expression.register == "question"
    assert expression.gain <= 0.25
