"""The engine's side of corrections: which line a correction means, and the hook that reads
the next lines of a channel with its corrections (:mod:`streamer.corrections.table`).

A line's *channel* is the chat channel it came from (``meta["chat"]``: ``twitch:#name``,
``youtube:…``, ``irc:host:port/#channel``); every other line (the control page, WebSocket
and OSC texts, stdin, ``POST /api/event``) belongs to :data:`LOCAL`. A correction names an
analysed line by its ``analysis`` id (one of the last :data:`REMEMBERED`), or gives the text
itself with a channel. Corrections from everywhere together are rate-limited
(:data:`RATE`); each error is one :class:`~streamer.errors.ConfigError` that says the fix.

A channel's corrections act twice on its lines: :meth:`CorrectionDesk.analyser_for` gives
the analyser its lines are read with, whose sentence reader is nudged toward what similar
corrected lines were (:mod:`streamer.corrections.nearest`; its readings name the correction
in ``reader.adjusted``), and :meth:`CorrectionDesk.reading` moves the reading by the
channel's table (:mod:`streamer.corrections.apply`).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

from streamer.contract.frame import AcceptedEvent, CorrectionEvent, TextEvent
from streamer.contract.ratelimit import RateConfig, TokenBucket
from streamer.corrections.apply import read_corrected, with_nudge
from streamer.corrections.files import MAX_CHANNELS, CorrectionFiles
from streamer.corrections.nearest import ReaderCorrections
from streamer.corrections.table import NEUTRAL, Correction, CorrectionTable, label_of
from streamer.errors import ConfigError

__all__ = ["LISTED", "LOCAL", "RATE", "REMEMBERED", "CorrectionDesk", "channel_of"]

#: The channel of lines that came from no chat channel.
LOCAL: Final = "local"
#: Analysed lines a correction may name by id.
REMEMBERED: Final = 512
#: Corrections taken per second (and at once), from every source together.
RATE: Final = RateConfig(0.5, 10)
#: Corrections one list (the ``corrections`` message) holds at most: the newest.
LISTED: Final = 1000
_NO_FUSION: Final = object()


def channel_of(event: TextEvent) -> str:
    chat = event.meta.get("chat") if event.meta else None
    return chat if isinstance(chat, str) and chat else LOCAL


class _Named:
    """An analyser whose readings name the correction that nudged their sentence reader
    (``reader.adjusted``), in the worker that reads them: the engine's loop does no more."""

    def __init__(self, analyser: Any, nearest: ReaderCorrections) -> None:
        self.analyser = analyser
        self.nearest = nearest

    @property
    def params(self) -> Any:
        return self.analyser.params

    @property
    def adjust(self) -> Any:
        """What a process worker sends its child (:class:`~streamer.pipeline.ParamsOnly`)."""
        return getattr(self.analyser, "adjust", None)

    @property
    def fusion(self) -> Any:
        return getattr(self.analyser, "fusion", None)

    def check(self, text: str) -> None:
        self.analyser.check(text)

    def analyse(self, text: str) -> Any:
        return with_nudge(self.analyser.analyse(text), self.nearest)

    def with_params(self, **changes: Any) -> _Named:
        return _Named(self.analyser.with_params(**changes), self.nearest)


@dataclass(frozen=True, slots=True)
class _Nudged:
    """A channel's analyser with its reader nudged, for the table and base it was made of."""

    table: CorrectionTable
    base: Any
    nearest: ReaderCorrections
    analyser: Any


@dataclass(frozen=True, slots=True)
class _Line:
    text: str
    channel: str
    shown: str


