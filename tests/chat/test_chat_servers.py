"""The chat input against real servers on loopback: Debian's ngircd (plain and TLS, nick
limits, join errors) with lines posted by a real IRC client (suckless sic), and the
Twitch-dialect replay server playing recorded Twitch lines (tags, emotes, subs, clears,
PING, RECONNECT), over TLS with a certificate the test made. Bad server input is dropped while
a real engine's frame clock keeps ticking."""

from __future__ import annotations

import asyncio
import logging
import shutil
import socket
import ssl
from collections.abc import AsyncIterator, Callable, Iterable
from contextlib import asynccontextmanager
from dataclasses import replace
from pathlib import Path

import pytest
from chatpeers import Ngircd, make_certificate, ngircd, twitch_chat
from fixtures.doubles import KeywordAnalyser, ListOutput
from fixtures.waiting import until

from adapters.chat import LOG_LINES_PER_MINUTE, ChatInput, ChatSettings
from streamer.animation import AnimationConfig
from streamer.bench.chat_server import HOLD, HOST, PAUSE, SYNC, HostileServer, ReplayServer
from streamer.chat.policy import PolicyConfig, Rates
from streamer.chat.targets import ChatTarget, parse_target
from streamer.contract.frame import TextEvent
from streamer.engine import Engine
from streamer.engine.analysis import InlineWorker

__all__ = ["ngircd"]

SIC = shutil.which("sic") or "/usr/bin/sic"
#: Rates no test line runs into.
OPEN = PolicyConfig(rates=Rates(user=100.0, user_burst=100, channel=1000.0,
                                channel_burst=1000, total=1000.0, total_burst=1000))
FAST = ChatSettings(policy=OPEN, backoff_base=0.05, backoff_cap=0.2)


class Reports:
    """The chat input's status lines, awaitable."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self._changed = asyncio.Event()

    def __call__(self, line: str) -> None:
        self.lines.append(line)
        self._changed.set()

    async def wait_for(self, text: str, timeout: float = 15.0) -> str:
        async def seen() -> str:
            while True:
                for line in self.lines:
                    if text in line:
                        return line
                self._changed.clear()
                await self._changed.wait()
        return await asyncio.wait_for(seen(), timeout)


class Sink:
    def __init__(self) -> None:
        self.events: list[TextEvent] = []
        self._changed = asyncio.Event()
        self.hook: Callable[[], None] | None = None

    def __call__(self, event: TextEvent) -> None:
        self.events.append(event)
        self._changed.set()
        if self.hook is not None:
            self.hook()

    async def wait_for(self, count: int, timeout: float = 20.0) -> list[TextEvent]:
        async def enough() -> list[TextEvent]:
            while len(self.events) < count:
                self._changed.clear()
                await self._changed.wait()
            return self.events
        return await asyncio.wait_for(enough(), timeout)


@asynccontextmanager
async def reading(*urls: str | ChatTarget, settings: ChatSettings = FAST,
                  control: Engine | None = None,
                  ) -> AsyncIterator[tuple[ChatInput, Sink, Reports]]:
    targets = tuple(u if isinstance(u, ChatTarget) else parse_target(u, "--chat")
                    for u in urls)
    reports, sink = Reports(), Sink()
    chat = ChatInput(targets, settings, control, report=reports)
    await chat.start(control.submit if control is not None else sink)
    try:
        yield chat, sink, reports
    finally:
        await chat.close()


@asynccontextmanager
async def sic(server: Ngircd, nick: str, channel: str) -> AsyncIterator[
        asyncio.subprocess.Process]:
    """A real IRC client in the channel; write ``:m #channel text`` lines to its stdin."""
    proc = await asyncio.create_subprocess_exec(
        SIC, "-h", "127.0.0.1", "-p", str(server.port), "-n", nick,
        stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.STDOUT)
    assert proc.stdin is not None and proc.stdout is not None
    try:
        await _read_until(proc, " 376 ")  # end of MOTD: registered
        proc.stdin.write(f":j {channel}\n".encode())
        await proc.stdin.drain()
        await _read_until(proc, " 366 ")  # end of NAMES: joined
        yield proc
    finally:
        proc.kill()
        await proc.wait()


async def _read_until(proc: asyncio.subprocess.Process, marker: str) -> None:
    assert proc.stdout is not None
    async def read() -> None:
        assert proc.stdout is not None
        while marker not in (await proc.stdout.readline()).decode(errors="replace"):
            pass
    await asyncio.wait_for(read(), 15)


