"""Long work in bounded pieces: the points where an analysis thread lets the frame loop go.

An analysis in a thread of the engine's process holds the interpreter lock while it runs.
Each time the frame loop gives the lock up for a system call (a frame written to each of
50 sockets is 50 of them), getting it back waits for the analysis thread to let go: up to a
switch interval (0.5 ms) per call. A 10,000-character text is ~70 ms of analysis, so a busy
channel of long texts cost the loop whole frames (measured: 58 → 35 fps with 50 speakers).
Long computations therefore call :func:`checkpoint` between bounded pieces of work
(:data:`PIECE_TOKENS` tokens, or a fraction of a pass over a text); a thread that has a
gate installed (:func:`install`, :class:`streamer.engine.analysis.ThreadWorker`) waits there
while the frame loop holds the gate shut — while it sends a frame — and the loop's writes
then take the lock back at once.

Elsewhere (tests, tools, a process worker's child) no gate is installed and a checkpoint
costs an attribute look-up.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Final

__all__ = ["PIECE_TOKENS", "checkpoint", "install"]

#: Tokens (or items of a pass over the tokens) read between two checkpoints: ~0.3 ms of
#: analysis, under one switch interval.
PIECE_TOKENS: Final = 8

_local = threading.local()


def checkpoint() -> None:
    """The end of a piece of work: wait here if this thread's gate is shut."""
    wait: Callable[[], object] | None = getattr(_local, "wait", None)
    if wait is not None:
        wait()


def install(wait: Callable[[], object] | None) -> None:
    """Give the calling thread a gate: ``wait`` is called at each :func:`checkpoint` (and
    returns when the thread may go on); None removes it."""
    _local.wait = wait
