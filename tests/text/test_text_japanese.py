"""Japanese lines (streamer/text/japanese.py): per-rule tables through the real segmenter
(fugashi + unidic-lite) into the default model."""

from __future__ import annotations

import pytest

from streamer.pipeline import Pipeline
from streamer.text.japanese import (
    CHARS_PER_RUN,
    RUNS_PER_LINE,
    fold,
    is_japanese,
    kaomoji,
    load_kaomoji,
    load_mlask,
    load_slang,
)
from streamer.vocab import EMOTIONS


def top(pipeline: Pipeline, line: str) -> str:
    expression = pipeline.analyse(line)
    assert expression.words, line
    c = expression.correlations
    return max(EMOTIONS, key=lambda e: c[e])


@pytest.mark.parametrize(
    ("text", "japanese"),
    [("かわいい", True), ("草", True), ("ｶﾜｲｲ", True), ("ｗｗｗ", True), ("www", True),
     ("888888", True), ("so happy", False), ("wow", False), ("8", False), ("jajaja", False),
     ("😭😭", False)],
)
def test_japanese_lines_are_told_apart(text: str, japanese: bool) -> None:
    assert is_japanese(text) is japanese


@pytest.mark.parametrize(
    ("typed", "folded"),
    [("ｗｗｗ", "www"), ("ｶﾜｲｲ", "カワイイ"), ("！？", "!?"), ("ＡＢＣ", "ABC"), ("草", "草")],
)
def test_width_and_script_folding(typed: str, folded: str) -> None:
    assert fold(typed) == folded


@pytest.mark.parametrize(
    ("line", "read"),
    [("かわいいーーー", "かわいい (cute)"), ("すごーい", "すごい (amazing)"),
     ("かわいいいいい", "かわいい (cute)"), ("こわっ", "こわっ (afraid)"),
     ("ｶﾜｲｲ", "カワイイ (cute)"), ("キターーー", "キタ (excited)")],
)
def test_elongation_is_folded(pipeline: Pipeline, line: str, read: str) -> None:
    assert read in pipeline.analyse(line).words


def test_elongation_strengthens(pipeline: Pipeline) -> None:
    plain = pipeline.read("かわいい")
    long = pipeline.read("かわいいーーー")
    assert long.terms[0].weight > plain.terms[0].weight


@pytest.mark.parametrize(
    ("line", "expected"),
    [("草", "happiness"), ("ｗｗｗ", "happiness"), ("ワロタ", "happiness"),
     ("てぇてぇ", "happiness"), ("尊い", "happiness"), ("888", "happiness"),
     ("ぴえん", "sadness"), ("キター！", "happiness"), ("ファッ！？", "surprise"),
     ("こわ", "fear"), ("きも", "disgust"), ("ムカつく", "anger"), ("えぐい", "surprise"),
     ("やばい！", "surprise"), ("マジ怖い", "fear"), ("なんでやねん", "surprise"),
     ("エモい", "happiness"), ("天才", "happiness"), ("緊張する", "fear"), ("萎える", "sadness"),
     ("泣きたい", "sadness"), ("台パン", "anger")],
)
def test_slang_and_stream_words(pipeline: Pipeline, line: str, expected: str) -> None:
    assert top(pipeline, line) == expected
    assert pipeline.analyse(line).gain >= 0.5, line


@pytest.mark.parametrize("line", ["うぽつ", "おつ", "こんばんは", "初見です", "おはよう",
                                  "こんばんは、初見です"])
def test_greetings_are_known_and_calm(pipeline: Pipeline, line: str) -> None:
    expression = pipeline.analyse(line)
    assert expression.gain <= 0.25
    assert not expression.unknown, expression.unknown


@pytest.mark.parametrize("line",
                         ["今日は何のゲームですか？", "次はいつ配信？", "怖いの苦手ですか？"])
def test_questions_are_calm(pipeline: Pipeline, line: str) -> None:
    assert pipeline.analyse(line).gain <= 0.25, line


def test_negation_negates_where_it_negates(pipeline: Pipeline) -> None:
    scary = pipeline.analyse("怖い")
    assert top(pipeline, "怖い") == "fear"
    not_scary = pipeline.analyse("怖くない")
    assert "怖くない (not afraid)" in not_scary.words
    assert top(pipeline, "怖くない") != "fear"
    assert not_scary.gain < scary.gain
    assert top(pipeline, "楽しくなかった") != "happiness"
    assert any(w.endswith("(not happy)") for w in pipeline.analyse("楽しくなかった").words)


