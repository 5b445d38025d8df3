"""The other languages of a VTuber's chat (issue 23 item 4): per-line language identification
(streamer/text/language.py, the real py3langid model), laughter/crying/shock marks of any
language (streamer/text/marks.py) and the Spanish, Portuguese and Indonesian readers
(streamer/text/latin.py), through the default model."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import pytest

from streamer.cli import main
from streamer.errors import ConfigError
from streamer.meaning.data import __file__ as data_init
from streamer.pipeline import Pipeline
from streamer.text.language import (
    CONFIRM,
    LANGUAGES,
    MAX_ENGLISH,
    MODEL,
    Identifier,
    load_model,
    words_of,
)
from streamer.text.latin import (
    LEXICON_LANGUAGES,
    WORDS_PER_LINE,
    load_lexicon,
    shared_identifier,
)
from streamer.text.marks import (
    MARKS_PER_LINE,
    WORD_CHARS,
    WORDS_CHECKED,
    find_marks,
    load_marks,
)
from streamer.vocab import EMOTIONS

TABLE = Path(__file__).parent / "data" / "langid_chat.tsv"
DATA = Path(data_init).parent


def _rows(path: Path) -> list[tuple[str, str]]:
    rows = []
    for raw in path.read_text("utf-8").splitlines():
        if raw.strip() and not raw.startswith("#"):
            label, text = raw.split("\t", 1)
            rows.append((label, text))
    return rows


def top(pipeline: Pipeline, line: str) -> str:
    expression = pipeline.analyse(line)
    assert expression.words, line
    c = expression.correlations
    return max(EMOTIONS, key=lambda e: c[e])


# -- identification ----------------------------------------------------------------------


def test_the_chat_table_is_told_apart_and_english_stays_english(pipeline: Pipeline) -> None:
    # Measured (docs/research/languages.md): 91.4 % of the 105 lines, every English one kept.
    identifier = shared_identifier()
    english = pipeline._english_word
    rows = _rows(TABLE)
    got = [(label, text, identifier.identify(text, english)) for label, text in rows]
    right = sum(label == found for label, _, found in got)
    assert right >= 0.9 * len(rows), [g for g in got if g[0] != g[2]]
    assert all(found == "en" for label, _, found in got if label == "en"), got


def test_no_english_chat_dev_line_is_called_another_language(pipeline: Pipeline) -> None:
    identifier = shared_identifier()
    flipped = [text for _, text in _rows(DATA / "chat_dev.tsv")
               if identifier.identify(text, pipeline._english_word) != "en"]
    assert flipped == []


def _latin(text: str) -> bool:
    return all(ord(ch) <= 0x36F or 0x1E00 <= ord(ch) <= 0x206F for ch in text)


def test_the_shipped_model_scores_as_py3langid_on_latin_script_lines(
    pipeline: Pipeline,
) -> None:
    # data/langid_latin.npz is py3langid's model cut to LANGUAGES and to the states Latin
    # text visits (streamer/text/langid_build.py): the same probabilities on such lines, and
    # the same language for every line of the language table and the chat dev sets.
    from py3langid.langid import MODEL_FILE, LanguageIdentifier

    full = LanguageIdentifier.from_model_file(MODEL_FILE, norm_probs=True)
    full.set_languages(list(LANGUAGES))

    def reference(text: str) -> Mapping[str, float]:
        return dict(full.rank(text))

    compact = load_model()
    lines = [text for _, text in _rows(TABLE)]
    for name in ("chat_dev.tsv", "chat_es_dev.tsv", "chat_pt_dev.tsv", "chat_id_dev.tsv"):
        lines += [text for _, text in _rows(DATA / name)]
    latin = [text for text in lines if _latin(text)]
    assert len(latin) > 500
    for text in latin:
        got, want = compact(text), reference(text)
        assert set(got) == set(LANGUAGES)
        assert max(abs(got[lang] - want[lang]) for lang in LANGUAGES) < 1e-5, text
    ours, theirs = Identifier(classifier=compact), Identifier(classifier=reference)
    english = pipeline._english_word
    assert [ours.identify(t, english) for t in lines] == [
        theirs.identify(t, english) for t in lines]


def test_the_shipped_model_is_built_for_these_languages() -> None:
    from importlib import resources

    import numpy as np

    with resources.files("streamer.text.data").joinpath(MODEL).open("rb") as model:
        languages = [str(lang) for lang in np.load(model)["languages"]]
    assert languages == list(LANGUAGES)  # else: python3 -m streamer.text.langid_build


@pytest.mark.parametrize("line", ["gg", "pog", "KEKW", "ok", "hi chat", "LUL LUL LUL",
                                  "W streamer", "jaw dropped", "hello chat", "lmao what",
                                  "no way", "mad", "monkaS", "omg", "", "🙂🙂"])
def test_short_and_emote_lines_stay_english(pipeline: Pipeline, line: str) -> None:
    assert shared_identifier().identify(line, pipeline._english_word) == "en"


def _fixed(scores: Mapping[str, float]) -> Identifier:
    return Identifier(classifier=lambda text: scores)


def test_the_rules_need_words_a_low_english_score_and_a_confirming_word() -> None:
    spanish = {"es": 0.9, "en": 0.05, "pt": 0.05}
    assert _fixed(spanish).identify("que miedo tengo") == "es"
    assert _fixed(spanish).identify("miedo") == "en"  # one word: too short to tell
    assert _fixed(spanish).identify("jaw dropped") == "en"  # no Spanish word in it
    leaning = {"es": 0.8, "en": MAX_ENGLISH + 0.01}
    assert _fixed(leaning).identify("que miedo tengo") == "en"
    # of the candidates, the one with most of its words wins (the model's order otherwise)
    both = {"es": 0.6, "pt": 0.3, "en": 0.0}
    assert _fixed(both).identify("que nojo mano") == "pt"
    assert _fixed({"ms": 0.9, "en": 0.0}).identify("aku takut banget") == "id"


def test_rescue_reads_short_lines_by_their_affect_phrases(pipeline: Pipeline) -> None:
    identifier = shared_identifier()

    def rescue(line: str) -> str:
        words = words_of(line)
        return identifier.rescue(words, [pipeline._english_word(w) for w in words])

    assert rescue("que asco") == "es"
    assert rescue("nojento") == "pt"
    assert rescue("kesel banget") == "id"
    # most words English: the line is English whatever phrase it holds
    assert rescue("this game is so top") == "en"
    assert rescue("legal") == "en"  # an English word


def test_a_line_of_english_words_never_asks_the_model(pipeline: Pipeline) -> None:
    def fail(text: str) -> dict[str, float]:
        raise AssertionError(f"the model was asked about {text!r}")

    identifier = Identifier(classifier=fail)
    assert identifier.identify("that jump scare got me so good", pipeline._english_word) == "en"
    with pytest.raises(AssertionError):
        identifier.identify("que miedo tengo", pipeline._english_word)


def test_the_confirm_tables_hold_no_english_function_or_chat_word(pipeline: Pipeline) -> None:
    rules = pipeline._analyzer.rules
    english = [(lang, w) for lang, words in CONFIRM.items() for w in words
               if w in rules.stopwords or w in rules.slang or w in rules.negators]
    assert english == []
    assert set(CONFIRM) <= set(LANGUAGES)


# -- marks -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "emotion"),
    [("jajaja", "happiness"), ("jsjsjs", "happiness"), ("kkkkkk", "happiness"),
     ("rsrsrs", "happiness"), ("wkwkwk", "happiness"), ("ㅋㅋㅋㅋ", "happiness"),
     ("哈哈哈哈", "happiness"), ("笑死", "happiness"), ("5555", "happiness"),
     ("mdr", "happiness"), ("ptdr", "happiness"), ("ㅠㅠ", "sadness"), ("ㅜㅜㅜ", "sadness"),
     ("呜呜呜", "sadness"), ("huhuhu", "sadness"), ("헐", "surprise"), ("卧槽", "surprise"),
     ("ㄷㄷ", "fear")],
)
def test_marks_read_in_any_line(pipeline: Pipeline, line: str, emotion: str) -> None:
    assert top(pipeline, line) == emotion


@pytest.mark.parametrize("line", ["정말 ㅋㅋㅋ 웃기다", "ㅋㅋㅋ 진짜", "ขำมาก 555",
                                  "哈哈哈 太好笑了", "c'est nul mdr", "das ist ja lustig hihi"])
def test_marks_read_in_languages_without_a_lexicon(pipeline: Pipeline, line: str) -> None:
    assert top(pipeline, line) == "happiness"


@pytest.mark.parametrize("line", ["kkkbox", "5555x", "the number 5555 7", "unmdr", "ok", "jaw"])
def test_marks_are_whole_words(line: str) -> None:
    found, _ = find_marks(line)
    assert not [m for m in found if m[1].name[0].isascii() and m[0] not in line.split()]
    if line in ("kkkbox", "5555x", "unmdr", "ok", "jaw"):
        assert found == []


def test_the_marks_table_has_sources_and_a_bounded_line() -> None:
    table = load_marks()
    assert len(table.marks) >= 25
    assert all(m.source and m.languages and m.words for m in table.marks)
    assert {"es", "pt", "id", "ko", "zh", "fr", "th"} <= {
        lang for m in table.marks for lang in m.languages}
    found, rest = find_marks("jaja " * 2_000)
    # 16 read, the first 256 words taken out, the rest left to the line's reader
    assert len(found) == MARKS_PER_LINE and rest.count("jaja") == 2_000 - WORDS_CHECKED
    found, rest = find_marks("ja" * 5_000)  # one 10,000-letter word: matched on its start
    assert [shown for shown, _ in found] == ["ja" * (WORD_CHARS // 2)] and not rest.strip()
    found, rest = find_marks("哈" * 10_000 + " ㅋㅋ" * 3_000)
    assert len(found) == MARKS_PER_LINE and not rest.strip()


def test_every_mark_and_lexicon_word_is_one_the_model_reads(pipeline: Pipeline) -> None:
    targets = {w for m in load_marks().marks for w in m.words}
    for lang in LEXICON_LANGUAGES:
        targets |= {w for words in load_lexicon(lang).affect.values() for w in words}
    assert [w for w in sorted(targets) if pipeline._lemmatize(w) is None] == []


# -- the readers -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "emotion"),
    [("que miedo", "fear"), ("tengo mucho miedo", "fear"), ("que asco", "disgust"),
     ("estoy muy triste", "sadness"), ("te amo mucho", "happiness"), ("odio este jefe", "anger"),
     ("no manches", "surprise"), ("triisteee", "sadness"), ("jajaja que lindo", "happiness"),
     ("LUL que miedo", "fear"),
     ("to com muito medo", "fear"), ("que nojo", "disgust"), ("que raiva", "anger"),
     ("to chorando", "sadness"), ("que fofa", "happiness"), ("meu deus", "surprise"),
     ("não acredito!!", "surprise"),
     ("takut banget", "fear"), ("jijik banget", "disgust"), ("sedih banget", "sadness"),
     ("kesel banget", "anger"), ("lucu banget", "happiness"), ("ya ampun", "surprise")],
)
def test_spanish_portuguese_indonesian_words(pipeline: Pipeline, line: str, emotion: str) -> None:
    assert top(pipeline, line) == emotion


@pytest.mark.parametrize(
    ("line", "negated"),
    [("no tengo miedo", "tengo miedo"), ("no me gusta nada", "me gusta"),
     ("não to triste", "triste"), ("gak takut", "takut"), ("tidak sedih kok", "sedih"),
     ("nggak takut aku", "takut")],
)
def test_negation_in_each_language(pipeline: Pipeline, line: str, negated: str) -> None:
    words = pipeline.analyse(line).words
    assert words and all(w.startswith(f"{negated} (not ") for w in words), words


def test_set_phrases_with_a_negator_are_not_negations(pipeline: Pipeline) -> None:
    for line in ("no manches", "no puede ser", "não acredito", "gak nyangka"):
        words = pipeline.analyse(line).words
        assert words and not any("(not " in w for w in words), (line, words)


def test_degree_words_before_and_after(pipeline: Pipeline) -> None:
    plain = pipeline.read("aku takut").terms
    after = pipeline.read("aku takut banget").terms
    before = pipeline.read("estoy muy triste").terms
    flat = pipeline.read("estoy triste").terms
    assert after[0].weight > plain[0].weight > 0
    assert before[0].weight > flat[0].weight > 0


@pytest.mark.parametrize("line", ["buenas noches a todos", "boa noite pessoal",
                                  "selamat malam semuanya", "hola desde mexico",
                                  "qual jogo é esse?", "halo dari indonesia"])
def test_greetings_and_questions_are_calm(pipeline: Pipeline, line: str) -> None:
    assert pipeline.analyse(line).gain <= 0.25


@pytest.mark.parametrize(
    ("line", "language"),
    [("j'ai trop peur", "fr"), ("c'est vraiment triste", "fr"), ("das ist so gruselig", "de"),
     ("ich habe angst LUL", "de"), ("sono così triste", "it"), ("che schifo davvero", "it"),
     ("nakakatakot naman grabe", "tl")],
)
def test_a_language_without_a_lexicon_is_calm_and_says_which(
    pipeline: Pipeline, line: str, language: str
) -> None:
    expression = pipeline.analyse(line)
    assert expression.gain == 0.0 and not expression.words
    assert (expression.register, expression.language) == ("language", language)


@pytest.mark.parametrize("line", ["我很生气", "好开心啊", "主播好可爱", "我爱你"])
def test_a_chinese_line_read_as_nothing_says_it_is_chinese(pipeline: Pipeline, line: str) -> None:
    expression = pipeline.analyse(line)
    assert not expression.words and (expression.register, expression.language) == (
        "language", "zh")


@pytest.mark.parametrize(("line", "read"), [("草", True), ("最高", True), ("大丈夫", False),
                                            ("我慢できない", True), ("笑死我了哈哈哈", True)])
def test_japanese_kanji_lines_are_not_called_chinese(
    pipeline: Pipeline, line: str, read: bool
) -> None:
    expression = pipeline.analyse(line)
    assert expression.language == "" and bool(expression.words) is read


def test_kansei_au_says_french_has_no_lexicon(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["au", "j'ai trop peur"]) != 0
    err = capsys.readouterr().err
    assert "language: fr, no lexicon" in err and len(err.strip().splitlines()) == 1


def test_english_lines_read_as_before(pipeline: Pipeline) -> None:
    # the words the English reader gives, not the Spanish one's (mucho, no, me ...)
    assert pipeline.analyse("no way that was so scary").words
    assert top(pipeline, "that jump scare got me") == "fear"
    assert pipeline.read("paper") == pipeline._analyzer.analyse("paper")


def test_a_flood_line_is_bounded(pipeline: Pipeline) -> None:
    line = ("que miedo " * 400)[:4000]
    reading = pipeline.read(line)
    assert 0 < len(reading.terms) <= 2 * WORDS_PER_LINE
    # words past the bound are read by nobody (not left to the English reader)
    tail = pipeline.read("que miedo " * WORDS_PER_LINE + "so happy")
    assert not any("happy" in w for w in tail.words) and tail.words


@pytest.mark.parametrize("language", LEXICON_LANGUAGES)
def test_the_dev_set_stays_at_its_measured_level(
    language: str, capsys: pytest.CaptureFixture[str]
) -> None:
    # Measured (docs/quality-languages.md): 100 / 100 / 100 / 100 % on each dev set (42 lines);
    # before this reader 32 / 21 / 24 % top-1. The guard sits a few lines below.
    assert main(["evaluate", f"bundled:chat-{language}-dev", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 42
    assert out["top1"] >= 0.9 and out["balanced_accuracy"] >= 0.9
    assert out["neutral_calm"] >= 0.85 and out["visible"] >= 0.85


def test_languages_off_reads_every_latin_line_as_english(pipeline: Pipeline) -> None:
    english_only = Pipeline(pipeline.model, rules=pipeline._analyzer.rules, languages=False)
    assert english_only.with_params(k=2.0).languages is False
    assert english_only.read("j'ai trop peur").register != "language"
    assert "que miedo (afraid)" not in english_only.read("que miedo tengo").words
    assert pipeline.read("que miedo tengo").words[0] == "que miedo (afraid)"
    # the marks and the scripts are not language identification: they still read
    assert english_only.analyse("jajaja").words and english_only.analyse("정말 무서워").language


def test_the_languages_setting_from_file_and_flag(tmp_path: Path) -> None:
    from streamer.cli import build_parser
    from streamer.cli.serve_cmd import settings_from_args

    parse = build_parser(["serve"]).parse_args
    assert settings_from_args(parse(["serve"]))[0].languages is True
    assert settings_from_args(parse(["serve", "--no-languages"]))[0].languages is False
    config = tmp_path / "c.toml"
    config.write_text("[text]\nlanguages = false\n", encoding="utf-8")
    assert settings_from_args(parse(["serve", "--config", str(config)]))[0].languages is False
    config.write_text('[text]\nlanguages = "no"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="languages"):
        settings_from_args(parse(["serve", "--config", str(config)]))
