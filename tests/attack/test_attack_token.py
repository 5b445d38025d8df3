"""The remote token is a secret (issue 19 row 7): kept in the user's config folder or given
in ``KANSEI_TOKEN``, never printed, never taken from the command line or a config file, at
least 16 bytes, and blanked from every log line — also the ``-vv`` access log, where every
``GET /ws?token=...`` is written. Real ``kansei serve`` processes; clients on loopback."""

from __future__ import annotations

import asyncio
import logging
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from attack.battery import attacks as attack
from websockets.asyncio.client import connect

from streamer.cli import main
from streamer.logs import RedactSecrets, redact

SERVE = (sys.executable, "-m", "streamer", "-vv", "serve", "--allow-remote", "--no-spelling",
         "--ws", "127.0.0.1:0")


def _start(env: dict[str, str], log: Path) -> tuple[subprocess.Popen[bytes], int]:
    out = log.open("wb")
    proc = subprocess.Popen(SERVE, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=out, env={**os.environ, "PYTHONUNBUFFERED": "1", **env})
    end = time.monotonic() + 90
    while time.monotonic() < end:
        found = re.search(r"listening: ws://127\.0\.0\.1:(\d+)/ws", log.read_text())
        if found:
            return proc, int(found.group(1))
        assert proc.poll() is None, log.read_text()[-800:]
        time.sleep(0.1)
    proc.kill()
    raise AssertionError("serve did not start")


def _stop(proc: subprocess.Popen[bytes]) -> None:
    proc.send_signal(signal.SIGINT)
    assert proc.wait(10) == 0


async def _clients(port: int, token: str) -> None:
    async with connect(f"ws://127.0.0.1:{port}/ws?token={token}", open_timeout=5) as ws:
        assert '"hello"' in str(await ws.recv())
    async with connect(f"ws://127.0.0.1:{port}/ws", open_timeout=5,
                       additional_headers={"Authorization": f"Bearer {token}"}) as ws:
        assert '"hello"' in str(await ws.recv())
    assert await asyncio.to_thread(attack.http_get, port, f"/?token={token}") == 200


def test_the_token_is_kept_in_the_config_folder_never_printed_nor_logged(
        tmp_path: Path) -> None:
    config = tmp_path / "config"
    log = tmp_path / "serve.log"
    proc, port = _start({"KANSEI_CONFIG_DIR": str(config)}, log)
    try:
        kept = config / "remote-token.secret"
        token = kept.read_text(encoding="utf-8").strip()
        assert len(token.encode()) >= 16
        asyncio.run(_clients(port, token))
        time.sleep(0.3)
    finally:
        _stop(proc)
    said = log.read_text()
    assert f"a new token was made and kept in {kept}" in said
    assert "GET /ws?token=*** HTTP/1.1" in said  # the -vv access log was written, blanked
    assert "GET /?token=*** HTTP/1.1" in said
    assert token not in said
    # A second start uses the kept one, says where it is, and still never shows it.
    proc, port = _start({"KANSEI_CONFIG_DIR": str(config)}, log)
    try:
        asyncio.run(_clients(port, token))
    finally:
        _stop(proc)
    said = log.read_text()
    assert f"need the token kept in {kept}" in said and token not in said
    assert kept.read_text(encoding="utf-8").strip() == token


def test_the_token_can_come_from_the_environment(tmp_path: Path) -> None:
    token = "env-token-0123456789abcdef"
    log = tmp_path / "serve.log"
    proc, port = _start({"KANSEI_CONFIG_DIR": str(tmp_path / "c"), "KANSEI_TOKEN": token}, log)
    try:
        asyncio.run(_clients(port, token))
    finally:
        _stop(proc)
    said = log.read_text()
    assert "need the token in KANSEI_TOKEN" in said and token not in said
    assert not (tmp_path / "c" / "remote-token.secret").exists()


def _error_of(argv: list[str], capsys: object) -> list[str]:
    assert main(argv) == 1
    err = capsys.readouterr().err  # type: ignore[attr-defined]
    return [line for line in err.splitlines() if line.strip()]


