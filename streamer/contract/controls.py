"""The streamer's live controls and the account of lines that did not move the face.

:class:`Controls` is the state every control source sets — the WebSocket ``control``
message, OSC ``/kansei/...``, the ``[controls]`` table of the config file (and its hot
reload), the broadcaster's and moderators' ``!kansei`` chat commands — checked in one place
(:meth:`Controls.changed`: a :class:`~streamer.errors.ConfigError` naming the bad field).
What they do to the face is :mod:`streamer.animation.limits`.

:class:`LineLog` counts every line that did not move the face by its reason, keeps the
latest lines (what they did, or why not) for the control page's status, and logs the first
drop of each reason once.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Final

from streamer import checks
from streamer.animation.limits import Caps
from streamer.errors import ConfigError
from streamer.vocab import EMOTIONS

__all__ = ["CONTROL_KEYS", "REASONS", "Controls", "LineLog", "top_emotion"]

log = logging.getLogger(__name__)

#: Why a line did not move the face (``analysis`` messages' ``reason``), in the order the
#: control page lists them.
REASONS: Final[tuple[str, ...]] = (
    "rate",      # over the sender's or the channel's rate (chat policy, flood rule)
    "bot",       # a known bot, or on the bots list
    "command",   # a bot command (!...), or a !kansei control command
    "calm",      # read, but no emotion in it (or an empty notice)
    "paused",    # the streamer paused the face
    "capped",    # its emotions are capped so low nothing shows
    "off",       # its emotions are switched off
    "unknown",   # no word of it is known
    "trigger",   # a trigger fired instead of the reading
    "denied",    # the allow/deny lists
    "removed",   # a moderator removed it before it showed
    "busy",      # the analysis queue was full or behind
)
#: Every key of a control change.
CONTROL_KEYS: Final = ("paused", "caps", "off", "hold", "fade", "mood_weight")
HOLD_RANGE: Final = (0.2, 30.0)
FADE_RANGE: Final = (0.1, 10.0)
#: Lines kept for the status's ``recent`` list.
RECENT: Final = 30
#: Below this share of a reaction left by its caps, the line counts as not shown.
VISIBLE: Final = 0.02


def _caps(value: Any, what: str, base: Mapping[str, float]) -> Mapping[str, float]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{what} must be a table of emotion = ceiling (0-1), e.g. "
                          "{ anger = 0.4 }")
    out = dict(base)
    for name, ceiling in value.items():
        if name not in EMOTIONS:
            raise ConfigError(f"{what}: unknown emotion {name!r}; known: {', '.join(EMOTIONS)}")
        out[name] = checks.number(ceiling, f"{what}.{name}", low=0.0, high=1.0)
    return MappingProxyType(out)


def _off(value: Any, what: str) -> tuple[str, ...]:
    names = checks.list_of(lambda v, w: checks.text(v, w, max_len=40), value, what,
                           max_items=len(EMOTIONS))
    for name in names:
        if name not in EMOTIONS:
            raise ConfigError(f"{what}: unknown emotion {name!r}; known: {', '.join(EMOTIONS)}")
    return tuple(e for e in EMOTIONS if e in names)


@dataclass(frozen=True, slots=True)
class Controls:
    """``caps`` per emotion (1 = none); ``off`` the emotions switched off; ``hold`` the base
    seconds a reaction holds and ``fade`` the seconds it fades (the animation settings'
    ``hold_base`` and ``release`` until changed); ``mood_weight`` scales the chat mood."""

    paused: bool = False
    caps: Mapping[str, float] = field(
        default_factory=lambda: MappingProxyType(dict.fromkeys(EMOTIONS, 1.0)))
    off: tuple[str, ...] = ()
    hold: float = 1.0
    fade: float = 1.2
    mood_weight: float = 1.0

    def changed(self, changes: Mapping[str, Any], what: str = "control") -> Controls:
        """These controls with ``changes`` applied (any subset of :data:`CONTROL_KEYS`)."""
        unknown = sorted(set(changes) - set(CONTROL_KEYS))
        if unknown:
            raise ConfigError(f"{what}: unknown control {unknown[0]!r}; known: "
                              f"{', '.join(CONTROL_KEYS)}")
        values: dict[str, Any] = {}
        for key, value in changes.items():
            where = f"{what}.{key}"
            if key == "paused":
                values[key] = checks.boolean(value, where)
            elif key == "caps":
                values[key] = _caps(value, where, self.caps)
            elif key == "off":
                values[key] = _off(value, where)
            elif key == "hold":
                values[key] = checks.number(value, where, low=HOLD_RANGE[0], high=HOLD_RANGE[1])
            elif key == "fade":
                values[key] = checks.number(value, where, low=FADE_RANGE[0], high=FADE_RANGE[1])
            else:
                values[key] = checks.number(value, where, low=0.0, high=1.0)
        return Controls(**{**self.as_fields(), **values})

    def as_fields(self) -> dict[str, Any]:
        return {"paused": self.paused, "caps": self.caps, "off": self.off, "hold": self.hold,
                "fade": self.fade, "mood_weight": self.mood_weight}

    def to_dict(self) -> dict[str, Any]:
        """The protocol's ``controls`` object (JSON-ready)."""
        return {"paused": self.paused, "caps": dict(self.caps), "off": list(self.off),
                "hold": self.hold, "fade": self.fade, "mood_weight": self.mood_weight}

    @property
    def ceilings(self) -> Caps:
        """Caps with the switched-off emotions at 0."""
        return Caps(MappingProxyType({e: 0.0 if e in self.off else self.caps.get(e, 1.0)
                                      for e in EMOTIONS}))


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