async def _say(proc: asyncio.subprocess.Process, channel: str, *texts: str) -> None:
    """Post each text, one at a time: sic reads standard input through stdio inside a
    select() loop, so lines that arrive together wait in its buffer until more input comes.
    It prints what it sent ("<nick> text"); that is the cue for the next line."""
    assert proc.stdin is not None
    for text in texts:
        proc.stdin.write(f":m {channel} {text}\n".encode())
        await proc.stdin.drain()
        await _read_until(proc, text[-4:])


# -- ngircd ------------------------------------------------------------------------------------
async def test_lines_posted_by_a_real_client_reach_the_sink(ngircd: Ngircd) -> None:
    async with reading(ngircd.url("#kansei"), settings=replace(
            FAST, policy=replace(OPEN, bots=("botty",)))) as (chat, sink, reports):
        joined = await reports.wait_for("joined")
        nick = chat.connections[0].nick
        assert joined == f"chat: joined irc #kansei as {nick}"
        assert nick.startswith("kansei") and len(nick) <= 9
        async with sic(ngircd, "alice", "#kansei") as alice, \
                sic(ngircd, "botty", "#kansei") as botty:
            await _say(botty, "#kansei", "I am a bot and I am so happy")
            await _say(alice, "#kansei", "!uptime", "so happy to be here",
                       "\x01ACTION waves sadly\x01", "\x02bold\x02 and \x0304red\x03 words")
            events = await sink.wait_for(3)
            # ngircd serves each client in its own turn: the bot's line, said first, can
            # reach us after alice's, and a sic killed before ngircd read its line loses it.
            counts = chat.policy.counts
            await until(lambda: counts["bot"] >= 1, timeout=15, what="the bot's line")
    assert [(e.source, e.user, e.text) for e in events] == [
        ("irc", "alice", "so happy to be here"),
        ("irc", "alice", "waves sadly"),
        ("irc", "alice", "bold and red words")]
    assert events[1].meta["kind"] == "action"
    assert events[0].meta["mood"] == f"irc:127.0.0.1:{ngircd.port}/#kansei"
    assert events[0].client == "#kansei/alice"
    assert counts["bot"] == 1 and counts["command"] == 1 and counts["taken"] == 3


async def test_tls_with_the_certificate_verified(ngircd: Ngircd) -> None:
    trusted = replace(FAST, ca_file=ngircd.ca_file)
    async with reading(ngircd.url("#secure", tls=True), settings=trusted) as (_, sink, reports):
        await reports.wait_for("joined irc #secure")
        async with sic(ngircd, "bob", "#secure") as bob:  # sic speaks plain; same channel
            await _say(bob, "#secure", "happy over TLS")
            (event,) = await sink.wait_for(1)
    assert event.text == "happy over TLS"
    # Without the test CA the certificate is not trusted: a clear line, and no joining.
    async with reading(ngircd.url("#secure", tls=True)) as (chat, _, reports):
        line = await reports.wait_for("not trusted")
        assert "certificate" in line and "ca_file" in line and "retrying in" in line
        assert chat.connections[0].connections == 0


async def test_a_taken_or_too_long_nick_gets_another_within_9_characters(
        ngircd: Ngircd) -> None:
    first = replace(FAST, nick="kansei")
    async with reading(ngircd.url("#nicks"), settings=first) as (a, _, ra), \
            reading(ngircd.url("#nicks"), settings=first) as (b, _, rb):
        await ra.wait_for("joined")
        await rb.wait_for("joined")
        nicks = {a.connections[0].nick, b.connections[0].nick}
    assert "kansei" in nicks and len(nicks) == 2
    assert all(len(n) <= 9 for n in nicks)
    async with reading(ngircd.url("#nicks"), settings=replace(FAST, nick="waytoolongnick")) \
            as (c, _, rc):
        await rc.wait_for("joined")
        assert c.connections[0].nick == "waytoolon", "cut to the server's 9 characters"


