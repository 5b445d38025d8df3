"""Edit the config file while ``kansei serve`` runs: ``[synthesis]``, ``[controls]`` and
``[[triggers]]`` apply at once.

The file is looked at once a second (its modification time and size; no OS-specific file
watcher). When it changed and still parses, new synthesis parameters become a params event
from source ``config`` — like a change from the viewer's controls, so every output and the
recording see it; so does a changed ``[controls]`` table (a control dropped from the table
goes back to its default); changed triggers replace the running ones (the cooldowns of those
kept go on). Other changes need a restart, and the log says so; a file that no longer parses
(an unknown action, a regular expression that does not compile, a cooldown that is not a
positive number...) is reported in one line and the running settings stay.

Reading the file (TOML, and the rig files it names: up to 1,024 parameters each) happens in
a thread, not in the loop, so editing the config never costs the frame clock a frame.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Final

from streamer.contract.ports import Control
from streamer.contract.registry import AdapterSpec
from streamer.engine.settings import ServeSettings, load_settings
from streamer.errors import KanseiError

__all__ = ["POLL_SECONDS", "ConfigWatcher"]

log = logging.getLogger(__name__)

POLL_SECONDS: Final = 1.0


class ConfigWatcher:
    """Polls ``path``; applies ``[synthesis]`` changes to ``control``."""

    def __init__(self, path: Path, settings: ServeSettings, specs: Sequence[AdapterSpec],
                 control: Control, say: Callable[[str], None]) -> None:
        self.path = path
        self.settings = settings
        self.specs = specs
        self.control = control
        self.say = say
        self._stamp = self._read_stamp()
        self._task: asyncio.Task[None] | None = None
        self.applied = 0

    def _read_stamp(self) -> tuple[int, int] | None:
        try:
            st = self.path.stat()
        except OSError:
            return None
        return (st.st_mtime_ns, st.st_size)

    def start(self) -> None:
        self._task = asyncio.create_task(self._watch(), name="kansei-config-watch")

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None

    async def _watch(self) -> None:
        while True:
            await asyncio.sleep(POLL_SECONDS)
            if self._changed():
                self._apply(await asyncio.to_thread(self._load))

    def check(self) -> bool:
        """Look once (reading in the caller's thread); whether a change was applied."""
        return self._changed() and self._apply(self._load())

    def _changed(self) -> bool:
        stamp = self._read_stamp()
        if stamp == self._stamp or stamp is None:
            return False
        self._stamp = stamp
        return True

    def _load(self) -> ServeSettings | KanseiError:
        try:
            return load_settings(self.path, None, self.specs, "serve")
        except KanseiError as exc:
            return exc

    def _apply(self, new: ServeSettings | KanseiError) -> bool:
        if isinstance(new, KanseiError):
            self.say(f"config {self.path} changed but does not load, keeping the running "
                     f"settings: {new}")
            return False
        applied = False
        if dict(new.synthesis) != dict(self.settings.synthesis):
            changes: Mapping[str, Any] = dict(new.synthesis)
            try:
                self.control.set_params(changes, "config", str(self.path))
            except KanseiError as exc:
                self.say(f"config {self.path}: [synthesis] refused: {exc}")
            else:
                applied = True
                self.applied += 1
                self.say(f"config {self.path}: [synthesis] applied")
        if dict(new.controls) != dict(self.settings.controls):
            applied = self._controls(new) or applied
        if new.triggers != self.settings.triggers:
            self.control.set_triggers(new.triggers)
            applied = True
            self.applied += 1
            self.say(f"config {self.path}: {len(new.triggers)} trigger(s) applied")
        rest_old = _without_synthesis(self.settings)
        rest_new = _without_synthesis(new)
        if rest_old != rest_new:
            self.say(f"config {self.path}: other changes apply after a restart")
        self.settings = new
        return applied


    def _controls(self, new: ServeSettings) -> bool:
        from streamer.contract.controls import Controls

        animation = new.animation
        default = Controls(hold=animation.hold_base, fade=animation.release).to_dict()
        changes = {k: default[k] for k in self.settings.controls if k not in new.controls}
        changes.update(new.controls)
        try:
            self.control.set_controls(changes, "config", str(self.path))
        except KanseiError as exc:
            self.say(f"config {self.path}: [controls] refused: {exc}")
            return False
        self.applied += 1
        self.say(f"config {self.path}: [controls] applied")
        return True


def _without_synthesis(settings: ServeSettings) -> tuple[Any, ...]:
    core = {k: v for k, v in settings.core.items() if k != "triggers"}
    return (core, repr(settings.animation), repr(dict(settings.adapters)))
