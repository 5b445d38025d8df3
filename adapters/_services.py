"""Where each chat service beyond IRC is, and where its credentials are kept: the addresses,
secret names (:mod:`streamer.userconfig`) and environment variables that ``adapters.chat``
names in its options and errors.

They live apart from the readers (``adapters._youtube``, ``adapters._eventsub``,
``adapters._streamerbot``) so that a ``kansei serve`` that reads no such service never
imports them: the three cost 60 ms of every start.
"""

from __future__ import annotations

from typing import Final

__all__ = ["EVENTSUB_URL", "EVENTS_REFRESH_SECRET", "EVENTS_TOKEN_SECRET",
           "STREAMERBOT_PASSWORD_ENV", "STREAMERBOT_PASSWORD_SECRET", "TWITCH_API", "YOUTUBE_API",
           "YOUTUBE_KEY_ENV", "YOUTUBE_KEY_SECRET"]

#: Where the YouTube Data API is.
YOUTUBE_API: Final = "https://youtube.googleapis.com/"
#: Environment variable holding the YouTube API key (else the secret below).
YOUTUBE_KEY_ENV: Final = "KANSEI_YOUTUBE_KEY"
#: Secret holding the YouTube API key.
YOUTUBE_KEY_SECRET: Final = "youtube-key"

#: Twitch's EventSub WebSocket.
EVENTSUB_URL: Final = "wss://eventsub.wss.twitch.tv/ws"
#: Twitch's Helix API (EventSub subscriptions, the token's user).
TWITCH_API: Final = "https://api.twitch.tv/helix/"
#: Secrets holding the EventSub user token and its refresh token.
EVENTS_TOKEN_SECRET: Final = "twitch-events-token"
EVENTS_REFRESH_SECRET: Final = "twitch-events-refresh"

#: Environment variable holding Streamer.bot's WebSocket server password (else the secret).
STREAMERBOT_PASSWORD_ENV: Final = "KANSEI_STREAMERBOT_PASSWORD"
#: Secret holding it.
STREAMERBOT_PASSWORD_SECRET: Final = "streamerbot-password"
