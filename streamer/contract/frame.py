"""Values the engine hands to its outputs: frames and accepted text events."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Final

from streamer.animation.state import REST_GAZE, REST_HEAD, REST_VISEMES

__all__ = ["TRIGGER_KEY", "AcceptedEvent", "ActionEvent", "ControlsEvent", "CorrectionEvent",
           "Frame", "ParamsEvent", "TextEvent", "TriggerEvent"]


#: ``TextEvent.meta`` key: the trigger a line matched (fired with ``speak``, or held back by
#: its cooldown); the analysis of the line names it.
TRIGGER_KEY: Final = "trigger"


@dataclass(frozen=True, slots=True)
class Frame:
    """One animation frame. ``seq`` is the frame number on the clock's grid (a gap means
    frames were skipped); ``t`` is seconds since the engine started (``seq / fps``);
    ``event`` is the id of the latest text event the frame reflects (0 = none yet).

    ``au`` and ``emotions`` are 0–1 per :data:`~streamer.vocab.AU_NAMES` /
    :data:`~streamer.vocab.EMOTIONS`; ``head`` (degrees per :data:`~streamer.vocab.HEAD_AXES`),
    ``gaze`` (degrees per :data:`~streamer.vocab.GAZE_AXES`, relative to the head) and
    ``visemes`` (0–1 per :data:`~streamer.vocab.VISEMES`) are the motion beyond the expression.
    """

    seq: int
    t: float
    au: Mapping[str, float]
    emotions: Mapping[str, float]
    event: int = 0
    head: Mapping[str, float] = field(default_factory=lambda: REST_HEAD)
    gaze: Mapping[str, float] = field(default_factory=lambda: REST_GAZE)
    visemes: Mapping[str, float] = field(default_factory=lambda: REST_VISEMES)


@dataclass(frozen=True, slots=True)
class TextEvent:
    """What every input adapter produces: a text, an optional intensity gain, and who sent it
    (``source`` names the adapter, ``client`` one peer of it; together the rate-limit key).

    ``speak`` asks for the mouth to move through the words (visemes), over ``duration``
    seconds if given (so a text-to-speech voice and the mouth end together), else at the
    configured speaking rate. ``user`` is a display name for people (a chat user), shown by
    outputs; ``meta`` carries what the source knows beyond that (chat tags), JSON-ready.
    """

    text: str
    intensity: float | None = None
    source: str = "api"
    client: str = ""
    speak: bool = False
    duration: float | None = None
    user: str = ""
    meta: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True, slots=True)
class AcceptedEvent:
    """A text event the engine analysed and triggered at engine time ``t``.

    ``moved`` says whether it moved the face; if not, ``reason`` says why (one of
    :data:`streamer.contract.controls.REASONS`). ``trigger`` names the trigger the line fired.
    A line dropped before analysis (the chat policy, the flood rule) has ``id`` 0 and an
    empty ``analysis``.
    """

    id: int
    t: float
    event: TextEvent
    analysis: Mapping[str, Any]  # Expression.to_dict()
    moved: bool = True
    reason: str | None = None
    trigger: str | None = None


@dataclass(frozen=True, slots=True)
class ControlsEvent:
    """The live controls changed at engine time ``t`` (all of them, as they now apply:
    :meth:`streamer.contract.controls.Controls.to_dict`), by ``source`` (``user``: who)."""

    t: float
    controls: Mapping[str, Any]
    source: str = "api"
    user: str = ""


@dataclass(frozen=True, slots=True)
class TriggerEvent:
    """A trigger matched a line at ``t``: it ``fired``, or was ``held`` back
    (``cooldown`` or ``user_cooldown``)."""

    t: float
    name: str
    fired: bool
    held: str | None = None
    source: str = ""
    user: str = ""


@dataclass(frozen=True, slots=True)
class ActionEvent:
    """A trigger's action for an output to carry out at ``t``: ``kind`` is ``vts_hotkey``,
    ``vts_expression``, ``vrchat``, ``vmc`` or ``streamerbot``; ``name`` the hotkey,
    expression, parameter, clip or Streamer.bot action; ``value`` the value to set; ``hold``
    seconds before it is set back (0: never)."""

    t: float
    kind: str
    name: str
    value: float = 1.0
    hold: float = 0.0
    trigger: str = ""
    #: a VRChat parameter's type: float, int or bool ("" : the rig's, else float)
    value_type: str = ""


@dataclass(frozen=True, slots=True)
class ParamsEvent:
    """The synthesis parameters changed at engine time ``t`` (all of them, as they now
    apply), asked for by ``source``/``client``."""

    t: float
    params: Mapping[str, Any]
    source: str = "api"
    client: str = ""


@dataclass(frozen=True, slots=True)
class CorrectionEvent:
    """A correction was ``added`` or ``undone`` at engine time ``t`` by ``source``/``user``;
    ``correction`` is :meth:`streamer.corrections.table.Correction.to_dict`."""

    t: float
    action: str
    correction: Mapping[str, Any]
    source: str = ""
    user: str = ""
