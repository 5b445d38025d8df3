"""Every adapter, found by looking: each module of this package that defines ``SPEC``.

Adding an adapter is writing one module with its :class:`~streamer.contract.registry.AdapterSpec`;
``kansei serve`` and ``kansei replay`` take their flags, config-file sections and start-up
lines from here.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil

import adapters
from streamer.contract.registry import ROLES, AdapterSpec

__all__ = ["for_command", "specs"]


@functools.cache
def specs() -> tuple[AdapterSpec, ...]:
    """Every adapter, inputs first, then outputs, each by ``order``."""
    found: list[AdapterSpec] = []
    for module in pkgutil.iter_modules(adapters.__path__):
        if module.name.startswith("_") or module.name == "registry":
            continue
        spec = getattr(importlib.import_module(f"adapters.{module.name}"), "SPEC", None)
        if isinstance(spec, AdapterSpec):
            found.append(spec)
    names = [s.name for s in found]
    if len(names) != len(set(names)):
        raise RuntimeError(f"two adapters share a name: {sorted(names)}")
    return tuple(sorted(found, key=lambda s: (ROLES.index(s.role), s.order, s.name)))


def for_command(command: str) -> tuple[AdapterSpec, ...]:
    return tuple(spec for spec in specs() if command in spec.commands)
