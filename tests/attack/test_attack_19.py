"""Issue 19, rows 4, 5, 7, 8, 10 and 12 (VTube Studio, credentials, origins, slow viewers,
header faults, connection exhaustion) against real ``kansei serve`` processes, as ``python3 -m
tests.attack.battery`` runs them (:mod:`attack.battery.attacks`, rows ``19.*``), shorter. Each row:
the server alive, the viewer's frame rate kept, its memory and log small, no traceback."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from attack.battery import attacks as attack
from test_attack_live import kept_up, run

from streamer.pipeline import Pipeline

SECONDS = 3.0
#: Log lines a row may write in its seconds (the issue: at most 50 a minute).
LOG_LINES = 50 * SECONDS / 60 + 3


@pytest.fixture(scope="module")
def server(pipeline: Pipeline, tmp_path_factory: pytest.TempPathFactory
           ) -> Iterator[attack.Server]:
    workdir = tmp_path_factory.mktemp("attack19")
    config = workdir / "limits.toml"
    config.write_text("[outputs.preview]\nslow_seconds = 0.5\n", encoding="utf-8")
    srv = attack.Server(workdir, ("--config", str(config), "--preview", "127.0.0.1:0"))
    try:
        yield srv
    finally:
        srv.kill()


def _special(kind: str, tmp_path: Path) -> Iterator[attack.Server]:
    srv, why, cleanup = attack._special_server(kind, tmp_path)
    if srv is None:
        pytest.skip(why)
    try:
        yield srv
        ended = srv.stop()
        assert ended["exit"] == 0 and not ended["traceback"], srv.log_text()[-2000:]
    finally:
        srv.kill()
        cleanup()


@pytest.fixture
def special(request: pytest.FixtureRequest, pipeline: Pipeline,
            tmp_path: Path) -> Iterator[attack.Server]:
    yield from _special(request.param, tmp_path)


@pytest.mark.parametrize("special", ["vts-reject"], indirect=True)
def test_19_4_a_vts_refusing_every_token_is_given_up_after_three(
        special: attack.Server) -> None:
    r = run(special, attack.vts_tokens_refused, SECONDS)
    kept_up(special, r, 40)
    # Before: 13,004 token cycles in 22 s and the token file rewritten ~600 times a second.
    # No stored token: three pop-ups, three refusals, then one line and nothing more.
    assert r.result["auth_requests"] == 3 and r.result["token_requests"] == 3, r.result
    assert r.result["connections"] == 1 and r.result["gave_up_line"] == 1
    assert r.result["log_lines"] <= LOG_LINES, special.log_text()[-2000:]


@pytest.mark.parametrize("special", ["vts-flood"], indirect=True)
def test_19_5_a_vts_event_flood_is_dropped_within_the_inbound_budget(
        special: attack.Server) -> None:
    r = run(special, attack.vts_event_flood, SECONDS)
    kept_up(special, r, 40)
    assert r.result["events_sent"] > 0
    assert r.result["log_lines"] <= LOG_LINES, special.log_text()[-2000:]
    assert "VTube Studio messages dropped" in special.log_text()


@pytest.mark.parametrize("special", ["vts-huge"], indirect=True)
def test_19_12_a_50_mb_vts_message_is_a_line_and_a_backed_off_reconnect(
        special: attack.Server) -> None:
    r = run(special, attack.vts_huge_message, SECONDS)
    kept_up(special, r, 40)
    # Backoff 0.5 s doubling to 5 s: a handful of connections, never a loop.
    assert 1 <= r.result["connections"] <= 6, r.result
    assert r.result["dropped_lines"] >= 1 or "over 1024 kB" in special.log_text()
    assert r.result["log_lines"] <= LOG_LINES


@pytest.mark.parametrize("special", ["remote"], indirect=True)
def test_19_7_the_remote_token_is_never_printed_on_the_command_line_or_logged(
        special: attack.Server) -> None:
    r = run(special, attack.remote_token_secrecy, SECONDS)
    kept_up(special, r, 40)
    assert r.result["token_bytes"] >= 16 and r.result["said_where"]
    assert r.result["requests"] > 3 and r.result["access_log_redacted"], r.result
    assert r.result["token_in_log"] is False
    assert r.result["token_in_cmdline"] in (False, None)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="127.0.0.2 is Linux's")
@pytest.mark.parametrize("special", ["wildcard"], indirect=True)
def test_19_8_a_server_on_every_address_takes_the_viewer_from_each_of_them(
        special: attack.Server) -> None:
    r = run(special, attack.origin_every_address, 1.5)
    kept_up(special, r, 40)
    assert r.result["origin_127.0.0.1"].startswith("HTTP/1.1 101"), r.result
    assert r.result["origin_lan_like"].startswith("HTTP/1.1 101"), r.result
    assert r.result["origin_rebound_name"].startswith("HTTP/1.1 403"), r.result


def test_19_10_mjpeg_viewers_reading_slower_than_the_stream_free_their_slots(
        server: attack.Server) -> None:
    r = run(server, attack.mjpeg_slow_viewers, SECONDS)
    kept_up(server, r, 40)
    # Before: all 32 slots held by slow readers, every new viewer 503 for the whole run.
    assert r.result["cut_by_server"] == 32, r.result
    assert r.result["new_viewer_late"] == "ok", r.result


def test_19_12_two_origin_headers_are_a_400(server: attack.Server) -> None:
    r = run(server, attack.ws_two_origins, 1.5)
    kept_up(server, r, 40)
    assert set(r.result["statuses"]) == {"HTTP/1.1 400 Bad Request"}, r.result
    assert "Traceback" not in server.log_text()


def test_19_12_half_open_connections_are_bounded_and_a_newcomer_gets_in(
        server: attack.Server) -> None:
    r = run(server, attack.ws_half_open, SECONDS)
    kept_up(server, r, 40)
    assert r.result["newcomer"] == "ok", r.result
    assert r.result["closed_by_server"] > 0  # the cap evicted idle handshakes
    assert r.log_bytes < 4096, server.log_text()[-2000:]
    assert "connections still in their handshake dropped" in server.log_text()


def test_19_rows_leave_no_traceback(server: attack.Server) -> None:
    assert "Traceback" not in server.log_text()
