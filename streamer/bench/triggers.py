"""``kansei bench triggers``: the cost of matching one chat line against the triggers.

Figures (measured, never asserted in tests) for :data:`TRIGGERS` (50 triggers of every match
kind: commands, words, emotes, regular expressions, rewards, bits, notices, roles) over
:data:`LINES` (chat lines as the Twitch dialect tags them; a few match, most do not):

``match_us``
    :meth:`streamer.triggers.Matcher.match` per line, the line already read: CPU time of
    the process (so a busy shared machine does not count its other work), mean over every
    line, median of the rounds (target: 20 us).
``match_wall_us``
    the same in wall-clock time.
``line_us``
    reading the text event's meta into a :class:`~streamer.triggers.Line` and matching it:
    what :meth:`streamer.engine.Engine.match_triggers` costs before any action.
``match_us_max``
    the slowest line's mean.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Any, Final

from streamer.chat.bridge import text_event
from streamer.chat.events import Message, UserNotice
from streamer.chat.policy import Verdict
from streamer.chat.twitch import chat_line
from streamer.contract.frame import TextEvent
from streamer.triggers import Matcher, Trigger, line_of, parse_triggers

__all__ = ["LINES", "TARGET_US", "TRIGGERS", "measure", "report"]

TARGET_US: Final = 20.0


def _tables() -> list[dict[str, Any]]:
    tables: list[dict[str, Any]] = []
    for i in range(10):
        tables.append({"name": f"cmd{i}", "command": f"!cmd{i}", "emotion": "happiness"})
        tables.append({"name": f"word{i}", "word": f"word{i}", "emotion": "surprise"})
    for i in range(5):
        tables.append({"name": f"emote{i}", "emote": f"Emote{i}", "emotion": "happiness"})
        tables.append({"name": f"re{i}", "regex": rf"\b(lo+l|ha(ha)+){i}\b",
                       "emotion": "happiness"})
        tables.append({"name": f"reward{i}", "reward": f"reward-{i}", "vts_hotkey": "Wave"})
        tables.append({"name": f"bits{i}", "bits": 100 * (i + 1), "emotion": "surprise"})
        tables.append({"name": f"mod{i}", "command": f"!mod{i}", "role": "moderator",
                       "vts_hotkey": "Hat"})
    tables += [{"name": n, "event": n, "emotion": "happiness"}
               for n in ("sub", "resub", "gift", "raid", "bitsbadgetier")]
    return tables


#: 50 triggers, every kind.
TRIGGERS: Final[tuple[Trigger, ...]] = parse_triggers(_tables())

_TEXTS: Final = ("sooo happyyy", "that was TERRIFYING!!!", "lol i'm so sad", "KEKW KEKW",
                 "omg the ending made me cry :( ugh", "!cmd3 @friend",
                 "@streamer GG that clutch was insane!!! #hype", "word7 is the word",
                 "i really dont like mondays but the coffee is great", "hahaha3")


def _events() -> list[TextEvent]:
    events: list[TextEvent] = []
    for n, text in enumerate(_TEXTS):
        tags = {"display-name": f"Viewer{n}", "badges": "subscriber/3" if n % 3 else "",
                "emotes": "25:0-3" if text.startswith("KEKW") else "", "id": f"b-{n}"}
        if n == 4:
            tags["bits"] = "250"
        if n == 8:
            tags["custom-reward-id"] = "reward-2"
        line = chat_line(Message("#bench", f"viewer{n}", text, tags))
        events.append(text_event(line, Verdict(True, "taken", line.text), "twitch",
                                 "twitch:#bench"))
    notice = chat_line(UserNotice("#bench", "", {"msg-id": "raid", "login": "raider"}))
    events.append(text_event(notice, Verdict(True, "taken", "yay"), "twitch", "twitch:#bench"))
    return events


#: Chat lines as the engine gets them (text events with the Twitch tags in their meta).
LINES: Final[tuple[TextEvent, ...]] = tuple(_events())


def measure(quick: bool = False) -> dict[str, Any]:
    repeat = 200 if quick else 2000
    rounds = 3 if quick else 7
    lines = [line_of(e.text, e.client, e.meta) for e in LINES]
    matched = sum(bool(Matcher(TRIGGERS).match(line, 0.0)) for line in lines)
    match_rounds, wall_rounds, full_rounds, worst = [], [], [], []
    for _ in range(rounds):
        # Time far apart per call, so no cooldown holds a trigger back: every call does the
        # whole work of a line that fires.
        matcher = Matcher(TRIGGERS)
        per_line = []
        wall = time.perf_counter()
        t = 0.0
        for line in lines:
            start = time.process_time()
            for _ in range(repeat):
                t += 1e6
                matcher.match(line, t)
            per_line.append((time.process_time() - start) / repeat * 1e6)
        wall_rounds.append((time.perf_counter() - wall) / repeat / len(lines) * 1e6)
        match_rounds.append(statistics.fmean(per_line))
        worst.append(max(per_line))
        start = time.process_time()
        for _ in range(repeat // 10):
            for event in LINES:
                t += 1e6
                matcher.match(line_of(event.text, event.client, event.meta), t)
        full_rounds.append((time.process_time() - start) / (repeat // 10) / len(LINES) * 1e6)
    return {
        "triggers": len(TRIGGERS),
        "lines": len(lines),
        "lines_matching": matched,
        "repeat": repeat,
        "match_us": round(statistics.median(match_rounds), 2),
        "match_us_max": round(statistics.median(worst), 2),
        "match_wall_us": round(statistics.median(wall_rounds), 2),
        "line_us": round(statistics.median(full_rounds), 2),
        "target_us": TARGET_US,
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
    }


def report(args: argparse.Namespace) -> dict[str, Any]:
    return measure(quick=bool(args.quick))
