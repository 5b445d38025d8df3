"""The channel mood (pure, time as a parameter) and the engine's two chat hooks: a busy mood
group shows a steady blend instead of flickering line to line, a quiet one shows each line
as itself, and withdrawn texts never move the face."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import pytest
from fixtures.doubles import Expr, ListOutput

from streamer.animation import AnimationConfig, Target
from streamer.animation.limits import NO_CAPS
from streamer.animation.mood import MOOD_KEY, WEIGHT_KEY, MoodConfig, MoodGroups, MoodMixer
from streamer.contract.frame import TextEvent
from streamer.contract.ratelimit import RateConfig
from streamer.engine import Engine, FakeClock
from streamer.engine.clock import Tick
from streamer.errors import ConfigError
from streamer.vocab import AU_NAMES, EMOTIONS

HAPPY = Target.make({"AU12": 0.9, "AU06": 0.5}, {"happiness": 1.0})
SAD = Target.make({"AU15": 0.8, "AU01": 0.6}, {"sadness": 1.0})
CALM = Target.make({})


def test_quiet_lines_show_as_themselves_busy_ones_fold() -> None:
    mood = MoodMixer(MoodConfig(quiet_gap=2.0))
    assert mood.add(HAPPY, 1.0, 0.0) is True
    assert mood.add(SAD, 1.0, 3.0) is True, "3 s after the previous line: quiet"
    assert mood.add(HAPPY, 1.0, 3.5) is False, "0.5 s after: busy"
    assert mood.folded == 1 and mood.active
    assert MoodMixer(MoodConfig(enabled=False)).add(HAPPY, 1.0, 0.0) is True


def test_mood_groups_fold_only_their_own_busy_lines_and_layer_their_moods() -> None:
    groups = MoodGroups()
    assert not groups and not groups.fold(HAPPY, {MOOD_KEY: "chan"}, 0.0)
    groups.configure("chan", MoodConfig(quiet_gap=2.0))
    assert groups and groups.mixer("chan") is not None and groups.mixer("other") is None
    meta = {MOOD_KEY: "chan", WEIGHT_KEY: 2.0}
    assert not groups.fold(HAPPY, meta, 0.0), "a quiet line shows as itself"
    assert groups.fold(HAPPY, meta, 0.5), "a busy one joins the mood"
    assert not groups.fold(HAPPY, {MOOD_KEY: "other"}, 0.6) and not groups.fold(HAPPY, None, 0.6)
    au, emotions = {"AU12": 0.0}, {"happiness": 0.0}
    layered_au, layered_emotions = groups.layered(au, emotions, 1.0, NO_CAPS, 1.0)
    assert layered_au["AU12"] > 0.0 and layered_emotions["happiness"] > 0.0
    assert groups.layered(au, emotions, 0.0, NO_CAPS, 1.0) == (au, emotions), "weight 0: none"


def test_the_blend_is_a_decaying_weighted_mean() -> None:
    c = MoodConfig(half_life=4.0, rise=0.0, neutral_weight=0.25)
    mood = MoodMixer(c)
    mood.add(HAPPY, 1.0, 0.0)
    mood.add(SAD, 3.0, 0.0)
    mixed = mood.blend(0.0)
    assert mixed is not None
    au12, au15 = AU_NAMES.index("AU12"), AU_NAMES.index("AU15")
    assert mixed[au12] == pytest.approx(0.9 * 1 / 4) and mixed[au15] == pytest.approx(0.8 * 3 / 4)
    # Four seconds later a new happy line has twice the weight of the old ones (one
    # half-life), minus nothing else: (0.9·(0.5 + 1)) / (0.5·4 + 1).
    mood.add(HAPPY, 1.0, 4.0)
    mixed = mood.blend(4.0)
    assert mixed is not None
    assert mixed[au12] == pytest.approx(0.9 * 1.5 / 3.0)
    # A line without emotion counts a quarter.
    calm = MoodMixer(c)
    calm.add(HAPPY, 1.0, 0.0)
    calm.add(CALM, 1.0, 0.0)
    calm_mixed = calm.blend(0.0)
    assert calm_mixed is not None and calm_mixed[au12] == pytest.approx(0.9 / 1.25)


def test_presence_fades_in_holds_and_fades_out() -> None:
    c = MoodConfig(quiet_gap=2.0, attack=0.6, release=2.0)
    mood = MoodMixer(c)
    mood.add(HAPPY, 1.0, 0.0)
    assert mood.sample(0.5) is None, "one quiet line: no mood layer"
    t = 1.0
    for _ in range(10):  # a line every 0.5 s from t=1
        mood.add(HAPPY, 1.0, t)
        t += 0.5
    last = t - 0.5
    assert mood.presence(1.0) == 0.0 and 0 < mood.presence(1.3) < 1
    assert mood.presence(1.6) == pytest.approx(1.0)
    assert mood.presence(last + 1.9) == pytest.approx(1.0), "held for quiet_gap"
    assert 0 < mood.presence(last + 3.0) < 1
    assert mood.presence(last + 4.01) == 0.0
    assert mood.sample(last + 4.5) is None and not mood.active


def test_no_jumps_when_a_line_arrives() -> None:
    mood = MoodMixer(MoodConfig(rise=0.5))
    mood.add(SAD, 1.0, 0.0)
    mood.add(SAD, 1.0, 0.5)
    mood.add(SAD, 1.0, 1.0)
    before = mood.sample(1.5)
    mood.add(HAPPY, 3.0, 1.5)  # a heavy, opposite line
    au12 = [mood.sample(1.5 + i / 60) for i in range(40)]
    values = [before.au["AU12"] if before else 0.0] + [s.au["AU12"] for s in au12 if s]
    steps = [abs(b - a) for a, b in itertools.pairwise(values)]
    assert max(steps) < 0.05, "its share rises over `rise` seconds"
    assert values[-1] > 0.3, "and then it shows"


def test_mood_config_checks() -> None:
    with pytest.raises(ConfigError):
        MoodConfig(half_life=0)
    with pytest.raises(ConfigError):
        MoodConfig.from_table({"quiet_gap": float("inf")})
    with pytest.raises(ConfigError, match="unknown mood setting"):
        MoodConfig.from_table({"quietgap": 1})
    with pytest.raises(ConfigError):
        MoodConfig.from_table({"enabled": "yes"})


@pytest.mark.parametrize(("key", "value", "message"), [
    ("half_life", 1e308, r"mood.half_life must be in \(0, 3600\], not 1e\+308"),
    ("rise", -1.0, r"mood.rise must be in \[0, 3600\]"),
    ("neutral_weight", 1e308, r"mood.neutral_weight must be in \[0, 100\]"),
    ("gain", 2.0, r"mood.gain must be in \[0, 1\]"),
    ("attack", "1", "mood.attack must be a finite number"),
])
def test_every_mood_setting_has_a_range(key: str, value: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        MoodConfig.from_table({key: value})


# -- the engine hooks ------------------------------------------------------------------------
def _expr(text: str) -> Expr:
    au = dict.fromkeys(AU_NAMES, 0.0)
    em = dict.fromkeys(EMOTIONS, 0.0)
    if "happy" in text:
        au["AU12"], au["AU06"], em["happiness"] = 0.9, 0.5, 1.0
    if "sad" in text:
        au["AU15"], au["AU01"], em["sadness"] = 0.8, 0.6, 1.0
    return Expr(text, au, em)


@dataclass
class _Analyser:
    params: dict[str, Any] = field(default_factory=dict)
    calls: list[str] = field(default_factory=list)

    def check(self, text: str) -> None:
        return None

    def analyse(self, text: str) -> Expr:
        self.calls.append(text)
        return _expr(text)

    def with_params(self, **changes: Any) -> _Analyser:
        return self


class _ManualWorker:
    """Holds jobs until the test runs them."""

    capacity = 1
    frame_share = None  # never competes with the frame loop

    def __init__(self) -> None:
        self.jobs: list[tuple[Callable[[], Any], Callable[[Any], None]]] = []

    def start(self) -> None: ...
    def hold(self) -> None: ...
    def release(self, seconds: float) -> None: ...
    def close(self) -> None: ...

    def run(self, analyser: Any, text: str, done: Callable[[Any], None]) -> None:
        self.jobs.append((lambda: analyser.analyse(text), done))

    def finish_all(self) -> None:
        while self.jobs:
            job, done = self.jobs.pop(0)
            done(job())


def _engine(**kw: Any) -> tuple[Engine, ListOutput]:
    out = ListOutput()
    engine = Engine(_Analyser(), clock=FakeClock(), fps=60,
                    animation=AnimationConfig(idle=False), outputs=[out], **kw)
    return engine, out


def _chat(text: str, user: str, group: str = "twitch:#c", weight: float = 1.0) -> TextEvent:
    return TextEvent(text, None, "twitch", f"#c/{user}", user=user,
                     meta=MappingProxyType({MOOD_KEY: group, WEIGHT_KEY: weight}))


def _au12_over(engine: Engine, lines: list[tuple[float, TextEvent]], seconds: float,
               fps: int = 60) -> list[float]:
    out: list[float] = []
    pending = sorted(lines, key=lambda item: item[0])
    for i in range(int(seconds * fps)):
        t = i / fps
        while pending and pending[0][0] <= t:
            engine.submit(pending.pop(0)[1])
        out.append(engine.tick(Tick(i, t, 0.0, 0)).au["AU12"])
    return out


def _busy_channel(rate: int, seconds: float = 8.0) -> list[tuple[float, TextEvent]]:
    # `rate` lines a second from many users, happy and sad in turn.
    return [(i / rate, _chat("so happy" if i % 2 else "so sad", f"user{i}"))
            for i in range(int(seconds * rate))]


def _run(rate: int, mood: bool) -> tuple[list[float], list[float], int]:
    engine, out = _engine()
    if mood:
        engine.configure_mood("twitch:#c", MoodConfig())
    au12 = _au12_over(engine, _busy_channel(rate), 8.0)[3 * 60:7 * 60]  # inside the stretch
    au15 = [f.au["AU15"] for f in out.frames][3 * 60:7 * 60]
    return au12, au15, len(out.events)


def _spread(values: list[float]) -> float:
    return max(values) - min(values)


def test_a_busy_channel_shows_a_steady_mood_instead_of_flickering() -> None:
    # One line a second: line by line the smile comes and goes with every other line.
    au12, _, _ = _run(1, mood=False)
    assert _spread(au12) > 0.8
    au12, au15, events = _run(1, mood=True)
    assert _spread(au12) < 0.25, "the mood drifts, it does not flicker"
    assert 0.25 < sum(au12) / len(au12) < 0.6 and 0.25 < sum(au15) / len(au15) < 0.6
    assert events == 8, "every line is still an accepted event"
    # Four lines a second: line by line both expressions pile up near their maximum.
    au12, au15, _ = _run(4, mood=False)
    assert min(au12) > 0.85 and min(au15) > 0.75
    au12, au15, _ = _run(4, mood=True)
    assert _spread(au12) < 0.05 and _spread(au15) < 0.05
    assert min(au12) > 0.3 and max(au12) < 0.6, "about half happy, half sad"


def test_a_quiet_channel_shows_each_line_as_itself() -> None:
    lines = [(3.0 * i, _chat("so happy", f"user{i}")) for i in range(3)]
    plain, _ = _engine()
    moody, _ = _engine()
    moody.configure_mood("twitch:#c", MoodConfig())
    assert _au12_over(moody, lines, 9.0) == pytest.approx(_au12_over(plain, lines, 9.0))


def test_unconfigured_groups_and_other_inputs_are_untouched() -> None:
    lines = _busy_channel(4, 3.0)
    plain, _ = _engine()
    other, _ = _engine()
    other.configure_mood("twitch:#elsewhere", MoodConfig())
    assert _au12_over(other, lines, 3.0) == pytest.approx(_au12_over(plain, lines, 3.0))


def test_withdraw_takes_back_texts_in_every_queue_before_they_show() -> None:
    worker = _ManualWorker()
    engine, out = _engine(worker=worker, rate=RateConfig(rate=1.0, burst=1))
    engine.submit(_chat("happy one", "a"))  # running in the worker
    engine.submit(_chat("happy two", "b"))  # waiting for analysis
    engine.submit(_chat("happy three", "a"))  # pending in a's flood rule
    engine.submit(_chat("so sad", "c"))  # waiting, not withdrawn
    assert len(worker.jobs) == 1
    removed = engine.withdraw(lambda e: "happy" in e.text)
    assert removed == 3 and engine.withdrawn == 3
    worker.finish_all()
    for i in range(120):
        frame = engine.tick(Tick(i, i / 60, 0.0, 0))
        worker.finish_all()
    assert [e.event.text for e in out.events] == ["so sad"]
    # Nothing vanishes silently: each line taken back is told, with its reason.
    assert sorted((e.event.text, e.reason) for e in out.dropped) == [
        ("happy one", "removed"), ("happy three", "removed"), ("happy two", "removed")]
    assert engine.control_status()["reasons"]["removed"] == 3
    assert frame.au["AU12"] == 0.0 and max(f.au["AU12"] for f in out.frames) == 0.0
    assert math.isclose(max(f.au["AU15"] for f in out.frames), 0.8, rel_tol=0.05)
