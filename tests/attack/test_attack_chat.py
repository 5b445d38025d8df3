"""Issue 19, rows 2 and 9: a real ``kansei serve --chat irc://…`` reading an IRC server on
loopback that turns hostile — it floods ``PING`` and never reads our ``PONG`` s, floods
chat lines, lines of 1,200 tags or ``USERNOTICE``/``CLEARCHAT``/``NOTICE`` spam, or says
``RECONNECT`` on every connection — while a well-behaved viewer in another process counts
its frames. The rows of ``python3 -m tests.attack.battery``
(:func:`attack.battery.attacks.irc_hostile`), run shorter, with the issue's figures: the
server alive, the viewer at 0.95 of the frame rate of a no-attack baseline in the same period,
at most 40 MB more memory, at most 50 log lines (a minute's worth) and no traceback, Ctrl-C
within 2 s.

The baseline is a second ``kansei serve`` with its own viewer, running beside the attacked
one for the whole module: on a machine shared with other work, the frame rate of either
follows the machine's load from one second to the next (a server that had 60 fps just
before an attack that costs it nothing can have 55 during it), so only a baseline measured
over the same seconds tells the attack's cost from the machine's.

A window that misses the 0.95 is measured once more (``WINDOWS``).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from attack.battery import attacks as attack

from streamer.pipeline import Pipeline

#: Seconds of each attack: over 4 s the two viewers' rates differed by up to 7 % at load 6-9
#: whatever the attack (the RECONNECT row included); over 8 s by less.
SECONDS = 8.0
#: Windows of SECONDS an attack may take to show the frame rate held, the attack going on
#: between them. A loaded machine alone (the tests beside the timing block, even lowered)
#: has put the two rates 8 % apart in one window, with the attack costing nothing measurable
#: (its server spent 0.02 core more than the baseline on the PING flood); an attack that costs
#: frames costs them in every window, so it fails the second as it failed the first.
WINDOWS = 2


@pytest.fixture(scope="module")
def control(pipeline: Pipeline, tmp_path_factory: pytest.TempPathFactory
            ) -> Iterator[attack.Server]:
    """A server nobody attacks, watched like the attacked ones: the baseline."""
    srv = attack.Server(tmp_path_factory.mktemp("control"), ())
    try:
        yield srv
    finally:
        srv.kill()


@pytest.mark.parametrize("mode", ["ping", "lines", "tags", "notices", "reconnect"])
def test_a_hostile_irc_server_changes_nothing(control: attack.Server, tmp_path: Path,
                                              mode: str) -> None:
    srv, _, stop_peer = attack.chat_server(tmp_path, mode)
    try:
        assert srv.peer.connections == 1, "the chat input connected"
        t = time.monotonic()
        time.sleep(1.0)  # the peer holds its attack
        before = srv.frames_between(t + 0.25, time.monotonic())[0]
        srv.reset_peak()
        rss0 = srv.rss()
        windows: list[tuple[float, float, dict[str, Any]]] = []
        for _ in range(WINDOWS):
            start = time.monotonic()
            result = attack.irc_hostile(attack.Context(srv, SECONDS, tmp_path))
            end = time.monotonic()
            time.sleep(0.6)  # the watcher's report for the last moments
            windows.append((srv.frames_between(start + 0.25, end)[0],
                            control.frames_between(start + 0.25, end)[0], result))
            if windows[-1][0] >= 0.95 * windows[-1][1]:
                break
        rss1 = srv.rss()
        result = windows[0][2]
        assert before > 20, "the viewer was not getting frames before the attack"
        fps, baseline, _ = windows[-1]
        assert fps >= 0.95 * baseline, "; ".join(
            f"{f:.1f} fps vs {b:.1f} without attack meanwhile ({r})" for f, b, r in windows)
        assert srv.alive()
        if mode == "reconnect":
            assert 2 <= result["connections"] <= 6, f"reconnects back off: {result}"
        else:
            assert result["server_lines_sent"] >= 1000, "the server did attack"
            assert result["connections"] == 0, f"the flood cost no reconnect: {result}"
        if attack.memory_source() is not None and rss0 is not None and rss1 is not None:
            assert max(srv.peak, rss1) - rss0 <= 40, f"{max(srv.peak, rss1) - rss0:.1f} MB more"
        log = srv.log_text()
        assert result["log_lines"] <= 50, log[-3000:]
        ended = srv.stop()
        assert ended["exit"] == 0 and ended["stopped_line"] and not ended["traceback"], (
            ended, srv.log_text()[-2000:])
        assert ended["stop_s"] is not None and ended["stop_s"] < 2
        assert srv.log_text().count("\n") <= 60, "start-up lines plus at most 50"
    finally:
        srv.kill()
        stop_peer()
