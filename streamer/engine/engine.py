"""The engine: text events in, animated frames out, at a fixed rate.

Per tick: apply a pending params change, release rate-limited texts whose token came back,
sample the animator at the frame's time, publish the :class:`Frame` to :attr:`Engine.frames`
(latest-wins fan-out) and hand it to every :class:`~streamer.contract.ports.Output`.

Text takes three steps, none of them inside a tick's critical path:

1. :meth:`Engine.submit` checks the text (too long, undecodable: :class:`InputError` at once,
   so the sender gets a reply) and applies the per-sender flood rule
   (:mod:`streamer.engine.flood`: a token bucket; the excess coalesces into the sender's
   latest text).
2. The analysis queue (:mod:`streamer.engine.analysis_queue`) holds at most one text per
   sender (latest wins) and at most ``max_waiting`` senders (the oldest is dropped beyond
   that, counted and logged), and a text that waited longer than ``max_wait`` seconds is
   dropped as stale: the global budget. However many senders, sockets or datagrams, the
   work waiting is bounded.
3. The :class:`~streamer.engine.analysis.Worker` analyses it beside the loop (a worker with
   a ``frame_share`` only in the window its :class:`~streamer.engine.analysis.FrameBudget`
   leaves after each frame); the result is triggered at the engine time it comes back and
   sent to the outputs as an :class:`AcceptedEvent`. A busy channel makes texts wait and
   coalesce (one per sender), never frames.

Params changes are engine events too: :meth:`set_params` checks them at once
(:class:`ConfigError`), they merge while pending, and at most one is applied every
``params_interval`` seconds, then sent to every output (``send_params``) — so the recording
holds them and a replay re-applies them. The engine reads time only through its
:class:`~streamer.engine.clock.Clock`.

Two hooks serve chat inputs: a text whose ``meta`` names a *mood group* configured with
:meth:`Engine.configure_mood` goes through that group's
:class:`~streamer.animation.mood.MoodMixer` (a busy channel shows its blended mood, a quiet
one each line), and :meth:`Engine.withdraw` takes back texts that have not moved the face
yet (a moderator removed them).

With ``corrections`` (the streamer's, kept per channel), a text is analysed with its
channel's corrections nudging the sentence reader, and each reading is moved by its
channel's corrections as it comes back from the worker, before it is triggered
(:mod:`streamer.corrections.desk`).
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import gc
import logging
import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Any, Final

from streamer.animation import AnimationConfig, Animator, Target
from streamer.animation.mood import MoodConfig, MoodGroups
from streamer.animation.pronunciation import default_lexicon
from streamer.animation.speech import Utterance, check_duration
from streamer.animation.steps import Steps
from streamer.contract.controls import Controls
from streamer.contract.fanout import Fanout
from streamer.contract.frame import (
    TRIGGER_KEY,
    AcceptedEvent,
    ActionEvent,
    ControlsEvent,
    CorrectionEvent,
    Frame,
    ParamsEvent,
    TextEvent,
    TriggerEvent,
)
from streamer.contract.ports import (
    ActionTaker,
    Audience,
    ControlsListener,
    CorrectionListener,
    EngineInfo,
    Output,
)
from streamer.contract.ratelimit import RateConfig, TokenBucket
from streamer.corrections.desk import CorrectionDesk
from streamer.corrections.files import CorrectionFiles
from streamer.engine.analysis import (
    Analyser,
    Expression,
    FrameBudget,
    InlineWorker,
    Outcome,
    Worker,
    params_dict,
)
from streamer.engine.analysis_queue import (
    DEFAULT_MAX_WAIT,
    DEFAULT_MAX_WAITING,
    AnalysisQueue,
    Sender,
)
from streamer.engine.clock import Clock, FrameClock, MonotonicClock, Tick
from streamer.engine.flood import FloodRule
from streamer.engine.linelog import VISIBLE, LineLog, top_emotion
from streamer.errors import ConfigError, KanseiError
from streamer.logs import RateLimitedLog
from streamer.triggers import Decision, Matcher, Trigger, line_of
from streamer.triggers.spec import DEFAULT_ACTION_HOLD

__all__ = ["Analyser", "Engine", "Expression", "settle_heap"]  # the protocols: re-exported

log = logging.getLogger(__name__)

#: Frames between sweeps of idle flood-rule senders (about 4 s at 60 fps).
_FORGET_EVERY: Final = 256
#: Longest text the mouth says (characters; about two minutes of speech).
MAX_SPOKEN_CHARS: Final = 2000
#: Pieces of speech layout (each :data:`~streamer.animation.steps.STEP` words or items) a
#: tick may do, and the time after which it stops sooner: under a millisecond a tick, so
#: laying out a long line never holds up a frame (a 2,000-character line takes 25-50 frames).
LAYOUT_STEPS_PER_TICK: Final = 3
LAYOUT_SECONDS_PER_TICK: Final = 0.001
#: Seconds between two applied params changes (more often, they merge).
DEFAULT_PARAMS_INTERVAL: Final = 0.1
#: Lines dropped before analysis told one by one to the outputs, per second (bursts of
#: twice that): a flood of chat over its rates must not become a flood of messages to every
#: viewer. Beyond it they are still counted and listed (:meth:`Engine.control_status`).
TOLD_RATE: Final = 20.0

def settle_heap() -> None:
    """Collect once, then freeze every object alive (the loaded model) out of the collector.

    A full collection over the model's objects costs ~50 ms here — three frames — and would
    otherwise happen at a random tick; frozen, later collections only walk new objects.
    Then hand the heap's free pages back to the system where the C library can (glibc:
    loading the model frees large temporaries, ~7 MB the process would otherwise keep).
    """
    gc.collect()
    gc.freeze()
    _trim_malloc()


def _trim_malloc() -> None:
    try:
        trim = ctypes.CDLL(None).malloc_trim
    except (AttributeError, OSError, TypeError):  # not glibc (macOS, Windows, musl)
        return
    trim(0)


def _act(action: ActionEvent, output: ActionTaker) -> None:
    output.send_action(action)


class Engine:
    def __init__(
        self,
        analyser: Analyser,
        *,
        clock: Clock | None = None,
        fps: float = 60.0,
        animation: AnimationConfig | None = None,
        rate: RateConfig | None = None,
        outputs: Sequence[Output] = (),
        worker: Worker | None = None,
        max_waiting: int = DEFAULT_MAX_WAITING,
        max_wait: float = DEFAULT_MAX_WAIT,
        params_interval: float = DEFAULT_PARAMS_INTERVAL,
        rest: bool = False,
        speak_all: bool = False,
        controls: Mapping[str, Any] | None = None,
        triggers: Sequence[Trigger] = (),
        corrections: CorrectionFiles | None = None,
    ) -> None:
        self.analyser = analyser
        #: Mouth every accepted text, not only those marked ``speak``.
        self.speak_all = speak_all
        self.clock: Clock = clock or MonotonicClock()
        self.fps = fps
        self.animator = Animator(animation)
        self.rate = rate or RateConfig()
        self.outputs: list[Output] = list(outputs)
        #: inputs that carry out trigger actions too (Streamer.bot's DoAction)
        self.actors: list[ActionTaker] = []
        self.worker: Worker = worker or InlineWorker()
        share = self.worker.frame_share
        self._budget = None if share is None else FrameBudget(share, 1.0 / fps)
        self.params_interval = params_interval
        #: Rest while nobody receives frames (every output an unwatched Audience, no one
        #: subscribed to :attr:`frames`).
        self.rest = rest
        self._audiences: list[Audience] | None = None
        self.frames: Fanout[Frame] = Fanout()
        self.events: Fanout[AcceptedEvent] = Fanout()
        self._frame_clock = FrameClock(self.clock, fps)
        self._start: float | None = None
        self._last_t = 0.0
        self._flood: FloodRule[Sender, TextEvent] = FloodRule(self.rate)
        # Texts waiting for the worker: one per sender, oldest first.
        self._waiting = AnalysisQueue(self.reject, max_waiting=max_waiting, max_wait=max_wait)
        self._running = 0
        self._dispatching = False
        #: Set once run() has closed the worker: an analysis that finishes after it (its
        #: thread or child ends it) starts no other.
        self._closed = False
        self._finished: tuple[TextEvent, AcceptedEvent | None] | None = None
        self._next_analyser: Analyser | None = None
        self._params_from: Sender = ("api", "")
        self._params_t = -math.inf
        self._next_id = 1
        self._last_event = 0
        self.frame_count = 0
        self.lateness: deque[float] = deque(maxlen=100_000)
        self._failures: dict[int, RateLimitedLog] = {}
        self._analysis_log = RateLimitedLog(log, "analysis failed; text dropped", first=3)
        self._moods = MoodGroups()
        self._running_events: list[TextEvent] = []  # being analysed (capacity: a few)
        self._withdrawn: set[int] = set()  # ids of those taken back
        self.withdrawn = 0
        # The spoken line being laid out, a few words a tick, and its engine time. One:
        # the mouth says only the newest line, so a newer one replaces it.
        self._layout: tuple[Steps[Utterance], float] | None = None
        self.layouts_replaced = 0  # spoken lines replaced before they were laid out
        self._animation = self.animator.config  # before the hold/fade controls
        self.controls = Controls(hold=self._animation.hold_base, fade=self._animation.release)
        if controls:
            self._apply_controls(self.controls.changed(controls, "controls"), 0.0)
        #: every line that did or did not move the face, counted by reason
        self.lines = LineLog()
        self.matcher = Matcher(triggers)
        self._told = TokenBucket(RateConfig(TOLD_RATE, int(2 * TOLD_RATE)), 0.0)
        self.untold = 0  # dropped lines counted but not sent one by one (over TOLD_RATE)
        #: the streamer's corrections (None: not taken, e.g. with --mode paper)
        self.corrections = None if corrections is None else CorrectionDesk(
            corrections, self.clock.now, self._tell_correction, event_time=self._event_time)
        self._correction_log = RateLimitedLog(log, "corrections not applied to a line",
                                              first=3)

    # -- information ----------------------------------------------------------------
    @property
    def info(self) -> EngineInfo:
        return EngineInfo(
            fps=self.fps,
            params=params_dict(self.analyser.params),
            animation=dataclasses.asdict(self.animator.config),
            controls=self.controls.to_dict(),
        )

    @property
    def skipped(self) -> int:
        return self._frame_clock.skipped

    @property
    def rested(self) -> int:
        """Frames not made because nobody was watching."""
        return self._frame_clock.rested

    @property
    def backlog(self) -> int:
        """Texts waiting for analysis or running (the global budget's fill)."""
        return len(self._waiting) + self._running

    @property
    def dropped(self) -> int:
        """Texts dropped by the global analysis budget (``max_waiting`` senders)."""
        return self._waiting.dropped

    @property
    def stale(self) -> int:
        """Texts dropped after waiting longer than ``max_wait``."""
        return self._waiting.stale

    @property
    def coalesced(self) -> int:
        """Texts replaced in the analysis queue by a newer one of their sender."""
        return self._waiting.coalesced

    def now(self) -> float:
        """Engine time: seconds since :meth:`run` started (0 before)."""
        return 0.0 if self._start is None else self.clock.now() - self._start

    # -- params ---------------------------------------------------------------------
    def set_params(self, changes: Mapping[str, Any], source: str = "api",
                   client: str = "") -> Mapping[str, Any]:
        """Check ``changes`` now (:class:`ConfigError` if invalid) and apply them within
        ``params_interval``; the parameters that will then apply."""
        base = self._next_analyser or self.analyser
        try:
            candidate = base.with_params(**changes)
        except KanseiError:
            raise
        except (TypeError, ValueError, OverflowError) as exc:
            raise ConfigError(f"bad params: {exc}") from None
        self._next_analyser = candidate
        self._params_from = (source, client)
        self._apply_params(self._last_t)
        return params_dict(candidate.params)

    def _apply_params(self, t: float) -> None:
        if self._next_analyser is None or t - self._params_t < self.params_interval:
            return
        self.analyser, self._next_analyser = self._next_analyser, None
        self._params_t = t
        event = ParamsEvent(t, params_dict(self.analyser.params), *self._params_from)
        self._send(lambda output: output.send_params(event), "params", 0)

    # -- text -----------------------------------------------------------------------
    def submit(self, event: TextEvent) -> AcceptedEvent | None:
        """Take ``event``: the accepted event if it was analysed at once (an inline worker
        with nothing queued), else None (queued, coalesced or analysing). Raises
        :class:`~streamer.errors.InputError` for text the pipeline refuses."""
        self.analyser.check(event.text)
        if self._speaks(event):
            check_duration(event.duration)
        t = self._event_time()
        key = (event.source, event.client)
        replaced = self._flood.pending(key)
        item = self._flood.offer(key, event, t)
        if replaced is not None and replaced is not self._flood.pending(key) \
                and replaced is not item:
            self.reject(replaced, "rate")
        if item is None:
            return None
        self._queue(key, item)
        finished = self._finished
        return finished[1] if finished is not None and finished[0] is item else None

    def _speaks(self, event: TextEvent) -> bool:
        return event.speak or self.speak_all

    def _event_time(self) -> float:
        # Between the previous frame and the next one, so the next frame already shows it.
        t = self.now()
        next_t = self._last_t + 1.0 / self.fps
        return max(self._last_t, min(t, next_t - 1e-4))

    def _queue(self, key: Sender, event: TextEvent) -> None:
        if self._waiting.put(key, event, self.clock.now()):
            self._dispatch()

    def _dispatch(self) -> None:
        if self._dispatching:
            return  # an inline worker finished inside run(): the loop below goes on
        if self._closed:
            return  # stopped: the waiting texts stay waiting
        self._dispatching = True
        try:
            self._apply_params(self._last_t)
            self._waiting.drop_stale(self.clock.now())
            while (event := self._waiting.first()) is not None \
                    and self._running < self.worker.capacity:
                started = self.clock.now()
                if self._budget is not None:
                    if not self._budget.allows(len(event.text), started, self._running):
                        break  # waits for the window after the next frame
                    self._budget.started()
                self._waiting.pop_first()
                self._running += 1
                self._running_events.append(event)
                self.worker.run(self._analyser_for(event), event.text,
                                functools.partial(self._done, event, started))
        finally:
            self._dispatching = False

    def _analyser_for(self, event: TextEvent) -> Analyser:
        """The analyser ``event`` is read with: its channel's corrections nudge the
        sentence reader (:meth:`CorrectionDesk.analyser_for`)."""
        if self.corrections is None:
            return self.analyser
        try:
            analyser: Analyser = self.corrections.analyser_for(event, self.analyser)
        except Exception:  # a reading without them beats no reading
            self._correction_log("from %s/%s", event.source, event.client, exc_info=True)
            return self.analyser
        return analyser

    def _done(self, event: TextEvent, started: float, outcome: Outcome) -> None:
        self._running -= 1
        if self._budget is not None:
            self._budget.finished(len(event.text), self.clock.now() - started)
        self._running_events = [e for e in self._running_events if e is not event]
        if id(event) in self._withdrawn:
            self._withdrawn.discard(id(event))
            self._finished = (event, None)  # taken back while it was being analysed
        else:
            self._finished = (event, self._accept(event, outcome))
        self._dispatch()

    def _accept(self, event: TextEvent, outcome: Outcome) -> AcceptedEvent | None:
        if isinstance(outcome, BaseException):
            self._analysis_log("from %s/%s: %s", event.source, event.client, outcome,
                               exc_info=not isinstance(outcome, KanseiError))
            return None
        expr: Expression = outcome
        if self.corrections is not None:
            try:
                expr = self.corrections.reading(event, expr)
            except Exception:  # a reading without them beats no reading
                self._correction_log("from %s/%s", event.source, event.client, exc_info=True)
        t = self._event_time()
        gain = 1.0 if event.intensity is None else event.intensity
        target = Target.from_expression(expr, gain)
        analysis = expr.to_dict()
        reason = self._why_not(target, analysis)
        if reason != "paused" and self._speaks(event):
            self._speak(event, t)
            reason = None  # the mouth moves through it
        if reason in (None, "calm", "unknown"):
            # A calm line still counts in its channel's mood (it calms it down).
            self._show(event, target, t)
        trigger = event.meta.get(TRIGGER_KEY) if event.meta else None
        accepted = AcceptedEvent(self._next_id, t, event, analysis, reason is None, reason,
                                 trigger if isinstance(trigger, str) else None)
        self._next_id += 1
        self._last_event = accepted.id
        top = top_emotion(target.emotions)
        self._note(accepted, top)
        if self.corrections is not None:
            self.corrections.seen(accepted, top if reason != "calm" else None)
        self.events.publish(accepted)
        self._send(lambda output: output.send_event(accepted), "event", accepted.id)
        return accepted

    def _why_not(self, target: Target, analysis: Mapping[str, Any]) -> str | None:
        """Why a reading does not move the face (None: it does)."""
        if self.controls.paused:
            return "paused"
        if target.is_neutral:
            return "unknown" if analysis.get("unknown") and not analysis.get("words") \
                else "calm"
        caps = self.animator.caps
        if caps.trivial:
            return None
        if caps.scale(target.emotions) * max(target.au.values()) >= VISIBLE:
            return None
        if any(v > 0.0 and e in self.controls.off for e, v in target.emotions.items()):
            return "off"
        return "capped"

    def _note(self, accepted: AcceptedEvent, top: str | None = None) -> None:
        event = accepted.event
        self.lines.line({"id": accepted.id, "t": round(accepted.t, 3), "source": event.source,
                         "user": event.user, "text": event.text[:200], "moved": accepted.moved,
                         "reason": accepted.reason, "trigger": accepted.trigger, "top": top})

    # -- what did not move the face, controls, triggers -----------------------------------
    def reject(self, event: TextEvent, reason: str, trigger: str | None = None) -> None:
        """``event`` will not move the face, for ``reason`` (:data:`REASONS`): an
        ``analysis`` with id 0 to the outputs, and counted."""
        if trigger is None:
            named = event.meta.get(TRIGGER_KEY) if event.meta else None
            trigger = named if isinstance(named, str) else None
        t = self._event_time()
        accepted = AcceptedEvent(0, t, event, {}, False, reason, trigger)
        self._note(accepted)
        if not self._told.take(t):
            self.untold += 1
            return
        self._send(lambda output: output.send_event(accepted), "event", 0)

    def controls_dict(self) -> dict[str, Any]:
        return self.controls.to_dict()

    def set_controls(self, changes: Mapping[str, Any], source: str = "api",
                     user: str = "") -> Mapping[str, Any]:
        """Check ``changes`` (:class:`ConfigError` naming the bad one) and apply them now;
        told to every output that listens (the WebSocket clients, the recording)."""
        new = self.controls.changed(changes)
        t = self._event_time()
        self._apply_controls(new, t)
        event = ControlsEvent(t, new.to_dict(), source, user)
        for output in self.outputs:
            if isinstance(output, ControlsListener):
                self._send_one(output, lambda o: o.send_controls(event), "controls")
        return event.controls

    def _apply_controls(self, new: Controls, t: float) -> None:
        animator = self.animator
        animator.set_paused(new.paused, t)
        animator.caps = new.ceilings
        base = self._animation
        if (new.hold, new.fade) != (base.hold_base, base.release) \
                or animator.config is not base:
            animator.config = dataclasses.replace(
                base, hold_base=new.hold, hold_min=min(base.hold_min, new.hold),
                hold_max=max(base.hold_max, new.hold), release=new.fade)
        self.controls = new

    def set_triggers(self, triggers: Sequence[Trigger]) -> None:
        """Replace the triggers (a hot reload): the cooldowns of those kept go on."""
        self.matcher = self.matcher.replaced(triggers)

    def match_triggers(self, event: TextEvent) -> TextEvent | None:
        """Run the triggers on ``event``: each one that matched is told to the outputs
        (fired or held back), the one that fired acts. The event to read on — ``event``,
        naming in its meta the trigger that matched but was held back, or for a ``speak``
        trigger the event mouthed and naming it — or None if a trigger took the line."""
        if not self.matcher.triggers:
            return event
        t = self._event_time()
        decisions = self.matcher.match(line_of(event.text, event.client, event.meta), t)
        fired: Decision | None = None
        for decision in decisions:
            self._tell_trigger(TriggerEvent(t, decision.trigger.name, decision.fired,
                                            decision.held, event.source, event.user))
            if decision.fired:
                fired = decision
        if fired is None:
            if not decisions:
                return event
            # Held back: the line goes on as ordinary chat, naming the trigger it matched.
            return dataclasses.replace(event, meta=MappingProxyType(
                {**event.meta, TRIGGER_KEY: decisions[0].trigger.name}))
        trigger = fired.trigger
        action = trigger.action
        if action.target is not None and not self.controls.paused:
            self.animator.trigger(action.target, t, hold=action.hold,
                                  pinned=trigger.priority > 0)
        for kind, name in action.outputs:
            act = ActionEvent(t, kind, name, action.value, action.hold or DEFAULT_ACTION_HOLD,
                              trigger.name, action.vrchat_type or "")
            for output in (*self.outputs, *self.actors):
                if isinstance(output, ActionTaker):
                    self._send_one(output, functools.partial(_act, act), "action")
        if action.speak:
            return dataclasses.replace(event, speak=True, meta=MappingProxyType(
                {**event.meta, TRIGGER_KEY: trigger.name}))
        self.reject(event, "trigger", trigger.name)
        return None

    def _tell_correction(self, event: CorrectionEvent) -> None:
        for output in self.outputs:
            if isinstance(output, CorrectionListener):
                self._send_one(output, lambda o: o.send_correction(event), "correction")

    def _tell_trigger(self, event: TriggerEvent) -> None:
        for output in self.outputs:
            if isinstance(output, ControlsListener):
                self._send_one(output, lambda o: o.send_trigger(event), "trigger")

    def control_status(self) -> dict[str, Any]:
        """The control page's ``reasons``, ``triggers`` and ``recent`` (JSON-ready)."""
        status = self.lines.snapshot()
        status["triggers"] = self.matcher.status(self._last_t)
        return status

    def _speak(self, event: TextEvent, t: float) -> None:
        # Laid out by the ticks, LAYOUT_STEPS_PER_TICK pieces each (laying out 2,000
        # characters at once took 25-35 ms: two frames, and fifty speakers held the loop for
        # over a second). A spoken text longer than MAX_SPOKEN_CHARS mouths its beginning
        # only, over its share of the duration.
        text, duration = event.text, event.duration
        if len(text) > MAX_SPOKEN_CHARS:
            if duration is not None:
                duration *= MAX_SPOKEN_CHARS / len(text)
            text = text[:MAX_SPOKEN_CHARS]
        if self._layout is not None:
            self.layouts_replaced += 1
        self._layout = (self.animator.speech.layout_steps(text, duration), t)

    def _lay_out(self) -> None:
        """Go on laying out the newest spoken line; once done, the mouth says it from the
        time it was accepted (its words keep their times; a long line's first frames are
        skipped rather than the whole line running late)."""
        if self._layout is None:
            return
        steps, t = self._layout
        started = self.clock.now()
        for _ in range(LAYOUT_STEPS_PER_TICK):
            try:
                next(steps)
            except StopIteration as stop:
                self._layout = None
                line: Utterance = stop.value
                self.animator.speech.say(line.shifted(t))
                return
            if self.clock.now() - started >= LAYOUT_SECONDS_PER_TICK:
                return

    # -- chat hooks: mood groups, withdrawal ----------------------------------------------
    def configure_mood(self, group: str, config: MoodConfig) -> None:
        """Texts whose ``meta["mood"]`` is ``group`` blend into one mood (see
        :mod:`streamer.animation.mood`); other texts, and unknown groups, show as themselves."""
        self._moods.configure(group, config)

    def _show(self, event: TextEvent, target: Target, t: float) -> None:
        if self._moods.fold(target, event.meta, t):
            return  # folded into the group's mood
        if not target.is_neutral:
            self.animator.trigger(target, t)

    def withdraw(self, match: Callable[[TextEvent], bool]) -> int:
        """Take back every text ``match`` accepts that has not moved the face yet: pending
        in the flood rule, waiting for analysis, or being analysed. How many."""
        taken: list[TextEvent] = []

        def take(event: TextEvent) -> bool:
            if match(event):
                taken.append(event)
                return True
            return False

        removed = self._flood.withdraw(take)
        for event in taken:
            self.reject(event, "removed")
        removed += self._waiting.withdraw(match)
        for event in self._running_events:
            if match(event):
                self._withdrawn.add(id(event))
                self.reject(event, "removed")
                removed += 1
        self.withdrawn += removed
        return removed

    def _release_pending(self, t: float) -> None:
        # Only senders with something pending: the tick must not cost O(senders ever seen).
        for key, item in self._flood.release(t):
            self._queue(key, item)

    @property
    def senders(self) -> int:
        """Senders the flood rule currently remembers."""
        return len(self._flood)

    @property
    def pending(self) -> int:
        """Senders whose newest text waits for a flood-rule token."""
        return len(self._flood.waiting)

    # -- frames ---------------------------------------------------------------------
    def tick(self, tick: Tick) -> Frame:
        """Produce, publish and send the frame for ``tick`` (public for replay/tests)."""
        # An analysis thread waits meanwhile: each write of the frame gives up the lock,
        # and taking it back behind a running analysis costs up to a switch interval.
        self.worker.hold()
        try:
            return self._tick(tick)
        finally:
            budget = self._budget
            self.worker.release(math.inf if budget is None or self._start is None
                                else budget.left(self.clock.now()))

    def _tick(self, tick: Tick) -> Frame:
        self._last_t = tick.t
        self._apply_params(tick.t)
        self._release_pending(tick.t)
        if tick.index % _FORGET_EVERY == 0:
            self._flood.forget_idle(tick.t)
        self._lay_out()
        state = self.animator.sample(tick.t)
        au, emotions = state.au, state.emotions
        if self._moods:
            weight = self.controls.mood_weight * self.animator.pause.gain(tick.t)
            au, emotions = self._moods.layered(au, emotions, weight, self.animator.caps, tick.t)
        frame = Frame(tick.index, tick.t, au, emotions, self._last_event,
                      state.head, state.gaze, state.visemes)
        self.frame_count += 1
        self.lateness.append(tick.lateness)
        self.frames.publish(frame)
        self._send(lambda output: output.send_frame(frame), "frame", frame.seq)
        if self._budget is not None and self._start is not None:
            self._budget.open(self._start + (tick.index + 1) / self.fps)
            self._dispatch()
        return frame

    def _send(self, send: Callable[[Output], None], what: str, number: int) -> None:
        for output in self.outputs:
            self._send_one(output, send, what, number)

    def _send_one(self, output: Any, send: Callable[[Any], None], what: str,
                  number: int = 0) -> None:
        try:
            send(output)
        except Exception:
            # Whatever an output does wrong, the clock goes on: the traceback the first
            # time, then a count now and then (not 60 tracebacks a second).
            failures = self._failures.get(id(output))
            if failures is None:
                failures = self._failures[id(output)] = RateLimitedLog(
                    log, f"output {output!r} failed; continuing", level=logging.ERROR)
            failures("on %s %d", what, number, exc_info=True)

    def _resting(self) -> bool:
        if self._audiences is None or len(self.frames):
            return False
        return not any(audience.watched for audience in self._audiences)

    def _watch_outputs(self) -> None:
        """Rest only if every output can say whether it is watched."""
        audiences: list[Audience] = [o for o in self.outputs if isinstance(o, Audience)]
        if not self.rest or len(audiences) != len(self.outputs):
            self._audiences = None
            return
        for audience in audiences:
            audience.on_watched(self._frame_clock.wake)
        self._audiences = audiences

    async def run(self) -> None:
        """Tick until :meth:`stop`."""
        # Parse the pronouncing dictionary (0.1 s, once per process) before the first frame,
        # not inside the tick that gets the first spoken line.
        default_lexicon()
        self._start = self.clock.now()
        if not math.isfinite(self._start):
            raise ConfigError("clock returned a non-finite time")
        self.worker.start()
        self._closed = False
        self._watch_outputs()
        try:
            await self._frame_clock.run(self.tick, self._start, resting=self._resting)
        finally:
            self._closed = True
            self.worker.close()

    def stop(self) -> None:
        self._frame_clock.stop()
