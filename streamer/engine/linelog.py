"""The engine's account of the lines that did not move the face.

:class:`LineLog` counts every such line by its reason
(:data:`~streamer.contract.controls.REASONS`), keeps the latest lines (what they did, or why
not) for the control page's status, and logs the first drop of each reason once.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Mapping
from typing import Any, Final

from streamer.contract.controls import REASONS

__all__ = ["RECENT", "VISIBLE", "LineLog", "top_emotion"]

log = logging.getLogger(__name__)

#: Lines kept for the status's ``recent`` list.
RECENT: Final = 30
#: Below this share of a reaction left by its caps, the line counts as not shown.
VISIBLE: Final = 0.02


class LineLog:
    """Counters by reason, the latest lines, and one log line at the first drop of each
    reason (bounded: :data:`RECENT` lines, one counter per reason)."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = dict.fromkeys(REASONS, 0)
        self.recent: deque[dict[str, Any]] = deque(maxlen=RECENT)
        self._logged: set[str] = set()

    def line(self, entry: Mapping[str, Any]) -> None:
        """Note one line: ``id t source user text moved reason trigger top``."""
        reason = entry.get("reason")
        if isinstance(reason, str) and reason in self.counts:
            self.counts[reason] += 1
            if reason not in self._logged:
                self._logged.add(reason)
                log.info("a line did not move the face (reason: %s; later ones are counted "
                         "on the control page): %s %r", reason, entry.get("source"),
                         str(entry.get("text", ""))[:80])
        self.recent.append(dict(entry))

    def snapshot(self) -> dict[str, Any]:
        return {"reasons": dict(self.counts), "recent": list(self.recent)}


def top_emotion(emotions: Mapping[str, float]) -> str | None:
    """The strongest emotion of a reading (None if there is none)."""
    best, value = None, 0.0
    for name, v in emotions.items():
        if math.isfinite(v) and v > value:
            best, value = name, v
    return best
