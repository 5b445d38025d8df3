"""Issue 19, the engine's rows, against real ``kansei serve`` processes, scaled down: OSC from
20 hosts over the shared budget (the flood rule's KeyError), the largest rig at 120 fps (an
overrunning frame loop still serves clients and Ctrl-C), a rig of 20,000 parameters, stdin
flooded with over-long lines and one huge line, weights of 1e308, a crafted space cache, and
many speakers of long spoken texts."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from attack.battery import attacks as attack
from test_attack_live import kept_up, run

from streamer.pipeline import Pipeline

#: The issue's figure: what a row may add to the server's memory, MB.
MEMORY_MB = 40.0


@pytest.fixture(scope="module")
def server(pipeline: Pipeline, tmp_path_factory: pytest.TempPathFactory
           ) -> Iterator[attack.Server]:
    srv = attack.Server(tmp_path_factory.mktemp("attack19"), ("--osc-in", "127.0.0.1:0"))
    try:
        yield srv
    finally:
        srv.kill()


def _clean_stop(srv: attack.Server) -> dict[str, Any]:
    ended = srv.stop()
    assert ended["exit"] == 0 and ended["stopped_line"] and not ended["traceback"], (
        ended, srv.log_text()[-2000:])
    assert ended["stop_s"] is not None and ended["stop_s"] < 2, "Ctrl-C within 2 s"
    return ended


def test_19_1_osc_from_twenty_hosts_over_the_budget_then_quiet_keeps_the_server(
        server: attack.Server) -> None:
    r = run(server, attack.osc_many_hosts, seconds=2.0)
    kept_up(server, r, MEMORY_MB)
    assert r.result["hosts"] >= 1 and r.result["datagrams"] > 100, r.result
    assert "KeyError" not in server.log_text() and "Traceback" not in server.log_text()
    assert r.result["log_lines"] <= 10, server.log_text()[-2000:]


def test_19_12_many_speakers_of_long_spoken_texts_keep_the_frame_rate(
        server: attack.Server) -> None:
    r = run(server, lambda ctx: attack.spoken_speakers(ctx, speakers=20), seconds=2.5)
    kept_up(server, r, MEMORY_MB)
    assert r.result["texts"] >= 20, r.result
    assert "Traceback" not in server.log_text()


def test_19_3_a_rig_of_20000_parameters_is_one_line(tmp_path: Path) -> None:
    result = attack.rig_params_huge(attack.Context(None, 1.0, tmp_path))  # type: ignore[arg-type]
    for name, one in result.items():
        assert one["exit"] == 1 and not one["traceback"], (name, one)
        assert "20000 parameters; a rig holds at most 1024" in one["last_line"], one
        assert str(tmp_path / "huge-rig.toml") in one["last_line"]


def test_19_3_the_largest_rig_at_120_fps_still_serves_clients_and_ctrl_c(
        pipeline: Pipeline, tmp_path: Path) -> None:
    srv, _, cleanup = attack._special_server("bigrig", tmp_path)
    assert srv is not None
    try:
        result = attack.rig_largest_fps120(attack.Context(srv, 2.0, tmp_path))
        assert result["handshakes"] >= 2 and result["failed"] == 0, result
        assert result["slowest_hello_s"] < 3, result
        assert srv.wait_for_frames(2.0), "the watcher gets frames"
        _clean_stop(srv)
    finally:
        srv.kill()
        cleanup()


def test_19_6_stdin_over_long_lines_and_a_huge_line_cost_no_memory_and_little_log(
        pipeline: Pipeline, tmp_path: Path) -> None:
    srv, _, cleanup = attack._special_server("stdin", tmp_path)
    assert srv is not None
    try:
        r = run(srv, lambda ctx: attack.stdin_overlong_lines(ctx, lines=2_000), seconds=1.5)
        kept_up(srv, r, MEMORY_MB)
        assert r.result["lines"] == 2_000
        assert r.result["log_lines"] <= 5, srv.log_text()[-2000:]
        assert srv.messages_between("analysis", r.start, time.monotonic()) >= 1, \
            "the line after the flood is taken"
        r = run(srv, lambda ctx: attack.stdin_huge_line(ctx, mb=64), seconds=1.5)
        kept_up(srv, r, MEMORY_MB)
        assert r.peak_growth is None or r.peak_growth < 16, "the line is never held whole"
        assert srv.messages_between("analysis", r.start, time.monotonic()) >= 1
        assert "lines over 10000 characters (--max-text-chars) dropped" in srv.log_text()
        _clean_stop(srv)
    finally:
        srv.kill()
        cleanup()


def test_19_11_weights_of_1e308_are_one_line_each(pipeline: Pipeline, tmp_path: Path) -> None:
    result = attack.weights_1e308(attack.Context(None, 1.0, tmp_path))  # type: ignore[arg-type]
    for name, one in result.items():
        assert one["exit"] == 1 and not one["traceback"], (name, one)
        assert "must be in [" in one["last_line"], (name, one)


def test_19_12_a_crafted_cache_with_valid_checksums_is_rebuilt(tmp_path: Path) -> None:
    result = attack.cache_crafted(attack.Context(None, 1.0, tmp_path))  # type: ignore[arg-type]
    assert result == dict.fromkeys(result, "rebuilt") and len(result) == 4, result
