"""Play a recording back to outputs at its original timing, through the same clock."""

from __future__ import annotations

from collections.abc import Sequence

from streamer.engine.clock import Clock
from streamer.engine.frame import AcceptedEvent, Frame
from streamer.engine.ports import Output
from streamer.errors import ConfigError
from streamer.wire.recording import Recording

__all__ = ["Player"]


class Player:
    """Sends a recording's events and frames to ``outputs`` at ``t / speed`` after start.

    Frames are never skipped or re-timed: a replay re-recorded holds the same frames.
    """

    def __init__(self, recording: Recording, outputs: Sequence[Output], clock: Clock,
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
        items: list[tuple[float, int, AcceptedEvent | Frame]] = [
            (e.t, 0, e) for e in self.recording.events
        ]
        items += [(f.t, 1, f) for f in self.recording.frames]
        # Stable: events before frames of the same instant, as they were recorded.
        items.sort(key=lambda item: (item[0], item[1]))
        start = self.clock.now()
        for t, _, item in items:
            if self._stopping:
                break
            await self.clock.sleep_until(start + t / self.speed)
            for output in self.outputs:
                if isinstance(item, Frame):
                    output.send_frame(item)
                else:
                    output.send_event(item)
            if isinstance(item, Frame):
                self.sent += 1
        return self.sent
