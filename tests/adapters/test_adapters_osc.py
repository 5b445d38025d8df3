"""OSC out to a real third-party peer (liblo's oscdump), OSC in over a real UDP socket."""

from __future__ import annotations

import asyncio
import logging
import shutil
import socket
from types import MappingProxyType

import pytest
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

from adapters.osc_in import OscInput
from adapters.osc_out import OscOutput
from streamer.animation import AnimationConfig, Animator, Target
from streamer.contract.frame import AcceptedEvent, Frame, TextEvent
from streamer.contract.ports import EngineInfo
from streamer.errors import ConfigError
from streamer.vocab import AU_NAMES, EMOTIONS

OSCDUMP = shutil.which("oscdump") or "/usr/bin/oscdump"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _frame(seq: int) -> Frame:
    animator = Animator(AnimationConfig(seed=4))
    animator.trigger(Target.make({"AU06": 0.4, "AU12": 0.8}, {"happiness": 0.9}), 0.0)
    state = animator.sample(1.0 + seq / 60)
    return Frame(seq, 1.0 + seq / 60, state.au, state.emotions, 1)


async def test_oscdump_receives_our_bundles() -> None:
    port = _free_udp_port()
    proc = await asyncio.create_subprocess_exec(
        OSCDUMP, "-L", str(port), stdout=asyncio.subprocess.PIPE,
        stderr=asyncio.subprocess.PIPE,
    )
    out = OscOutput("127.0.0.1", port)
    await out.start(EngineInfo(fps=60))
    try:
        assert proc.stdout is not None
        frame = _frame(0)
        lines: list[str] = []
        # oscdump prints nothing when ready: send until the first bundle shows up.
        for attempt in range(50):
            out.send_frame(_frame(attempt))
            try:
                lines.append((await asyncio.wait_for(proc.stdout.readline(), 0.1)).decode())
                break
            except TimeoutError:
                continue
        assert lines, "oscdump printed nothing"
        first_seq = attempt
        per_frame = len(AU_NAMES) + len(EMOTIONS)
        while len(lines) < per_frame:
            lines.append((await asyncio.wait_for(proc.stdout.readline(), 2)).decode())
    finally:
        await out.close()
        proc.terminate()
        await proc.wait()
    frame = _frame(first_seq)
    parsed = [line.split() for line in lines]
    # "<timetag> <address> <typetags> <value>"
    assert [p[1] for p in parsed] == [f"/kansei/au/{a}" for a in AU_NAMES] + \
        [f"/kansei/emotion/{e}" for e in EMOTIONS]
    assert all(p[2] == "f" for p in parsed)
    values = {p[1]: float(p[3]) for p in parsed}
    assert values["/kansei/au/AU12"] == pytest.approx(frame.au["AU12"], abs=1e-6)
    assert values["/kansei/au/AU12"] > 0.7
    assert values["/kansei/emotion/happiness"] == pytest.approx(0.9, abs=1e-6)
    assert out.sent >= 1


async def test_osc_output_survives_nobody_listening() -> None:
    out = OscOutput("127.0.0.1", _free_udp_port())
    await out.start(EngineInfo(fps=60))
    frame = Frame(0, 0.0, MappingProxyType(dict.fromkeys(AU_NAMES, 0.1)),
                  MappingProxyType(dict.fromkeys(EMOTIONS, 0.0)))
    for _ in range(20):
        out.send_frame(frame)
        await asyncio.sleep(0.001)
    assert out.sent + out.dropped == 20
    await out.close()


@pytest.mark.parametrize(
    ("host", "port", "message"),
    [("255.255.255.255", 9000, "broadcast"), ("127.0.0.1", 0, "needs a port")],
)
async def test_osc_output_refuses_unusable_destinations(host: str, port: int,
                                                        message: str) -> None:
    out = OscOutput(host, port)
    with pytest.raises(ConfigError, match=message):
        await out.start(EngineInfo(fps=60))
    await out.close()


class _Sink:
    def __init__(self) -> None:
        self.events: list[TextEvent] = []

    def __call__(self, event: TextEvent) -> AcceptedEvent | None:
        self.events.append(event)
        return None


async def test_osc_input_takes_text_messages_and_bundles(caplog: pytest.LogCaptureFixture) -> None:
    sink = _Sink()
    source = OscInput("127.0.0.1", 0)
    await source.start(sink)
    msg = OscMessageBuilder("/kansei/text")
    msg.add_arg("so happy")
    msg.add_arg(1.5)
    bundle = OscBundleBuilder(IMMEDIATELY)
    plain = OscMessageBuilder("/kansei/text")
    plain.add_arg("quiet")
    bundle.add_content(plain.build())
    wrong = OscMessageBuilder("/kansei/txt")
    wrong.add_arg("typo")
    latin1 = b"/kansei/text\x00\x00\x00\x00,s\x00\x00caf\xe9\x00\x00\x00\x00"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx, caplog.at_level(logging.WARNING):
        for data in (msg.build().dgram, b"\x13garbage\x00", bundle.build().dgram,
                     wrong.build().dgram, latin1):
            tx.sendto(data, ("127.0.0.1", source.port))
        for _ in range(100):
            if source.accepted + source.rejected >= 5:
                break
            await asyncio.sleep(0.01)
    await source.close()
    assert [(e.text, e.intensity, e.source) for e in sink.events] == [
        ("so happy", 1.5, "osc"), ("quiet", None, "osc")]
    assert source.rejected == 3
    assert "not an OSC packet" in caplog.text and "unknown OSC address" in caplog.text
    assert "not UTF-8" in caplog.text and "Traceback" not in caplog.text


async def test_a_garbage_flood_is_counted_but_its_logging_is_bounded(
    caplog: pytest.LogCaptureFixture,
) -> None:
    source = OscInput("127.0.0.1", 0)
    await source.start(_Sink())
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx, caplog.at_level(logging.WARNING):
        for i in range(200):
            tx.sendto(b"\x13garbage %d\x00" % i, ("127.0.0.1", source.port))
        for _ in range(200):
            if source.rejected >= 200:
                break
            await asyncio.sleep(0.01)
    await source.close()
    assert source.rejected == 200
    lines = [r.getMessage() for r in caplog.records if r.name == "adapters.osc_in"]
    assert len(lines) == 10
    assert "(10 so far; from now on 1 in 1000 is logged)" in lines[-1]
