"""Live controls, reasons and triggers in the engine, ticked by hand (time is a parameter)."""

from __future__ import annotations

from typing import Any

import pytest
from fixtures.doubles import KeywordAnalyser, ListOutput

from streamer.animation import AnimationConfig
from streamer.animation.limits import PAUSE_EASE, Caps, PauseRamp
from streamer.animation.mood import MoodConfig
from streamer.contract.controls import REASONS, Controls
from streamer.contract.frame import TextEvent
from streamer.engine import Engine, FakeClock
from streamer.engine.analysis import InlineWorker
from streamer.engine.clock import Tick
from streamer.errors import ConfigError
from streamer.triggers import parse_table


def _engine(animation: AnimationConfig | None = None, **kw: Any) -> tuple[Engine, ListOutput]:
    out = ListOutput()
    engine = Engine(KeywordAnalyser(), clock=FakeClock(), fps=60, worker=InlineWorker(),
                    animation=animation or AnimationConfig(idle=False), outputs=[out], **kw)
    return engine, out


def _run(engine: Engine, start: int, frames: int) -> list[Any]:
    return [engine.tick(Tick(i, i / 60, 0.0, 0)) for i in range(start, start + frames)]


def test_pause_eases_the_expression_to_rest_within_a_second_and_resume_brings_it_back(
) -> None:
    engine, out = _engine(animation=AnimationConfig(idle=True, hold_base=5.0, hold_max=8.0))
    engine.submit(TextEvent("so happy"))
    before = _run(engine, 0, 30)[-1]
    assert before.au["AU12"] > 0.5
    engine.set_controls({"paused": True}, "ws", "tester")
    during = _run(engine, 30, 60)
    assert during[0].au["AU12"] > 0.3, "eases, does not jump"
    at_rest = [f for f in during if f.t >= 0.5 + PAUSE_EASE]
    # At rest within a second: no emotion, the smile down to the idle drift.
    assert at_rest and all(f.emotions["happiness"] == 0.0 and f.au["AU12"] <= 0.05
                           for f in at_rest), "at rest within a second"
    assert any(f.au["AU45"] > 0.0 for f in _run(engine, 90, 600)), "the idle layer goes on"
    # A line while paused is read, told, and does not move the face.
    accepted = engine.submit(TextEvent("happy again"))
    assert accepted is not None and not accepted.moved and accepted.reason == "paused"
    engine.set_controls({"paused": False}, "ws", "tester")
    engine.submit(TextEvent("so happy"))
    assert _run(engine, 690, 40)[-1].au["AU12"] > 0.5
    assert [c.controls["paused"] for c in out.controls] == [True, False]
    assert out.controls[0].source == "ws" and out.controls[0].user == "tester"


def test_a_cap_holds_an_emotion_under_its_ceiling_and_off_switches_it_off() -> None:
    engine, _ = _engine()
    engine.set_controls({"caps": {"anger": 0.4}})
    engine.submit(TextEvent("so angry"))
    frames = _run(engine, 0, 60)
    assert max(f.emotions["anger"] for f in frames) == pytest.approx(0.4, abs=1e-6)
    assert 0.2 < max(f.au["AU04"] for f in frames) <= 0.8 * 0.4 + 1e-6
    engine.set_controls({"off": ["anger"]})
    assert engine.submit(TextEvent("angry again")).reason == "off"  # type: ignore[union-attr]
    assert _run(engine, 60, 200)[-1].au["AU04"] == 0.0
    # A cap applies to what is already on the face too (it is a function of t).
    engine.set_controls({"off": [], "caps": {"anger": 1.0, "happiness": 0.0}})
    accepted = engine.submit(TextEvent("so happy"))
    assert accepted is not None and accepted.reason == "capped" and not accepted.moved


