"""A Twitch user token by the OAuth device code flow, kept fresh, sans I/O.

The streamer approves Kansei once in a browser; the token and refresh token are kept (by the
glue, in the user's config folder) and refreshed before they expire and whenever Twitch
answers 401. :class:`TwitchAuth` says which request to make (:meth:`~TwitchAuth.next_request`
when :attr:`~TwitchAuth.next_deadline` has come) and what each answer means
(:meth:`~TwitchAuth.receive` with the status and parsed JSON, :meth:`~TwitchAuth.failed`
with no usable answer). Time is passed in.

=============  =========================================================================
state          request
=============  =========================================================================
``VALIDATE``   ``GET /oauth2/validate`` with the kept token: whose it is, its scopes and
               how long it lives
``REFRESH``    ``POST /oauth2/token`` ``grant_type=refresh_token`` (a public client: no
               secret)
``DEVICE``     ``POST /oauth2/device`` with the client id and the scopes: a user code
``POLL``       ``POST /oauth2/token`` ``grant_type=urn:ietf:params:oauth:grant-type:
               device_code`` every ``interval`` s (``authorization_pending``: again;
               ``slow_down``: 5 s slower) until approved, denied or expired
``READY``      none until the token is due for a refresh
``STOPPED``    none: the fix is the user's (a bad client id, the approval denied)
=============  =========================================================================

No event, request or repr holds a token where a log line could show it: :class:`Request`
keeps its form and headers out of its repr.
"""

from __future__ import annotations

import enum
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Final

from streamer.chat.backoff import Backoff

__all__ = ["DEFAULT_AUTH", "DEVICE_GRANT", "Code", "Config", "Failed", "Ready", "Request",
           "Retrying", "State", "Stopped", "Tokens", "TwitchAuth"]

DEFAULT_AUTH: Final = "https://id.twitch.tv/oauth2/"
DEVICE_GRANT: Final = "urn:ietf:params:oauth:grant-type:device_code"
#: A token with less life left than this is refreshed (Twitch's user tokens live ~4 h).
REFRESH_BEFORE: Final = 600.0
#: Seconds between two polls at least, whatever the answer says.
_MIN_INTERVAL: Final = 1.0
_MAX_INTERVAL: Final = 60.0
#: The longest a device code is waited for (Twitch gives 1,800 s).
_MAX_EXPIRY: Final = 3600.0


class State(enum.Enum):
    VALIDATE = "checking the kept token"
    REFRESH = "refreshing the token"
    DEVICE = "asking Twitch for a code"
    POLL = "waiting for the approval in the browser"
    READY = "approved"
    STOPPED = "stopped"


@dataclass(frozen=True, slots=True)
class Config:
    client_id: str
    scopes: tuple[str, ...]
    backoff_base: float = 1.0
    backoff_cap: float = 60.0


@dataclass(frozen=True, slots=True)
class Request:
    """``method`` ``path`` (under the OAuth base URL), with a form body or headers."""

    method: str
    path: str
    form: tuple[tuple[str, str], ...] = field(default=(), repr=False)
    headers: tuple[tuple[str, str], ...] = field(default=(), repr=False)


@dataclass(frozen=True, slots=True)
class Tokens:
    """New tokens to keep (never shown in a repr)."""

    access: str = field(repr=False)
    refresh: str = field(repr=False)


@dataclass(frozen=True, slots=True)
class Code:
    """Show the user this code at this address, once."""

    url: str
    user_code: str
    expires_in: float


@dataclass(frozen=True, slots=True)
class Ready:
    """The token works: it belongs to ``login`` (``user_id``) with these scopes."""

    login: str
    user_id: str
    scopes: tuple[str, ...]
    expires_in: float


@dataclass(frozen=True, slots=True)
class Retrying:
    kind: str
    detail: str
    delay: float
    first: bool


@dataclass(frozen=True, slots=True)
class Failed:
    """A step failed in a way a new approval fixes (``why``); the flow starts again."""

    why: str


@dataclass(frozen=True, slots=True)
class Stopped:
    line: str


Event = Tokens | Code | Ready | Retrying | Failed | Stopped


def _str(value: Any, limit: int = 500) -> str:
    return value[:limit] if isinstance(value, str) else ""


def _seconds(value: Any, default: float, high: float) -> float:
    if isinstance(value, int | float) and not isinstance(value, bool) and value >= 0:
        return float(min(value, high))
    return default


