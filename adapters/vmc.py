"""VMC protocol out: the face as blendshapes, head and eye bones to a VMC receiver (VSeeFace,
VMagicMirror, Warudo, VNyan: they listen on 39539 by convention).

The rig (``--vmc-shapes``: the VRM 0.x presets by default, VRM 1.0, ARKit perfect sync, or a
file) turns each frame into shape values; :mod:`streamer.wire.vmc` packs them into bundles.
VMC blendshape values are weights 0..1, so only those rigs are taken — the shipped VTube
Studio and VRChat mappings (FaceAngleX -30..30, an emotion index 0..6) and files with ranges
beyond 0..1 are a one-line error when the settings are read.

Tracking stays the streamer's: by default only the clips that carry an expression go out
(the emotion presets, and the mouth/brow shapes of perfect sync) — never the blink, the
visemes, the LookAt clips or the head and eye bones, which the receiver's own tracking
drives, unless ``--vmc-drive`` (or the rig's ``drive``) names their part.
Sending never blocks the tick: a datagram the kernel will not take, or that bounces because
the receiver is gone, is dropped and counted (:mod:`adapters._udp`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

from adapters._udp import UdpSender, udp_status
from streamer import checks
from streamer.contract.frame import AcceptedEvent, ActionEvent, Frame, ParamsEvent
from streamer.contract.ports import EngineInfo, LinkStatus
from streamer.contract.registry import AdapterSpec, BuildContext
from streamer.endpoint import Endpoint
from streamer.errors import ConfigError
from streamer.logs import RateLimitedLog
from streamer.options import Option, Section
from streamer.rigs import BUILTIN_RIGS, Rig, drive_parts, load_rig, rig_spec, tracking_parts
from streamer.suggest import did_you_mean
from streamer.triggers.held import Held
from streamer.wire import vmc
from streamer.wire.pacing import RateGate

__all__ = ["DRIVE_PARTS", "SHAPE_RIGS", "SPEC", "VmcOutput", "driven_shapes", "load_shapes",
           "shapes_spec"]

log = logging.getLogger(__name__)

DEFAULT_SHAPES: Final = "vrm0"
#: The shipped rigs made of blendshapes (values 0..1), the only ones VMC can carry.
SHAPE_RIGS: Final[tuple[str, ...]] = ("vrm0", "vrm1", "arkit")
_SHAPE_RANGE: Final = (0.0, 1.0)
#: What ``--vmc-drive`` can take over from the receiver's tracking: blink (Blink clips), mouth
#: (visemes, JawOpen), head (the Head bone), eyes (the eye bones and LookAt clips).
DRIVE_PARTS: Final[tuple[str, ...]] = ("blink", "mouth", "head", "eyes")


def _drive(value: Any, what: str) -> tuple[str, ...]:
    return drive_parts(value, what, DRIVE_PARTS)


def driven_shapes(rig: Rig, drive: tuple[str, ...] | None = None) -> tuple[str, ...]:
    """The rig's shapes that go out: every one tracking does not own, and those of the parts
    ``drive`` (else the rig's own ``drive``) names (pure)."""
    parts = tracking_parts(rig, like=SHAPE_RIGS)
    driven = rig.drive if drive is None else drive
    return tuple(n for n in rig.names if n not in parts or parts[n] in driven)
_MAX_RATE: Final = 1000.0
_REST_POSE: Final[Mapping[str, float]] = MappingProxyType({})


class VmcOutput:
    def __init__(self, host: str, port: int, rig: Rig, *, rate: float | None = None,
                 drive: tuple[str, ...] | None = None,
                 max_bytes: int = vmc.MAX_BUNDLE_BYTES) -> None:
        self.host = host
        self.port = port
        self.rig = rig
        self.rate = rate
        self.drive = rig.drive if drive is None else drive
        self.shapes = driven_shapes(rig, self.drive)
        self.bone_groups = tuple(g for g in vmc.BONE_GROUPS if g in self.drive)
        self.encoder = vmc.VmcEncoder(
            self.shapes, [b for group in self.bone_groups for b in vmc.BONE_GROUPS[group]],
            max_bytes)
        self.udp = UdpSender(host, port, f"--vmc {Endpoint(host, port)}")
        self.frames = 0
        self._gate: RateGate | None = None
        self._last_t = 0.0
        self._held = Held()  # clips set by triggers, until their hold ends
        self._no_clip = RateLimitedLog(log, "trigger: VMC clip not in the rig; not sent",
                                       level=logging.WARNING)

    async def start(self, info: EngineInfo) -> None:
        self._gate = RateGate(self.rate or info.fps)
        await self.udp.open()

    def send_frame(self, frame: Frame) -> None:
        if self._gate is None or not self._gate.due(frame.t):
            return
        self._last_t = frame.t
        values = self.rig.evaluate(frame)
        if len(self._held):
            self._held.due(frame.t)
            values = {**values, **self._held.values}
        for bundle in self.encoder.encode(frame.t, values, frame.head, frame.gaze):
            self.udp.send(bundle)
        self.frames += 1

    def send_action(self, action: ActionEvent) -> None:
        """A trigger's ``vmc`` action: a clip of the rig held at its value for the hold."""
        if action.kind != "vmc":
            return
        if action.name not in self.rig.names:
            self._no_clip("%s (trigger %s; the rig has %s)", action.name, action.trigger,
                          ", ".join(self.rig.names))
            return
        self._held.hold(action.name, min(1.0, max(0.0, action.value)), action.t, action.hold)

    def send_event(self, event: AcceptedEvent) -> None:
        return None  # VMC carries frames only

    def send_params(self, event: ParamsEvent) -> None:
        return None

    def status(self, now: float) -> tuple[LinkStatus, ...]:
        return udp_status("vmc", self.udp)

    async def close(self) -> None:
        if self.udp.is_open:
            # Leave the avatar at rest rather than frozen mid-expression.
            for bundle in self.encoder.encode(self._last_t, self.rig.rest(), _REST_POSE,
                                              _REST_POSE):
                self.udp.send(bundle)
        self.udp.close()

    def describe(self) -> str:
        bones = [b for group in self.bone_groups for b in vmc.BONE_GROUPS[group]]
        rate = f"{self.rate:g}/s" if self.rate else "every frame"
        left = len(self.rig.parameters) - len(self.shapes)
        kept = f", {left} left to your tracking" if left else ""
        return (f"vmc out: udp://{Endpoint(self.host, self.port)} ({self.rig.name}: "
                f"{len(self.shapes)} shapes{kept}"
                + (f", bones {' '.join(bones)}" if bones else ", no bones") + f", {rate})")


def shapes_spec(value: Any, what: str) -> str | Path:
    """A check for ``--vmc-shapes``: one of :data:`SHAPE_RIGS` or a rig file (``.toml``)."""
    spec = value if isinstance(value, Path) else checks.text(value, what, max_len=1000)
    if isinstance(spec, str) and spec.lower() in BUILTIN_RIGS:
        spec = spec.lower()  # VRM0 as vrm0: the names are case-blind, like file systems
    if isinstance(spec, str) and spec not in SHAPE_RIGS and Path(spec).suffix.lower() != ".toml":
        other = f" ({spec} maps another output's parameters)" if spec in BUILTIN_RIGS else ""
        raise ConfigError(f"{what} must be {', '.join(SHAPE_RIGS)} or a rig file (.toml) of "
                          f"0-1 blendshapes, not {spec!r}{other}"[:300]
                          + ("" if other else did_you_mean(spec[:100], SHAPE_RIGS)))
    return rig_spec(spec, what)


def load_shapes(spec: str | Path) -> Rig:
    """The rig for ``--vmc-shapes``; :class:`ConfigError` (one line) for a parameter whose
    range leaves 0..1 (a VMC receiver reads every value as a blendshape weight)."""
    rig = load_rig(spec)
    low, high = _SHAPE_RANGE
    for p in rig.parameters:
        if p.minimum < low or p.maximum > high:
            raise ConfigError(f"rig {rig.origin}: parameter {p.name!r} ranges over "
                              f"[{p.minimum:g}, {p.maximum:g}], but VMC blendshapes take "
                              f"{low:g}-{high:g} (--vmc-shapes wants a blendshape rig)")
    return rig


def _check(values: Mapping[str, Any]) -> None:
    load_shapes(values["shapes"])


def _build(values: Mapping[str, Any], ctx: BuildContext) -> VmcOutput:
    target: Endpoint = values["target"]
    shapes: str | Path = values["shapes"]
    return VmcOutput(target.host, target.port, load_shapes(shapes), rate=values["rate"],
                     drive=values["drive"])


SPEC: Final = AdapterSpec(
    name="vmc",
    role="output",
    section=Section("outputs.vmc", "VMC protocol out (VSeeFace, VMagicMirror, Warudo, VNyan)", (
        Option("target", checks.endpoint,
               "send the face to a VMC receiver at this address (they listen on port 39539)",
               None, flag="--vmc", metavar="HOST:PORT"),
        Option("shapes", shapes_spec,
               "which blendshapes: vrm0 (the VRM 0.x presets every model has), vrm1, arkit "
               "(perfect sync: the 52 ARKit shapes) or a rig mapping file of blendshapes "
               "(values 0-1)",
               DEFAULT_SHAPES, flag="--vmc-shapes", metavar="vrm0|vrm1|arkit|FILE.toml",
               relative_path=True),
        Option("rate", lambda v, what: checks.number(v, what, low=0.0, low_open=True,
                                                     high=_MAX_RATE),
               "VMC frames per second (default: every engine frame)", None,
               flag="--vmc-rate", metavar="N", toml="number"),
        Option("drive", _drive,
               "parts of the face the receiver's own tracking owns that Kansei Face drives "
               "instead: blink (Blink clips), mouth (visemes A I U E O, JawOpen), head (the "
               "Head bone), eyes (eye bones, LookAt clips), or none (default: the mapping "
               "file's drive, else none: only the emotion clips go out)", None,
               flag="--vmc-drive", metavar="blink,mouth,head,eyes|none",
               toml="array of strings"),
    ), primary="target"),
    build=_build,
    describe=lambda out: out.describe(),
    commands=("serve", "replay"),
    order=20,
    check=_check,
)
