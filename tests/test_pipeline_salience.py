"""Salience and gain: how large the face shows a line, beyond the paper's normalised mix."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import pytest

from streamer.animation.target import Target
from streamer.meaning.default import SALIENCE_FLOOR, SALIENCE_SPAN
from streamer.pipeline import Pipeline
from streamer.vocab import AU_NAMES, EMOTIONS


def test_a_line_without_emotion_stays_calm(pipeline: Pipeline) -> None:
    calm = pipeline.analyse("the table is brown")
    # The paper's eq. 8 alone would show it at full size: its mix still has winners.
    assert max(calm.intensity.values()) > 0.5
    assert calm.gain < 0.3
    target = Target.from_expression(calm)
    assert max(target.au.values()) < 0.3


def test_clear_emotion_shows_at_full_size(pipeline: Pipeline) -> None:
    for text in ("joy merry", "sorrow dark", "that was terrifying"):
        expr = pipeline.analyse(text)
        assert expr.gain == pytest.approx(1.0), text


def test_softening_and_emphasis_change_the_size(pipeline: Pipeline) -> None:
    sad = pipeline.analyse("sad")
    slightly = pipeline.analyse("slightly sad")
    assert slightly.strength < 1.0
    assert slightly.gain < sad.gain
    assert Target.from_expression(slightly).au["AU15"] < Target.from_expression(sad).au["AU15"]


def test_default_salience_follows_its_documented_rule(pipeline: Pipeline) -> None:
    model = pipeline.model
    # sqrt(clip((max c - floor) / span, 0, 1)), e.g. max c = floor + span/4 -> sqrt(1/4) = 0.5
    quarter = dict.fromkeys(EMOTIONS, 0.0) | {"fear": SALIENCE_FLOOR + SALIENCE_SPAN / 4}
    assert model.salience(quarter) == pytest.approx(0.5)
    assert model.salience(dict.fromkeys(EMOTIONS, SALIENCE_FLOOR / 2)) == 0.0
    assert model.salience(dict.fromkeys(EMOTIONS, 0.9)) == 1.0


def test_paper_mode_is_shown_at_full_size(paper_pipeline: Pipeline) -> None:
    expr = paper_pipeline.analyse("the table is brown")
    assert expr.salience == 1.0
    assert expr.to_dict()["gain"] == 1.0


def test_unknown_only_text_has_no_gain(pipeline: Pipeline) -> None:
    assert pipeline.analyse("xyzzy qwrt").gain == 0.0


@dataclass(frozen=True)
class _Expr:
    text: str
    intensity: MappingProxyType[str, float]
    emotions: MappingProxyType[str, float]
    strength: float
    gain: float


def test_target_scales_aus_and_emotions_by_gain_times_input_intensity() -> None:
    au = MappingProxyType(dict.fromkeys(AU_NAMES, 0.0) | {"AU12": 0.8})
    em = MappingProxyType(dict.fromkeys(EMOTIONS, 0.0) | {"happiness": 1.0})
    target = Target.from_expression(_Expr("happy", au, em, 1.0, 0.5), 0.5)
    # 0.8 x gain 0.5 x input intensity 0.5 = 0.2; happiness 1.0 x 0.25 = 0.25
    assert target.au["AU12"] == pytest.approx(0.2)
    assert target.emotions["happiness"] == pytest.approx(0.25)
