"""OSC over UDP in: ``/kansei/text s [f]`` and ``/kansei/speak s [f]`` messages (or bundles of
them) become text events (``speak`` ones are mouthed, the float their duration);
``/kansei/params s x ...`` changes the synthesis, ``/kansei/pause``, ``/kansei/resume`` and
``/kansei/control s x ...`` the live controls (:func:`streamer.wire.osc.decode_controls`),
``/kansei/correct s [i]`` corrects a line (:func:`streamer.wire.osc.decode_corrections`).

Parsing: :func:`streamer.wire.osc.parse_packet` (bounded: sizes checked, nesting and message
count capped). A datagram that does not parse, or carries another address, is counted and
logged rate-limited — never silently dropped, never a log line per datagram.

Limits, so no sender (or spoofed crowd of senders) can cost the frame loop more than a bounded
share:

* the sender is the source *host*: a new source port per datagram is still one sender for
  the engine's flood rule;
* each host may send ``rate`` datagrams a second (bursts of twice that), all hosts together
  ``SHARED_RATE_FACTOR`` times that; the rest is dropped before it is parsed.

Remote use (``--allow-remote`` with this listener beyond loopback): a datagram from a host
that is not loopback counts only if that host presented the token — a ``/kansei/auth s
TOKEN`` message, alone or first in a bundle — within the last ``AUTH_SECONDS`` of activity.
"""

from __future__ import annotations

import asyncio
import hmac
import logging
from collections.abc import Mapping
from typing import Any, Final

from streamer import checks
from streamer.contract.frame import TextEvent
from streamer.contract.ports import Control, EventSink
from streamer.contract.ratelimit import RateConfig, TokenBucket
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.endpoint import Endpoint, is_loopback_host, listen_failed
from streamer.errors import ConfigError, KanseiError
from streamer.logs import RateLimitedLog
from streamer.options import Option, Section
from streamer.wire import osc

__all__ = ["AUTH_SECONDS", "DEFAULT_RATE", "SPEC", "OscInput"]

log = logging.getLogger(__name__)

#: Datagrams a second one host may send (bursts of twice as many).
DEFAULT_RATE: Final = 100.0
#: All hosts together may send this many times one host's rate.
SHARED_RATE_FACTOR: Final = 4.0
#: A remote host's token counts for this long after its last datagram.
AUTH_SECONDS: Final = 600.0
#: Hosts remembered (budgets, authorisations); the least recently seen is forgotten first.
MAX_HOSTS: Final = 4096


class _Protocol(asyncio.DatagramProtocol):
    def __init__(self, owner: OscInput) -> None:
        self._owner = owner

    def datagram_received(self, data: bytes, addr: tuple[str | int, ...]) -> None:
        self._owner.received(data, str(addr[0]), asyncio.get_running_loop().time())

    def error_received(self, exc: Exception) -> None:
        self._owner.socket_errors("%s", exc)


