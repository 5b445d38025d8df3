"""How overlapping contributions to one AU combine.

Rule: the *probabilistic sum* ``1 − Π(1 − vᵢ)`` of the contributions ``vᵢ ∈ [0, 1]``.

Why this rule and not a plain sum or max:

* it never exceeds 1 and never goes below the largest contribution, so two events that both
  raise AU12 look stronger together than either alone (a sum would, but clips at 1 and loses
  shape; ``max`` would hide the second event entirely);
* it is commutative and associative, so the order events arrived in does not matter;
* a contribution of 0 is the identity, so an event that is fading in from weight 0 leaves the
  face exactly where it was at the moment it starts — which is what makes a new event start
  "from the current value" without a jump.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["psum", "psum2"]


def psum2(a: float, b: float) -> float:
    """Probabilistic sum of two values in [0, 1]."""
    return 1.0 - (1.0 - a) * (1.0 - b)


def psum(values: Iterable[float]) -> float:
    """Probabilistic sum ``1 − Π(1 − vᵢ)``; each value is clamped to [0, 1] first."""
    rest = 1.0
    for v in values:
        rest *= 1.0 - min(1.0, max(0.0, v))
    return 1.0 - rest
