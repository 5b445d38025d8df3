"""The one exception hierarchy of Kansei Face.

::

    KanseiError
    ├── DictionaryError      the WordNet source is missing, unreadable or malformed
    ├── SpaceCacheError      a cached semantic space cannot be read (callers rebuild it)
    ├── InputError           user input that cannot be processed (empty, not UTF-8, too large)
    ├── LexiconError         an evaluation lexicon file that does not parse
    ├── ProtocolError        a wire message that does not parse or has the wrong shape
    ├── ConfigError          a configuration file or flag that makes no sense
    ├── FaceModelError       a face model file that does not parse
    └── RecordingError       a recording that cannot be written or replayed

Every error the command line can meet is a :class:`KanseiError`; ``kansei`` prints its
message (never a traceback) and exits non-zero. Each class carries ``code``, the ``error``
code a wire client is answered with when one reaches it (``{"type": "error", "error": code}``).
(A WebSocket message over the size limit is no error of this tree: the websockets library
closes that connection with 1009 before our code sees the message.)

Outside the tree on purpose: :class:`~streamer.contract.fanout.FanoutClosed` is not an error
but the end of a subscriber's stream, raised by ``Subscription.get`` the way
``StopAsyncIteration`` ends an iterator. It reaches no user and carries no wire code, and
deriving it from :class:`KanseiError` would let an ``except KanseiError`` meant for bad input
swallow the signal that an output should stop.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "DictionaryError",
    "FaceModelError",
    "InputError",
    "KanseiError",
    "LexiconError",
    "ProtocolError",
    "RecordingError",
    "SpaceCacheError",
]


class KanseiError(Exception):
    """Base class of every error Kansei Face raises on purpose."""

    code: str = "error"


class DictionaryError(KanseiError):
    """The dictionary (WordNet database files) is missing or malformed."""


class SpaceCacheError(KanseiError):
    """A cached semantic space is corrupt or was built from other inputs."""


class InputError(KanseiError):
    """User input that cannot be processed."""

    code = "bad_text"


class LexiconError(KanseiError):
    """An evaluation lexicon that does not parse."""


class ProtocolError(KanseiError):
    """A wire message that does not parse or has the wrong shape."""

    code = "bad_message"


class ConfigError(KanseiError):
    """A configuration file or command-line flag that makes no sense (on the wire: params
    that make no sense)."""

    code = "bad_params"


class FaceModelError(KanseiError):
    """A face model file that does not parse."""


class RecordingError(KanseiError):
    """A recording that cannot be written or replayed."""
