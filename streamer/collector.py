"""The cyclic garbage collector paused while a process makes what it keeps.

Parsing WordNet, building a word space and importing a command's modules each allocate
hundreds of thousands to millions of objects that live until the work ends or as long as the
process, and next to no cycles: the collector, triggered by the allocations, would walk them
again and again (a third of WordNet's parse, 1.7 s of a 17-s space build, 0.07 s of each
command's start). The pause is process-wide; nested pauses leave it to the outermost."""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["collector_paused"]


@contextlib.contextmanager
def collector_paused(freeze: bool = False) -> Iterator[None]:
    """The collector off for the block, back on after it if it was on; with ``freeze``,
    what is alive at the block's end is first moved out of its reach for good
    (:func:`gc.freeze`), before a collection could walk it once more."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if freeze:
            gc.freeze()
        if collecting:
            gc.enable()
