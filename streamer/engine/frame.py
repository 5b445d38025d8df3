"""Values the engine hands to its outputs: frames and accepted text events."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["AcceptedEvent", "Frame", "TextEvent"]


@dataclass(frozen=True, slots=True)
class Frame:
    """One animation frame. ``seq`` is the frame number on the clock's grid (a gap means
    frames were skipped); ``t`` is seconds since the engine started (``seq / fps``);
    ``event`` is the id of the latest text event the frame reflects (0 = none yet)."""

    seq: int
    t: float
    au: Mapping[str, float]
    emotions: Mapping[str, float]
    event: int = 0


@dataclass(frozen=True, slots=True)
class TextEvent:
    """What every input adapter produces: a text, an optional intensity gain, and who sent it
    (``source`` names the adapter, ``client`` one peer of it; together the rate-limit key)."""

    text: str
    intensity: float | None = None
    source: str = "api"
    client: str = ""


@dataclass(frozen=True, slots=True)
class AcceptedEvent:
    """A text event the engine analysed and triggered at engine time ``t``."""

    id: int
    t: float
    event: TextEvent
    analysis: Mapping[str, Any]  # Expression.to_dict()
