"""A channel's mood: a decaying, weighted blend of its recent lines, shown as one steady layer.

A busy chat flickering line by line would throw the face from one expression to the next
several times a second. Lines that share a *mood group* (the ``mood`` key of their
:attr:`~streamer.contract.frame.TextEvent.meta`, e.g. one Twitch channel) go through a
:class:`MoodMixer` instead:

* **quiet** — the group's previous line came ``quiet_gap`` seconds ago or more: the line
  shows as itself (:meth:`MoodMixer.add` returns True and the engine triggers it as any text);
* **busy** — it came sooner: the line joins the mood and is not triggered on its own.

The mood at time ``t`` is the weighted mean of every line's target, each weighted by
``weight · 2^(−age/half_life)`` (lines without emotion count ``neutral_weight`` as much, so
small talk dilutes the mood without erasing it); a new line's share grows from 0 to full
over ``rise`` seconds, so no line makes the face jump. The layer fades in over ``attack``
when the group turns busy, holds while busy lines keep coming, and fades out over
``release`` once ``quiet_gap`` has passed without one. Its value per AU and emotion is
``gain · presence(t) · mood(t)``; the engine adds it to the animator's own by the
probabilistic sum (:mod:`streamer.animation.blend`).

:class:`MoodGroups` holds every configured group's mixer: which texts fold into a mood, and
the layers the moods add to a frame.

Pure: the time is a parameter; :meth:`MoodMixer.sample` may be called at any time not before
the latest :meth:`~MoodMixer.add`.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from streamer import checks
from streamer.animation.blend import psum2
from streamer.animation.easing import get_easing
from streamer.animation.limits import Caps
from streamer.animation.target import Target
from streamer.errors import ConfigError
from streamer.vocab import AU_NAMES, EMOTIONS

__all__ = ["MOOD_KEY", "WEIGHT_KEY", "MoodConfig", "MoodGroups", "MoodLayer", "MoodMixer"]

#: :attr:`TextEvent.meta` key naming the line's mood group (absent: no mood, shown as itself).
MOOD_KEY: Final = "mood"
#: :attr:`TextEvent.meta` key with the line's weight in its mood (absent: 1).
WEIGHT_KEY: Final = "weight"

_NAMES: Final = (*AU_NAMES, *EMOTIONS)
_N_AU: Final = len(AU_NAMES)
#: Longest of the mood's times (seconds): an hour is already a mood that never changes.
_MAX_SECONDS: Final = 3600.0
#: The settings that are not seconds, and their largest values.
_HIGH: Final[Mapping[str, float]] = MappingProxyType({"neutral_weight": 100.0, "gain": 1.0})
Vector = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class MoodConfig:
    """How a mood group blends (all times in seconds)."""

    #: fold busy lines into the mood (False: every line shows as itself)
    enabled: bool = True
    #: a line this long after the previous one shows as itself
    quiet_gap: float = 2.0
    #: a line's weight in the mood halves every half_life
    half_life: float = 4.0
    #: a new line's share grows to full over this (no jumps)
    rise: float = 0.5
    #: the layer fades in over this when the group turns busy ...
    attack: float = 0.6
    #: ... and out over this once quiet_gap passed without a busy line
    release: float = 2.0
    #: lines without emotion count this much (times their weight)
    neutral_weight: float = 0.25
    #: scale of the whole layer
    gain: float = 1.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "enabled":
                if not isinstance(value, bool):
                    raise ConfigError(f"mood.enabled must be true or false, not {value!r}")
                continue
            checks.number(value, f"mood.{f.name}", low=0.0, high=_HIGH.get(f.name, _MAX_SECONDS),
                          low_open=f.name == "half_life", strict=True)

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> MoodConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ConfigError(f"unknown mood setting {unknown[0]!r}; known: "
                              f"{', '.join(sorted(known))}")
        return cls(**table)


@dataclass(frozen=True, slots=True)
class MoodLayer:
    """The mood's contribution at one time: 0–1 per AU and emotion."""

    au: Mapping[str, float]
    emotions: Mapping[str, float]
    presence: float


def _vector(target: Target) -> Vector:
    return np.fromiter((*(target.au.get(n, 0.0) for n in AU_NAMES),
                        *(target.emotions.get(n, 0.0) for n in EMOTIONS)),
                       dtype=np.float64, count=len(_NAMES))