def message_of(body: Any) -> str:
    """Twitch's error ``message`` (or ``error``) of an answer, lower-cased."""
    if not isinstance(body, dict):
        return ""
    text = body.get("message") or body.get("error") or ""
    return _str(text, 200).strip().lower()


class TwitchAuth:
    def __init__(self, config: Config, access: str | None = None, refresh: str | None = None,
                 rng: random.Random | None = None) -> None:
        self.config = config
        self._access = access or ""
        self._refresh = refresh or ""
        self.state = State.VALIDATE if self._access else \
            State.REFRESH if self._refresh else State.DEVICE
        self.next_deadline: float | None = 0.0
        self.login = ""
        self.user_id = ""
        self.scopes: tuple[str, ...] = ()
        self.stop_line = ""
        self._device_code = ""
        self._interval = 5.0
        self._code_expires = 0.0
        self._pending: Request | None = None
        self._backoff = Backoff(config.backoff_base, config.backoff_cap, rng)
        self._trouble = ""
        self.refreshes = 0

    def __repr__(self) -> str:
        return f"TwitchAuth({self.state.name}, {self.login!r})"

    @property
    def token(self) -> str:
        """The access token (for the glue's Authorization header only)."""
        return self._access

    @property
    def ready(self) -> bool:
        return self.state is State.READY

    @property
    def stopped(self) -> bool:
        return self.state is State.STOPPED

    # -- what to ask --------------------------------------------------------------------------
    def next_request(self, now: float) -> Request | None:
        if self._pending is not None or self.next_deadline is None or now < self.next_deadline:
            return None
        if self.state is State.READY:
            self.state = State.REFRESH if self._refresh else State.VALIDATE
        if self.state is State.STOPPED:
            return None
        request = self._request()
        self._pending = request
        self.next_deadline = None
        return request

    def _request(self) -> Request:
        c = self.config
        if self.state is State.VALIDATE:
            return Request("GET", "validate", headers=(("Authorization",
                                                         f"OAuth {self._access}"),))
        if self.state is State.REFRESH:
            return Request("POST", "token", form=(
                ("client_id", c.client_id), ("grant_type", "refresh_token"),
                ("refresh_token", self._refresh)))
        if self.state is State.DEVICE:
            return Request("POST", "device", form=(("client_id", c.client_id),
                                                   ("scopes", " ".join(c.scopes))))
        return Request("POST", "token", form=(
            ("client_id", c.client_id), ("scopes", " ".join(c.scopes)),
            ("device_code", self._device_code), ("grant_type", DEVICE_GRANT)))

    def unauthorized(self, now: float) -> None:
        """The API answered 401 with this token: refresh it now (or approve again)."""
        if self.state is State.READY:
            self.state = State.REFRESH if self._refresh else State.DEVICE
            self.next_deadline = now

    # -- answers ------------------------------------------------------------------------------
    def failed(self, kind: str, detail: str, now: float) -> list[Event]:
        """No usable answer (timeout, refused connection, 5xx, not JSON): try again after a
        backoff, in the same state."""
        self._pending = None
        if self.state is State.STOPPED:
            return []
        delay = self._backoff.next()
        if self.state is State.POLL:
            delay = max(delay, self._interval)
        first = kind != self._trouble
        self._trouble = kind
        self.next_deadline = now + delay
        return [Retrying(kind, detail, delay, first)]

    def receive(self, status: int, body: Any, now: float) -> list[Event]:
        request, self._pending = self._pending, None
        if request is None or self.state is State.STOPPED:
            return []
        if status >= 500 or status == 429:
            return self.failed(f"http {status}", message_of(body) or "no detail", now)
        if not isinstance(body, dict):
            return self.failed("malformed", "the answer is not a JSON object", now)
        return _ANSWERS[self.state](self, status, body, now)

    def _ok(self) -> None:
        self._trouble = ""
        self._backoff.reset()

    def _stop(self, line: str) -> list[Event]:
        self.state = State.STOPPED
        self.next_deadline = None
        self.stop_line = line
        return [Stopped(line)]

    def _restart(self, why: str, now: float) -> list[Event]:
        self._access = self._refresh = ""
        self.state = State.DEVICE
        self.next_deadline = now
        return [Failed(why)]

    def _on_validate(self, status: int, body: Mapping[str, Any], now: float) -> list[Event]:
        if status == 401:
            if self._refresh:
                self.state = State.REFRESH
                self.next_deadline = now
                return []
            return self._restart("the kept Twitch token is no longer valid", now)
        if status != 200:
            return self.failed(f"http {status}", message_of(body) or "no detail", now)
        self._ok()
        scopes = body.get("scopes")
        self.scopes = tuple(_str(s, 100) for s in scopes[:100]) \
            if isinstance(scopes, list) else ()
        self.login = _str(body.get("login"), 100).lower()
        self.user_id = _str(body.get("user_id"), 100)
        if _str(body.get("client_id"), 200) not in ("", self.config.client_id):
            return self._restart("the kept Twitch token belongs to another client id", now)
        missing = [s for s in self.config.scopes if s not in self.scopes]
        if missing:
            return self._restart(f"the kept Twitch token lacks {', '.join(missing)}", now)
        expires = _seconds(body.get("expires_in"), 3600.0, 10**8)
        self.state = State.READY
        # expires_in 0: a token that does not expire (Twitch says so for some old tokens).
        self.next_deadline = now + max(60.0, expires - REFRESH_BEFORE) if expires else None
        return [Ready(self.login, self.user_id, self.scopes, expires)]

    def _on_tokens(self, status: int, body: Mapping[str, Any], now: float) -> list[Event]:
        """A 200 answer of POST /token (refresh or device code)."""
        access = _str(body.get("access_token"), 1000)
        refresh = _str(body.get("refresh_token"), 1000)
        if not access:
            return self.failed("malformed", "a token answer with no access_token", now)
        self._access, self._refresh = access, refresh or self._refresh
        self.state = State.VALIDATE
        self.next_deadline = now
        self._ok()
        return [Tokens(self._access, self._refresh)]

    def _on_refresh(self, status: int, body: Mapping[str, Any], now: float) -> list[Event]:
        if status == 200:
            self.refreshes += 1
            return self._on_tokens(status, body, now)
        if status in (400, 401):
            return self._restart("Twitch refused the kept refresh token "
                                 f"({message_of(body) or status})", now)
        return self.failed(f"http {status}", message_of(body) or "no detail", now)

    def _on_device(self, status: int, body: Mapping[str, Any], now: float) -> list[Event]:
        if status != 200:
            message = message_of(body)
            if status in (400, 401, 403, 404):
                return self._stop(
                    f"Twitch refused the client id ({message or status}); check "
                    "inputs.chat.twitch_client_id (docs/streaming/eventsub.md says how to "
                    "register one)")
            return self.failed(f"http {status}", message or "no detail", now)
        code = _str(body.get("device_code"), 1000)
        user_code = _str(body.get("user_code"), 50)
        url = _str(body.get("verification_uri"), 500)
        if not code or not user_code or not url.startswith(("https://", "http://")):
            return self.failed("malformed", "a device answer with no code or address", now)
        self._ok()
        self._device_code = code
        self._interval = max(_MIN_INTERVAL, min(_MAX_INTERVAL,
                                                _seconds(body.get("interval"), 5.0, 60.0)))
        expires = _seconds(body.get("expires_in"), 1800.0, _MAX_EXPIRY)
        self._code_expires = now + expires
        self.state = State.POLL
        self.next_deadline = now + self._interval
        return [Code(url, user_code, expires)]

    def _on_poll(self, status: int, body: Mapping[str, Any], now: float) -> list[Event]:
        if status == 200:
            return self._on_tokens(status, body, now)
        message = message_of(body)
        if "authorization_pending" in message or "pending" in message:
            if now >= self._code_expires:
                return self._restart("the code expired before it was approved", now)
            self.next_deadline = now + self._interval
            return []
        if "slow_down" in message or "slow down" in message:
            self._interval = min(_MAX_INTERVAL, self._interval + 5.0)
            self.next_deadline = now + self._interval
            return []
        if "denied" in message:
            return self._stop("the approval was denied in the browser; start again to "
                              "get a new code")
        if "expired" in message or "invalid device code" in message:
            return self._restart("the code expired before it was approved", now)
        return self.failed(f"http {status}", message or "no detail", now)


_ANSWERS: Final[Mapping[State, Callable[[TwitchAuth, int, Mapping[str, Any], float],
                                        list[Event]]]] = {
    State.VALIDATE: TwitchAuth._on_validate,
    State.REFRESH: TwitchAuth._on_refresh,
    State.DEVICE: TwitchAuth._on_device,
    State.POLL: TwitchAuth._on_poll,
}
