"""A non-blocking, connected UDP socket for outputs that send datagrams (OSC, VMC, VRChat).

A datagram the kernel cannot take right now, or that bounces (nobody listens: ICMP port
unreachable comes back as ConnectionRefusedError on a later send), is dropped and counted;
the next frame supersedes it anyway, so a vanished receiver never stalls the tick. Repeated
failures are logged now and then, never once per frame.
"""

from __future__ import annotations

import asyncio
import logging
import socket

from streamer.contract.ports import LinkState, LinkStatus
from streamer.errors import ConfigError
from streamer.logs import RateLimitedLog

__all__ = ["UdpSender", "udp_status"]

log = logging.getLogger(__name__)


class UdpSender:
    """``what`` names the output in messages (``--vmc 127.0.0.1:39539``)."""

    def __init__(self, host: str, port: int, what: str) -> None:
        self.host = host
        self.port = port
        self.what = what
        self.sent = 0
        self.dropped = 0
        self._sock: socket.socket | None = None
        self._refused = RateLimitedLog(log, f"{what}: nobody listening, datagrams dropped",
                                       level=logging.INFO)
        self._failed = RateLimitedLog(log, f"{what}: datagrams dropped")

    async def open(self) -> None:
        """Resolve and connect; :class:`ConfigError` (one line) if the address is unusable."""
        if self.port == 0:
            raise ConfigError(f"{self.what}: a destination needs a port")
        loop = asyncio.get_running_loop()
        try:
            infos = await loop.getaddrinfo(self.host, self.port, type=socket.SOCK_DGRAM)
        except OSError as exc:
            raise ConfigError(f"{self.what}: cannot find that host "
                              f"({exc.strerror or exc})") from None
        family, kind, proto, _, address = infos[0]
        sock = socket.socket(family, kind, proto)
        sock.setblocking(False)
        try:
            sock.connect(address)  # UDP: no packet, but the kernel checks the route
        except OSError as exc:
            sock.close()
            raise ConfigError(
                f"{self.what}: {exc.strerror or exc}"
                + (" (a broadcast address needs SO_BROADCAST; use a unicast one)"
                   if isinstance(exc, PermissionError) else "")
            ) from None
        self._sock = sock

    @property
    def is_open(self) -> bool:
        return self._sock is not None

    def send(self, dgram: bytes) -> bool:
        """Send one datagram now or drop it; True if the kernel took it."""
        if self._sock is None:
            return False
        try:
            self._sock.send(dgram)
        except (BlockingIOError, ConnectionRefusedError) as exc:
            self.dropped += 1
            self._refused("%s", exc)
            return False
        except OSError as exc:
            # The route went away (network down, interface gone): drop, keep the clock.
            self.dropped += 1
            self._failed("%s", exc.strerror or exc)
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


def udp_status(name: str, udp: UdpSender) -> tuple[LinkStatus, ...]:
    """A UDP output's link for the control page: datagrams have no peer that answers, so
    "sending" is all there is to know, with how many went out and how many the kernel refused
    (refused ones usually mean nobody listens at the address)."""
    if not udp.is_open:
        return (LinkStatus(name, LinkState.STOPPED, "not sending"),)
    detail = f"to {udp.host}:{udp.port}, {udp.sent} sent"
    if udp.dropped:
        detail += f", {udp.dropped} dropped (is the receiver listening?)"
    return (LinkStatus(name, LinkState.SENDING, detail),)