@pytest.mark.parametrize(("channel", "reason"), [
    ("#invite", "the channel is invite-only (473)"),
    ("#keyed", "the channel needs a key (475)"),
])
async def test_join_errors_are_one_clear_line(ngircd: Ngircd, channel: str, reason: str) -> None:
    async with reading(ngircd.url(channel)) as (chat, _, reports):
        line = await reports.wait_for("cannot join")
        await asyncio.sleep(0.3)  # a retry would show up as another line
    assert line == f"chat: {chat.targets[0]}: cannot join {channel}: {reason}; not reconnecting"
    assert [x for x in reports.lines if "join" in x] == [line]
    assert chat.connections[0].state == "stopped" and chat.connections[0].connections == 1


async def test_a_full_channel(ngircd: Ngircd) -> None:
    async with sic(ngircd, "carol", "#full"), reading(ngircd.url("#full")) as (_, _, reports):
        line = await reports.wait_for("cannot join")
    assert line.endswith("cannot join #full: the channel is full (471); not reconnecting")


async def test_several_channels_at_once(ngircd: Ngircd) -> None:
    async with reading(ngircd.url("#one"), ngircd.url("#two")) as (chat, sink, reports):
        await reports.wait_for("joined irc #one")
        await reports.wait_for("joined irc #two")
        async with sic(ngircd, "dave", "#one") as dave:
            dave_stdin = dave.stdin
            assert dave_stdin is not None
            dave_stdin.write(b":j #two\n")
            await dave_stdin.drain()
            await _read_until(dave, " 366 ")
            await _say(dave, "#one", "happy in one")
            await _say(dave, "#two", "sad in two")
            events = await sink.wait_for(2)
    assert sorted((e.meta["channel"], e.text) for e in events) == [
        ("#one", "happy in one"), ("#two", "sad in two")]
    assert len({e.meta["mood"] for e in events}) == 2, "one mood group per channel"
    assert len(chat.connections) == 2


# -- the Twitch dialect ------------------------------------------------------------------------
def _tls_server_context(folder: Path) -> tuple[ssl.SSLContext, Path]:
    cert, key = make_certificate(folder)
    context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    context.load_cert_chain(cert, key)
    return context, cert


def _twitch_once(script: Iterable[str | bytes]) -> ReplayServer:
    """A server replaying ``script`` on the first join and nothing on later ones."""
    calls = []

    def serve() -> Iterable[str | bytes]:
        calls.append(1)
        return list(script) if len(calls) == 1 else []
    return ReplayServer(serve)


def _with_pause_before(lines: list[str], marker: str, seconds: float) -> list[str]:
    at = next(i for i, line in enumerate(lines) if marker in line)
    return [*lines[:at], f"{PAUSE} {seconds}", *lines[at:]]


async def test_recorded_twitch_session_over_tls(tmp_path: Path) -> None:
    context, cert = _tls_server_context(tmp_path)
    script = _with_pause_before(twitch_chat(), "display-name=Spammer", 1.0)
    server = _twitch_once(script)
    server.ssl_context = context
    async with server:
        target = replace(parse_target("twitch:KanseiTest", "--chat"), host="127.0.0.1",
                         port=server.port)
        settings = replace(FAST, ca_file=cert, delay=0.4)
        engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                        worker=InlineWorker(), outputs=[out := ListOutput()])
        async with reading(target, settings=settings, control=engine) as (chat, _, reports):
            joined = await reports.wait_for("joined twitch #kanseitest")
            await reports.wait_for("asked us to reconnect")
            await asyncio.sleep(0.6)  # the holdback lets the last lines go
            await reports.wait_for("joined twitch #kanseitest")
            conn = chat.connections[0]
            assert conn.connections == 2, "RECONNECT: connected again"
    assert joined.startswith("chat: joined twitch #kanseitest as justinfan")
    texts = [(e.event.user, e.event.text) for e in out.events]
    assert texts == [
        ("ronni", "Kappa Keepo Kappa"),
        ("HappyViewer", "this is so much fun, i love this stream"),
        ("ronni", "cheer what a wonderful happy surprise"),
        ("NewFriend", "hello everyone, first time here and I am so happy"),
        ("SadPanda", "is so sad and gloomy today"),
        ("ronni", "Great stream -- keep it up!"),
        ("FreshSub", "yay, thank you!"),
        ("TestChannel", "yay, thank you!"),
    ], "no bot, no command; the deleted line and the timed-out user's line never showed"
    meta = out.events[2].event.meta
    assert meta["bits"] == 100 and meta["weight"] == 1.5 and meta["user_id"] == "1337"
    assert out.events[3].event.meta["first"] is True
    assert out.events[0].event.meta["emotes"] == ["Kappa", "Keepo", "Kappa"]
    assert conn.withdrawn == 2
    assert all(e.event.source == "twitch" for e in out.events)
    # What we sent: only what a reader needs.
    sent = {line.split()[0] for line in server.received}
    assert sent <= {"CAP", "NICK", "JOIN", "PONG", "QUIT"}, server.received
    assert server.received[0] == "CAP REQ :message-tags twitch.tv/tags twitch.tv/commands"
    assert "PONG :tmi.twitch.tv" in server.received or "PONG tmi.twitch.tv" in server.received


