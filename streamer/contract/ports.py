"""The seams every adapter plugs into: outputs receive frames, inputs push text events.

Adding an avatar protocol (VMC, VRChat OSC, VTube Studio) means writing one more
:class:`Output`; adding a chat source (Twitch/IRC) means one more :class:`Input` that calls
the sink with :class:`~streamer.contract.frame.TextEvent` s. The engine knows neither; each
adapter declares itself in :mod:`streamer.contract.registry`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from streamer.animation.mood import MoodConfig
from streamer.contract.frame import (
    AcceptedEvent,
    ActionEvent,
    ControlsEvent,
    CorrectionEvent,
    Frame,
    ParamsEvent,
    TextEvent,
    TriggerEvent,
)
from streamer.triggers.spec import Trigger
from streamer.vocab import AU_NAMES, EMOTIONS, GAZE_AXES, HEAD_AXES, VISEMES

if TYPE_CHECKING:
    from streamer.corrections.desk import CorrectionDesk

__all__ = ["ActionTaker", "Audience", "BotDoor", "BotGate", "Control", "ControlsListener",
           "CorrectionListener",
           "EngineInfo", "EventSink", "Input", "LinkBoard", "LinkState", "LinkStatus", "Output",
           "Reporting"]


@dataclass(frozen=True, slots=True)
class EngineInfo:
    """What an output needs to know before the first frame (hello message, file header)."""

    fps: float
    params: Mapping[str, Any] = field(default_factory=dict)
    animation: Mapping[str, Any] = field(default_factory=dict)
    au_names: tuple[str, ...] = AU_NAMES
    emotions: tuple[str, ...] = EMOTIONS
    head_axes: tuple[str, ...] = HEAD_AXES
    gaze_axes: tuple[str, ...] = GAZE_AXES
    visemes: tuple[str, ...] = VISEMES
    #: False for a replay: nothing sent to it changes the face.
    live: bool = True
    #: the live controls at start (:meth:`streamer.contract.controls.Controls.to_dict`)
    controls: Mapping[str, Any] = field(default_factory=dict)


#: Called by inputs with each event; returns the accepted event, or None if it was coalesced.
EventSink = Callable[[TextEvent], AcceptedEvent | None]


class Output(Protocol):
    async def start(self, info: EngineInfo) -> None: ...

    def send_frame(self, frame: Frame) -> None:
        """Called once per frame inside the tick: must not block (queue or drop instead)."""

    def send_event(self, event: AcceptedEvent) -> None:
        """Called once per accepted text event."""

    def send_params(self, event: ParamsEvent) -> None:
        """Called when the synthesis parameters changed."""

    async def close(self) -> None: ...


@runtime_checkable
class Audience(Protocol):
    """An output whose frames only matter while someone receives them (a server's clients).

    Optional: an output without it is always watched. While every output is an unwatched
    audience the engine rests — no frame is made, no wake-up at all — and the first peer to
    arrive wakes it; the face is a function of time, so nothing is lost.
    """

    @property
    def watched(self) -> bool:
        """Someone receives this output's frames now."""

    def on_watched(self, wake: Callable[[], None]) -> None:
        """Call ``wake`` (in the loop's thread) whenever a first peer arrives."""


@runtime_checkable
class ControlsListener(Protocol):
    """An output that also hears control changes and trigger matches (optional: the
    WebSocket server tells its clients, the recorder writes them down)."""

    def send_controls(self, event: ControlsEvent) -> None: ...

    def send_trigger(self, event: TriggerEvent) -> None: ...


@runtime_checkable
class CorrectionListener(Protocol):
    """An output that hears the streamer's corrections, added and undone (optional: the
    WebSocket server tells its clients, the recorder writes them down)."""

    def send_correction(self, event: CorrectionEvent) -> None: ...


@runtime_checkable
class ActionTaker(Protocol):
    """An output that carries out trigger actions of its own kind (a VTS hotkey, a VRChat
    parameter, a VMC clip); optional. Must not block."""

    def send_action(self, action: ActionEvent) -> None: ...


class LinkState(Enum):
    """Where an output's or a source's link stands, in the words the control page shows."""

    CONNECTING = "connecting"
    AUTHORISING = "authorising"  # connected, logging in / waiting for the user's Allow
    CONNECTED = "connected"
    RETRYING = "retrying"  # lost or refused; the next attempt is scheduled
    SENDING = "sending"  # connectionless (UDP): datagrams go out, nobody answers
    STOPPED = "stopped"  # not trying any more (denied, fatal error, closed)


@dataclass(frozen=True, slots=True)
class LinkStatus:
    """One link of an output or a chat source (a chat input has one per channel)."""

    name: str
    state: LinkState
    detail: str = ""

    @classmethod
    def retrying(cls, name: str, at: float, now: float) -> LinkStatus:
        """Waiting for the next attempt at loop time ``at`` (whole seconds, rounded up)."""
        left = math.ceil(at - now)
        return cls(name, LinkState.RETRYING, f"retrying in {left} s" if left > 0
                   else "retrying now")


@runtime_checkable
class Reporting(Protocol):
    """An output or input with a connection state (optional: the control page lists it)."""

    def status(self, now: float) -> Sequence[LinkStatus]:
        """Its links now; ``now`` is the event loop's time (retry deadlines are on it)."""


@runtime_checkable
class LinkBoard(Protocol):
    """An output that shows the others' links (the WebSocket server's control page)."""

    def show_links(self, outputs: Sequence[Reporting], sources: Sequence[Reporting]) -> None:
        """The outputs and sources to report on, once every adapter has started."""


@runtime_checkable
class BotGate(Protocol):
    """An input that judges bots' lines by its own policy (the chat input: bot filter,
    allow/deny, rates, roles, mood and triggers, one policy for every source)."""

    def take_bot(self, event: TextEvent, trigger: str) -> None:
        """A bot's line (``trigger``: a trigger it asks for by name, or "")."""


@runtime_checkable
class BotDoor(Protocol):
    """An output that takes bots' lines in (the WebSocket server's ``POST /api/event``)."""

    def use_gate(self, gate: BotGate) -> None:
        """From now on, hand bots' lines to ``gate`` instead of straight to the engine."""


class Input(Protocol):
    async def start(self, sink: EventSink) -> None:
        """Begin delivering events to ``sink`` (returns once listening)."""

    async def close(self) -> None: ...


class Control(Protocol):
    """What inputs drive: :class:`streamer.engine.Engine` (None in a replay)."""

    def submit(self, event: TextEvent) -> AcceptedEvent | None: ...
    def set_params(self, changes: Mapping[str, Any], source: str = "api",
                   client: str = "") -> Mapping[str, Any]: ...
    def configure_mood(self, group: str, config: MoodConfig) -> None:
        """Texts whose ``meta["mood"]`` is ``group`` blend into one mood (chat channels)."""
    def withdraw(self, match: Callable[[TextEvent], bool]) -> int:
        """Take back texts ``match`` accepts that have not moved the face yet."""
    def reject(self, event: TextEvent, reason: str, trigger: str | None = None) -> None:
        """``event`` will not move the face, for ``reason``: told to the outputs (an
        ``analysis`` with id 0) and counted."""
    def set_controls(self, changes: Mapping[str, Any], source: str = "api",
                     user: str = "") -> Mapping[str, Any]:
        """Change the live controls (:class:`~streamer.errors.ConfigError` if invalid);
        the controls as they now apply."""
    def match_triggers(self, event: TextEvent) -> TextEvent | None:
        """Run the triggers on ``event``: the event to read on, or None if a trigger
        took the line."""
    def set_triggers(self, triggers: Sequence[Trigger]) -> None:
        """Replace the triggers (the cooldowns of those kept go on)."""
    def controls_dict(self) -> dict[str, Any]:
        """The live controls as they apply now."""
    def control_status(self) -> dict[str, Any]:
        """The control page's ``reasons``, ``triggers`` and ``recent``."""
    @property
    def corrections(self) -> CorrectionDesk | None:
        """The streamer's corrections (None: not taken, e.g. with ``--mode paper``)."""
