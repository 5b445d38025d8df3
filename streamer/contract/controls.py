"""The streamer's live controls, and why a line may not move the face.

:class:`Controls` is the state every control source sets — the WebSocket ``control``
message, OSC ``/kansei/...``, the ``[controls]`` table of the config file (and its hot
reload), the broadcaster's and moderators' ``!kansei`` chat commands — checked in one place
(:meth:`Controls.changed`: a :class:`~streamer.errors.ConfigError` naming the bad field).
What they do to the face is :mod:`streamer.animation.limits`.

:data:`REASONS` are why a line did not move the face, as every output is told them; the
engine's account of such lines is :mod:`streamer.engine.linelog`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Final

from streamer import checks
from streamer.animation.limits import Caps
from streamer.errors import ConfigError
from streamer.vocab import EMOTIONS

__all__ = ["CONTROL_KEYS", "REASONS", "Controls"]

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