async def test_the_twitch_dialect_is_negotiated_on_any_server() -> None:
    async with _twitch_once(twitch_chat()) as server:
        url = f"irc://127.0.0.1:{server.port}/#kanseitest"
        async with reading(url) as (_, sink, reports):
            await reports.wait_for("joined irc #kanseitest")
            events = await sink.wait_for(8)
    assert server.received[0] == "CAP LS 302"
    assert "CAP REQ :twitch.tv/tags twitch.tv/commands" in server.received
    assert events[0].user == "ronni" and events[0].meta["emotes"] == ["Kappa", "Keepo", "Kappa"]
    assert events[0].source == "irc"


async def test_a_dropped_connection_is_made_again_with_backoff() -> None:
    server = ReplayServer(lambda: ["PING :tmi.twitch.tv"], hang_up=True)
    async with server, reading(f"irc://127.0.0.1:{server.port}/#drops") as (chat, _, reports):
        for _ in range(3):
            await reports.wait_for("connection lost")
            reports.lines.clear()
        assert chat.connections[0].connections >= 3
    retry = [line for line in reports.lines if "retrying in" in line]
    assert all("connection lost" in line for line in retry)


async def test_a_hold_in_the_script_waits_for_the_test() -> None:
    """``@@HOLD`` sends what came before it and nothing more until the test sets ``hold``
    (it has seen what those lines did), then the rest."""
    before, after = ":a!a@h PRIVMSG #kanseitest :before", ":b!b@h PRIVMSG #kanseitest :after"
    hold = asyncio.Event()
    async with ReplayServer(lambda: [before, HOLD, after], hold=hold) as server:
        reader, writer = await asyncio.open_connection("127.0.0.1", server.port)
        try:
            writer.write(b"NICK justinfan1\r\nJOIN #kanseitest\r\n")
            seen: list[str] = []

            async def read_until(text: str) -> None:
                while not any(text in line for line in seen):
                    raw = await asyncio.wait_for(reader.readline(), 10)
                    assert raw, f"closed before {text!r}: {seen}"
                    seen.append(raw.decode())

            await read_until(":before")
            # the replay sent its batch and waits: "after" was never written
            assert not any(":after" in str(line) for _, line in server.stamps)
            hold.set()
            await read_until(":after")
        finally:
            writer.close()


