"""Chat test peers: a real IRC server (Debian's ngircd) started per module on loopback, with a
TLS port whose certificate comes from a throwaway CA; and the Twitch-dialect replay server
(streamer.bench.chat_server), which replays recorded Twitch lines; and the reading of a
``kansei serve`` child's stderr up to the line a test waits for."""

from __future__ import annotations

import asyncio
import shutil
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

NGIRCD = shutil.which("ngircd") or "/usr/sbin/ngircd"
OPENSSL = shutil.which("openssl") or "/usr/bin/openssl"
DATA = Path(__file__).resolve().parent / "data"
TWITCH_SESSION = DATA / "twitch_session.irc"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass(frozen=True)
class Ngircd:
    port: int
    tls_port: int
    ca_file: Path
    log: Path

    def url(self, channel: str, tls: bool = False) -> str:
        scheme, port = ("ircs", self.tls_port) if tls else ("irc", self.port)
        return f"{scheme}://127.0.0.1:{port}/{channel}"


def make_certificate(folder: Path) -> tuple[Path, Path]:
    """A self-signed certificate for 127.0.0.1/localhost (it is its own CA)."""
    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run([OPENSSL, "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout",
                    str(key), "-out", str(cert), "-days", "2", "-subj", "/CN=localhost",
                    "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1"],
                   check=True, capture_output=True)
    return cert, key


def _wait_listening(port: int, proc: subprocess.Popen[bytes], log: Path) -> None:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"ngircd exited: {log.read_text(errors='replace')[-2000:]}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.05)
    raise RuntimeError("ngircd did not start listening")


@pytest.fixture(scope="module")
def ngircd(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Ngircd]:
    if not Path(NGIRCD).exists():
        pytest.fail("ngircd is not installed (bash .ci/install installs it)")
    folder = tmp_path_factory.mktemp("ngircd")
    cert, key = make_certificate(folder)
    port, tls_port = free_port(), free_port()
    conf = folder / "ngircd.conf"
    conf.write_text(f"""\
[Global]
Name = irc.kansei.test
Info = Kansei Face test server
Listen = 127.0.0.1
Ports = {port}
MotdPhrase = Kansei Face test server
PidFile = {folder / "ngircd.pid"}
[Limits]
MaxConnectionsIP = 0
MaxJoins = 0
[Options]
PAM = no
Ident = no
DNS = no
[SSL]
CertFile = {cert}
KeyFile = {key}
Ports = {tls_port}
[Channel]
Name = #full
Modes = +l 1
[Channel]
Name = #invite
Modes = +i
[Channel]
Name = #keyed
Modes = +k secret
""", encoding="utf-8")
    log = folder / "ngircd.log"
    with log.open("wb") as out:
        proc = subprocess.Popen([NGIRCD, "--nodaemon", "--config", str(conf)], stdout=out,
                                stderr=subprocess.STDOUT)
    try:
        _wait_listening(port, proc, log)
        _wait_listening(tls_port, proc, log)
        yield Ngircd(port, tls_port, cert, log)
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def twitch_session() -> list[str]:
    """Every server line of the recorded Twitch session."""
    from streamer.bench.chat_server import read_script

    return read_script(TWITCH_SESSION)


def twitch_chat() -> list[str]:
    """The session's lines after the join (what the replay server sends on a JOIN)."""
    lines = twitch_session()
    start = next(i for i, line in enumerate(lines) if " ROOMSTATE " in line) + 1
    return lines[start:]


async def said_all(proc: asyncio.subprocess.Process, texts: tuple[str, ...], said: list[str],
                   timeout: float = 90.0) -> None:
    """:func:`said_until` for several lines that come in either order (a source's start and
    the model's, each on its own task): returns once every text is in a line said so far."""
    while not all(any(text in line for line in said) for text in texts):
        missing = next(t for t in texts if not any(t in line for line in said))
        await said_until(proc, missing, said, timeout)


async def said_until(proc: asyncio.subprocess.Process, text: str, said: list[str],
                     timeout: float = 90.0) -> str:
    """Read ``proc``'s stderr line by line, each appended to ``said`` (what the test prints
    when it fails), up to the first line holding ``text``: that line. A child that exits
    first fails the test with all it said; one silent for ``timeout`` seconds, with a
    TimeoutError."""
    assert proc.stderr is not None
    while True:
        line = (await asyncio.wait_for(proc.stderr.readline(), timeout)).decode()
        assert line, f"serve exited; it said: {''.join(said)}"
        said.append(line)
        if text in line:
            return line
