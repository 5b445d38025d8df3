"""VTube Studio out: Kansei Face as a VTS plugin (``kansei serve --vts``).

The protocol is :mod:`streamer.wire.vts` (sans-I/O); this module owns the WebSocket, the
reconnect loop and the token file. The rig (``--vts-map``: VTS's default inputs, or a rig
mapping file) turns each frame into parameter values; the plugin injects them every frame
(or ``--vts-rate`` times a second) and at least every half second while idle, since VTS lets
go of a parameter it has not heard about for a second.

Tracking stays the streamer's: the inputs their face tracker drives (the rig's ``tracking``
parts: head, eyes, mouth) are not sent unless ``--vts-drive`` (or the rig's ``drive``) names
their part, and then in "set" mode; every other input goes in "add" mode as an offset from its
rest, which VTS adds to the tracked value — a smile from chat lifts the streamer's own mouth.

The model's own expressions (the rig's ``[expressions]``: an ``.exp3.json`` per emotion) are
switched on and off with ExpressionActivationRequest as the leading emotion changes
(:class:`~streamer.wire.vts.ExpressionChooser` decides; this module only sends). A file the
model lacks is one error line once VTS has listed the model's expressions.

Nothing here can stall the tick: :meth:`VtsOutput.send_frame` only evaluates the rig and
writes to the socket's buffer (``websockets.broadcast``, no await); the number of injects
VTS has not answered yet is capped, so a VTS that stops reading costs a bounded buffer. A
VTS that is not running yet, restarts, answers nonsense or stops answering is reconnected
with backoff in a task of its own. A user who clicks Deny gets one line, and the other
outputs never notice.

The token VTS grants is kept with :func:`streamer.userconfig.write_secret` (owner-only, in
the user's config folder) and never logged.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import difflib
import logging
import random
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

from websockets.asyncio.client import ClientConnection, connect
from websockets.asyncio.connection import broadcast
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.frames import CloseCode
from websockets.uri import parse_uri

from adapters.limits import InboundBudget
from streamer import checks
from streamer.chat.backoff import Backoff
from streamer.contract.frame import AcceptedEvent, ActionEvent, Frame, ParamsEvent
from streamer.contract.ports import EngineInfo, LinkState, LinkStatus
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.errors import ConfigError
from streamer.logs import RateLimitedLog, status
from streamer.options import Option, Section
from streamer.rigs import Rig, drive_parts, load_rig, rig_spec, tracking_parts
from streamer.triggers.held import Held
from streamer.userconfig import config_dir, read_secret, write_secret
from streamer.wire import vts
from streamer.wire.vts import (
    AccessDenied,
    ApiInactive,
    Authenticated,
    AwaitingAllow,
    BadReply,
    CustomParameter,
    DominantEmotion,
    ErrorReply,
    Event,
    ExpressionChooser,
    ExpressionsListed,
    ExpressionSwitched,
    Hotkey,
    HotkeyDone,
    ParametersReady,
    Phase,
    PluginInfo,
    Stalled,
    TokenGranted,
    TokenRejected,
    TokensRefused,
    VtsClient,
)

__all__ = ["DEFAULT_MAP", "DRIVE_PARTS", "SPEC", "TOKEN_SECRET", "WRITE_LIMIT", "VtsOutput",
           "icon_base64", "layering", "vts_url"]

log = logging.getLogger(__name__)

DEFAULT_MAP: Final = "vts"
#: The secret (streamer.userconfig) holding the token VTS granted.
TOKEN_SECRET: Final = "vts-token"
ICON_SIDE: Final = 128  # README: the pop-up icon is exactly 128 x 128
_ICON_MAX_BYTES: Final = 256 * 1024
_MAX_RATE: Final = 1000.0
#: Largest message taken from VTS (an InputParameterList of 300 custom parameters is ~60 kB).
_MAX_MESSAGE: Final = 1024 * 1024
_OPEN_TIMEOUT: Final = 5.0
#: Bytes that may wait to be written to VTS, whatever put them there: our requests (the
#: token request carries the icon, ~350 kB) or the WebSocket library's automatic pongs.
WRITE_LIMIT: Final = 1024 * 1024
#: What VTS may make us do per second: our own requests are answered at most once a frame
#: (240 fps at most) plus a few events; beyond this a peer is flooding, and the excess is
#: dropped unparsed (then reading pauses), so the frame clock never notices.
INBOUND_MESSAGES: Final = 1000
#: Seconds per second spent handling VTS's messages (a tenth of a core).
INBOUND_SECONDS: Final = 0.1
#: The budget is kept per tenth of a second: a whole second's worth handled in one go would
#: itself hold up a frame or two.
_INBOUND_WINDOW: Final = 0.1
#: Messages taken in a row before the session yields to the loop.
_YIELD_EVERY: Final = 16
#: How often the session looks at the clock: keepalive resend and unanswered requests.
_POLL: Final = vts.KEEPALIVE / 4
#: What ``--vts-drive`` can take over from the face tracker (VTS has no separate blink input:
#: the lids are EyeOpenLeft/Right, part of "eyes").
DRIVE_PARTS: Final[tuple[str, ...]] = ("head", "eyes", "mouth")


def _drive(value: Any, what: str) -> tuple[str, ...]:
    return drive_parts(value, what, DRIVE_PARTS)


def layering(rig: Rig, drive: tuple[str, ...] | None = None) -> tuple[tuple[str, ...],
                                                                        tuple[str, ...]]:
    """``(set, add)``: the rig's inputs injected in "set" mode (tracking-owned parts that
    ``drive`` — else the rig's own ``drive`` — names) and in "add" mode (everything tracking
    does not own); tracking-owned inputs of parts not driven are in neither (pure)."""
    parts = tracking_parts(rig, like=(DEFAULT_MAP,))
    driven = rig.drive if drive is None else drive
    set_names = tuple(n for n in rig.names if n in parts and parts[n] in driven)
    add_names = tuple(n for n in rig.names if n not in parts)
    return set_names, add_names


def vts_url(value: Any, what: str) -> str:
    """``ws://HOST:PORT`` (or ``wss://``), or ``HOST:PORT`` for short."""
    text = checks.text(value, what, max_len=1000).strip()
    if "://" not in text:
        text = "ws://" + text
    try:
        parse_uri(text)
    except InvalidURI:
        raise ConfigError(f"{what} must be a ws:// address such as {vts.DEFAULT_URL}, "
                          f"not {value!r}") from None
    return text


