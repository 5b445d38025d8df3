"""``kansei serve`` settings: a TOML file (``--config``) overridden by flags.

The file's layout (every key optional; unknown keys are a :class:`ConfigError`)::

    mode = "default"          # meaning model: default | paper
    fps = 60

    [ws]
    listen = "127.0.0.1:8765"
    allow_origins = ["http://localhost:3000"]
    allow_remote = false      # required to bind beyond loopback
    max_message_bytes = 65536
    strategy = "broadcast"    # broadcast | tasks

    [inputs]
    stdin = false
    osc = "127.0.0.1:9000"    # /kansei/text in
    rate = 5.0                # text events per second per sender (token bucket)
    burst = 10
    max_text_chars = 2000     # longer live texts are refused (analysis runs in the tick loop)

    [outputs]
    osc = "127.0.0.1:9001"    # bundles out
    record = "session.jsonl"
    preview = "127.0.0.1:8766"

    [synthesis]               # paper §3.2
    k = 10.0
    alpha = 18.0
    removal = "mean"

    [animation]               # see streamer.animation.config.AnimationConfig
    attack = 0.25
"""

from __future__ import annotations

import ipaddress
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from streamer.animation import AnimationConfig
from streamer.errors import ConfigError
from streamer.tomlfile import read_toml

__all__ = [
    "DEFAULT_MAX_TEXT_CHARS",
    "DEFAULT_PREVIEW",
    "DEFAULT_WS",
    "Endpoint",
    "ServeSettings",
    "load_toml",
]

#: Longest live text event, in characters. Text is analysed inside the frame loop: measured with
#: the default model, 2,000 characters of chat cost ~10 ms (under one frame at 60 fps), 10,000
#: (the pipeline's own limit) ~45 ms, i.e. ~3 skipped frames per message. 2,000 is Discord's
#: message limit (Twitch allows 500), so chat never meets it.
DEFAULT_MAX_TEXT_CHARS: Final = 2000

_TOP: Final = {"mode", "fps", "ws", "inputs", "outputs", "synthesis", "animation"}
_TABLES: Final[Mapping[str, frozenset[str]]] = {
    "ws": frozenset({"listen", "allow_origins", "allow_remote", "max_message_bytes",
                     "strategy"}),
    "inputs": frozenset({"stdin", "osc", "rate", "burst", "max_text_chars"}),
    "outputs": frozenset({"osc", "record", "preview"}),
    "synthesis": frozenset({"k", "alpha", "removal", "epsilon"}),
}


@dataclass(frozen=True, slots=True)
class Endpoint:
    host: str
    port: int

    @classmethod
    def parse(cls, text: str, what: str) -> Endpoint:
        """``HOST:PORT``, ``[v6]:PORT`` or ``:PORT`` (host 127.0.0.1)."""
        host, sep, port_text = str(text).rpartition(":")
        if not sep:
            raise ConfigError(f"{what}: expected HOST:PORT, got {text!r}")
        host = host.strip("[]") or "127.0.0.1"
        try:
            port = int(port_text)
        except ValueError:
            raise ConfigError(f"{what}: port must be a number, got {port_text!r}") from None
        if not 0 <= port <= 65535:
            raise ConfigError(f"{what}: port {port} out of range 0-65535")
        return cls(host, port)

    @property
    def is_loopback(self) -> bool:
        if self.host == "localhost":
            return True
        try:
            return ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            return False

    def __str__(self) -> str:
        return f"[{self.host}]:{self.port}" if ":" in self.host else f"{self.host}:{self.port}"


DEFAULT_WS: Final = Endpoint("127.0.0.1", 8765)
DEFAULT_PREVIEW: Final = Endpoint("127.0.0.1", 8766)