def test_reasons_are_counted_and_the_recent_lines_kept() -> None:
    engine, out = _engine()
    engine.submit(TextEvent("so happy", source="ws"))
    assert engine.submit(TextEvent("calm", source="ws")).reason == "calm"  # type: ignore[union-attr]
    assert engine.submit(TextEvent("xyzzy", source="osc")).reason \
        == "unknown"  # type: ignore[union-attr]
    engine.reject(TextEvent("!uptime", source="twitch", user="bob"), "command")
    status = engine.control_status()
    assert set(status["reasons"]) == set(REASONS)
    assert status["reasons"]["calm"] == 1 and status["reasons"]["unknown"] == 1
    assert status["reasons"]["command"] == 1
    assert [(r["text"], r["moved"], r["reason"]) for r in status["recent"]] == [
        ("so happy", True, None), ("calm", False, "calm"), ("xyzzy", False, "unknown"),
        ("!uptime", False, "command")]
    assert status["recent"][0]["top"] == "happiness" and status["recent"][3]["id"] == 0
    assert out.dropped[0].reason == "command" and out.dropped[0].event.user == "bob"


def test_the_first_drop_of_each_reason_is_one_log_line(caplog: pytest.LogCaptureFixture
                                                       ) -> None:
    engine, _ = _engine()
    with caplog.at_level("INFO", logger="streamer.engine.linelog"):
        for _ in range(50):
            engine.reject(TextEvent("spam"), "rate")
            engine.reject(TextEvent("!x"), "command")
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2 and "reason: rate" in lines[0] and "reason: command" in lines[1]
    assert engine.control_status()["reasons"]["rate"] == 50


def test_bad_controls_are_config_errors_naming_the_field_and_change_nothing() -> None:
    engine, out = _engine()
    for bad, words in (({"caps": {"rage": 0.5}}, "unknown emotion 'rage'"),
                       ({"caps": {"anger": 2}}, r"control.caps.anger must be in \[0, 1\]"),
                       ({"hold": 0}, r"control.hold must be in \[0.2, 30\]"),
                       ({"fade": "slow"}, "control.fade must be a number"),
                       ({"off": "anger"}, "control.off must be a list"),
                       ({"paused": 1}, "control.paused must be true or false"),
                       ({"volume": 1}, "unknown control 'volume'")):
        with pytest.raises(ConfigError, match=words):
            engine.set_controls(bad)
    assert engine.controls == Controls(hold=1.0, fade=1.2) and out.controls == []


def test_hold_fade_and_mood_weight_change_what_comes_next() -> None:
    engine, _ = _engine()
    engine.set_controls({"hold": 4.0, "fade": 0.5})
    engine.submit(TextEvent("happy"))
    [event] = engine.animator.events
    assert event.envelope.hold == pytest.approx(4.0 + 0.35)  # hold_base + one word
    assert event.envelope.release == 0.5
    assert engine.info.controls["hold"] == 4.0
    # The chat mood's weight scales the mood layer.
    weights = []
    for weight in (1.0, 0.25):
        moody, _ = _engine()
        moody.configure_mood("twitch:#c", MoodConfig())
        moody.set_controls({"mood_weight": weight})
        for i in range(12):
            moody.submit(TextEvent("so happy", source="twitch", client=f"#c/u{i}",
                                   meta={"mood": "twitch:#c", "weight": 1.0}))
        frames = _run(moody, 0, 300)
        weights.append(max(f.au["AU12"] for f in frames if f.t > 3.0))  # the line's is gone
    assert 0.0 < weights[1] < weights[0] * 0.5


def test_pause_ramp_and_caps_are_pure_functions_of_t() -> None:
    ramp = PauseRamp().switch(True, 10.0)
    assert ramp.gain(10.0) == 1.0 and ramp.gain(10.0 + PAUSE_EASE) == 0.0
    back = ramp.switch(False, 10.0 + PAUSE_EASE / 2)  # resumed half way: from where it was
    assert back.gain(10.0 + PAUSE_EASE / 2) == pytest.approx(ramp.gain(10.0 + PAUSE_EASE / 2))
    assert back.gain(20.0) == 1.0
    caps = Caps({"anger": 0.4, "happiness": 1.0})
    assert caps.scale({"anger": 0.8}) == pytest.approx(0.5)
    assert caps.scale({"anger": 0.5, "happiness": 0.5}) == pytest.approx(0.9)
    assert caps.scale({}) == 1.0


