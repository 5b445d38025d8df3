"""Play a recording back to outputs at its original timing, through the same clock.

The player pulls items one at a time from its source (a
:class:`~streamer.wire.recording.RecordingReader` streams them off the disk, so a replay holds
one line in memory however long the recording), sleeps until each one's time and hands it to
every output. An item stamped earlier than the one before it (a hand-edited file) is sent at
once: time never runs backwards.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any, Final, Protocol

from streamer.contract.frame import (
    AcceptedEvent,
    ControlsEvent,
    CorrectionEvent,
    Frame,
    ParamsEvent,
    TriggerEvent,
)
from streamer.contract.ports import ControlsListener, CorrectionListener, Output
from streamer.engine.clock import Clock
from streamer.errors import ConfigError

__all__ = ["Player", "Source"]

Item = AcceptedEvent | ParamsEvent | Frame | ControlsEvent | TriggerEvent | CorrectionEvent


class Source(Protocol):
    """Where a player's items come from, in time order."""

    def items(self) -> Iterator[Item]: ...

def _controls(output: Output, item: ControlsEvent) -> None:
    # The controls' effect is in the recorded frames already; the change is told again,
    # as coming from the replay, to outputs that listen (a viewer's control page).
    if isinstance(output, ControlsListener):
        output.send_controls(dataclasses.replace(item, source="replay"))


def _correction(output: Output, item: CorrectionEvent) -> None:
    # Told as recorded; a replay does not change the files corrections are kept in.
    if isinstance(output, CorrectionListener):
        output.send_correction(item)


def _trigger(output: Output, item: TriggerEvent) -> None:
    if isinstance(output, ControlsListener):
        output.send_trigger(item)


#: What each kind of recorded item is handed to an output with.
_SEND: Final[Mapping[type, Callable[[Output, Any], None]]] = {
    ParamsEvent: lambda output, item: output.send_params(item),
    AcceptedEvent: lambda output, item: output.send_event(item),
    Frame: lambda output, item: output.send_frame(item),
    ControlsEvent: _controls,
    TriggerEvent: _trigger,
    CorrectionEvent: _correction,
}


class Player:
    """Sends a recording's events, params changes and frames to ``outputs`` at
    ``t / speed`` after start.

    Frames are never skipped or re-timed: a replay re-recorded holds the same frames.
    """

    def __init__(self, recording: Source, outputs: Sequence[Output], clock: Clock,
                 speed: float = 1.0) -> None:
        if not speed > 0:
            raise ConfigError(f"--speed must be > 0, got {speed}")
        self.recording = recording
        self.outputs = list(outputs)
        self.clock = clock
        self.speed = speed
        self.sent = 0
        self._stopping = False

    def stop(self) -> None:
        self._stopping = True

    async def run(self) -> int:
        """Play to the end (or :meth:`stop`); the number of frames sent."""
        start = self.clock.now()
        for item in self.recording.items():
            if self._stopping:
                break
            await self.clock.sleep_until(start + item.t / self.speed)
            send = _SEND[type(item)]
            for output in self.outputs:
                send(output, item)
            if type(item) is Frame:
                self.sent += 1
        return self.sent