def icon_base64(path: Path) -> str:
    """A 128 x 128 PNG or JPG file as the base64 text VTS wants (checked here, so a wrong
    icon is a start-up error rather than a refused token request)."""
    import cv2
    import numpy as np

    try:
        data = path.read_bytes()[:_ICON_MAX_BYTES + 1]
    except OSError as exc:
        raise ConfigError(f"[outputs.vts] icon {path}: {exc.strerror or exc}") from None
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    is_image = data[:8] == b"\x89PNG\r\n\x1a\n" or data[:2] == b"\xff\xd8"
    if len(data) > _ICON_MAX_BYTES or image is None or not is_image:
        raise ConfigError(f"[outputs.vts] icon {path}: not a PNG or JPG image (up to "
                          f"{_ICON_MAX_BYTES // 1024} kB)")
    height, width = image.shape[:2]
    if (width, height) != (ICON_SIDE, ICON_SIDE):
        raise ConfigError(f"[outputs.vts] icon {path}: VTube Studio wants exactly "
                          f"{ICON_SIDE}x{ICON_SIDE} pixels, not {width}x{height}")
    return base64.b64encode(data).decode("ascii")


def face_icon(face: str = "default") -> str | None:
    """The face itself, smiling, as the pop-up's icon (None if it cannot be drawn)."""
    import cv2

    from streamer.face.model import load_face_model
    from streamer.face.render import render_face

    try:
        model = None if face == "default" else load_face_model(face)
        image = render_face({"AU06": 0.5, "AU12": 0.8, "AU25": 0.2}, (ICON_SIDE, ICON_SIDE),
                            model=model)
        ok, png = cv2.imencode(".png", image)
    except Exception as exc:  # an icon is a nicety: never fail start-up over it
        log.debug("no face icon for VTube Studio: %s", exc)
        return None
    return base64.b64encode(png.tobytes()).decode("ascii") if ok else None