def test_a_confirmation_question_is_not_negated(pipeline: Pipeline) -> None:
    words = pipeline.analyse("やばくない？").words
    assert words and not any("(not " in w for w in words), words
    assert not any("(not " in w for w in pipeline.analyse("なんでやねん").words)


@pytest.mark.parametrize(("line", "expected"),
                         [("えっ！？", "surprise"), ("は？", "surprise"), ("えっ", "surprise")])
def test_surprise_cues(pipeline: Pipeline, line: str, expected: str) -> None:
    assert top(pipeline, line) == expected


def test_mixed_lines_read_both_languages(pipeline: Pipeline) -> None:
    words = pipeline.analyse("草 lol").words
    assert "草 (laugh)" in words and "laugh" in words
    assert top(pipeline, "泣いた😭") == "sadness"


def test_kansei_au_json_shows_the_japanese_words(pipeline: Pipeline) -> None:
    record = pipeline.analyse("怖かった").to_dict()
    assert record["words"] == ["怖かっ (afraid)"]
    assert max(record["em"], key=record["em"].get) == "fear"


def test_tables_load_and_name_their_source() -> None:
    assert len(load_mlask()) > 2900  # 3220 entries, 2989 distinct words
    assert load_mlask()["怖い"] == ("怖",)
    assert load_slang()["草"].words == ("laugh", "amused")


@pytest.mark.parametrize("line",
                         ["怖い" * 5000, "草w" * 5000, "かわいいーー" * 1600, "あ" * 10_000])
def test_a_flood_line_is_read_within_bounds(pipeline: Pipeline, line: str) -> None:
    # CHARS_PER_RUN of one run, RUNS_PER_LINE runs and w runs: the work stays bounded
    words = pipeline.analyse(line).words
    assert len(words) <= 2 * RUNS_PER_LINE * 2
    assert len(pipeline.analyse("怖い" * 5000).words) <= CHARS_PER_RUN // 2


@pytest.mark.parametrize(
    ("line", "expected"),
    [("(´；ω；｀)", "sadness"), ("ヽ(´▽`)ノ", "happiness"), ("(╯°□°)╯︵ ┻━┻", "anger"),
     ("((((；ﾟДﾟ))))", "fear"), ("Σ(ﾟДﾟ)", "surprise"), ("( ﾟ∀ﾟ)", "happiness"),
     ("(＃ﾟДﾟ)", "anger"), ("(≧▽≦)", "happiness"), ("so sad (´；ω；｀)", "sadness")],
)
def test_kaomoji(pipeline: Pipeline, line: str, expected: str) -> None:
    assert top(pipeline, line) == expected


def test_a_bracketed_remark_is_no_face(pipeline: Pipeline) -> None:
    assert kaomoji("(1/3)") == [] and kaomoji("(笑)") == []
    assert pipeline.analyse("(笑)").words == ("笑 (laugh)", "笑 (amused)")
    assert len(load_kaomoji()) > 20 and load_kaomoji()[0][0] == "╬"
    assert any(part == "#" for part, _ in load_kaomoji())


@pytest.mark.parametrize(
    ("line", "expected"),
    [("許せない", "anger"), ("イラつく", "anger"), ("ブチギレ", "anger"),
     ("堪忍袋の緒が切れた", "anger"), ("頭きた", "anger"), ("信じられない", "surprise"),
     ("想定外", "surprise"), ("目を疑った", "surprise"), ("ガクブル", "fear"),
     ("背筋が凍った", "fear"), ("おっかない", "fear"), ("きっしょ", "disgust"),
     ("ドン引き", "disgust"), ("気色悪い", "disgust"), ("ぐろすぎる", "disgust"),
     ("涙腺崩壊", "sadness"), ("立ち直れない", "sadness"), ("ガチャ爆死", "sadness"),
     ("歌うますぎる", "happiness"), ("優勝！", "happiness"), ("神曲", "happiness"),
     ("ひぃぃぃ", "fear"), ("ゾワッとした", "fear"), ("お化け", "fear"), ("うるさい", "anger"),
     ("胸が痛い", "sadness"), ("失恋", "sadness"), ("許せへん", "anger"),
     ("めっちゃええやん", "happiness"), ("ぞっとした", "fear"), ("いい加減にしてくれ", "anger"),
     ("凹んだ", "sadness"), ("許さへん", "anger"), ("よっしゃあああ！", "happiness"),
     ("心が折れた", "sadness"), ("ぐすっ", "sadness"), ("うそーん", "surprise"),
     ("チッ", "anger"), ("ゲェ", "disgust")],
)
def test_net_slang_and_set_phrases(pipeline: Pipeline, line: str, expected: str) -> None:
    # 許せない and 信じられない end in ない: set phrases, not a negation of their stem
    assert top(pipeline, line) == expected, pipeline.analyse(line).words
    assert not any("(not " in w for w in pipeline.analyse(line).words)


