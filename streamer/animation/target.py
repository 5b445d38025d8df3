"""What one text event asks the face to do."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol

from streamer.vocab import AU_NAMES, EMOTIONS

__all__ = ["ExpressionLike", "Target"]


class ExpressionLike(Protocol):
    """The part of :class:`streamer.pipeline.Expression` a target is built from."""

    @property
    def text(self) -> str: ...
    @property
    def intensity(self) -> Mapping[str, float]: ...
    @property
    def strength(self) -> float: ...
    @property
    def emotions(self) -> Mapping[str, float]: ...
    @property
    def gain(self) -> float: ...


def _unit(values: Mapping[str, float], names: tuple[str, ...], gain: float) -> Mapping[str, float]:
    return MappingProxyType(
        {n: min(1.0, max(0.0, float(values.get(n, 0.0)) * gain)) for n in names}
    )


@dataclass(frozen=True, slots=True)
class Target:
    """AU intensities (0–1) an event animates towards, plus hints for its duration.

    ``strength`` is the text's emphasis (1 neutral, up to 2 shouted, down to 0 softened);
    ``words`` and ``chars`` measure the message length. Both lengthen the hold
    (:meth:`AnimationConfig.hold_for`).
    """

    au: Mapping[str, float]
    emotions: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    strength: float = 1.0
    words: int = 1
    chars: int = 0

    @classmethod
    def make(
        cls,
        au: Mapping[str, float],
        emotions: Mapping[str, float] | None = None,
        *,
        strength: float = 1.0,
        words: int = 1,
        chars: int = 0,
        gain: float = 1.0,
    ) -> Target:
        """Clamp to [0, 1] and fill every AU / emotion name (missing names are 0)."""
        return cls(
            au=_unit(au, AU_NAMES, gain),
            emotions=_unit(emotions or {}, EMOTIONS, gain),
            strength=min(2.0, max(0.0, strength)),
            words=max(0, words),
            chars=max(0, chars),
        )

    @classmethod
    def from_expression(cls, expr: ExpressionLike, intensity: float = 1.0) -> Target:
        """The target of a pipeline :class:`~streamer.pipeline.Expression`.

        ``intensity`` (an input's optional gain, e.g. OSC's float argument) scales the AUs and
        the emotion shares, on top of the expression's own :attr:`gain` (salience x emphasis:
        a line without emotion stays calm, "slightly sad" shows less than "sad").
        """
        text = expr.text
        return cls.make(
            expr.intensity,
            expr.emotions,
            strength=expr.strength,
            words=len(text.split()),
            chars=len(text),
            gain=intensity * expr.gain,
        )

    @property
    def is_neutral(self) -> bool:
        return not any(self.au.values())

    def to_dict(self) -> dict[str, Any]:
        return {"au": dict(self.au), "emotions": dict(self.emotions), "strength": self.strength,
                "words": self.words, "chars": self.chars}