async def test_bad_server_input_is_dropped_while_the_clock_keeps_ticking(
        caplog: pytest.LogCaptureFixture) -> None:
    good = ("@display-name=Fine;id=ok-1 :fine!fine@fine.tmi.twitch.tv PRIVMSG #kanseitest "
            ":still so happy")
    flood = [f":u{i}!u@h PRIVMSG #kanseitest :{'x' * 400}" for i in range(5000)]
    # 2,500 lines of a few bytes go over the line budget (2,000 at once) even on a client
    # reading slowly; 2 MB of long lines alone trip the byte budget only on a fast one.
    chatter = [f":{HOST} 372 justinfan12345 :-" for _ in range(2500)]
    script: list[str | bytes] = [
        b":x!x@h PRIVMSG #kanseitest :caf\xe9 latin-1, not UTF-8",
        "@" + "a=" + "b" * 9000 + " :x PRIVMSG #kanseitest :oversized",
        "@broken;;=;" + " :x PRIVMSG #kanseitest",
        "@@@ ::: ???",
        "@emotes=abc:1-99999999999999999999;bits=-5;badges=,,, :y!y@h PRIVMSG #kanseitest "
        ":broken tags still read",
        *flood,
        *chatter,
        # The good line comes once the client has read the flood (a pause on the server
        # is none on a client still working off its backlog) and its budget has refilled.
        SYNC,
        f"{PAUSE} 0.2",
        good,
    ]
    engine = Engine(KeywordAnalyser(), fps=60, animation=AnimationConfig(idle=False),
                    worker=InlineWorker(), outputs=[out := ListOutput()])
    caplog.set_level(logging.WARNING, logger="adapters.chat")
    async with _twitch_once(script) as server:
        run = asyncio.create_task(engine.run())
        try:
            async with reading(f"irc://127.0.0.1:{server.port}/#kanseitest",
                               control=engine) as (chat, _, reports):
                await reports.wait_for("joined")
                # A deadline, not a bound (a loaded machine reads 2 MB slowly): the frame
                # gaps below are the bound.
                await until(lambda: any(e.event.text == "still so happy" for e in out.events),
                            timeout=60, poll=0.05, what="the line after the flood")
        finally:
            engine.stop()
            await run
    texts = [e.event.text for e in out.events]
    assert "still so happy" in texts and "broken tags still read" in texts
    assert "oversized" not in " ".join(texts)
    conn = chat.connections[0]
    assert conn.connections == 1, "bad input never cost the connection"
    assert any(r.startswith("PONG") and "kansei-sync-1" in r for r in server.received)
    bad_logs = [r for r in caplog.records if "bad lines" in r.getMessage()]
    flood_logs = [r for r in caplog.records if "flood" in r.getMessage()]
    assert 1 <= len(bad_logs) <= 5 and 1 <= len(flood_logs) <= 10, "logged, rate-limited"
    gaps = [b.t - a.t for a, b in zip(out.frames, out.frames[1:], strict=False)]
    assert len(out.frames) > 60 and max(gaps) < 0.25, "the frame clock kept ticking"


async def test_a_burst_is_handled_in_small_steps_so_the_loop_keeps_turning() -> None:
    lines = [f"@display-name=V{i};id=b-{i} :v{i}!v@h PRIVMSG #kanseitest :line {i} so happy"
             for i in range(2000)]  # ~140 KB at once, within the flood budget
    gate = asyncio.Event()
    turns = 0
    marks: list[int] = []

    async def ticker() -> None:
        nonlocal turns
        while True:
            turns += 1
            await asyncio.sleep(0)

    wide = replace(FAST, policy=PolicyConfig(rates=Rates(channel=1e5, channel_burst=10**5,
                                                             total=1e5, total_burst=10**5)))
    async with ReplayServer(lambda: lines, gate=gate) as server, \
            reading(f"irc://127.0.0.1:{server.port}/#kanseitest", settings=wide) as (
                _, sink, reports):
        await reports.wait_for("joined")
        spin = asyncio.create_task(ticker())
        sink.hook = lambda: marks.append(turns)
        gate.set()
        await sink.wait_for(2000)
        spin.cancel()
    # ~140 KB in small steps: the loop turned between steps (one read of 256 KB handled
    # at once would turn it once or twice).
    assert marks[-1] - marks[0] >= 10


# -- hostile servers (issue 19, rows 2 and 9) ----------------------------------------------------
def _waiting(chat: ChatInput) -> int:
    """Bytes our side has written to the server that it has not taken yet."""
    protocol = chat.connections[0]._protocol
    transport = None if protocol is None else protocol._transport
    return 0 if transport is None else transport.get_write_buffer_size()


async def test_a_ping_flood_from_a_server_that_never_reads_costs_no_memory() -> None:
    async with HostileServer("ping") as server, \
            reading(f"irc://127.0.0.1:{server.port}/#flood") as (chat, _, reports):
        await reports.wait_for("joined")
        peak = 0
        for _ in range(30):  # 3 s: tens of thousands of PINGs
            await asyncio.sleep(0.1)
            peak = max(peak, _waiting(chat))
        conn = chat.connections[0]
        assert server.sent_lines > 5000, "the server did flood"
        assert conn.connections == 1, "a few PONGs a second do not fill a buffer"
    assert peak < 4096, f"{peak} bytes of PONG waiting for a server that never reads"


