"""The pipeline benchmark runs and reports figures (their values are not asserted)."""

from __future__ import annotations

import json

from streamer.bench.pipeline import CHAT_LINES, measure
from streamer.pipeline import Pipeline


def test_bench_reports_positive_figures(paper_pipeline: Pipeline) -> None:
    figures = measure(paper_pipeline, quick=True)
    json.dumps(figures)
    assert figures["model"] == "paper" and figures["lines"] == len(CHAT_LINES)
    for key in ("text_us", "synthesis_us", "analyse_us", "cold_text_us"):
        assert figures[key] > 0, key


def test_bench_reports_japanese_figures(pipeline: Pipeline) -> None:
    figures = measure(pipeline, quick=True)
    assert figures["model"] == "default"
    for key in ("ja_analyse_us", "ja_analyse_p99_us"):
        assert figures[key] > 0, key
    assert figures["ja_analyse_p99_us"] >= figures["ja_analyse_us"]
    for key in ("corrected_line_us", "corrected_line_p99_us", "corrected_build_ms"):
        assert figures[key] > 0, key
    assert figures["corrected_line_p99_us"] >= figures["corrected_line_us"]