def test_a_trigger_fires_its_emotion_past_the_reader_and_holds_it() -> None:
    hug = parse_table({"name": "hug", "command": "!hug", "emotion": "happiness",
                       "strength": 0.8, "hold": 3, "cooldown": 10})
    engine, out = _engine(triggers=[hug])
    line = TextEvent("!hug @bob", source="twitch", client="#c/alice", user="alice",
                     meta={"login": "alice"})
    assert engine.match_triggers(line) is None, "the trigger took the line"
    frames = _run(engine, 0, 60)
    assert frames[-1].emotions["happiness"] == pytest.approx(0.8, abs=0.01)
    assert frames[-1].au["AU12"] > 0.3
    # An ordinary line does not cut the trigger's reaction short (priority over chat).
    engine.submit(TextEvent("so angry"))
    assert _run(engine, 60, 60)[-1].emotions["happiness"] > 0.5
    # Held back by its cooldown: told, and the line goes on as ordinary chat, naming it.
    after = engine.match_triggers(line)
    assert after is not None and after.text == line.text and after.meta["trigger"] == "hug"
    engine.reject(after, "command")
    assert [(t.name, t.fired, t.held) for t in out.triggers] == [
        ("hug", True, None), ("hug", False, "cooldown")]
    assert [(d.reason, d.trigger) for d in out.dropped] == [("trigger", "hug"),
                                                             ("command", "hug")]
    status = engine.control_status()
    assert status["triggers"][0]["fired"] == 1 and status["triggers"][0]["held"] == 1
    assert status["triggers"][0]["ready_in"] == pytest.approx(10 - 119 / 60, abs=0.01)


def test_output_actions_go_to_outputs_and_speak_reads_the_line() -> None:
    wave = parse_table({"name": "wave", "reward": "r-1", "vts_hotkey": "Wave",
                        "vrchat": "Hug", "vrchat_type": "bool", "hold": 2})
    say = parse_table({"name": "say", "word": "hello", "speak": True})
    engine, out = _engine(triggers=[wave, say])
    assert engine.match_triggers(TextEvent("hi", meta={"reward": "r-1"})) is None
    assert [(a.kind, a.name, a.hold, a.value_type) for a in out.actions] == [
        ("vts_hotkey", "Wave", 2.0, "bool"), ("vrchat", "Hug", 2.0, "bool")]
    after = engine.match_triggers(TextEvent("hello there happy"))
    assert after is not None and after.speak and after.meta["trigger"] == "say"
    accepted = engine.submit(after)
    assert accepted is not None and accepted.trigger == "say" and accepted.moved


def test_a_flood_of_dropped_lines_is_counted_but_told_at_a_bounded_rate() -> None:
    from streamer.engine.engine import TOLD_RATE

    engine, out = _engine()
    for i in range(500):
        engine.reject(TextEvent(f"spam {i}"), "rate")
    assert len(out.dropped) == 2 * TOLD_RATE and engine.untold == 500 - 2 * TOLD_RATE
    assert engine.control_status()["reasons"]["rate"] == 500
    assert engine.control_status()["recent"][-1]["text"] == "spam 499"
    _run(engine, 0, 60)  # a second later the budget is back
    engine.reject(TextEvent("later"), "bot")
    assert out.dropped[-1].event.text == "later"


def test_a_spoken_line_moves_the_face_through_its_mouth_even_when_calm() -> None:
    engine, _ = _engine()
    said = engine.submit(TextEvent("calm words", speak=True))
    assert said is not None and said.moved and said.reason is None
    engine.set_controls({"paused": True})
    paused = engine.submit(TextEvent("calm words", speak=True))
    assert paused is not None and paused.reason == "paused"
    # Paused, the mouth does not say it either (the first line's words are over by then).
    frames = _run(engine, 400, 120)
    assert all(v == 0.0 for f in frames for v in f.visemes.values())


def test_the_start_up_lines_name_the_triggers_and_the_controls_changed() -> None:
    from streamer.cli.serve_cmd import _describe_controls

    engine, _ = _engine(triggers=[parse_table({"command": "!hug", "emotion": "happiness"})],
                        controls={"caps": {"anger": 0.4}, "off": ["disgust"]})
    assert _describe_controls(engine) == ["triggers: 1 (hug)",
                                          "controls: anger at most 0.4, disgust off"]
    assert _describe_controls(_engine()[0]) == []
