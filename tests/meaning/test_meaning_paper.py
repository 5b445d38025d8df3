"""Row construction (negation rule), the paper model on a tiny dictionary and on WordNet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from streamer.errors import InputError
from streamer.meaning.model import load_model
from streamer.meaning.paper import gloss_matrix, gloss_row, load_paper_model
from streamer.meaning.space import correlation, select_subspace, semantic_centre
from streamer.meaning.term import Term
from streamer.meaning.vocabulary import Vocabulary, gloss_tokens
from streamer.meaning.wordnet import load_wordnet
from streamer.vocab import EMOTIONS

VOCAB = Vocabulary("t", ("feeling", "hope", "joy", "sad", "aa", "bb", "cc", "dd"), "test")
COL = {w: i for i, w in enumerate(VOCAB.words)}


def row_of(text: str) -> dict[str, float]:
    row = gloss_row(gloss_tokens(text), VOCAB, lambda t: t)
    return {VOCAB.words[c]: v for c, v in row.items()}


def test_negation_window_and_breaks() -> None:
    # "without" negates the next 3 content words; "or" is a function word and does not count;
    # ";" ends the scope, so "sad" is affirmative.
    assert row_of("feeling without joy or hope; sad") == {
        "feeling": 1.0, "joy": -1.0, "hope": -1.0, "sad": 1.0,
    }
    # window of 3 content words: aa bb cc negated, dd not
    assert row_of("not aa bb cc dd") == {"aa": -1.0, "bb": -1.0, "cc": -1.0, "dd": 1.0}
    # "but" ends the scope
    assert row_of("not aa but bb") == {"aa": -1.0, "bb": 1.0}


def test_affirmative_use_wins() -> None:
    assert row_of("joy and not joy") == {"joy": 1.0}
    assert row_of("not joy, joy") == {"joy": 1.0}
    assert row_of("never joy") == {"joy": -1.0}


def test_gloss_matrix_by_hand(tiny_wordnet_dir) -> None:
    wn = load_wordnet(tiny_wordnet_dir)
    vocab = Vocabulary("t", ("feeling", "joy", "pleasure", "sadness"), "test")
    matrix, names = gloss_matrix(wn, vocab, ["happiness", "fear", "sadness", "joy", "wonder"])
    dense = matrix.toarray()
    # happiness: "a state of joy and pleasure"             -> joy +1, pleasure +1
    # fear:      "a feeling of danger; not pleasure"       -> feeling +1, pleasure −1
    # sadness:   "a feeling of sorrow; not joy" + own col  -> feeling +1, joy −1, sadness +1
    # joy:       "a feeling of great pleasure and happiness" + own column -> all but sadness
    # wonder:    "the feeling aroused by something strange and surprising" -> feeling +1
    np.testing.assert_array_equal(
        dense,
        [[0, 1, 1, 0], [1, 0, -1, 0], [1, -1, 0, 1], [1, 1, 1, 0], [1, 0, 0, 0]],
    )
    assert names == ("happiness", "fear", "sadness", "joy", "wonder")


def test_tiny_dictionary_model_end_to_end(tiny_wordnet_dir, tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("KANSEI_CACHE_DIR", str(tmp_path / "cache"))
    model = load_paper_model(tiny_wordnet_dir, progress=False)
    # The default vocabulary on this dictionary: the forced affect words that are lemmas here
    # plus every other definition lemma (far fewer than 2,000 exist).
    assert {"happiness", "joy", "sadness", "fear", "wonder"} <= set(model.space.basic_words)
    assert model.lemmatize("Joyousnesses") == "joyousness"
    assert model.lemmatize("nonsense") is None
    corr = model.correlations([Term("joy")])
    assert tuple(corr) == EMOTIONS
    assert all(0.0 <= v <= 1.0 + 1e-12 for v in corr.values())
    # the context "happiness" alone: its own candidate has every selected axis of G⁺ with
    # G⁺_j = ĥ_j/‖ĥ‖∞, so η(happiness; happiness) = sqrt(Σ_{Λ} ĥ_j⁴)/(‖ĥ‖∞·‖ĥ‖) > 0
    h = model.space.map_headword("happiness")
    centre = h / np.max(np.abs(h))
    keep = centre > 0
    expected = math.sqrt(float(np.sum((centre[keep] * h[keep]) ** 2))) / np.linalg.norm(h)
    assert model.correlations([Term("happiness")])["happiness"] == pytest.approx(expected)
    # a second load comes from the cache
    again = load_paper_model(tiny_wordnet_dir, progress=False)
    np.testing.assert_allclose(again.candidates, model.candidates)


def test_real_model_interface(paper_model) -> None:
    assert paper_model.name == "paper"
    assert paper_model.lemmatize("happier") == "happy"
    assert paper_model.lemmatize("geese") == "goose"
    assert paper_model.lemmatize("qwertyuiop") is None
    corr = paper_model.correlations([Term("joy"), Term("merry")])
    assert tuple(corr) == EMOTIONS
    assert all(0.0 < v < 1.0 for v in corr.values())
    with pytest.raises(InputError):
        paper_model.correlations([])
    with pytest.raises(InputError):
        paper_model.correlations([Term("qwertyuiop")])


def test_candidates_are_the_emotion_rows(paper_model) -> None:
    for i, emotion in enumerate(EMOTIONS):
        row = paper_model.space.row(emotion)
        assert row[paper_model.space.basic_words.index(emotion)] > 0  # own column
        np.testing.assert_allclose(paper_model.candidates[i], row @ paper_model.space.basis)


def test_weights_scale_the_centre(paper_model) -> None:
    # G⁺ is normalised by its ∞-norm: doubling every weight changes nothing, while a
    # negation flips G⁺ and so selects the complementary axes.
    plain = paper_model.score([Term("joy"), Term("merry")])
    doubled = paper_model.score([Term("joy", 2.0), Term("merry", 2.0)])
    assert doubled.correlations == pytest.approx(plain.correlations)
    negated = paper_model.score([Term("joy", -1.0), Term("merry", -1.0)])
    np.testing.assert_allclose(negated.centre, -plain.centre)
    assert negated.subspace + plain.subspace <= paper_model.space.rank
    intensified = paper_model.score([Term("joy", 3.0), Term("merry")])
    assert intensified.correlations != pytest.approx(plain.correlations)


def test_load_model_paper_mode(paper_model) -> None:
    model = load_model("paper", progress=False)
    assert model.name == "paper"
    assert model.correlations([Term("sad")]) == pytest.approx(
        paper_model.correlations([Term("sad")])
    )


def test_fast_scoring_equals_the_reference_equations(paper_model) -> None:
    # PaperModel.score maps Σ wᵢxᵢ once and uses x̂²·(G⁺1_Λ)²; it must equal the
    # term-by-term equations of streamer.meaning.space.
    contexts = [
        [Term("joy"), Term("merry")],
        [Term("cheerful", 2.0), Term("exciting", -1.0)],
        [Term("dog"), Term("run"), Term("quickly", 0.5)],
    ]
    for terms in contexts:
        mapped = np.stack([paper_model.space.map_headword(t.lemma) for t in terms])
        centre = semantic_centre(mapped, [t.weight for t in terms])
        expected = correlation(paper_model.candidates, centre, select_subspace(centre, 0.0))
        score = paper_model.score(terms)
        np.testing.assert_allclose(score.centre, centre, atol=1e-12)
        np.testing.assert_allclose(list(score.correlations.values()), expected, atol=1e-12)
        assert score.subspace == int((centre > 0).sum())


def test_corrupt_real_layout_cache_is_rebuilt(tiny_wordnet_dir, tmp_path, caplog) -> None:
    import logging

    from streamer.meaning.paper import load_paper_space

    root = tmp_path / "cache"
    first = load_paper_model(tiny_wordnet_dir, progress=False, cache_root=root)
    path = load_paper_space(tiny_wordnet_dir, progress=False, cache_root=root).path
    (path / "m_data.npy").write_bytes((path / "m_data.npy").read_bytes()[:-8])  # truncated
    with caplog.at_level(logging.WARNING):
        again = load_paper_model(tiny_wordnet_dir, progress=False, cache_root=root)
    assert "rebuilding" in caplog.text
    np.testing.assert_allclose(again.candidates, first.candidates)


def test_dictionary_without_emotion_words_is_a_clear_error(tmp_path) -> None:
    from fixtures.meaning import write_wordnet

    from streamer.errors import DictionaryError, SpaceCacheError

    source = write_wordnet(tmp_path / "wn", ("00000001 03 n 01 cat 0 000 | a small cat",))
    with pytest.raises(SpaceCacheError, match="no row for the emotion words"):
        load_paper_model(source, progress=False, cache_root=tmp_path / "cache")
    # definitions that use no lemma of the dictionary: no basic words at all
    bare = write_wordnet(tmp_path / "bare", ("00000001 03 n 01 cat 0 000 | a small animal",))
    with pytest.raises(DictionaryError, match="none of its own lemmas"):
        load_paper_model(bare, progress=False, cache_root=tmp_path / "cache")
