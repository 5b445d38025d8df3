"""Where to read chat from, as ``--chat`` and ``[inputs.chat] channels`` write it.

* ``twitch:CHANNEL`` — Twitch's own IRC endpoint (``irc.chat.twitch.tv:6697``, TLS);
* ``irc://HOST[:PORT]/#channel`` — any IRC server, plain TCP (port 6667 by default);
* ``ircs://HOST[:PORT]/#channel`` — the same over TLS with the certificate verified (6697);
* ``youtube:VIDEO_ID`` or ``youtube:@handle`` — a YouTube live stream's chat, or the chat of
  whatever the channel ``@handle`` streams now (:mod:`streamer.chat.youtube`);
* ``streamerbot://HOST[:PORT][/ENDPOINT]`` — Streamer.bot's WebSocket server (port 8080 and
  endpoint ``/`` by default, as Streamer.bot's own are): the chat of every platform it
  connects, its redemptions and custom events (:mod:`streamer.chat.streamerbot`).

An IRC URL's ``#`` would start a URL fragment, so ``irc://host/#chan``, ``irc://host/chan``
and ``irc://host/%23chan`` all name ``#chan``; ``irc://NICK@host/#chan`` sets the nick.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Final
from urllib.parse import unquote, urlsplit

from streamer.chat.irc import normalise_channel
from streamer.endpoint import Endpoint
from streamer.errors import ConfigError

__all__ = ["BOTS", "DEFAULT_PORTS", "STREAMERBOT_PORT", "TWITCH_SERVER", "ChatTarget",
           "parse_target"]

TWITCH_SERVER: Final = Endpoint("irc.chat.twitch.tv", 6697)
#: scheme -> (default port, TLS)
DEFAULT_PORTS: Final = {"irc": (6667, False), "ircs": (6697, True)}
_CHANNEL_CHARS_REFUSED: Final = frozenset(" ,\x07\r\n\x00")
#: A YouTube video id (11 characters today; a little room) or a channel @handle.
_YOUTUBE: Final = re.compile(r"[A-Za-z0-9_-]{1,64}|@[A-Za-z0-9._-]{1,100}")
#: Streamer.bot's WebSocket server defaults (Servers/Clients > WebSocket Server).
STREAMERBOT_PORT: Final = 8080
_ENDPOINT: Final = re.compile(r"/[A-Za-z0-9._~/-]{0,100}")


@dataclass(frozen=True, slots=True)
class ChatTarget:
    """One channel to read. ``source`` is what text events from it say they come from."""

    source: str  # "twitch", "irc", "youtube", "streamerbot", or "bot" (POST /api/event)
    host: str
    port: int
    channel: str
    tls: bool
    nick: str | None = None

    @property
    def twitch(self) -> bool:
        return self.source == "twitch"

    @property
    def youtube(self) -> bool:
        return self.source == "youtube"

    @property
    def streamerbot(self) -> bool:
        return self.source == "streamerbot"

    @property
    def url(self) -> str:
        """A Streamer.bot target's WebSocket address (``channel`` is its endpoint)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}{self.channel}"

    @property
    def group(self) -> str:
        """The channel's name among every chat input (its mood group)."""
        if self.streamerbot:
            return f"streamerbot:{self.host}:{self.port}"
        if self.source == "bot":
            return "bots"
        if self.youtube:
            return f"youtube:{self.channel}"
        if self.twitch:
            return f"twitch:{self.channel}"
        return f"irc:{self.host}:{self.port}/{self.channel}"

    def __str__(self) -> str:
        if self.streamerbot:
            return "streamerbot" + self.url[2:]
        if self.source == "bot":
            return "bots"
        if self.youtube:
            return self.group
        if self.twitch:
            return f"twitch:{self.channel.lstrip('#')}"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{'ircs' if self.tls else 'irc'}://{host}:{self.port}/{self.channel}"


#: Where bots' lines (``POST /api/event``, the WebSocket's ``event``) are judged: one more
#: channel of the chat input, its own mood.
BOTS: Final = ChatTarget("bot", "", 0, "bots", False)


def _channel(name: str, what: str, value: str) -> str:
    name = name.strip()
    if not name.lstrip("#&") or len(name) > 200 or set(name) & _CHANNEL_CHARS_REFUSED:
        raise ConfigError(f"{what}: no valid channel in {value!r} (expected e.g. "
                          "twitch:somechannel or irc://irc.libera.chat/#channel)")
    return normalise_channel(name)


def parse_target(value: Any, what: str) -> ChatTarget:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{what} must be a chat address like twitch:CHANNEL or "
                          f"irc://HOST:PORT/#channel, not {value!r}")
    value = value.strip()
    scheme, sep, rest = value.partition(":")
    scheme = scheme.lower()
    if sep and scheme == "twitch":
        return ChatTarget("twitch", TWITCH_SERVER.host, TWITCH_SERVER.port,
                          _channel(rest.lstrip("/"), what, value), True)
    if sep and scheme == "youtube":
        name = rest.strip().lstrip("/")
        if not _YOUTUBE.fullmatch(name):
            raise ConfigError(f"{what}: {value!r} is not youtube:VIDEO_ID or youtube:@handle "
                              "(the id is the v=... part of the stream's address)")
        return ChatTarget("youtube", "", 0, name, True)
    if sep and scheme == "streamerbot":
        return _streamerbot(value, what)
    if not sep or scheme not in DEFAULT_PORTS:
        raise ConfigError(f"{what}: {value!r} is not twitch:CHANNEL, youtube:VIDEO_ID, "
                          "youtube:@handle, streamerbot://HOST:PORT, irc://... or ircs://...")
    parts = urlsplit(value)
    try:
        port = parts.port
    except ValueError:
        raise ConfigError(f"{what}: bad port in {value!r}") from None
    if not parts.hostname:
        raise ConfigError(f"{what}: no host in {value!r}")
    default_port, tls = DEFAULT_PORTS[scheme]
    channel = parts.fragment or unquote(parts.path.lstrip("/"))
    return ChatTarget("irc", parts.hostname, port or default_port,
                      _channel(channel, what, value), tls, unquote(parts.username or "") or None)


def _streamerbot(value: str, what: str) -> ChatTarget:
    parts = urlsplit(value)
    try:
        port = parts.port
    except ValueError:
        raise ConfigError(f"{what}: bad port in {value!r}") from None
    endpoint = parts.path or "/"
    if not parts.hostname or not _ENDPOINT.fullmatch(endpoint) or parts.query \
            or parts.username:
        raise ConfigError(f"{what}: {value!r} is not streamerbot://HOST[:PORT][/ENDPOINT], "
                          "e.g. streamerbot://127.0.0.1:8080 (the address and port of "
                          "Streamer.bot's WebSocket server)")
    return ChatTarget("streamerbot", parts.hostname, port or STREAMERBOT_PORT, endpoint,
                      False)