@dataclass(frozen=True, slots=True)
class ServeSettings:
    mode: str = "default"
    fps: float = 60.0
    ws: Endpoint = DEFAULT_WS
    allow_origins: tuple[str, ...] = ()
    allow_remote: bool = False
    max_message_bytes: int = 64 * 1024
    strategy: str = "broadcast"
    stdin: bool = False
    osc_in: Endpoint | None = None
    rate: float = 5.0
    burst: int = 10
    max_text_chars: int = DEFAULT_MAX_TEXT_CHARS
    osc_out: Endpoint | None = None
    record: Path | None = None
    preview: Endpoint | None = None
    synthesis: Mapping[str, Any] = field(default_factory=dict)
    animation: AnimationConfig = field(default_factory=AnimationConfig)

    def check(self) -> ServeSettings:
        """:class:`ConfigError` for listening beyond loopback without ``allow_remote``."""
        listening = [("--ws", self.ws), ("--osc-in", self.osc_in), ("--preview", self.preview)]
        for flag, endpoint in listening:
            if endpoint is not None and not endpoint.is_loopback and not self.allow_remote:
                raise ConfigError(
                    f"{flag} {endpoint} is not a loopback address; anyone on the network "
                    "could drive the face. Pass --allow-remote if that is what you want."
                )
        if self.max_text_chars < 1:
            raise ConfigError(f"--max-text-chars must be at least 1, got {self.max_text_chars}")
        if not (0 < self.fps <= 240):
            raise ConfigError(f"--fps must be in (0, 240], got {self.fps}")
        return self


def _table(data: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise ConfigError(f"config: [{name}] must be a table")
    known = _TABLES.get(name)
    if known is not None:
        unknown = sorted(set(value) - known)
        if unknown:
            raise ConfigError(f"config: unknown key {name}.{unknown[0]}; "
                              f"known: {', '.join(sorted(known))}")
    return value


def _typed(value: Any, kind: type | tuple[type, ...], key: str) -> Any:
    if isinstance(value, bool) and kind is not bool:
        raise ConfigError(f"config: {key} has the wrong type ({value!r})")
    if not isinstance(value, kind):
        raise ConfigError(f"config: {key} has the wrong type ({value!r})")
    return value


def load_toml(path: Path) -> dict[str, Any]:
    """Settings (as keyword arguments of :class:`ServeSettings`) from a TOML file."""
    data = read_toml(path, "config")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError(f"config {path}: unknown key {unknown[0]!r}; "
                          f"known: {', '.join(sorted(_TOP))}")
    out: dict[str, Any] = {}
    if "mode" in data:
        out["mode"] = _typed(data["mode"], str, "mode")
    if "fps" in data:
        out["fps"] = float(_typed(data["fps"], (int, float), "fps"))
    ws = _table(data, "ws")
    if "listen" in ws:
        out["ws"] = Endpoint.parse(_typed(ws["listen"], str, "ws.listen"), "ws.listen")
    if "allow_origins" in ws:
        origins = _typed(ws["allow_origins"], list, "ws.allow_origins")
        out["allow_origins"] = tuple(_typed(o, str, "ws.allow_origins") for o in origins)
    if "allow_remote" in ws:
        out["allow_remote"] = _typed(ws["allow_remote"], bool, "ws.allow_remote")
    if "max_message_bytes" in ws:
        out["max_message_bytes"] = _typed(ws["max_message_bytes"], int, "ws.max_message_bytes")
    if "strategy" in ws:
        out["strategy"] = _typed(ws["strategy"], str, "ws.strategy")
    inputs = _table(data, "inputs")
    if "stdin" in inputs:
        out["stdin"] = _typed(inputs["stdin"], bool, "inputs.stdin")
    if "osc" in inputs:
        out["osc_in"] = Endpoint.parse(_typed(inputs["osc"], str, "inputs.osc"), "inputs.osc")
    if "rate" in inputs:
        out["rate"] = float(_typed(inputs["rate"], (int, float), "inputs.rate"))
    if "burst" in inputs:
        out["burst"] = _typed(inputs["burst"], int, "inputs.burst")
    if "max_text_chars" in inputs:
        out["max_text_chars"] = _typed(inputs["max_text_chars"], int, "inputs.max_text_chars")
    outputs = _table(data, "outputs")
    if "osc" in outputs:
        out["osc_out"] = Endpoint.parse(_typed(outputs["osc"], str, "outputs.osc"),
                                        "outputs.osc")
    if "record" in outputs:
        record = Path(_typed(outputs["record"], str, "outputs.record"))
        out["record"] = record if record.is_absolute() else path.parent / record
    if "preview" in outputs:
        out["preview"] = Endpoint.parse(_typed(outputs["preview"], str, "outputs.preview"),
                                        "outputs.preview")
    synthesis = _table(data, "synthesis")
    if synthesis:
        out["synthesis"] = dict(synthesis)
    animation = _table(data, "animation")
    if animation:
        out["animation"] = AnimationConfig.from_mapping(animation)
    return out
