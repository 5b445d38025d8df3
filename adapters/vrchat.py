"""VRChat OSC out: avatar parameters (``/avatar/parameters/<name>``) an avatar creator wires
into the animator — by default ``Kansei/Happiness`` ... ``Kansei/Sadness`` (floats 0..1) and
``Kansei/Emotion`` (int, the dominant emotion); names, types and ranges from a rig file.

VRChat drops parameter traffic above about 10 Hz, so each parameter goes out when it changed,
at most ``max-rate`` times a second, and again every ``refresh`` seconds when it did not
(:class:`~streamer.wire.pacing.ChangePacer`, a pure function of frame time). VRChat listens
on 9000 by default.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Final

from adapters._udp import UdpSender, udp_status
from streamer import checks
from streamer.contract.frame import AcceptedEvent, ActionEvent, Frame, ParamsEvent
from streamer.contract.ports import EngineInfo, LinkStatus
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.endpoint import Endpoint
from streamer.options import Option, Section
from streamer.rigs import Rig, load_rig, rig_spec
from streamer.triggers.held import Held
from streamer.wire.pacing import ChangePacer
from streamer.wire.vrchat import encode_parameter

__all__ = ["SPEC", "VrchatOutput"]

DEFAULT_MAP: Final = "vrchat"
#: VRChat drops parameter updates faster than ~10 Hz (measured; see the brief's known facts).
DEFAULT_MAX_RATE: Final = 10.0
DEFAULT_REFRESH: Final = 3.0
#: Changes below VRChat's synced-float resolution (8 bits over -1..1) are not worth sending;
#: the refresh still delivers the exact value.
FLOAT_EPSILON: Final = 1.0 / 127


class VrchatOutput:
    def __init__(self, host: str, port: int, rig: Rig, *, max_rate: float = DEFAULT_MAX_RATE,
                 refresh: float = DEFAULT_REFRESH) -> None:
        self.host = host
        self.port = port
        self.rig = rig
        self.max_rate = max_rate
        self.refresh = refresh
        self.pacer = ChangePacer(rig.names, min_interval=1.0 / max_rate, refresh=refresh,
                                 epsilon=FLOAT_EPSILON)
        self._types = {p.name: p.type for p in rig.parameters}
        self.udp = UdpSender(host, port, f"--vrchat {Endpoint(host, port)}")
        self.messages = 0
        self._held = Held()  # parameters set by triggers, until their hold ends
        self._held_types: dict[str, str] = {}

    async def start(self, info: EngineInfo) -> None:
        await self.udp.open()

    def send_action(self, action: ActionEvent) -> None:
        """A trigger's ``vrchat`` action: the parameter set now, and back to 0 after its
        hold (checked on each frame)."""
        if action.kind != "vrchat" or not self.udp.is_open:
            return
        kind = action.value_type or self._types.get(action.name, "float")
        for gone in self._held.hold(action.name, action.value, action.t, action.hold):
            self._set(gone, 0.0, self._held_types.pop(gone, "float"))
        self._held_types[action.name] = kind
        self._set(action.name, action.value, kind)

    def _set(self, name: str, value: float, kind: str) -> None:
        self.udp.send(encode_parameter(name, value, kind))
        self.messages += 1

    def send_frame(self, frame: Frame) -> None:
        if not self.udp.is_open:
            return
        if len(self._held):
            for name in self._held.due(frame.t):
                self._set(name, 0.0, self._held_types.pop(name, "float"))
        for name, value in self.pacer.due(frame.t, self.rig.evaluate(frame)):
            self.udp.send(encode_parameter(name, value, self._types[name]))
            self.messages += 1

    def send_event(self, event: AcceptedEvent) -> None:
        return None

    def send_params(self, event: ParamsEvent) -> None:
        return None

    def status(self, now: float) -> tuple[LinkStatus, ...]:
        return udp_status("vrchat", self.udp)

    async def close(self) -> None:
        if self.udp.is_open:
            # Leave the avatar's parameters at rest, not on the last expression.
            for name, value in self.rig.rest().items():
                self.udp.send(encode_parameter(name, value, self._types[name]))
        self.udp.close()

    def describe(self) -> str:
        names = self.rig.names
        shown = ", ".join(names[:3]) + (f" ... ({len(names)} parameters)" if len(names) > 3
                                        else "")
        return (f"vrchat out: udp://{Endpoint(self.host, self.port)} /avatar/parameters/ "
                f"{shown}; on change, <= {self.max_rate:g}/s each, refresh every "
                f"{self.refresh:g} s")


def _check(values: Mapping[str, Any]) -> None:
    load_rig(values["map"])


def _build(values: Mapping[str, Any], ctx: BuildContext) -> VrchatOutput:
    target: Endpoint = values["target"]
    mapping: str | Path = values["map"]
    return VrchatOutput(target.host, target.port, load_rig(mapping),
                        max_rate=values["max_rate"], refresh=values["refresh"])


SPEC: Final = AdapterSpec(
    name="vrchat",
    role="output",
    section=Section("outputs.vrchat", "VRChat OSC out (avatar parameters)", (
        Option("target", checks.endpoint,
               "send avatar parameters to VRChat's OSC port at this address (VRChat "
               "listens on 9000)", None, flag="--vrchat", metavar="HOST:PORT"),
        Option("map", rig_spec,
               "the avatar parameters to send: vrchat (Kansei/Happiness ... Kansei/Emotion) "
               "or a rig mapping file", DEFAULT_MAP, flag="--vrchat-map",
               metavar="FILE.toml", relative_path=True),
        Option("max_rate", lambda v, what: checks.number(v, what, low=0.0, low_open=True,
                                                         high=DEFAULT_MAX_RATE),
               "most updates per second of one parameter (VRChat drops faster traffic)",
               DEFAULT_MAX_RATE, toml="number"),
        Option("refresh", lambda v, what: checks.number(v, what, low=0.5, high=60.0),
               "seconds between re-sends of a parameter that did not change",
               DEFAULT_REFRESH, toml="number"),
    ), primary="target"),
    build=_build,
    describe=lambda out: out.describe(),
    commands=("serve", "replay"),
    order=25,
    check=_check,
)