class MoodMixer:
    def __init__(self, config: MoodConfig | None = None) -> None:
        self.config = config or MoodConfig()
        c = self.config
        self._decay = math.log(2.0) / c.half_life
        self._attack = get_easing("out_cubic")
        self._release = get_easing("in_out_cubic")
        # Lines older than `rise`, summed and decayed to _t_ref.
        self._sum: Vector = np.zeros(len(_NAMES))
        self._weight = 0.0
        self._t_ref = 0.0
        # Lines still rising: (time, weight, vector).
        self._young: deque[tuple[float, float, Vector]] = deque()
        self._last_line: float | None = None
        # The current busy streak: when its fade-in began, from which presence, and the
        # time of its latest busy line.
        self._streak_start: float | None = None
        self._streak_from = 0.0
        self._last_busy = 0.0
        self.lines = 0
        self.folded = 0

    # -- presence ---------------------------------------------------------------------------
    def presence(self, t: float) -> float:
        """How much of the layer shows at ``t`` (0 when no busy streak is running)."""
        c = self.config
        start = self._streak_start
        if start is None:
            return 0.0
        release_at = self._last_busy + c.quiet_gap
        rise_t = min(t, release_at)
        if c.attack <= 0 or rise_t >= start + c.attack:
            up = 1.0
        else:
            x = max(0.0, rise_t - start) / c.attack
            up = self._streak_from + (1.0 - self._streak_from) * self._attack(x)
        if t <= release_at:
            return up
        if c.release <= 0 or t >= release_at + c.release:
            return 0.0
        return up * (1.0 - self._release((t - release_at) / c.release))

    # -- lines ------------------------------------------------------------------------------
    def add(self, target: Target, weight: float, t: float) -> bool:
        """Take one line at ``t``: True if it should show as itself (quiet), False if it
        was folded into the mood (busy)."""
        c = self.config
        t = max(t, self._t_ref, t if self._last_line is None else self._last_line)
        quiet = self._last_line is None or t - self._last_line >= c.quiet_gap
        self._last_line = t
        self.lines += 1
        w = max(0.0, weight) * (c.neutral_weight if target.is_neutral else 1.0)
        if w > 0:
            self._young.append((t, w, _vector(target)))
        if not c.enabled or quiet:
            return True
        self.folded += 1
        if self.presence(t) <= 0.0 or self._streak_start is None \
                or t > self._last_busy + c.quiet_gap:
            # A new streak, fading in from wherever the previous one's fade-out is.
            self._streak_from = self.presence(t)
            self._streak_start = t
        self._last_busy = t
        return False

    def _settle(self, t: float) -> None:
        """Move lines that finished rising into the decayed sum; decay it to ``t``."""
        c = self.config
        if t > self._t_ref:
            factor = math.exp(-self._decay * (t - self._t_ref))
            self._sum *= factor
            self._weight *= factor
            self._t_ref = t
        while self._young and t - self._young[0][0] >= c.rise:
            born, w, vec = self._young.popleft()
            w_now = w * math.exp(-self._decay * (t - born))
            self._sum += w_now * vec
            self._weight += w_now
        if self._weight < 1e-12 and not self._young:
            self._sum[:] = 0.0
            self._weight = 0.0

    def blend(self, t: float) -> Vector | None:
        """The mood at ``t`` (AUs then emotions, 0–1), None if no line has weight."""
        self._settle(t)
        total = self._sum.copy()
        weight = self._weight
        rise = self.config.rise
        for born, w, vec in self._young:
            share = w * math.exp(-self._decay * (t - born))
            if rise > 0:
                x = min(1.0, max(0.0, (t - born) / rise))
                share *= x * x * (3.0 - 2.0 * x)  # smoothstep: no kink at either end
            total += share * vec
            weight += share
        if weight <= 1e-12:
            return None
        mixed: Vector = total / weight
        return mixed

    def sample(self, t: float) -> MoodLayer | None:
        """The layer at ``t``, or None when nothing of it shows."""
        p = self.presence(t) * self.config.gain
        if p <= 0.0:
            if self._streak_start is not None and t > self._last_busy + self.config.quiet_gap \
                    + self.config.release:
                self._streak_start = None  # the streak is over
            self._settle(t)
            return None
        mixed = self.blend(t)
        if mixed is None:
            return None
        values = np.clip(mixed * p, 0.0, 1.0).tolist()
        return MoodLayer(MappingProxyType(dict(zip(AU_NAMES, values[:_N_AU], strict=True))),
                         MappingProxyType(dict(zip(EMOTIONS, values[_N_AU:], strict=True))), p)

    @property
    def active(self) -> bool:
        """Whether a streak is running or fading (the engine samples only active mixers)."""
        return self._streak_start is not None


class MoodGroups:
    """Every configured mood group's :class:`MoodMixer`; texts of other groups, or of none,
    show as themselves."""

    def __init__(self) -> None:
        self._mixers: dict[str, MoodMixer] = {}

    def __bool__(self) -> bool:
        return bool(self._mixers)

    def configure(self, group: str, config: MoodConfig) -> None:
        self._mixers[group] = MoodMixer(config)

    def mixer(self, group: str) -> MoodMixer | None:
        """``group``'s mixer, if it is configured."""
        return self._mixers.get(group)

    def fold(self, target: Target, meta: Mapping[str, Any] | None, t: float) -> bool:
        """Whether a text with ``meta`` and ``target`` joins its group's mood at ``t``
        instead of showing as itself (a busy group; see :meth:`MoodMixer.add`)."""
        group = meta.get(MOOD_KEY) if meta else None
        mixer = self._mixers.get(group) if isinstance(group, str) else None
        if mixer is None or meta is None:
            return False
        weight = meta.get(WEIGHT_KEY, 1.0)
        return not mixer.add(target, float(weight) if checks.is_number(weight) else 1.0, t)

    def layered(self, au: Mapping[str, float], emotions: Mapping[str, float], weight: float,
                caps: Caps, t: float) -> tuple[Mapping[str, float], Mapping[str, float]]:
        """``au``/``emotions`` with every active mood layer added at ``weight`` (the
        probabilistic sum), within ``caps``."""
        for mixer in self._mixers.values():
            layer = mixer.sample(t) if mixer.active else None
            if layer is None or weight <= 0.0:
                continue
            scale = weight * caps.scale(layer.emotions)
            au = {k: psum2(v, scale * layer.au.get(k, 0.0)) for k, v in au.items()}
            emotions = {k: psum2(v, weight * caps.clip(k, layer.emotions.get(k, 0.0)))
                        for k, v in emotions.items()}
        return au, emotions
