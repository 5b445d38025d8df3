"""``--chat youtube:VIDEO_ID`` and ``--chat youtube:@handle``: the asyncio glue around
:class:`streamer.chat.youtube.YouTubeChat`.

One task per target: it waits for the core's next deadline, makes the GET
(:func:`adapters._httpget.get`, bounded in time and size), parses the JSON and reads a page
into lines (in a thread when the answer is large, so the frame clock never waits on it),
and hands the core's lines and withdrawals to the chat connection's policy, holdback and
engine (``take``/``clear``: the same path Twitch chat takes). The API key is added to each
request's URL here and nowhere else; no log line carries a URL.
"""

from __future__ import annotations

import asyncio
import json
import logging
import random
import ssl
from collections.abc import Callable
from typing import Any, Final
from urllib.parse import urlencode

from adapters._httpget import GetFailed, get
from streamer.chat import youtube as yt
from streamer.chat.events import ClearChat, ClearMessage
from streamer.chat.twitch import ChatLine
from streamer.logs import RateLimitedLog

__all__ = ["MAX_ANSWER", "YouTubeReader"]

log = logging.getLogger(__name__)

#: Largest answer read (a page of 2,000 messages is about 2.5 MB).
MAX_ANSWER: Final = 4 * 1024 * 1024
#: Seconds one request may take.
TIMEOUT: Final = 15.0
#: Answers larger than this are parsed in a thread.
_THREAD_PARSE: Final = 256 * 1024
#: Pages with more items than this are read into lines in a thread.
_THREAD_ITEMS: Final = 100
#: Lines handed on between yields to the event loop (about what IRC hands on per 4 KiB read).
_BATCH: Final = 8
#: A status line every time this many more quota units are spent.
QUOTA_STEP: Final = 1000


class YouTubeReader:
    def __init__(self, name: str, config: yt.Config, api: str, key: str,
                 take: Callable[[ChatLine], None],
                 clear: Callable[[ClearChat | ClearMessage], None],
                 report: Callable[[str], None], *, context: ssl.SSLContext | None = None,
                 rng: random.Random | None = None, timeout: float = TIMEOUT,
                 max_answer: int = MAX_ANSWER) -> None:
        self.name = name
        self.core = yt.YouTubeChat(config, rng)
        self._api = api if api.endswith("/") else api + "/"
        self._key = key
        self._take = take
        self._clear = clear
        self._report = report
        self._context = context
        self._timeout = timeout
        self._max_answer = max_answer
        self._closing = False
        self._quota_shown = 0
        self._trouble_log = RateLimitedLog(log, f"chat {name}: the YouTube API failed again",
                                           first=0, every=100)

    def __repr__(self) -> str:  # never the key
        return f"YouTubeReader({self.name!r}, {self.core.state.name})"

    @property
    def state(self) -> str:
        return self.core.state.value

    def _url(self, request: yt.Request) -> str:
        return f"{self._api}{request.path}?{urlencode((*request.params, ('key', self._key)))}"

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        core = self.core
        while not self._closing and not core.stopped:
            now = loop.time()
            request = core.next_request(now)
            if request is None:
                deadline = core.next_deadline
                # The glue's wait for the core's deadline (time is the core's input).
                await asyncio.sleep(0.0 if deadline is None else max(0.0, deadline - now))
                continue
            try:
                status, body = await get(self._url(request), timeout=self._timeout,
                                         max_bytes=self._max_answer, context=self._context)
            except GetFailed as exc:
                await self._handle(core.failed(exc.kind, exc.detail, loop.time()))
                continue
            data = await self._parse(body)
            items = data.get("items") if isinstance(data, dict) else None
            if isinstance(items, list) and len(items) > _THREAD_ITEMS:
                # ~12 us an item: a full page of 500 would hold the frame clock for 6 ms.
                # Only this task touches the core, and it waits here: no race.
                events = await asyncio.to_thread(core.receive, status, data, loop.time())
            else:
                events = core.receive(status, data, loop.time())
            await self._handle(events)
            self._show_quota()

    async def _parse(self, body: bytes) -> Any:
        try:
            if len(body) > _THREAD_PARSE:
                return await asyncio.to_thread(json.loads, body)
            return json.loads(body)
        except (ValueError, RecursionError):
            return None  # the core reads "not a JSON object" (or the HTTP status)

    async def _handle(self, events: list[yt.Chat]) -> None:
        handed = 0
        for event in events:
            if isinstance(event, yt.Line):
                self._take(event.line)
                handed += 1
                if handed % _BATCH == 0:
                    await asyncio.sleep(0)  # a page of 2,000 lines must not hold a frame
            elif isinstance(event, ClearChat | ClearMessage):
                self._clear(event)
            elif isinstance(event, yt.ChatFound):
                c = self.core.config
                self._report(f"chat: reading {self.name} (video {event.video_id}; read every "
                             f"{c.min_interval:g} s, or less often if YouTube asks: "
                             f"{yt.COSTS['liveChatMessages.list']} quota units a read, at most "
                             f"{self._hourly(c.min_interval):,} an hour)")
            elif isinstance(event, yt.Retrying):
                line = f"chat: {self.name}: {event.kind}: {event.detail}; retrying in " \
                       f"{event.delay:.1f} s"
                if event.first:
                    self._report(line)
                else:
                    self._trouble_log("%s", line)
            elif isinstance(event, yt.Clamped):
                log.warning("chat %s: YouTube asked to poll every %d ms; polling every %g s",
                            self.name, event.asked_ms, event.used)
            elif isinstance(event, yt.Stopped):
                self._report(f"chat: {self.name}: {event.line}; not reading it any more "
                             f"({self.core.quota_used:,} quota units used)")

    @staticmethod
    def _hourly(interval: float) -> int:
        return round(3600 / interval * yt.COSTS["liveChatMessages.list"])

    def _show_quota(self) -> None:
        used = self.core.quota_used
        if used - self._quota_shown >= QUOTA_STEP:
            self._quota_shown = used - used % QUOTA_STEP
            self._report(f"chat: {self.name}: {used:,} YouTube quota units used so far "
                         f"(about {self._hourly(self.core.interval):,} an hour at the "
                         f"current {self.core.interval:g} s interval; 10,000 a day by "
                         "default)")

    def close(self) -> None:
        self._closing = True
