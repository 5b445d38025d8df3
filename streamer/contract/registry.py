"""What an adapter declares about itself, so ``serve``, ``replay`` and the settings are built
from a table instead of knowing each adapter.

An adapter module (in the ``adapters`` package) defines ``SPEC = AdapterSpec(...)``: its
config-file :class:`~streamer.options.Section` (whose options are also its flags), whether it
is an input or an output, how it is built from its settings, and the start-up line that says
what it is doing, and (``check``) what must hold of its settings beyond each option's own
check — the files they name read and checked when the settings are read, so a broken rig file
is a one-line error before the meaning model loads, not a minute later. :mod:`adapters.registry`
collects every module's ``SPEC``; adding an adapter is writing one module.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Literal, TextIO

from streamer.contract.ports import Control, Input, Output
from streamer.options import Section

__all__ = ["ROLES", "AdapterSpec", "BuildContext", "Role"]

Role = Literal["input", "output"]
ROLES: Final[tuple[Role, ...]] = ("input", "output")


@dataclass(frozen=True, slots=True)
class BuildContext:
    """What an adapter may need besides its own settings."""

    #: the engine (submit text, change params); None in a replay
    control: Control | None
    fps: float = 60.0
    allow_remote: bool = False
    #: the token remote clients must present (None: remote use is off)
    token: str | None = None
    #: the face style outputs that draw a face use (``default``, ``anime`` or a file)
    face: str = "default"
    #: the user's config directory (tokens and other per-user state live there)
    config_dir: Path | None = None
    stdin: TextIO | None = None
    core: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class AdapterSpec:
    """One adapter, as the command line, the config file and ``serve``/``replay`` see it.

    The adapter is on when its section's ``primary`` option (or one of ``enabled_by``) is set
    (by a flag or the file) and that value is not ``False``; ``always`` adapters (the
    WebSocket server of ``serve``) are on regardless. ``listens`` names the options holding
    addresses it listens on: those must be loopback unless remote use is allowed.
    """

    name: str
    role: Role
    section: Section
    build: Callable[[Mapping[str, Any], BuildContext], Input | Output]
    describe: Callable[[Any], str]
    #: which commands offer it
    commands: tuple[str, ...] = ("serve",)
    always: tuple[str, ...] = ()
    listens: tuple[str, ...] = ()
    #: order among adapters of its role (start-up lines, help)
    order: int = 100
    #: raises :class:`~streamer.errors.ConfigError` for settings it cannot build from (reads
    #: the files they name); run by :func:`streamer.engine.settings.load_settings`
    check: Callable[[Mapping[str, Any]], None] | None = None
    #: more options that turn it on like ``primary`` does (chat's ``--events``)
    enabled_by: tuple[str, ...] = ()
    #: further tables whose keys are this adapter's settings too (the WebSocket server's
    #: ``[viewer]``): their flags, file keys and reference entries as for ``section``
    also: tuple[Section, ...] = ()

    @property
    def sections(self) -> tuple[Section, ...]:
        return (self.section, *self.also)

    def enabled(self, values: Mapping[str, Any], command: str) -> bool:
        if command in self.always:
            return True
        primary = self.section.primary
        keys = (primary, *self.enabled_by) if primary is not None else self.enabled_by
        return any(values.get(key) not in (None, False) for key in keys)

    def settings(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """``values`` with every unset option at its default."""
        out = {o.key: o.default for s in self.sections for o in s.options}
        out.update(values)
        return out
