"""The real-time engine (the runtime): frame clock, analysis, the engine loop and settings.

What adapters use to talk to it is :mod:`streamer.contract`.
"""

from __future__ import annotations

from streamer.engine.clock import Clock, FakeClock, FrameClock, MonotonicClock
from streamer.engine.engine import Engine

__all__ = ["Clock", "Engine", "FakeClock", "FrameClock", "MonotonicClock"]