def test_an_intensifier_that_is_an_affect_word_is_one_only_before_another(
    pipeline: Pipeline,
) -> None:
    # 大変 alone is an ML-Ask word ("awful"); before one it is "very" (keigo: 大変遺憾です)
    alone = pipeline.read("大変")
    assert alone.words and all(w.startswith("大変 (") for w in alone.words)
    formal = pipeline.analyse("大変遺憾です")
    assert not any(w.startswith("大変 (") for w in formal.words), formal.words
    assert top(pipeline, "大変遺憾です") == "anger"
    plain = pipeline.read("遺憾です")
    assert pipeline.read("大変遺憾です").terms[0].weight > plain.terms[0].weight
    assert top(pipeline, "大変楽しく拝見しております") == "happiness"


def test_a_katakana_entry_reads_in_hiragana_too(pipeline: Pipeline) -> None:
    assert "イラつく" in load_slang() and "いらつく" in load_slang()
    assert top(pipeline, "いらつく") == "anger"
    assert load_slang()["きた"].span_only  # a form the table has is kept as written


def test_a_stressing_small_tsu_and_katakana_for_effect_are_read(pipeline: Pipeline) -> None:
    assert top(pipeline, "きっも") == "disgust"  # きも with a stressing っ
    assert top(pipeline, "ｳｿﾀﾞﾛ") == "surprise"  # うそだろ in half-width katakana
    for line in ("ちょっと待って", "もっと見たい", "ホラーゲーム"):  # real っ, real katakana
        assert not pipeline.read(line).words, line  # (the sentence reader may read them)


@pytest.mark.parametrize(
    ("line", "expected"),
    [("ふざけるな", "ふざける (angry)"), ("ふざけんな", "ふざけん (angry)"),
     ("キレるわ", "キレる (angry)"), ("キレられた", "キレ (angry)"),
     ("おめでと～！", "おめでと (happy)"), ("おめでとー", "おめでと (happy)")],
)
def test_an_ichidan_verb_matches_its_stem_in_every_form(
        pipeline: Pipeline, line: str, expected: str) -> None:
    # the tables list an ichidan verb by its stem (ふざけ, キレ); the segmenter's base form
    # (ふざける) and conjugations (キレる, キレられ) match it; おめでと is おめでとう clipped
    assert expected in pipeline.read(line).words, pipeline.read(line).words


def test_a_drawn_out_small_vowel_is_elongation(pipeline: Pipeline) -> None:
    assert top(pipeline, "おえぇ") == "disgust"
    assert pipeline.read("おえぇ").strength > pipeline.read("おえ").strength
    assert "ひぇ (afraid)" in pipeline.analyse("ひぇ").words  # a word of its own: kept


@pytest.mark.parametrize(
    ("line", "expected"),
    [("kawaii", "happiness"), ("sugoi", "surprise"), ("kowai", "fear"),
     ("kimoi", "disgust"), ("sabishii yo", "sadness"), ("orz", "sadness"),
     ("負けたorz", "sadness"), ("wktk", "happiness"), ("yatta!!", "happiness")],
)
def test_romaji_and_the_japanese_nets_latin_words(pipeline: Pipeline, line: str,
                                                  expected: str) -> None:
    # kawaii was corrected to "hawaii" before it had an entry
    assert top(pipeline, line) == expected, pipeline.analyse(line).words