def _custom_parameters(rig: Rig) -> tuple[CustomParameter, ...]:
    """The rig's custom parameters as VTS creates them; :class:`ConfigError` (one line) for
    a name, range or count VTS would refuse."""
    return vts.check_custom([CustomParameter(p.name, p.minimum, p.maximum, p.rest,
                                             p.comment[:vts.EXPLANATION_LIMIT])
                             for p in rig.parameters if p.custom])


def _rig_hotkeys(rig: Rig) -> tuple[Hotkey, ...]:
    return tuple(Hotkey(emotion, name) for emotion, name in rig.hotkeys.items())


class _BoundedConnection(ClientConnection):
    """A client connection whose write buffer is bounded for what the library writes on its
    own as well: it answers each ping with a pong as the ping arrives, not through the
    awaited sends ``write_limit`` pauses, so a peer that floods pings and reads nothing
    would grow the buffer without end. Past :data:`WRITE_LIMIT` the connection is aborted."""

    overfull = False

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        if not self.overfull and self.transport.get_write_buffer_size() > WRITE_LIMIT:
            self.overfull = True
            self.transport.abort()


class VtsOutput:
    """An :class:`~streamer.contract.ports.Output` driving VTube Studio as a plugin."""

    def __init__(self, url: str, rig: Rig, *, rate: float | None = None,
                 plugin: PluginInfo | None = None, face_found: bool | None = None,
                 drive: tuple[str, ...] | None = None, store_token: bool = True,
                 rng: random.Random | None = None,
                 backoff: tuple[float, float] = (0.5, 5.0),
                 reply_timeout: float = vts.REPLY_TIMEOUT,
                 inbound: tuple[int, float] = (INBOUND_MESSAGES, INBOUND_SECONDS)) -> None:
        self.url = url
        self.rig = rig
        self.rate = rate
        self.store_token = store_token
        custom = _custom_parameters(rig)
        self.hotkeys = _rig_hotkeys(rig)
        self.set_names, self.add_names = layering(rig, drive)
        self._rest = {name: value for name, value in rig.rest().items()
                      if name in self.add_names}
        # Claiming a face is found hides VTS's "tracking lost" from the streamer: only when
        # Kansei Face replaces some of the tracking does it speak for the face.
        found = bool(self.set_names) if face_found is None else face_found
        self.expressions = (ExpressionChooser(rig.expressions) if rig.expressions.files
                            else None)
        self.client = VtsClient(plugin or PluginInfo(), self.set_names + self.add_names,
                                additive=self.add_names, custom=custom,
                                interval=1.0 / rate if rate else 0.0, face_found=found,
                                reply_timeout=reply_timeout,
                                list_expressions=self.expressions is not None)
        self.dominant = DominantEmotion(threshold=rig.dominant_threshold)
        self.token_path = config_dir() / f"{TOKEN_SECRET}.secret"
        self.had_token = False
        self.connections = 0
        # The cap is low on purpose: a streamer restarting VTS wants the face back in
        # seconds, and a loopback connection attempt costs nothing.
        self._backoff = Backoff(backoff[0], backoff[1], rng)
        self._conn: ClientConnection | None = None
        self._task: asyncio.Task[None] | None = None
        self._closing: set[asyncio.Task[None]] = set()
        self._stopping = False
        messages, seconds = inbound
        self.inbound = InboundBudget(max(1, round(messages * _INBOUND_WINDOW)),
                                     seconds * _INBOUND_WINDOW, _INBOUND_WINDOW)
        self._per_second = inbound
        self._retry_at: float | None = None  # loop time of the next attempt while waiting
        self._loop: asyncio.AbstractEventLoop | None = None
        self._unreachable = RateLimitedLog(log, "VTube Studio not reachable", every=20)
        self._errors = RateLimitedLog(log, "VTube Studio answered with an error", every=500)
        self._bad = RateLimitedLog(log, "VTube Studio sent something unexpected", every=500)
        self._stalls = RateLimitedLog(log, "VTube Studio connection dropped", every=20)
        self._crashes = RateLimitedLog(log, "VTube Studio plugin error", every=100)
        self._flood = RateLimitedLog(log, "VTube Studio messages dropped", every=100_000)
        self._oversize = RateLimitedLog(log, "VTube Studio connection dropped", every=20)
        self._held = Held()  # expressions a trigger turned on, until their hold ends
        self._missed = RateLimitedLog(log, "trigger action not sent: VTube Studio is not "
                                      "connected", first=3, level=logging.INFO)

    # -- Output ---------------------------------------------------------------------------
    async def start(self, info: EngineInfo) -> None:
        token = read_secret(TOKEN_SECRET)
        self.had_token = token is not None
        self.client.use_token(token)
        self._loop = asyncio.get_running_loop()
        self._task = asyncio.create_task(self._run(), name="vts")

    def send_frame(self, frame: Frame) -> None:
        if self._conn is None or self._loop is None or not self.client.ready:
            return
        now = self._loop.time()
        if len(self._held):
            self._end_held(frame.t, now)
        values = self.rig.evaluate(frame)
        for name, rest in self._rest.items():
            values[name] -= rest  # "add" mode: the offset from rest, 0 when at rest
        self.client.update(values, now)
        if self.hotkeys:
            change = self.dominant.update(frame.emotions, frame.t)
            if change is not None:
                for hotkey in vts.hotkeys_for_change(change, self.hotkeys):
                    self.client.trigger(hotkey, now)
        if self.expressions is not None:
            for switch in self.expressions.update(frame.emotions, frame.t):
                self.client.switch_expression(switch, now)
        self._flush()

    def send_action(self, action: ActionEvent) -> None:
        """A trigger's ``vts_hotkey`` (run now) or ``vts_expression`` (on now, off after
        its hold); dropped while VTS is not connected (a trigger is of the moment)."""
        if action.kind not in ("vts_hotkey", "vts_expression"):
            return
        if self._conn is None or self._loop is None or not self.client.ready:
            self._missed("%s %s (trigger %s)", action.kind, action.name, action.trigger)
            return
        now = self._loop.time()
        if action.kind == "vts_hotkey":
            self.client.trigger(action.name, now)
        else:
            for gone in self._held.hold(action.name, 1.0, action.t, action.hold):
                self.client.switch_expression(vts.ExpressionSwitch(gone, False), now)
            self.client.switch_expression(vts.ExpressionSwitch(action.name, True), now)
        self._flush()

    def _end_held(self, t: float, now: float) -> None:
        for file in self._held.due(t):
            self.client.switch_expression(vts.ExpressionSwitch(file, False), now)

    def send_event(self, event: AcceptedEvent) -> None:
        return None  # VTS gets frames only

    def send_params(self, event: ParamsEvent) -> None:
        return None

    async def close(self) -> None:
        self._stopping = True
        conn = self._conn
        if conn is not None and self.expressions is not None and self._loop is not None:
            # Leave the model as the rigger made it, not stuck in our last expression.
            for switch in self.expressions.release():
                self.client.switch_expression(switch, self._loop.time())
            self._flush()
        if conn is not None:
            await conn.close()  # the closing handshake; the session loop then ends by itself
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    def describe(self) -> str:
        rate = f"{self.rate:g}/s" if self.rate else "every frame"
        extras = []
        if self.client.custom:
            extras.append(f"{len(self.client.custom)} custom")
        if self.hotkeys:
            extras.append(f"{len(self.hotkeys)} hotkeys")
        if self.expressions is not None:
            extras.append(f"{len(self.expressions.map.files)} expressions")
        more = f" ({', '.join(extras)})" if extras else ""
        driving = f", replacing {len(self.set_names)}" if self.set_names else ""
        token = (f"token from {self.token_path}" if self.had_token else
                 "first run: click Allow when VTube Studio asks")
        return (f"vts out: {self.url} (VTube Studio plugin '{self.client.plugin.name}': "
                f"{self.rig.name}, adding to {len(self.add_names)} tracked inputs{driving}"
                f"{more}, {rate}; {token})")

    def status(self, now: float) -> tuple[LinkStatus, ...]:
        """The plugin link, for the control page (:class:`~streamer.contract.ports.Reporting`)."""
        return (self._link(now),)

    def _link(self, now: float) -> LinkStatus:
        phase = self.client.phase
        if phase is Phase.DENIED:
            return LinkStatus("vts", LinkState.STOPPED,
                              "access denied in VTube Studio: restart and click Allow")
        if self._stopping or self._task is None:
            return LinkStatus("vts", LinkState.STOPPED, "not running")
        if self._retry_at is not None:
            return LinkStatus.retrying("vts", self._retry_at, now)
        if self._conn is None or phase in (Phase.IDLE, Phase.CHECKING):
            return LinkStatus("vts", LinkState.CONNECTING, self.url)
        if phase is Phase.REQUESTING_TOKEN:
            return LinkStatus("vts", LinkState.AUTHORISING, "click Allow in VTube Studio's pop-up")
        if phase is not Phase.READY:
            return LinkStatus("vts", LinkState.AUTHORISING, phase.value)
        return LinkStatus("vts", LinkState.CONNECTED,
                          f"driving {len(self.client.sending)} parameters")

    # -- connection -----------------------------------------------------------------------
    def _flush(self) -> None:
        messages = self.client.data_to_send()
        if self._conn is not None:
            for message in messages:
                broadcast((self._conn,), message)

    async def _run(self) -> None:
        while not self.client.stopped:
            try:
                reached = await self._attempt()
            except asyncio.CancelledError:
                raise
            except Exception:
                # A bug or a surprise from the library must not end the plugin for the rest
                # of the stream, nor flood the log: one traceback now and then, and retry.
                self._crashes("while talking to %s; reconnecting", self.url, exc_info=True)
                reached = False
            # A session that never got to injecting counts as a failed attempt: a peer that
            # takes the socket and answers nonsense backs off like one that refuses it.
            if reached:
                self._backoff.reset()
            if not self.client.stopped:
                delay = self._backoff.next()
                self._retry_at = asyncio.get_running_loop().time() + delay
                try:
                    await asyncio.sleep(delay)
                finally:
                    self._retry_at = None

    async def _attempt(self) -> bool:
        """One connection attempt and, if it opens, its session; whether it injected."""
        try:
            conn = await connect(self.url, open_timeout=_OPEN_TIMEOUT, compression=None,
                                 max_size=_MAX_MESSAGE, close_timeout=1.0, proxy=None,
                                 create_connection=_BoundedConnection)
        except (OSError, TimeoutError, InvalidHandshake) as exc:
            self._unreachable("%s (%s); trying again every few seconds. Is VTube Studio "
                              "running, with 'Start API' on in its settings?", self.url,
                              str(exc) or type(exc).__name__)
            return False
        self.connections += 1
        return await self._session(conn)

    async def _session(self, conn: ClientConnection) -> bool:
        """One connection, until it closes; whether it got as far as injecting."""
        assert self._loop is not None
        self._conn = conn
        reached = False
        poller = asyncio.create_task(self._poll(conn), name="vts-poll")
        try:
            self.client.connect(self._loop.time())
            self._flush()
            received = 0
            async for message in conn:
                received += 1
                if received % _YIELD_EVERY == 0:
                    # A queued message is handed over without suspending: let the frame clock
                    # and the other peers in between.
                    await asyncio.sleep(0)
                now = self._loop.time()
                if not self.inbound.admit(now):
                    self._flood("%s sends more than %d messages or %g s of work a second; "
                                "the excess is dropped unread", self.url,
                                *self._per_second)
                    pause = self.inbound.pause(now)
                    if pause > 0.0:
                        await asyncio.sleep(pause)  # TCP holds the rest back meanwhile
                    continue
                with self.inbound.work():
                    text = message if isinstance(message, str) else message.decode(
                        "utf-8", "replace")
                    self._react(self.client.receive(text, now), conn)
                    reached = reached or self.client.ready
                    self._flush()
        except ConnectionClosed as exc:
            if exc.sent is not None and exc.sent.code == CloseCode.MESSAGE_TOO_BIG:
                self._oversize("%s sent a message over %d kB; reconnecting", self.url,
                               _MAX_MESSAGE // 1024)
                reached = False  # a peer that does it every time backs off further
        finally:
            poller.cancel()
            self._conn = None
            if isinstance(conn, _BoundedConnection) and conn.overfull:
                self._oversize("%s reads nothing of what is sent to it (over %d kB waiting, "
                               "the pongs to its pings or our requests); reconnecting",
                               self.url, WRITE_LIMIT // 1024)
                reached = False  # a peer that does it every time backs off further
            stopped = self.client.stopped
            self.client.lost()
            if self.expressions is not None:
                self.expressions.reset()
            if reached and not stopped and not self._stopping:
                self._stalls("lost the connection to %s; reconnecting", self.url)
        return reached

    async def _poll(self, conn: ClientConnection) -> None:
        assert self._loop is not None
        while True:
            await asyncio.sleep(_POLL)
            self._react(self.client.poll(self._loop.time()), conn)
            self._flush()

    # -- what happened --------------------------------------------------------------------
    def _react(self, events: list[Event], conn: ClientConnection) -> None:
        for event in events:
            if self._on(event):
                # The session cannot go on: close; _run reconnects (unless stopped).
                task = asyncio.get_running_loop().create_task(conn.close())
                self._closing.add(task)
                task.add_done_callback(self._closing.discard)

    def _on(self, event: Event) -> bool:
        """Log or act on one event; True if the connection should close."""
        match event:
            case AwaitingAllow(version):
                status("vts: VTube Studio %s at %s: click Allow in its pop-up to let "
                       "Kansei Face drive the model", version, self.url)
            case TokenGranted(token):
                self._keep(token)
            case TokenRejected(reason):
                log.warning("VTube Studio refused the stored token (%s); asking for a new "
                            "one", reason)
            case TokensRefused(count, reason):
                log.warning("VTube Studio refused %d tokens in a row (%s); Kansei Face stops "
                            "asking this run. Fix: allow the plugin under Settings > Plugins "
                            "in VTube Studio, or delete %s, then restart", count, reason,
                            self.token_path)
                return True
            case Authenticated(version):
                status("vts: VTube Studio %s at %s: authenticated", version, self.url)
            case ParametersReady(sending, missing, refused):
                self._ready(sending, missing, refused)
            case AccessDenied():
                log.warning("VTube Studio: access denied in its pop-up; Kansei Face will not "
                            "drive the model this run (the other outputs go on). Restart and "
                            "click Allow to let it.")
                return True
            case ApiInactive():
                self._stalls("the plugin API at %s is off: turn on 'Start API' in VTube "
                             "Studio's settings", self.url)
                return True
            case ErrorReply(error):
                self._errors("%s", error)
            case BadReply(reason, wire):
                self._bad("%s: %s", reason, wire)
            case Stalled(reason):
                self._stalls("%s: %s; reconnecting", self.url, reason)
                return True
            case HotkeyDone(hotkey):
                log.debug("VTube Studio ran hotkey %r", hotkey)
            case ExpressionsListed(files, active, loaded):
                self._listed(files, active, loaded)
            case ExpressionSwitched(file, active):
                log.debug("VTube Studio turned expression %r %s", file,
                          "on" if active else "off")
        return False

    def _keep(self, token: str) -> None:
        if not self.store_token:
            return
        try:
            path = write_secret(TOKEN_SECRET, token)
        except ConfigError as exc:
            log.warning("VTube Studio allowed Kansei Face, but the token cannot be kept (%s): "
                        "it will ask again next time", exc)
            return
        self.token_path = path
        status("vts: VTube Studio allowed Kansei Face; token kept in %s", path)

    def _listed(self, files: tuple[str, ...], active: tuple[str, ...], loaded: bool) -> None:
        chooser = self.expressions
        if chooser is None:
            return
        chooser.listed(files)
        where = self.rig.origin or self.rig.name
        if not loaded:
            log.warning("VTube Studio has no model loaded: the [expressions] of %s wait for "
                        "one (load a model, and Kansei Face lists its expressions again when "
                        "it reconnects)", where)
            return
        for emotion, file in chooser.map.files.items():
            if file in files:
                continue
            close = difflib.get_close_matches(file, files, n=1, cutoff=0.5)
            hint = f"did you mean {close[0]!r}? " if close else ""
            log.error("VTube Studio's model has no expression %r (expressions.%s in %s): %s"
                      "its expressions are %s", file, emotion, where, hint,
                      ", ".join(files) or "none")
        # What a session before this one left on (this plugin's, or a hotkey's) goes off.
        for file in active:
            if file in chooser.map.files.values() and self._loop is not None:
                self.client.switch_expression(vts.ExpressionSwitch(file, False),
                                              self._loop.time())

    def _ready(self, sending: tuple[str, ...], missing: tuple[str, ...],
               refused: tuple[str, ...]) -> None:
        if refused:
            log.warning("VTube Studio would not create custom parameter(s) %s (see the "
                        "error above); they are not sent", ", ".join(refused))
        if missing:
            log.warning("VTube Studio has no input parameter(s) %s: not sent (check the "
                        "names in %s)", ", ".join(missing), self.rig.origin or self.rig.name)
        if not sending:
            log.warning("VTube Studio: none of the mapping's parameters exist there; "
                        "nothing to drive")
            return
        added = sum(name in self.client.additive for name in sending)
        replaced = len(sending) - added
        status("vts: VTube Studio %s: adding to %d inputs%s", self.client.version, added,
               f", replacing {replaced} (--vts-drive)" if replaced else "")


def _developer(value: Any, what: str) -> str:
    low, high = vts.NAME_LENGTH
    text = checks.text(value, what, max_len=high)
    if len(text) < low:
        raise ConfigError(f"{what} must be {low}-{high} characters, not {text!r}")
    return text


def _check(values: Mapping[str, Any]) -> None:
    rig = load_rig(values["map"])
    _custom_parameters(rig)
    _rig_hotkeys(rig)
    if values["icon"] is not None:
        icon_base64(values["icon"])


def _build(values: Mapping[str, Any], ctx: BuildContext) -> VtsOutput:
    icon_path: Path | None = values["icon"]
    icon = icon_base64(icon_path) if icon_path is not None else face_icon(ctx.face)
    plugin = PluginInfo(developer=values["developer"], icon=icon)
    return VtsOutput(values["url"], load_rig(values["map"]), rate=values["rate"],
                     plugin=plugin, face_found=values["face_found"], drive=values["drive"])


SPEC: Final = AdapterSpec(
    name="vts",
    role="output",
    section=Section("outputs.vts", "VTube Studio plugin out", (
        Option("url", vts_url,
               "drive VTube Studio through its plugin API at this address (bare --vts: "
               f"{vts.DEFAULT_URL}; VTS shows the port under Settings, 'Start API')", None,
               flag="--vts", metavar="URL", takes="optional", const=vts.DEFAULT_URL),
        Option("rate", lambda v, what: checks.number(v, what, low=0.0, low_open=True,
                                                     high=_MAX_RATE),
               "parameter updates per second (default: every engine frame; never fewer than "
               "2 a second, since VTS lets go of a parameter after 1 s)", None,
               flag="--vts-rate", metavar="N", toml="number"),
        Option("map", rig_spec,
               "which parameters and how the face drives them: vts (VTube Studio's default "
               "inputs) or a rig mapping file (custom parameters and hotkeys go there too)",
               DEFAULT_MAP, flag="--vts-map", metavar="vts|FILE.toml", relative_path=True),
        Option("icon", checks.path,
               "a 128x128 PNG or JPG for VTube Studio's Allow pop-up (default: the face)",
               None, relative_path=True),
        Option("developer", _developer,
               "the developer name the Allow pop-up shows (3-32 characters; the token is "
               "bound to it, so changing it asks again)", vts.DEFAULT_DEVELOPER),
        Option("drive", _drive,
               "parts of the face your tracking owns that Kansei Face drives instead: head "
               "(FaceAngle, FacePosition), eyes (EyeOpen, eye gaze), mouth (MouthOpen), or "
               "none (default: the mapping file's drive, else none: they stay your "
               "tracker's, and the rest is added to it)", None, flag="--vts-drive",
               metavar="head,eyes,mouth|none", toml="array of strings"),
        Option("face_found", lambda v, what: None if v is None else checks.boolean(v, what),
               "tell VTube Studio a face is tracked while Kansei Face drives it, so its "
               "'tracking lost' behaviour stays off (default: only when drive is on)", None,
               toml="boolean"),
    ), primary="url"),
    build=_build,
    describe=lambda out: out.describe(),
    commands=("serve", "replay"),
    order=25,
    check=_check,
)
