"""Spoken text through the engine (fake clock): speak / speak_all / duration, bad durations,
the wire decoders for speech, and a spoken line recorded and replayed with the mouth moving."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path
from typing import Any

import pytest
from fixtures.doubles import Expr, ListOutput
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from adapters.recorder import Recorder
from streamer.animation import AnimationConfig
from streamer.contract.frame import Frame, TextEvent
from streamer.engine import Engine, FakeClock
from streamer.engine.replay import Player
from streamer.errors import InputError, ProtocolError
from streamer.pipeline import Pipeline
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire import messages, osc
from streamer.wire.recording import read_recording

FPS = 60


class _Neutral:
    """Every line is emotionally neutral: only speech can move the mouth."""

    params: dict[str, Any] = {}  # noqa: RUF012

    def check(self, text: str) -> None:
        return None

    def analyse(self, text: str) -> Expr:
        return Expr(text, dict.fromkeys(AU_NAMES, 0.0), dict.fromkeys(EMOTIONS, 0.0))

    def with_params(self, **changes: Any) -> _Neutral:
        return self


async def _session(events: list[tuple[int, TextEvent]], frames: int, **kw: Any) -> ListOutput:
    clock, out = FakeClock(), ListOutput()
    engine = Engine(_Neutral(), clock=clock, fps=FPS, animation=AnimationConfig(idle=False),
                    outputs=[out], **kw)
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    pending = dict(events)
    for step in range(frames):
        if step in pending:
            engine.submit(pending[step])
        await clock.step()
    engine.stop()
    await clock.step()
    await task
    return out


def _open(frame: Frame) -> float:
    return sum(frame.visemes.values())


async def test_a_spoken_line_moves_the_mouth_and_closes_it_at_the_end() -> None:
    out = await _session([(6, TextEvent("hello there, papa", speak=True, duration=1.5))], 150)
    [event] = out.events
    moving = [f for f in out.frames if _open(f) > 0.0]
    assert moving and max(_open(f) for f in moving) > 0.5
    assert moving[0].t > event.t and moving[-1].t < event.t + 1.5
    assert moving[-1].t > event.t + 1.5 - 0.2, "mouths until the end of the given duration"
    assert all(_open(f) == 0.0 for f in out.frames if f.t >= event.t + 1.5)
    jaw = [f.au["AU26"] for f in moving]
    assert max(jaw) > 0.2, "open visemes drop the jaw"


async def test_unmarked_lines_are_not_mouthed_unless_speak_all() -> None:
    quiet = await _session([(3, TextEvent("hello there"))], 60)
    assert all(_open(f) == 0.0 for f in quiet.frames)
    spoken = await _session([(3, TextEvent("hello there"))], 60, speak_all=True)
    assert any(_open(f) > 0.3 for f in spoken.frames)


async def test_a_bad_duration_is_refused_and_the_clock_keeps_ticking() -> None:
    clock, out = FakeClock(), ListOutput()
    engine = Engine(_Neutral(), clock=clock, fps=FPS, animation=AnimationConfig(idle=False),
                    outputs=[out])
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    await clock.step()
    with pytest.raises(InputError, match="duration"):
        engine.submit(TextEvent("hello", speak=True, duration=math.nan))
    for _ in range(5):
        await clock.step()
    engine.submit(TextEvent("hello", speak=True))
    for _ in range(30):
        await clock.step()
    engine.stop()
    await clock.step()
    await task
    assert len(out.events) == 1 and len(out.frames) >= 36
    assert any(_open(f) > 0.3 for f in out.frames)


async def test_a_spoken_line_is_recorded_and_replays_with_the_mouth_moving(
    pipeline: Pipeline, tmp_path: Path
) -> None:
    clock = FakeClock()
    path = tmp_path / "spoken.jsonl"
    recorder = Recorder(path)
    engine = Engine(pipeline, clock=clock, fps=30, animation=AnimationConfig(seed=2),
                    outputs=[recorder])
    await recorder.start(engine.info)
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    for step in range(90):
        if step == 5:
            engine.submit(TextEvent("I am so happy to see you all", source="test", speak=True,
                                    duration=2.0))
        await clock.step()
    engine.stop()
    await clock.step()
    await task
    await recorder.close()

    original = read_recording(path)
    [event] = original.events
    assert event.event.speak and event.event.duration == 2.0
    assert original.header["animation"]["speech_rate"] == AnimationConfig().speech_rate
    mouthing = [f for f in original.frames if _open(f) > 0.05]
    assert len(mouthing) > 30

    replay_clock, sink = FakeClock(start=50.0), ListOutput()
    player = Player(original, [sink], replay_clock)
    play = asyncio.create_task(player.run())
    await asyncio.sleep(0)
    while not play.done():
        await replay_clock.step()
    await play
    assert sink.frames == list(original.frames)
    shapes = {max(f.visemes, key=lambda k: f.visemes[k]) for f in sink.frames if _open(f) > 0.3}
    assert len(shapes) >= 3, f"the mouth goes through several shapes, got {shapes}"
    heads = {round(f.head["pitch"], 3) for f in sink.frames}
    assert len(heads) > 30, "and the head moves"


# ---- wire ----------------------------------------------------------------------------------

def test_websocket_text_carries_speak_and_duration() -> None:
    req = messages.decode_client(messages.encode_text("hi", speak=True, duration=2.5))
    assert req == messages.TextRequest("hi", None, True, 2.5)
    plain = messages.decode_client('{"type":"text","text":"hi"}')
    assert plain == messages.TextRequest("hi")
    assert messages.decode_client('{"type":"text","text":"x","duration":600}') \
        == messages.TextRequest("x", None, False, 600.0)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('{"type":"text","text":"x","speak":1}', "'speak' must be true or false"),
        ('{"type":"text","text":"x","speak":"yes"}', "'speak' must be true or false"),
        ('{"type":"text","text":"x","duration":0}', "'duration'"),
        ('{"type":"text","text":"x","duration":-2}', "'duration'"),
        ('{"type":"text","text":"x","duration":600.5}', "'duration'"),
        ('{"type":"text","text":"x","duration":"2s"}', "'duration'"),
        ('{"type":"text","text":"x","duration":true}', "'duration'"),
        ('{"type":"text","text":"x","duration":1e999}', "'duration'"),
        ('{"type":"text","text":"x","voice":"en"}', "unknown field 'voice'"),
    ],
)
def test_websocket_speech_fields_are_checked(body: str, message: str) -> None:
    with pytest.raises(messages.WireError, match=message) as info:
        messages.decode_client(body)
    assert info.value.code == "bad_message"


def _osc(address: str, *args: Any) -> bytes:
    builder = OscMessageBuilder(address)
    for a in args:
        builder.add_arg(a)
    return bytes(builder.build().dgram)


def test_osc_speak_messages_decode() -> None:
    assert osc.decode_text_packet(_osc("/kansei/speak", "hello")) == \
        [osc.OscText("hello", speak=True)]
    assert osc.decode_text_packet(_osc("/kansei/speak", "hello", 2.5)) == \
        [osc.OscText("hello", None, True, 2.5)]
    assert osc.decode_text_packet(_osc("/kansei/speak", "hello", 3)) == \
        [osc.OscText("hello", None, True, 3.0)]
    bundle = OscBundleBuilder(IMMEDIATELY)
    for address in ("/kansei/text", "/kansei/speak"):
        msg = OscMessageBuilder(address)
        msg.add_arg("both")
        bundle.add_content(msg.build())
    assert [t.speak for t in osc.decode_text_packet(bundle.build().dgram)] == [False, True]


@pytest.mark.parametrize(
    ("args", "message"),
    [((0.0,), "duration must be"), ((700.0,), "duration must be"), ((True,), "duration must be"),
     ((float("nan"),), "duration must be"), ((1.0, 2.0), "takes a string"), (("s",), "duration")],
)
def test_osc_speak_arguments_are_checked(args: tuple[Any, ...], message: str) -> None:
    with pytest.raises(ProtocolError, match=message):
        osc.decode_text_packet(_osc("/kansei/speak", "hello", *args))


def test_osc_unknown_addresses_name_both_inputs() -> None:
    with pytest.raises(ProtocolError, match="/kansei/text, /kansei/speak, /kansei/params"):
        osc.decode_text_packet(_osc("/kansei/say", "hello"))


@pytest.mark.parametrize("text", [
    "hello there, how are you? I am fine.",
    "so... many!!! words; here — and (there) 123 ABC",
    "word " * 300,
    "",
    "😂😂😂",
])
@pytest.mark.parametrize("duration", [None, 7.5])
def test_a_line_laid_out_in_steps_is_the_line_laid_out_at_once(text: str,
                                                               duration: float | None) -> None:
    from streamer.animation.speech import layout, layout_steps
    from streamer.animation.steps import STEP

    config = AnimationConfig()
    steps = layout_steps(text, 2.0, config, duration)
    pieces = 0
    while True:
        try:
            next(steps)
            pieces += 1
        except StopIteration as stop:
            assert stop.value == layout(text, 2.0, config, duration)
            break
    assert pieces >= len(text.split()) // STEP, "long lines yield between pieces"


async def test_fifty_speakers_of_long_spoken_texts_never_lay_out_much_in_one_turn(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # issue 19, row 12: 50 speakers x 10,000-character spoken texts held the loop (laying out
    # one took 25-35 ms, in the loop, for each) and the watcher fell to 48-52 fps. Now every
    # turn of the loop (a submit, a tick) does a bounded piece of layout, and only the newest
    # line is laid out at all: the mouth says only that one.
    from streamer.animation.pronunciation import Lexicon
    from streamer.animation.steps import STEP
    from streamer.engine.engine import LAYOUT_STEPS_PER_TICK, MAX_SPOKEN_CHARS

    lookups = 0
    word = Lexicon.word

    def counting(self: Lexicon, token: str) -> Any:
        nonlocal lookups
        lookups += 1
        return word(self, token)

    monkeypatch.setattr(Lexicon, "word", counting)
    clock, out = FakeClock(), ListOutput()
    engine = Engine(_Neutral(), clock=clock, fps=FPS, animation=AnimationConfig(idle=False),
                    outputs=[out], rate=None)
    task = asyncio.create_task(engine.run())
    await asyncio.sleep(0)
    await clock.step()
    texts = [" ".join(f"word{i} number{k}," for k in range(1000)) for i in range(50)]
    bound = LAYOUT_STEPS_PER_TICK * STEP
    per_turn = []
    for i, text in enumerate(texts):
        before = lookups
        engine.submit(TextEvent(text, source="ws", client=f"c{i}", speak=True))
        per_turn.append(lookups - before)
    for _ in range(200):
        before = lookups
        await clock.step()
        per_turn.append(lookups - before)
    assert max(per_turn) <= bound, "one turn of the loop lays out a bounded piece"
    assert engine.layouts_replaced == 49
    said = engine.animator.speech.lines
    assert said and said[-1].text == texts[-1][:MAX_SPOKEN_CHARS]
    assert said[-1].start == pytest.approx(1 / FPS, abs=1 / FPS), "from its acceptance"
    assert lookups < 2 * MAX_SPOKEN_CHARS / 5, "one line's words, not fifty lines'"
    assert any(_open(f) > 0.1 for f in out.frames[-100:]), "and the mouth says it"
    engine.stop()
    await clock.step()
    await task
