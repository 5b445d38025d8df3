"""Rate limits: a :class:`RateConfig` (``rate`` tokens/s, ``burst`` at once) and the
:class:`TokenBucket` that applies it. Every input limits its peers with these, and the
engine's flood rule (:mod:`streamer.engine.flood`) is built from them. Pure: the time is a
parameter.
"""

from __future__ import annotations

from dataclasses import dataclass

from streamer import checks
from streamer.errors import ConfigError

__all__ = ["RateConfig", "TokenBucket"]


@dataclass(frozen=True, slots=True)
class RateConfig:
    rate: float = 5.0  # events per second per sender
    burst: int = 10

    def __post_init__(self) -> None:
        # not (rate > 0) rather than rate <= 0: NaN compares false both ways.
        if not (checks.is_number(self.rate) and self.rate > 0) or self.burst < 1:
            raise ConfigError("rate limit: rate must be a finite number > 0 and burst >= 1")


class TokenBucket:
    def __init__(self, config: RateConfig, t: float) -> None:
        self._config = config
        self._tokens = float(config.burst)
        self._last = t

    def _refill(self, t: float) -> None:
        if t > self._last:
            self._tokens = min(float(self._config.burst),
                               self._tokens + (t - self._last) * self._config.rate)
            self._last = t

    def full(self, t: float) -> bool:
        """Whether the bucket holds all ``burst`` tokens at ``t`` (a new bucket would too)."""
        self._refill(t)
        return self._tokens >= self._config.burst

    def available(self, t: float) -> float:
        """Tokens in the bucket at ``t``."""
        self._refill(t)
        return self._tokens

    def take(self, t: float, n: float = 1.0) -> bool:
        """Take ``n`` tokens if the bucket holds them."""
        self._refill(t)
        if self._tokens >= n:
            self._tokens -= n
            return True
        return False
