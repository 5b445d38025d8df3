"""OSC over UDP out: one bundle (or a few, each ≤ 1,500 bytes) per frame.

Encoding lives in :mod:`streamer.wire.osc`; the socket is :mod:`adapters._udp`'s, non-blocking:
a datagram the kernel cannot take right now is dropped and counted (the next frame supersedes
it anyway), so OSC can never stall the tick.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final

from adapters._udp import UdpSender, udp_status
from streamer import checks
from streamer.contract.frame import AcceptedEvent, Frame, ParamsEvent
from streamer.contract.ports import EngineInfo, LinkStatus
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.endpoint import Endpoint
from streamer.options import Option, Section
from streamer.wire import osc

__all__ = ["SPEC", "OscOutput"]

class OscOutput:
    def __init__(self, host: str, port: int, max_bytes: int = osc.MAX_BUNDLE_BYTES) -> None:
        self.host = host
        self.port = port
        self.max_bytes = max_bytes
        self.udp = UdpSender(host, port, f"--osc {host}:{port}")

    @property
    def sent(self) -> int:
        return self.udp.sent

    @property
    def dropped(self) -> int:
        return self.udp.dropped

    async def start(self, info: EngineInfo) -> None:
        await self.udp.open()

    def send_frame(self, frame: Frame) -> None:
        if not self.udp.is_open:
            return
        for bundle in osc.encode_frame(frame, self.max_bytes):
            self.udp.send(bundle)

    def send_event(self, event: AcceptedEvent) -> None:
        return None  # OSC carries frames only

    def send_params(self, event: ParamsEvent) -> None:
        return None

    def status(self, now: float) -> tuple[LinkStatus, ...]:
        return udp_status("osc", self.udp)

    async def close(self) -> None:
        self.udp.close()


def _build(values: Mapping[str, Any], ctx: BuildContext) -> OscOutput:
    target: Endpoint = values["target"]
    return OscOutput(target.host, target.port)


SPEC: Final = AdapterSpec(
    name="osc",
    role="output",
    section=Section("outputs.osc", "OSC out (/kansei/... bundles)", (
        Option("target", checks.endpoint,
               "send every frame as OSC bundles (/kansei/au/AU12 f, /kansei/head/yaw f, ...) "
               "to this address", None, flag="--osc", metavar="HOST:PORT"),
    ), primary="target"),
    build=_build,
    describe=lambda out: f"osc out: udp://{out.host}:{out.port} (/kansei/...)",
    commands=("serve", "replay"),
    order=10,
)