class CorrectionDesk:
    """Corrections kept in ``files``. ``clock`` gives the seconds the rate limit counts in,
    ``tell`` hears every change (at the engine time ``event_time`` gives), ``wall`` gives the
    Unix time a correction is listed with."""

    def __init__(self, files: CorrectionFiles, clock: Callable[[], float],
                 tell: Callable[[CorrectionEvent], None], *,
                 event_time: Callable[[], float] | None = None,
                 wall: Callable[[], float] = time.time) -> None:
        self.files = files
        self._now = clock
        self._event_time = event_time or clock
        self._tell = tell
        self._wall = wall
        self._lines: OrderedDict[int, _Line] = OrderedDict()
        self._last: OrderedDict[str, int] = OrderedDict()  # channel -> its newest line id
        self._bucket = TokenBucket(RATE, clock())
        self._nudged: OrderedDict[str, _Nudged] = OrderedDict()  # channel -> its analyser
        self.refused = 0  # corrections refused (rate, unknown line, bad emotion, full)

    # -- the engine's hooks ----------------------------------------------------------------
    def analyser_for(self, event: TextEvent, base: Any) -> Any:
        """The analyser ``event`` is read with: ``base`` (a pipeline) with its sentence
        reader nudged by the channel's corrections; ``base`` itself when the channel has
        none or ``base`` cannot be nudged (no sentence reader). A process worker's child is
        sent the channel and reads its file itself
        (:func:`streamer.corrections.nearest.from_file`)."""
        channel = channel_of(event)
        table = self.files.table(channel)
        nudged = self._nudged.get(channel)
        if not len(table):
            self._nudged.pop(channel, None)
            return base
        if nudged is not None and nudged.table is table and nudged.base is base:
            self._nudged.move_to_end(channel)
            return nudged.analyser
        with_adjust = getattr(base, "with_adjust", None)
        if with_adjust is None or getattr(base, "fusion", _NO_FUSION) is None:
            return base
        if nudged is not None and nudged.table is table:
            nearest = nudged.nearest  # the parameters changed, not the corrections
        else:
            nearest = ReaderCorrections(table, previous=nudged.nearest if nudged else None,
                                        source=(str(self.files.folder), channel))
        made = _Nudged(table, base, nearest, _Named(with_adjust(nearest), nearest))
        self._nudged[channel] = made
        self._nudged.move_to_end(channel)
        while len(self._nudged) > MAX_CHANNELS:
            self._nudged.popitem(last=False)
        return made.analyser

    def reading(self, event: TextEvent, expr: Any) -> Any:
        """``expr`` (a pipeline expression) read with its channel's corrections."""
        return read_corrected(self.files.table(channel_of(event)), expr)

    def seen(self, accepted: AcceptedEvent, top: str | None) -> None:
        """Remember an analysed line, so a correction can name it by id."""
        if not accepted.id:
            return
        event = accepted.event
        channel = channel_of(event)
        self._lines[accepted.id] = _Line(event.text, channel, top or NEUTRAL)
        while len(self._lines) > REMEMBERED:
            self._lines.popitem(last=False)
        self._last[channel] = accepted.id
        self._last.move_to_end(channel)
        while len(self._last) > REMEMBERED:
            self._last.popitem(last=False)

    # -- what sources ask for --------------------------------------------------------------
    def correct(self, emotion: Any, *, line: int | None = None, text: str | None = None,
                channel: str | None = None, source: str = "api",
                user: str = "") -> Correction:
        """Store that a line showed ``emotion``: the line with ``analysis`` id ``line``, the
        newest line of ``channel`` (neither ``line`` nor ``text``), or ``text`` said in
        ``channel`` (default :data:`LOCAL`). The correction stored; :class:`ConfigError`
        (counted) for one that cannot be taken."""
        try:
            correction = self._correct(emotion, line, text, channel, source, user)
        except ConfigError:
            self.refused += 1
            raise
        self._tell(CorrectionEvent(self._event_time(), "added", correction.to_dict(), source, user))
        return correction

    def _correct(self, emotion: Any, line: int | None, text: str | None, channel: str | None,
                 source: str, user: str) -> Correction:
        label = label_of(emotion)
        shown = ""
        if text is None:
            if line is None:
                where = channel or LOCAL
                line = self._last.get(where)
                if line is None:
                    raise ConfigError(f"correction: no line of {where} has been read yet")
            found = self._lines.get(line)
            if found is None:
                raise ConfigError(f"correction: line {line} is not among the last "
                                  f"{REMEMBERED} read; give its text instead")
            if channel is not None and channel != found.channel:
                raise ConfigError(f"correction: line {line} is from {found.channel}, not "
                                  f"{channel}")
            text, where, shown = found.text, found.channel, found.shown
        else:
            where = channel or LOCAL
        if not self._bucket.take(self._now()):
            raise ConfigError("correction: too many corrections at once; wait a few seconds")
        return self.files.add(where, text, label, shown=shown, line=line or 0, source=source,
                              user=user, at=round(self._wall(), 3))

    def undo(self, channel: str | None = None, number: int | None = None, *,
             source: str = "api", user: str = "") -> Correction:
        """Take back correction ``number`` of ``channel`` (default :data:`LOCAL`; None: its
        newest); the correction undone."""
        try:
            gone = self.files.undo(channel or LOCAL, number)
        except ConfigError:
            self.refused += 1
            raise
        self._tell(CorrectionEvent(self._event_time(), "undone", gone.to_dict(), source, user))
        return gone

    def listed(self, channel: str | None = None) -> list[dict[str, Any]]:
        """The corrections of ``channel`` (None: of every channel), oldest first: the
        newest :data:`LISTED` of them."""
        channels = [channel] if channel is not None else self.files.channels()
        every = [c for name in channels for c in self.files.table(name).corrections]
        every.sort(key=lambda c: c.at)  # stable: a channel's own stay in their order
        return [c.to_dict() for c in every[-LISTED:]]
