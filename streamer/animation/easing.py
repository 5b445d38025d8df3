"""Named easing curves, each a map [0, 1] -> [0, 1] with f(0) = 0 and f(1) = 1.

Envelopes name their curves (``AnimationConfig.attack_easing = "out_cubic"``) so a config file
can choose them; the table :data:`EASINGS` is the only place the names are resolved.
Curves that overshoot (``out_back``, elastic) are left out on purpose: an AU above 1 or below 0
means nothing to an avatar.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Final

from streamer.errors import ConfigError

__all__ = ["EASINGS", "Easing", "ease", "get_easing"]

Easing = Callable[[float], float]


def _linear(x: float) -> float:
    return x


def _in_quad(x: float) -> float:
    return x * x


def _out_quad(x: float) -> float:
    return 1.0 - (1.0 - x) * (1.0 - x)


def _in_out_quad(x: float) -> float:
    return 2.0 * x * x if x < 0.5 else 1.0 - (2.0 - 2.0 * x) * (2.0 - 2.0 * x) / 2.0


def _in_cubic(x: float) -> float:
    return x * x * x


def _out_cubic(x: float) -> float:
    return 1.0 - (1.0 - x) ** 3


def _in_out_cubic(x: float) -> float:
    return 4.0 * x * x * x if x < 0.5 else 1.0 - (-2.0 * x + 2.0) ** 3 / 2.0


def _in_expo(x: float) -> float:
    # 2^(10x-10) is 2^-10 at 0; subtract and rescale so the ends are exact.
    return float((math.pow(2.0, 10.0 * x - 10.0) - 2.0**-10) / (1.0 - 2.0**-10))


def _out_expo(x: float) -> float:
    return 1.0 - _in_expo(1.0 - x)


def _in_out_sine(x: float) -> float:
    return -(math.cos(math.pi * x) - 1.0) / 2.0


def _out_sine(x: float) -> float:
    return math.sin(x * math.pi / 2.0)


def _smoothstep(x: float) -> float:
    return x * x * (3.0 - 2.0 * x)


EASINGS: Final[Mapping[str, Easing]] = MappingProxyType(
    {
        "linear": _linear,
        "in_quad": _in_quad,
        "out_quad": _out_quad,
        "in_out_quad": _in_out_quad,
        "in_cubic": _in_cubic,
        "out_cubic": _out_cubic,
        "in_out_cubic": _in_out_cubic,
        "in_expo": _in_expo,
        "out_expo": _out_expo,
        "out_sine": _out_sine,
        "in_out_sine": _in_out_sine,
        "smoothstep": _smoothstep,
    }
)


def get_easing(name: str) -> Easing:
    """The curve called ``name``; :class:`ConfigError` naming the choices otherwise."""
    try:
        return EASINGS[name]
    except KeyError:
        raise ConfigError(
            f"unknown easing {name!r}; choose from {', '.join(sorted(EASINGS))}"
        ) from None


def ease(name: str, x: float) -> float:
    """``EASINGS[name]`` at ``x`` clamped to [0, 1] (so callers may pass raw progress)."""
    return get_easing(name)(min(1.0, max(0.0, x)))