async def test_a_server_that_does_not_read_what_we_write_is_dropped_and_retried() -> None:
    # PONGs of 400 bytes for every step of PINGs: far more than the server reads.
    chatty = replace(FAST, pong_rate=1e6, write_limit=16 * 1024)
    async with HostileServer("ping", pad=400) as server, \
            reading(f"irc://127.0.0.1:{server.port}/#flood", settings=chatty) as (
                chat, _, reports):
        peak = 0

        async def sample() -> None:
            nonlocal peak
            while True:
                peak = max(peak, _waiting(chat))
                await asyncio.sleep(0.01)

        sampler = asyncio.create_task(sample())
        line = await reports.wait_for("not reading what we send", timeout=30)
        reports.lines.clear()
        await reports.wait_for("joined", timeout=10)
        sampler.cancel()
    assert "connection lost (the server is not reading what we send (" in line
    assert "KiB waiting)); retrying in" in line
    assert server.connections >= 2, "connected again after the backoff"
    assert peak <= 16 * 1024 + 8 * 1024, f"{peak} bytes waiting: the limit held"


async def test_reconnect_on_every_connection_backs_off() -> None:
    settings = replace(FAST, backoff_base=0.05, backoff_cap=0.8)
    async with HostileServer("reconnect") as server, \
            reading(f"irc://127.0.0.1:{server.port}/#again", settings=settings) as (
                _, _, reports):
        for _ in range(150):
            waits = [line for line in reports.lines if "asked us to reconnect" in line]
            if len(waits) >= 6:
                break
            await asyncio.sleep(0.1)
    assert server.connections >= 6
    delays = [float(line.rsplit(" in ", 1)[1].removesuffix(" s")) for line in waits]
    assert len(delays) >= 6
    # 0.05 doubling to the cap, each in [d/2, d]: from the fourth on at least 0.2 s (an
    # immediate reconnect draws from [0, 0.05]).
    assert min(delays[3:6]) >= 0.15, delays


@pytest.mark.parametrize("mode", ["lines", "tags", "notices"])
async def test_a_flood_writes_a_few_log_lines_whatever_its_rate(
        mode: str, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="adapters.chat")
    async with HostileServer(mode) as server, \
            reading(f"irc://127.0.0.1:{server.port}/#flood") as (chat, _, reports):
        await reports.wait_for("joined")
        await asyncio.sleep(3.0)
        conn = chat.connections[0]
        assert conn.connections == 1
        dropped = conn._bad_log.count + conn._flood_log.count
        seen = conn.lines + conn._notice_log.count + conn._removed_log.count
    records = [r for r in caplog.records if r.name == "adapters.chat"
               and "registered as" not in r.getMessage()]
    assert dropped + seen >= 200, "the server did flood"
    # The shared budget: 20 at once, then 20 a minute (one more in these 3 s).
    assert len(records) <= LOG_LINES_PER_MINUTE + 1, [r.getMessage()[:120] for r in records]
    assert records, "the flood is reported"


async def test_status_says_where_each_channel_stands(ngircd: Ngircd) -> None:
    """The control page's words: retrying in N s while the server refuses, authorising while
    it has not let us in yet, connected once in the channel — one link per channel."""
    from streamer.contract.ports import LinkState, Reporting

    loop = asyncio.get_running_loop()
    writers: list[asyncio.StreamWriter] = []

    def hold(_: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        writers.append(writer)  # accepts, never answers: the login never completes

    silent = await asyncio.start_server(hold, "127.0.0.1", 0)
    silent_port = silent.sockets[0].getsockname()[1]
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        refused_port = probe.getsockname()[1]
    slow = replace(FAST, backoff_base=3.0, backoff_cap=3.0)
    try:
        async with reading(ngircd.url("#status"), f"irc://127.0.0.1:{silent_port}/#quiet",
                           f"irc://127.0.0.1:{refused_port}/#gone", settings=slow) \
                as (chat, _, reports):
            assert isinstance(chat, Reporting)
            await reports.wait_for("joined")
            await reports.wait_for("retrying")

            def states() -> list[LinkState]:
                return [link.state for link in chat.status(loop.time())]

            for _ in range(200):
                if states()[1] is LinkState.AUTHORISING:
                    break
                await asyncio.sleep(0.01)
            joined, quiet, gone = chat.status(loop.time())
            assert (joined.name, joined.state) == (str(chat.targets[0]), LinkState.CONNECTED)
            assert joined.detail.startswith("in the channel")
            assert quiet.state is LinkState.AUTHORISING and quiet.detail.startswith("logging in")
            assert gone.state is LinkState.RETRYING
            assert gone.detail in {f"retrying in {n} s" for n in range(1, 4)}
        assert {link.state for link in chat.status(loop.time())} == {LinkState.STOPPED}
    finally:
        for writer in writers:
            writer.close()
        silent.close()
