"""The text -> Expression pipeline over the real models."""

from __future__ import annotations

import json
import math

import pytest

from streamer.errors import ConfigError, InputError
from streamer.expression.synthesis import SynthesisParams, synthesise
from streamer.meaning.model import EmotionModel
from streamer.meaning.term import Term
from streamer.pipeline import Expression, Pipeline
from streamer.vocab import AU_NAMES, EMOTIONS


def test_analyse_runs_the_whole_method(
    paper_pipeline: Pipeline, paper_model: EmotionModel
) -> None:
    expr = paper_pipeline.analyse("joy merry")
    assert expr.words == ("joy", "merry")
    assert expr.unknown == ()
    assert expr.model == "paper"
    # eq. 7 straight from the model with the same terms
    direct = paper_model.correlations([Term("joy"), Term("merry")])
    assert dict(expr.correlations) == pytest.approx(dict(direct))
    # the rest is synthesis of those correlations
    s = synthesise(direct, SynthesisParams())
    for name in ("mix", "em", "g"):
        assert dict(getattr(expr, name)) == pytest.approx(dict(getattr(s, name))), name
    assert dict(expr.intensity) == pytest.approx(dict(s.intensity))
    assert sum(expr.mix.values()) == pytest.approx(100.0)
    assert expr.epsilon == pytest.approx(100 / 6)
    assert any(v > 0 for v in expr.intensity.values())


def test_emotions_facs_and_to_dict(paper_pipeline: Pipeline) -> None:
    expr = paper_pipeline.analyse("sorrow dark")
    assert dict(expr.emotions) == pytest.approx({e: expr.em[e] / 100 for e in EMOTIONS})
    assert dict(expr.facs) == pytest.approx({a: 5 * expr.intensity[a] for a in AU_NAMES})
    record = json.loads(json.dumps(expr.to_dict(), allow_nan=False))
    for key in ("words", "unknown", "correlations", "mix", "em", "g", "au", "intensity",
                "facs", "params", "strength", "text"):
        assert key in record, key
    assert list(record["au"]) == list(AU_NAMES)
    assert list(record["g"]) == list(EMOTIONS)
    assert record["params"] == {"k": 10.0, "alpha": 18.0, "removal": "mean", "epsilon": None}
    with pytest.raises(TypeError):
        expr.intensity["AU12"] = 1.0  # type: ignore[index]


def test_unknown_words_give_a_neutral_expression_not_an_error(paper_pipeline: Pipeline) -> None:
    expr = paper_pipeline.analyse("xyzzy qwrt")
    assert expr.empty and expr.words == ()
    assert expr.unknown == ("xyzzy", "qwrt")
    assert all(v == 0.0 for v in expr.intensity.values())
    assert all(v == 0.0 for v in expr.emotions.values())
    assert paper_pipeline.analyse("").empty


def test_limits(paper_pipeline: Pipeline) -> None:
    with pytest.raises(InputError, match="limit"):
        paper_pipeline.analyse("joy " * 3000)


def test_negation_and_emphasis_reach_the_model(paper_pipeline: Pipeline) -> None:
    expr = paper_pipeline.analyse("not happy")
    assert expr.words == ("not happy (unhappy)",) and expr.weights == (1.0,)
    # the negation moves the face away from happiness
    assert expr.mix["happiness"] < paper_pipeline.analyse("happy").mix["happiness"]
    # no usable antonym ("unangry" is defined as "not angry"): a negative weight instead
    expr = paper_pipeline.analyse("not angry")
    assert expr.words == ("not angry",) and expr.weights == (-1.0,)
    assert paper_pipeline.analyse("that was TERRIFYING!!!").strength == 2.0
    assert paper_pipeline.analyse("slightly sad").strength == pytest.approx(0.5)


def test_with_params(paper_pipeline: Pipeline) -> None:
    base = paper_pipeline.analyse("cheerful exciting")
    louder = paper_pipeline.with_params(k=14, alpha=16).analyse("cheerful exciting")
    assert dict(louder.correlations) == pytest.approx(dict(base.correlations))
    for e in EMOTIONS:
        if base.em[e] > 0:
            # eq. 17 with the new parameters
            assert louder.g[e] == pytest.approx(14 * math.log(base.em[e]) / math.log(16) + 1)
    kept_all = paper_pipeline.with_params(removal="none").analyse("cheerful exciting")
    assert all(v > 0 for v in kept_all.em.values())
    assert sum(1 for v in base.em.values() if v > 0) < 6
    assert paper_pipeline.params == SynthesisParams()  # unchanged
    with pytest.raises(ConfigError):
        paper_pipeline.with_params(alpha=1)


def test_default_pipeline_fixture(pipeline: Pipeline) -> None:
    expr = pipeline.analyse("joy merry")
    assert isinstance(expr, Expression)
    assert expr.model in ("default", "paper")
    assert expr.words and sum(expr.mix.values()) == pytest.approx(100.0)


def _distance(a: Expression, b: Expression) -> float:
    return sum(abs(a.mix[e] - b.mix[e]) for e in EMOTIONS)


def test_lol_on_a_sad_line_stays_sad(paper_pipeline: Pipeline) -> None:
    # "lol" is a tone marker (weight 0.5 against 1.5 for "so sad"): the line's mix must stay
    # nearer to "sad" than to "lol"
    line = paper_pipeline.analyse("lol i'm so sad")
    sad = paper_pipeline.analyse("sad")
    lol = paper_pipeline.analyse("lol")
    assert _distance(line, sad) < _distance(line, lol)


def test_chat_lines_give_complete_expressions(paper_pipeline: Pipeline) -> None:
    lines = ["sooo happyyy 😂", "that was TERRIFYING!!!", "not happy at all", "omg :D",
             "#blessed @mom https://example.com <3", "ugh, mondays... smh"]
    for text in lines:
        expr = paper_pipeline.analyse(text)
        assert expr.words and expr.unknown == (), text
        assert sum(expr.mix.values()) == pytest.approx(100.0), text
        assert all(0.0 <= v <= 1.0 for v in expr.intensity.values()), text
        assert 0.0 <= expr.strength <= 2.0


def _top(expr: Expression) -> str:
    return max(EMOTIONS, key=lambda e: expr.mix[e])


def test_default_pipeline_reads_chat_lines(pipeline: Pipeline) -> None:
    # The shipped model end to end on the paper's contexts and on chat lines.
    assert _top(pipeline.analyse("joy merry")) == "happiness"
    assert _top(pipeline.analyse("sorrow dark")) == "sadness"
    assert _top(pipeline.analyse("sooo happyyy 😂")) == "happiness"
    assert _top(pipeline.analyse("lol i'm so sad")) == "sadness"
    not_happy = pipeline.analyse("not happy at all")
    assert not_happy.mix["happiness"] < pipeline.analyse("happy").mix["happiness"] / 2
    assert _top(not_happy) != "happiness"
