"""The pipeline benchmark runs and reports figures (their values are not asserted)."""

from __future__ import annotations

import json
import mmap
import sys
from pathlib import Path

from streamer.bench.pipeline import CHAT_LINES, measure, varied_lines
from streamer.bench.proc import anonymous_mb, mapped_mb
from streamer.pipeline import Pipeline
from streamer.text.japanese import is_japanese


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


def test_bench_reports_the_memory_of_the_identifier_and_japanese(pipeline: Pipeline) -> None:
    figures = measure(pipeline, quick=True)
    json.dumps(figures)
    for key in ("langid_mb", "ja_mb", "ja_dictionary_mb"):
        assert key in figures, key
    if sys.platform == "linux":  # /proc tells; elsewhere the figures are None
        assert figures["ja_dictionary_mb"] > 0  # the Japanese lines read the dictionary
        assert figures["langid_mb"] is not None and figures["ja_mb"] is not None


def test_memory_figures_see_a_mapped_file_and_the_heap(tmp_path: Path) -> None:
    if sys.platform != "linux":
        assert mapped_mb("anything") is None or mapped_mb("anything") == 0.0
        return
    path = tmp_path / "kansei-mapped.bin"
    path.write_bytes(b"\1" * (8 << 20))
    assert mapped_mb("kansei-mapped.bin") == 0.0
    with path.open("rb") as file, mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as view:
        assert sum(view[i] for i in range(0, len(view), 4096)) == len(view) // 4096
        resident = mapped_mb("kansei-mapped.bin")
        assert resident is not None and 7.5 <= resident <= 8.5
    # A fresh private anonymous mapping, written page by page: a bytearray could reuse heap
    # pages an earlier test in this worker left resident, so nothing would grow (and
    # mmap's default, shared, is counted as shmem, not anonymous).
    before = anonymous_mb()
    with mmap.mmap(-1, 32 << 20, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS) as block:
        for i in range(0, len(block), 4096):
            block[i] = 1
        after = anonymous_mb()
    assert before is not None and after is not None and after - before >= 30, (before, after)


def test_varied_lines_are_distinct_chat_lines_of_their_language() -> None:
    english, japanese = varied_lines("en", 500), varied_lines("ja", 500)
    assert len(set(english)) == len(english) == 500
    assert len(set(japanese)) == len(japanese) == 500
    assert varied_lines("en", 500) == english  # seeded
    assert all(line.isascii() or not is_japanese(line) for line in english)
    assert sum(is_japanese(line) for line in japanese) > 450


def test_bench_reports_the_spread_of_varied_lines(pipeline: Pipeline) -> None:
    figures = measure(pipeline, quick=True)
    for prefix in ("varied", "ja_varied"):
        spread = [figures[f"{prefix}_line{k}_us"] for k in ("", "_p90", "_p99", "_max")]
        assert 0 < spread[0] <= spread[1] <= spread[2] <= spread[3], (prefix, spread)
        assert figures[f"{prefix}_lines"] == 1_000
        assert figures[f"{prefix}_cpu_p99_us"] > 0
        assert 0 <= figures[f"{prefix}_gc_slowest"] <= 10
