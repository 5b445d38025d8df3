"""``kansei bench chat`` runs end to end, briefly (its figures are not asserted, only that
they are there and add up): a second of flood per phase after half a second of silence, each
phase still a flood and a silence (the bench's own run: 60 s, 2 s)."""

from __future__ import annotations

import argparse
import json

import pytest

from streamer.bench import chat


@pytest.mark.usefixtures("pipeline")  # the default model's space is cached
def test_bench_chat_reports_every_phase() -> None:
    figures = chat.report(argparse.Namespace(seconds=1.0, quick=True), idle=0.5)
    json.dumps(figures)
    for phase in ("policy", "every_line"):
        result = figures[phase]
        assert result["lines_read"] > 0
        assert sum(result["policy"].values()) == result["lines_read"]
        assert result["submitted"] == result["policy"]["taken"]
        assert result["lateness_flood"]["n"] > 0 and result["lateness_silent"]["n"] > 0
    assert figures["every_line"]["policy"]["taken"] > figures["policy"]["policy"]["taken"]
    events = figures["eventsub"]
    assert events["lines_read"] >= events["burst_events"]  # at least one burst, all read
    assert sum(events["policy"].values()) == events["lines_read"]
    assert events["lateness_flood"]["n"] > 0 and events["lateness_silent"]["n"] > 0
    # The YouTube-sized channel: pages of 75 through the YouTube test peer.
    for phase in ("youtube_policy", "youtube_every_line"):
        result = figures[phase]
        assert result["messages_served"] >= 75 and result["polls"] >= 2
        assert result["lines_read"] == result["messages_served"]
        assert result["lateness_silent"]["n"] > 0 and result["rss_mb"]["peak"] is not None
    assert figures["youtube_every_line"]["submitted"] > figures["youtube_policy"]["submitted"]
