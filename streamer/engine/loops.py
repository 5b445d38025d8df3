"""Which asyncio event loop runs the engine: the standard one, or uvloop where installed.

uvloop (libuv) wakes and writes with less Python in the way; ``pip install
'kansei-face[fast]'`` brings it (winloop on Windows, uvloop's port, where uvloop does not
build). The default is the standard loop: every adapter is tested on it, and uvloop's
measured gain here is within the noise (docs/engine-load.md). ``auto`` takes uvloop when it
is installed and the standard loop otherwise; asking for ``uvloop`` when it is missing is a
:class:`ConfigError`, not a silent fallback. ``kansei bench engine`` measures both.
"""

from __future__ import annotations

import asyncio
import importlib
import sys
from collections.abc import Callable, Coroutine
from typing import Any, Final, TypeVar

from streamer.errors import ConfigError

__all__ = ["LOOPS", "current", "loop_factory", "resolve", "run"]

T = TypeVar("T")

#: The ``--loop`` choices.
LOOPS: Final = ("auto", "asyncio", "uvloop")
#: kansei serve's loop unless told: every adapter is tested on it.
DEFAULT: Final = "asyncio"
#: The module standing in for uvloop on each platform.
_FAST: Final = "winloop" if sys.platform == "win32" else "uvloop"

LoopFactory = Callable[[], asyncio.AbstractEventLoop]


def _fast_factory() -> LoopFactory | None:
    try:
        module = importlib.import_module(_FAST)
    except ImportError:
        return None
    factory: LoopFactory = module.new_event_loop
    return factory


def resolve(name: str) -> str:
    """The loop ``name`` stands for here: ``"asyncio"`` or ``"uvloop"``."""
    if name not in LOOPS:
        raise ConfigError(f"unknown event loop {name!r}; choose from {', '.join(LOOPS)}")
    if name == "asyncio":
        return name
    if _fast_factory() is None:
        if name == "auto":
            return "asyncio"
        raise ConfigError(f"--loop uvloop: {_FAST} is not installed "
                          "(pip install 'kansei-face[fast]')")
    return "uvloop"


def loop_factory(name: str) -> LoopFactory | None:
    """What makes the loop ``name`` (None: asyncio's own)."""
    return _fast_factory() if resolve(name) == "uvloop" else None


def current() -> str:
    """The running loop's kind: ``"uvloop"`` or ``"asyncio"``."""
    module = type(asyncio.get_running_loop()).__module__
    return "uvloop" if module.split(".")[0] == _FAST else "asyncio"


def run(main: Coroutine[Any, Any, T], name: str = DEFAULT) -> T:
    """:func:`asyncio.run` on the loop ``name``."""
    with asyncio.Runner(loop_factory=loop_factory(name)) as runner:
        return runner.run(main)
