"""Every tunable number of the animation, in one frozen dataclass.

Defaults and their reasons:

Envelope (per text event)
    ``attack`` 0.25 s with ``out_cubic``: facial actions reach apex in roughly 0.2–0.5 s;
    a decelerating curve reads as a muscle settling. ``release`` 1.2 s with
    ``in_out_cubic``: expressions fade more slowly than they appear.

Hold (how long the apex lasts) — a person lingers on a longer message and a stronger one::

    base   = hold_base + hold_per_word · words            (seconds)
    factor = 1 + hold_strength_gain · (strength − 1)       (strength ∈ [0, 2], 1 = neutral)
    hold   = clamp(base · factor, hold_min, hold_max)

    With the defaults (1.0 s, 0.35 s/word — about the time to read a word aloud —,
    gain 0.5, bounds 0.8–6 s): "happy" holds 1.35 s, a 10-word line 4.5 s, a shouted
    10-word line (strength 2) 6 s (the cap).

Overlap
    ``supersede`` (default True): a new event cuts the hold of every older event short; each
    older event releases from the weight it has at that instant (retargeting from the
    current value, never a jump). While they cross-fade the layers blend by the probabilistic
    sum (:mod:`streamer.animation.blend`). With ``supersede=False`` events keep their own
    envelopes and simply blend.

Idle layer (see :mod:`streamer.animation.idle` for the literature)
    Blink inter-onset intervals log-normal with mean ``blink_interval_mean`` 3.5 s
    (≈ 17 blinks/min at rest) and log-sd ``blink_interval_sigma``; duration log-normal with
    median ``blink_duration_median`` 0.2 s clipped to [0.1, 0.4] s, of which the closing
    phase takes ``blink_close_fraction`` (closing is faster than opening).
    Micro-movement: ``micro_amplitude`` (≤ 0.05) of smooth seeded noise on brows, lids
    and lips.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from streamer.animation.easing import EASINGS
from streamer.errors import ConfigError

__all__ = ["DEFAULT_MICRO_AUS", "AnimationConfig"]

#: AUs that drift slightly when the face is idle (brows, lids, lips). AU45 is the blink's.
DEFAULT_MICRO_AUS: tuple[str, ...] = ("AU01", "AU02", "AU04", "AU05", "AU07", "AU12", "AU15",
                                      "AU25")


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) \
        and math.isfinite(value)


def _count(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


#: field annotation -> (accepts, what the message says it must be)
_TYPE_RULES: dict[str, tuple[Callable[[object], bool], str]] = {
    "float": (_finite, "a finite number"),
    "int": (_count, "a whole number >= 0"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "str": (lambda v: isinstance(v, str), "a string"),
}


@dataclass(frozen=True, slots=True)
class AnimationConfig:
    attack: float = 0.25
    release: float = 1.2
    attack_easing: str = "out_cubic"
    release_easing: str = "in_out_cubic"
    hold_base: float = 1.0
    hold_per_word: float = 0.35
    hold_strength_gain: float = 0.5
    hold_min: float = 0.8
    hold_max: float = 6.0
    supersede: bool = True
    idle: bool = True
    seed: int = 0
    blink_interval_mean: float = 3.5
    blink_interval_sigma: float = 0.6
    blink_interval_min: float = 0.5
    blink_interval_max: float = 12.0
    blink_duration_median: float = 0.2
    blink_duration_sigma: float = 0.3
    blink_duration_min: float = 0.1
    blink_duration_max: float = 0.4
    blink_close_fraction: float = 0.35
    blink_depth: float = 1.0
    micro_amplitude: float = 0.03
    micro_aus: tuple[str, ...] = field(default=DEFAULT_MICRO_AUS)
    micro_min_hz: float = 0.05
    micro_max_hz: float = 0.35

    def __post_init__(self) -> None:
        self._check_types()
        for name in ("attack", "release", "hold_base", "hold_per_word", "hold_min",
                     "blink_duration_median"):
            if getattr(self, name) < 0:
                raise ConfigError(f"animation.{name} must be >= 0, got {getattr(self, name)}")
        if self.hold_max < self.hold_min:
            raise ConfigError("animation.hold_max must be >= animation.hold_min")
        for name in ("attack_easing", "release_easing"):
            if getattr(self, name) not in EASINGS:
                raise ConfigError(
                    f"animation.{name}: unknown easing {getattr(self, name)!r}; "
                    f"choose from {', '.join(sorted(EASINGS))}"
                )
        if self.blink_interval_mean <= 0 or self.blink_interval_min <= 0:
            raise ConfigError("animation.blink_interval_mean/min must be > 0")
        if not 0.0 < self.blink_close_fraction < 1.0:
            raise ConfigError("animation.blink_close_fraction must be in (0, 1)")
        if not 0.0 <= self.micro_amplitude <= 0.05:
            raise ConfigError("animation.micro_amplitude must be in [0, 0.05]")
        if not 0.0 <= self.blink_depth <= 1.0:
            raise ConfigError("animation.blink_depth must be in [0, 1]")

    def _check_types(self) -> None:
        # Values come from TOML files: a string, a bool or nan/inf must be refused here,
        # not surface later as a TypeError or as NaN intensities in every frame.
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            rule = _TYPE_RULES.get(str(f.type))
            if rule is not None and not rule[0](value):
                raise ConfigError(f"animation.{f.name} must be {rule[1]}, got {value!r}")
        if not all(isinstance(au, str) for au in self.micro_aus):
            raise ConfigError(f"animation.micro_aus must be AU names, got {self.micro_aus!r}")

    def hold_for(self, words: int, strength: float) -> float:
        """Hold time (s) of an event with ``words`` words and emphasis ``strength``."""
        base = self.hold_base + self.hold_per_word * max(0, words)
        factor = 1.0 + self.hold_strength_gain * (min(2.0, max(0.0, strength)) - 1.0)
        return min(self.hold_max, max(self.hold_min, base * factor))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> AnimationConfig:
        """Build from a config-file table; unknown keys are a :class:`ConfigError`."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"unknown animation setting {unknown[0]!r}; known: {', '.join(sorted(known))}"
            )
        values = dict(data)
        if "micro_aus" in values:
            values["micro_aus"] = tuple(values["micro_aus"])
        try:
            return cls(**values)
        except TypeError as exc:
            raise ConfigError(f"animation settings: {exc}") from exc
