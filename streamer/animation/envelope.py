"""Attack / hold / release envelope of one event: a pure function of ``t``.

The envelope yields a *weight* in [0, 1]; the event's AU value is ``weight · target``.
:meth:`Envelope.cut` returns the envelope released early at some time — it releases from
the weight it had at that instant, so the curve stays continuous (retargeting from the
current value).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from streamer.animation.easing import get_easing

__all__ = ["Envelope"]


@dataclass(frozen=True, slots=True)
class Envelope:
    start: float
    attack: float
    hold: float
    release: float
    attack_easing: str = "out_cubic"
    release_easing: str = "in_out_cubic"
    #: When set, the release begins here (from the weight at this time) instead of after hold.
    cut_at: float | None = None

    @property
    def release_start(self) -> float:
        natural = self.start + self.attack + self.hold
        return natural if self.cut_at is None else min(natural, self.cut_at)

    @property
    def end(self) -> float:
        """From this time on the weight is 0."""
        return self.release_start + self.release

    def _rise(self, t: float) -> float:
        """The weight without release: attack then hold."""
        if t <= self.start:
            return 0.0
        if self.attack <= 0.0 or t >= self.start + self.attack:
            return 1.0
        return get_easing(self.attack_easing)((t - self.start) / self.attack)

    def weight(self, t: float) -> float:
        rel = self.release_start
        if t <= rel:
            return self._rise(t)
        top = self._rise(rel)
        if self.release <= 0.0 or t >= rel + self.release:
            return 0.0
        return top * (1.0 - get_easing(self.release_easing)((t - rel) / self.release))

    def cut(self, t: float) -> Envelope:
        """This envelope with its release starting at ``t`` (no-op if it already has)."""
        if t >= self.release_start:
            return self
        return dataclasses.replace(self, cut_at=t)
