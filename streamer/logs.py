"""Logging that stays small under a flood: the first occurrences, then one in N.

A peer that sends garbage 10,000 times a second, or an output that fails every frame, must
not turn into 10,000 log writes a second inside the frame loop. :class:`RateLimitedLog`
counts every occurrence and writes the first ``first`` of them, then one in ``every``, each
carrying the running count. :class:`RateLimitedLogger` does the same for a logger we hand to a
library (websockets), keyed by each message's format string, since we do not own its call
sites. One in N is a share, not a cap: several logs of one peer can share a
:class:`LogBudget`, an absolute cap in lines a minute whatever the rate of the flood.
:class:`RedactSecrets` keeps credentials that arrive in requests (``?token=``,
``Authorization: Bearer``) out of every log line, whoever logs them.
"""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Callable
from typing import Any, Final

__all__ = ["REDACTED_LOGGERS", "STATUS_LOGGER", "LogBudget", "RateLimitedLog",
           "RateLimitedLogger", "RedactSecrets", "redact", "status"]

#: User-facing status lines of running adapters ("click Allow in VTube Studio", "joined
#: #channel"). The command line prints them as ``kansei: <line>`` at the default verbosity,
#: like the start-up lines; elsewhere they are ordinary INFO log records.
STATUS_LOGGER: Final = "kansei.status"
_status = logging.getLogger(STATUS_LOGGER)


def status(line: str, *args: Any) -> None:
    """Tell the user what an adapter is doing now (never a secret: names, not values)."""
    _status.info(line, *args)


#: ``token=VALUE`` (or ``key=VALUE``, as Google API keys travel) in a query string or form,
#: ``token: VALUE`` / ``"token": "VALUE"``, ``Bearer VALUE`` / ``Basic VALUE`` / ``OAuth
#: VALUE`` (Twitch's token check; a word of 20 or more, so "OAuth address" stays) in an
#: Authorization header, a Twitch ``oauth:VALUE``.
_SECRET: Final = re.compile(
    r"""(?P<key>(?:token|password|(?<![a-z])key)["']?\s*[=:]\s*["']?|(?:Bearer|Basic)\s+"""
    r"""|OAuth\s+(?=[\w-]{20,})"""
    r"""|oauth:)"""
    r"""(?P<value>[^\s&"',;]+)""", re.IGNORECASE)
#: Loggers a :class:`RedactSecrets` filter is put on besides our own handlers: the library
#: loggers that write request lines, and the ones we hand to the library.
REDACTED_LOGGERS: Final = ("websockets", "websockets.server", "websockets.client",
                           "adapters.ws_server", "adapters.mjpeg")


def redact(text: str) -> str:
    """``text`` with every credential value replaced by ``***``."""
    return _SECRET.sub(lambda m: m.group("key") + "***", text)


class RedactSecrets(logging.Filter):
    """Rewrites a record's message with its credentials blanked (never drops a record)."""

    def filter(self, record: logging.LogRecord) -> bool:
        message = record.getMessage()
        clean = redact(message)
        if clean != message:
            record.msg, record.args = clean, None
        if record.exc_info and not record.exc_text:
            record.exc_text = redact(logging.Formatter().formatException(record.exc_info))
        elif record.exc_text:
            record.exc_text = redact(record.exc_text)
        return True


def _written(n: int, first: int, every: int) -> bool:
    """Whether the ``n``-th occurrence (counted from 1) is logged: the first ``first``, then
    one in ``every``."""
    return n <= first or n % every == 0


class LogBudget:
    """At most ``per_minute`` lines a minute (and as many at once), shared by the logs of one
    peer: what is over it is still counted by each log, just not written. Glue only: it
    reads ``clock`` (monotonic seconds)."""

    def __init__(self, per_minute: int, clock: Callable[[], float] = time.monotonic) -> None:
        self.per_minute = per_minute
        self._clock = clock
        self._tokens = float(per_minute)
        self._last = clock()
        self.withheld = 0

    def take(self) -> bool:
        now = self._clock()
        if now > self._last:
            self._tokens = min(float(self.per_minute),
                               self._tokens + (now - self._last) * self.per_minute / 60.0)
            self._last = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        self.withheld += 1
        return False


class RateLimitedLog:
    def __init__(self, logger: logging.Logger, what: str, *, first: int = 1,
                 every: int = 1000, level: int = logging.WARNING,
                 budget: LogBudget | None = None) -> None:
        self._logger = logger
        self._what = what
        self._first = first
        self._every = every
        self._level = level
        self._budget = budget
        self.count = 0

    def __call__(self, detail: str, *args: Any, exc_info: bool = False,
                 occurrences: int = 1) -> bool:
        """Count ``occurrences`` (one, or a batch counted elsewhere: lines a flood rule
        dropped); log if one of them is among the first or is an N-th. Returns whether a
        line was written."""
        before = self.count
        self.count += occurrences
        n = self.count
        if not (before < self._first or n // self._every > before // self._every):
            return False
        if self._budget is not None and not self._budget.take():
            return False
        more = (f"; from now on 1 in {self._every} is logged"
                if before < self._first <= n else "")
        self._logger.log(self._level, "%s (%d so far%s): " + detail, self._what, n, more, *args,
                         exc_info=exc_info)
        return True


class RateLimitedLogger(logging.LoggerAdapter):  # type: ignore[type-arg]
    """A logger whose every distinct message (format string and level) is written the first
    ``first`` times, then one in ``every``."""

    #: Distinct messages tracked; beyond that, counts start over (bounded memory).
    MAX_KEYS = 1024

    def __init__(self, logger: logging.Logger, *, first: int = 5, every: int = 1000) -> None:
        super().__init__(logger, {})
        self._first = first
        self._every = every
        self._counts: dict[tuple[int, str], int] = {}

    def log(self, level: int, msg: object, *args: object, **kwargs: Any) -> None:
        if not self.isEnabledFor(level):
            return
        key = (level, str(msg))
        if key not in self._counts and len(self._counts) >= self.MAX_KEYS:
            self._counts.clear()
        n = self._counts[key] = self._counts.get(key, 0) + 1
        if not _written(n, self._first, self._every):
            return
        if n >= self._first:
            msg = f"{msg} [{n} so far; 1 in {self._every} is logged]"
        self.logger.log(level, msg, *args, **kwargs)