def test_a_token_flag_or_config_key_is_a_one_line_error_saying_where_it_goes(
        tmp_path: Path, capsys: object, monkeypatch: object) -> None:
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path / "c"))  # type: ignore[attr-defined]
    where = str(tmp_path / "c" / "remote-token.secret")
    for argv in (["serve", "--allow-remote", "--token", "hunter2-hunter2-hunter2"],
                 ["serve", "--token=hunter2-hunter2-hunter2"]):
        lines = _error_of(argv, capsys)
        assert len(lines) == 1 and lines[0].startswith("kansei: error: --token is not taken")
        assert where in lines[0] and "KANSEI_TOKEN" in lines[0]
        assert "hunter2" not in lines[0]
    config = tmp_path / "kansei.toml"
    config.write_text('allow_remote = true\ntoken = "hunter2-hunter2-hunter2"\n')
    lines = _error_of(["serve", "--config", str(config)], capsys)
    assert len(lines) == 1 and "token in" in lines[0] and where in lines[0]


def test_a_short_token_is_refused_with_the_fix(tmp_path: Path, monkeypatch: object) -> None:
    from streamer.cli.serve_cmd import remote_token
    from streamer.engine.settings import ServeSettings
    from streamer.errors import ConfigError

    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path / "c"))  # type: ignore[attr-defined]
    settings = ServeSettings(allow_remote=True)
    monkeypatch.setenv("KANSEI_TOKEN", "short")  # type: ignore[attr-defined]
    try:
        remote_token(settings)
    except ConfigError as exc:
        assert "5 bytes; at least 16" in str(exc) and "KANSEI_TOKEN" in str(exc)
    else:
        raise AssertionError("a 5-byte token was taken")
    monkeypatch.delenv("KANSEI_TOKEN")  # type: ignore[attr-defined]
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "remote-token.secret").write_text("0123456789abcde\n")  # 15 bytes
    try:
        remote_token(settings)
    except ConfigError as exc:
        assert "15 bytes" in str(exc) and "delete" in str(exc)
    else:
        raise AssertionError("a 15-byte token was taken")
    (tmp_path / "c" / "remote-token.secret").write_text("0123456789abcdef\n")
    assert remote_token(settings) == "0123456789abcdef"


def test_the_redaction_filter_blanks_every_credential_form() -> None:
    for text, secret in (("< GET /ws?token=abc123XYZ-_ HTTP/1.1", "abc123XYZ-_"),
                         ("< GET /?transparent=1&token=q9q9q9q9 HTTP/1.1", "q9q9q9q9"),
                         ("> Authorization: Bearer zz-top-secret", "zz-top-secret"),
                         ('{"token": "json-secret-1"}', "json-secret-1"),
                         ("PASS oauth:twitchsecret", "twitchsecret"),
                         ("GET /youtube/v3/videos?id=v1&key=AIzaGoogleKey1", "AIzaGoogleKey1"),
                         ("api_key=AIzaOther", "AIzaOther"),
                         ("> Authorization: OAuth twitch-user-token-0123",
                          "twitch-user-token-0123"),
                         ("refresh_token=twitch-refresh-1&client_id=x", "twitch-refresh-1"),
                         ('{"access_token": "at-1", "refresh_token": "rt-1"}', "rt-1")):
        assert secret not in redact(text) and "***" in redact(text), text
    assert redact("token kept in /x/remote-token.secret") == (
        "token kept in /x/remote-token.secret")
    assert redact("hotkey: ctrl+k") == "hotkey: ctrl+k"  # a key= of its own only
    assert redact("Twitch's OAuth address") == "Twitch's OAuth address"
    record = logging.LogRecord("websockets.server", logging.DEBUG, __file__, 1,
                               "< GET %s HTTP/1.1", ("/ws?token=argsecret",), None)
    assert RedactSecrets().filter(record)
    assert record.getMessage() == "< GET /ws?token=*** HTTP/1.1"