class OscInput:
    def __init__(self, host: str = "127.0.0.1", port: int = 9000, *,
                 rate: float = DEFAULT_RATE, token: str | None = None,
                 control: Control | None = None) -> None:
        self.host = host
        self.port = port
        self.token = token
        #: where /kansei/params goes (the engine); None: params are refused
        self.control = control
        self._sink: EventSink | None = None
        self._transport: asyncio.DatagramTransport | None = None
        self._host_rate = RateConfig(rate, max(1, int(rate * 2)))
        shared = rate * SHARED_RATE_FACTOR
        self._shared = TokenBucket(RateConfig(shared, max(1, int(shared * 2))), 0.0)
        self._hosts: dict[str, TokenBucket] = {}
        self._authorised: dict[str, float] = {}  # host -> time of its last datagram
        self.accepted = 0
        self.rejected = 0
        self.dropped = 0  # over a budget, not parsed
        self._rejections = RateLimitedLog(log, "OSC in: datagrams rejected", first=10)
        self._drops = RateLimitedLog(log, "OSC in: datagrams over the rate limit dropped",
                                     first=1, every=10_000)
        self._unauthorised = RateLimitedLog(
            log, "OSC in: datagrams from remote hosts without the token dropped", first=3)
        self.socket_errors = RateLimitedLog(log, "OSC in: socket error", first=3)

    async def start(self, sink: EventSink) -> None:
        self._sink = sink
        loop = asyncio.get_running_loop()
        try:
            transport, _ = await loop.create_datagram_endpoint(
                lambda: _Protocol(self), local_addr=(self.host, self.port)
            )
        except OSError as exc:
            raise listen_failed("--osc-in", "[inputs.osc] listen", self.host, self.port,
                                exc) from None
        self._transport = transport
        self.port = int(transport.get_extra_info("sockname")[1])

    def _budget(self, host: str, now: float) -> bool:
        bucket = self._hosts.pop(host, None)  # re-inserted last: most recently seen
        if bucket is None:
            bucket = TokenBucket(self._host_rate, now)
            if len(self._hosts) >= MAX_HOSTS:
                del self._hosts[next(iter(self._hosts))]
        self._hosts[host] = bucket
        return bucket.take(now) and self._shared.take(now)

    def _trusted(self, host: str, token: str | None, now: float) -> bool:
        if self.token is None or is_loopback_host(host):
            return True
        if token is not None:
            if not hmac.compare_digest(token.encode(), self.token.encode()):
                self._unauthorised("%s sent a wrong token", host)
                return False
            self._authorised.pop(host, None)
            if len(self._authorised) >= MAX_HOSTS:
                del self._authorised[next(iter(self._authorised))]
            self._authorised[host] = now
            return True
        seen = self._authorised.pop(host, None)
        if seen is None or now - seen > AUTH_SECONDS:
            self._unauthorised("%s: send %s TOKEN first", host, osc.AUTH_ADDRESS)
            return False
        self._authorised[host] = now
        return True

    def received(self, data: bytes, host: str, now: float) -> None:
        if self._sink is None:
            return
        if not self._budget(host, now):
            self.dropped += 1
            self._drops("from %s", host)
            return
        try:
            messages = osc.parse_packet(data)
            if not self._trusted(host, osc.auth_token(messages), now):
                self.rejected += 1
                return
            texts = osc.decode_texts(messages)
            changes = osc.decode_params(messages)
            controls = osc.decode_controls(messages)
            corrections = osc.decode_corrections(messages)
        except KanseiError as exc:
            self.rejected += 1
            self._rejections("from %s: %s", host, exc)
            return
        for change in changes:
            try:
                if self.control is None:
                    raise ConfigError("this OSC input takes no params")
                self.control.set_params(change, "osc", host)
            except KanseiError as exc:
                self.rejected += 1
                self._rejections("params from %s refused: %s", host, exc)
        for control in controls:
            try:
                if self.control is None:
                    raise ConfigError("this OSC input takes no controls")
                self.control.set_controls(control, "osc", host)
            except KanseiError as exc:
                self.rejected += 1
                self._rejections("controls from %s refused: %s", host, exc)
        for emotion, line in corrections:
            try:
                desk = self.control.corrections if self.control is not None else None
                if desk is None:
                    raise ConfigError("this OSC input takes no corrections (none are kept "
                                      "with --mode paper)")
                desk.correct(emotion, line=line, source="osc", user=host)
            except KanseiError as exc:
                self.rejected += 1
                self._rejections("correction from %s refused: %s", host, exc)
        for item in texts:
            try:
                self._sink(TextEvent(item.text, item.intensity, "osc", host,
                                     speak=item.speak, duration=item.duration))
                self.accepted += 1
            except KanseiError as exc:
                self.rejected += 1
                self._rejections("text from %s refused: %s", host, exc)

    async def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None


def _build(values: Mapping[str, Any], ctx: BuildContext) -> OscInput:
    listen: Endpoint = values["listen"]
    return OscInput(listen.host, listen.port, rate=values["rate"], token=ctx.token,
                    control=ctx.control)


def _describe(src: OscInput) -> str:
    line = (f"osc in: udp://{src.host}:{src.port} /kansei/text, /kansei/speak, /kansei/params, "
            "/kansei/pause, /kansei/resume, /kansei/control, /kansei/correct")
    if src.token is not None and not is_loopback_host(src.host):
        line += f" (remote hosts: send {osc.AUTH_ADDRESS} TOKEN first)"
    return line


SPEC: Final = AdapterSpec(
    name="osc_in",
    role="input",
    section=Section("inputs.osc", "OSC in (/kansei/text, /kansei/speak, /kansei/params)", (
        Option("listen", checks.endpoint,
               "take texts over OSC (UDP) at this address: /kansei/text s [f] (a text, an "
               "optional gain 0-2), /kansei/speak s [f] (a line to mouth, an optional "
               "duration in seconds), /kansei/params s x ... (settings, as from the viewer), "
               "/kansei/pause, /kansei/resume, /kansei/control s x ... (the live controls: "
               "paused, caps.EMOTION, off, hold, fade, mood_weight), /kansei/correct s [i] "
               "(a line showed that emotion: the newest local line, or the one with that "
               "id) and, from remote hosts, /kansei/auth s (the token)", None,
               flag="--osc-in", metavar="HOST:PORT"),
        Option("rate", lambda v, w: checks.number(v, w, low=1.0, high=100_000.0),
               "datagrams a second one host may send (bursts of twice as many; the rest is "
               "dropped unread)", DEFAULT_RATE, flag="--osc-in-rate", metavar="N",
               toml="number"),
    ), primary="listen"),
    build=_build,
    describe=_describe,
    listens=("listen",),
    order=20,
)
