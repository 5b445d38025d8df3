"""``kansei serve`` / ``kansei replay`` as real processes: listening line, text in over
WebSocket, stdin and OSC, recording survives SIGKILL, clean SIGTERM, replay is identical."""

from __future__ import annotations

import asyncio
import json
import re
import signal
import socket
from pathlib import Path

import pytest
from conftest import ROOT
from fixtures.schemas import recording_validator
from fixtures.serve_process import KANSEI, kansei_serve, messages_for
from pythonosc.osc_message_builder import OscMessageBuilder
from websockets.asyncio.client import connect

from adapters.registry import for_command
from streamer.cli.serve_cmd import NEXT_STEPS
from streamer.engine.settings import ServeSettings, load_settings
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline
from streamer.wire.recording import read_recording


@pytest.fixture(scope="module")
def _space_cached(pipeline: Pipeline) -> None:
    """The default model's space is in KANSEI_CACHE_DIR before a subprocess needs it."""


def _fetch(url: str) -> bytes:
    import urllib.request

    with urllib.request.urlopen(url, timeout=10) as resp:
        return bytes(resp.read())


def _ws_url(said: dict[str, str]) -> str:
    pattern = r"(ws://127\.0\.0\.1:(\d+)/ws)\s+http://127\.0\.0\.1:(\d+)/"
    match = re.match(pattern, said["listening"])
    assert match and match.group(2) == match.group(3) and match.group(2) != "0"
    return match.group(1)




@pytest.mark.usefixtures("_space_cached")
async def test_serve_reacts_to_all_inputs_and_stops_cleanly_on_sigterm(tmp_path: Path) -> None:
    record = tmp_path / "session.jsonl"
    async with kansei_serve("--record", str(record), "--stdin", "--osc-in", "127.0.0.1:0",
                            "--fps", "50", "--preview", "127.0.0.1:0") as (proc, said):
        url = _ws_url(said)
        assert said["viewer"].endswith("?transparent=1")  # the viewer and the OBS address
        assert said["next"] == NEXT_STEPS.removeprefix("next: ")  # then where to read on
        preview = said["preview"]
        assert re.fullmatch(r"http://127\.0\.0\.1:[1-9]\d*/preview\.mjpg", preview), preview
        jpeg = await asyncio.to_thread(_fetch, preview.replace(".mjpg", ".jpg"))
        assert jpeg.startswith(b"\xff\xd8"), "the preview wired to the engine serves JPEGs"
        osc_port = int(said["osc in"].split()[0].rsplit(":", 1)[1])
        async with connect(url) as ws:
            hello = json.loads(await ws.recv())
            assert hello["fps"] == 50
            await ws.send(json.dumps({"type": "text", "text": "so happy"}))
            assert proc.stdin is not None
            proc.stdin.write(b"very sad and gloomy\n")
            await proc.stdin.drain()
            msg = OscMessageBuilder("/kansei/text")
            msg.add_arg("angry")
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
                tx.sendto(msg.build().dgram, ("127.0.0.1", osc_port))
            msgs = await messages_for(ws, 1.0)
        proc.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    frames = [m for m in msgs if m["type"] == "frame"]
    assert 40 <= len(frames) <= 52, "50 fps"
    texts = sorted(m["text"] for m in msgs if m["type"] == "analysis")
    assert texts == ["angry", "so happy", "very sad and gloomy"]
    rec = read_recording(record)
    assert rec.complete and not rec.torn
    assert sorted(e.event.source for e in rec.events) == ["osc", "stdin", "ws"]
    assert rec.info.fps == 50


@pytest.mark.usefixtures("_space_cached")
async def test_recording_survives_sigkill(tmp_path: Path) -> None:
    record = tmp_path / "killed.jsonl"
    async with kansei_serve("--record", str(record)) as (proc, said):
        async with connect(_ws_url(said)) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "text", "text": "happy"}))
            frames = [m for m in await messages_for(ws, 2.5) if m["type"] == "frame"]
        proc.kill()  # SIGKILL: no chance to flush
        await proc.wait()
    rec = read_recording(record)
    assert not rec.complete
    assert rec.events and rec.events[0].event.text == "happy"
    last_seen = frames[-1]["seq"]
    # At most the last second (60 frames) may be lost.
    assert rec.frames[-1].seq >= last_seen - 60
    seqs = [f.seq for f in rec.frames]
    assert seqs == sorted(set(seqs)), "every recorded frame once, in order"
    # Frames the clock skipped (a loaded machine) are absent everywhere; every frame the
    # viewer saw, up to the last one written before the kill, is in the file.
    seen = {m["seq"] for m in frames if m["seq"] <= seqs[-1]}
    assert seen <= set(seqs), sorted(seen - set(seqs))[:10]
    for line in rec.lines:
        recording_validator().validate(line)


@pytest.mark.usefixtures("_space_cached")
async def test_replay_rerecorded_is_identical_and_reaches_websocket(tmp_path: Path) -> None:
    original = tmp_path / "a.jsonl"
    async with kansei_serve("--record", str(original)) as (proc, said):
        async with connect(_ws_url(said)) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "text", "text": "so happy"}))
            await messages_for(ws, 0.5)
            await ws.send(json.dumps({"type": "text", "text": "surprised"}))
            await messages_for(ws, 0.5)
        proc.send_signal(signal.SIGINT)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    again = tmp_path / "b.jsonl"
    replay = await asyncio.create_subprocess_exec(
        *KANSEI, "replay", str(original), "--record", str(again), "--speed", "1.5",
        "--ws", "127.0.0.1:0", cwd=ROOT, stderr=asyncio.subprocess.PIPE)
    assert replay.stderr is not None
    line = (await asyncio.wait_for(replay.stderr.readline(), 30)).decode()
    url = re.search(r"ws://\S+", line)
    assert url, line
    async with connect(url.group(0)) as ws:
        assert json.loads(await ws.recv())["type"] == "hello"
        seen = [m for m in await messages_for(ws, 0.3) if m["type"] == "frame"]
    assert seen, "replay streams frames over WebSocket"
    assert await asyncio.wait_for(replay.wait(), 30) == 0
    a, b = read_recording(original), read_recording(again)
    assert len(a.frames) > 30
    assert b.frames == a.frames
    assert b.events == a.events
    assert b.header == a.header
    assert any(f.au["AU12"] > 0.3 for f in a.frames)


async def test_replay_stops_on_sigterm_while_waiting_for_a_distant_frame(
    tmp_path: Path,
) -> None:
    from streamer.contract.frame import Frame
    from streamer.contract.ports import EngineInfo
    from streamer.vocab import AU_NAMES, EMOTIONS
    from streamer.wire import recording

    def frame(seq: int, t: float) -> str:
        return recording.encode_frame(Frame(seq, t, dict.fromkeys(AU_NAMES, 0.1),
                                            dict.fromkeys(EMOTIONS, 0.0)), EngineInfo(fps=60))

    paused = tmp_path / "paused.jsonl"  # the second frame is an hour away
    paused.write_text("\n".join([recording.encode_header(EngineInfo(fps=60)), frame(0, 0.0),
                                 frame(1, 3600.0)]) + "\n", encoding="utf-8")
    replay = await asyncio.create_subprocess_exec(
        *KANSEI, "replay", str(paused), "--ws", "127.0.0.1:0", cwd=ROOT,
        stderr=asyncio.subprocess.PIPE)
    assert replay.stderr is not None
    try:
        line = (await asyncio.wait_for(replay.stderr.readline(), 30)).decode()
        assert "listening" in line, line
        replay.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(replay.wait(), 10) == 0
    finally:
        if replay.returncode is None:
            replay.kill()
            await replay.wait()
    rest = (await replay.stderr.read()).decode()
    assert "replayed 1 frames" in rest and "Traceback" not in rest


def test_remote_bind_needs_allow_remote_and_config_typos_fail() -> None:
    import subprocess

    result = subprocess.run([*KANSEI, "serve", "--ws", "0.0.0.0:0"], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "--allow-remote" in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("body", "message"),
    [
        (b"\x89PNG\r\n\x1a\n\xc4\xff\x00\x01", "not UTF-8"),
        (b"fps = = 3\n", "not valid TOML"),
    ],
)
def test_unreadable_config_is_one_line_not_a_traceback(
    tmp_path: Path, body: bytes, message: str
) -> None:
    import subprocess

    config = tmp_path / "c.toml"
    config.write_bytes(body)
    result = subprocess.run([*KANSEI, "serve", "--config", str(config)], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert result.stderr.startswith("kansei: error: config ") and message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def _load(path: Path) -> ServeSettings:
    return load_settings(path, None, for_command("serve"))


def test_example_config_loads_and_unknown_keys_are_errors(tmp_path: Path) -> None:
    settings = _load(ROOT / "examples" / "serve.toml")
    assert settings.adapters["ws"]["listen"].port == 8765
    assert settings.fps == 60 and settings.rate == 5.0
    assert settings.animation.attack == 0.25 and settings.synthesis["k"] == 10.0
    bad = tmp_path / "bad.toml"
    for body, message in [
        ('[ws]\nlisten = "127.0.0.1:1"\nlissen = 2\n', r"unknown key ws\.lissen"),
        ("[animation]\natack = 1\n", "atack"),
        ("fps = 'fast'\n", "fps"),
        ("[outputs]\nosc = 5\n", r"outputs\.osc\.target"),
        ("[outputs]\nvideo = 'x'\n", r"unknown key outputs\.video"),
        ("[outputs.bogus]\nx = 1\n", r"unknown key outputs\.bogus"),
        ("inputs = 3\n", r"\[inputs\] must be a table"),
        ("[synthesis]\nk = 1e308\n", "expressiveness"),
        # every number has a range (issue 19, row 11), and the line names the file
        ("[animation]\nblink_interval_mean = 1e308\n", "blink_interval_mean must be a finite "
                                                       "number within ±3600"),
        ("[inputs.chat]\nchannels = ['twitch:ok']\n[inputs.chat.weights]\nvip = 1e308\n",
         r"inputs\.chat\.weights\.vip must be in \[0, 1000\], not 1e\+308"),
        ("[inputs.chat]\nchannels = ['twitch:ok']\n[inputs.chat.mood]\nrise = 1e308\n",
         r"mood\.rise must be in \[0, 3600\]"),
    ]:
        bad.write_text(body, encoding="utf-8")
        with pytest.raises(ConfigError, match=message) as info:
            _load(bad)
        assert str(info.value).startswith(f"config {bad}: "), info.value
        assert "\n" not in str(info.value)


def test_adapter_shorthand_and_tables_say_the_same(tmp_path: Path) -> None:
    short, full = tmp_path / "short.toml", tmp_path / "full.toml"
    short.write_text('[inputs]\nosc = "127.0.0.1:9100"\nstdin = true\n'
                     '[outputs]\nrecord = "rec/x.jsonl"\n', encoding="utf-8")
    full.write_text('[inputs.osc]\nlisten = "127.0.0.1:9100"\n[inputs.stdin]\nenabled = true\n'
                    '[outputs.record]\npath = "rec/x.jsonl"\n', encoding="utf-8")
    a, b = _load(short), _load(full)
    assert a.adapters == b.adapters
    assert set(a.adapters) == {"ws", "stdin", "osc_in", "record"}
    assert a.adapters["record"]["path"] == tmp_path / "rec" / "x.jsonl", "relative to the file"


def test_flags_override_the_config_file(tmp_path: Path) -> None:
    from streamer.cli import build_parser
    from streamer.cli.serve_cmd import settings_from_args

    config = tmp_path / "c.toml"
    config.write_text('fps = 30\n[ws]\nlisten = "127.0.0.1:9999"\nallow_origins = ["http://a"]\n'
                      "[synthesis]\nk = 5.0\n", encoding="utf-8")
    args = build_parser(["serve"]).parse_args(["serve", "--config", str(config), "--fps", "24",
                                      "--allow-origin", "http://b", "--alpha", "20"])
    settings, params = settings_from_args(args)
    assert settings.fps == 24 and settings.adapters["ws"]["listen"].port == 9999
    assert settings.adapters["ws"]["allow_origins"] == ("http://a", "http://b")
    assert params.k == 5.0 and params.alpha == 20.0


@pytest.mark.usefixtures("_space_cached")
async def test_live_text_over_the_limit_is_refused_and_the_clock_keeps_ticking() -> None:
    async with kansei_serve("--max-text-chars", "50") as (proc, said):
        async with connect(_ws_url(said)) as ws:
            json.loads(await ws.recv())  # hello
            await ws.send(json.dumps({"type": "text", "text": "happy " * 20}))  # 120 chars
            await ws.send(json.dumps({"type": "text", "text": "so happy"}))
            msgs = await messages_for(ws, 0.8)
        proc.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    errors = [m for m in msgs if m["type"] == "error"]
    assert [e["error"] for e in errors] == ["bad_text"]
    assert "50" in errors[0]["message"]
    assert [m["text"] for m in msgs if m["type"] == "analysis"] == ["so happy"]
    seqs = [m["seq"] for m in msgs if m["type"] == "frame"]
    assert len(seqs) > 30 and seqs == sorted(seqs)


def test_max_text_chars_from_file_and_flag(tmp_path: Path) -> None:
    from streamer.cli import build_parser
    from streamer.cli.serve_cmd import settings_from_args

    config = tmp_path / "c.toml"
    config.write_text("[inputs]\nmax_text_chars = 300\n", encoding="utf-8")
    parse = build_parser(["serve"]).parse_args
    settings, _ = settings_from_args(parse(["serve", "--config", str(config)]))
    assert settings.max_text_chars == 300
    settings, _ = settings_from_args(parse(["serve", "--config", str(config),
                                            "--max-text-chars", "40"]))
    assert settings.max_text_chars == 40
    assert ServeSettings().max_text_chars == 10_000, "the pipeline's own limit"
    with pytest.raises(ConfigError, match="max-text-chars"):
        settings_from_args(parse(["serve", "--max-text-chars", "0"]))


@pytest.mark.usefixtures("_space_cached")
async def test_editing_the_config_of_a_running_serve_changes_the_params(tmp_path: Path) -> None:
    config = tmp_path / "live.toml"
    config.write_text("[synthesis]\nk = 10.0\n", encoding="utf-8")
    async with kansei_serve("--config", str(config)) as (proc, said):
        async with connect(_ws_url(said)) as ws:
            assert json.loads(await ws.recv())["params"]["k"] == 10.0
            config.write_text("[synthesis]\nk = 7.0\nremoval = 'none'\n", encoding="utf-8")
            params = None
            loop = asyncio.get_running_loop()
            end = loop.time() + 10
            while params is None and loop.time() < end:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if msg["type"] == "params":
                    params = msg["params"]
        proc.send_signal(signal.SIGINT)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    assert params is not None and params["k"] == 7.0 and params["removal"] == "none"


async def test_replay_without_outputs_plays_to_the_viewer_and_says_so(tmp_path: Path) -> None:
    from streamer.contract.frame import Frame
    from streamer.contract.ports import EngineInfo
    from streamer.wire import recording

    info = EngineInfo(fps=60)
    frames = [recording.encode_frame(Frame(i, i / 60, {"AU12": 0.5}, {}), info)
              for i in range(240)]
    path = tmp_path / "r.jsonl"
    path.write_text("\n".join([recording.encode_header(info), *frames]) + "\n", encoding="utf-8")
    replay = await asyncio.create_subprocess_exec(
        *KANSEI, "replay", str(path), cwd=ROOT, stderr=asyncio.subprocess.PIPE)
    assert replay.stderr is not None
    try:
        said = (await asyncio.wait_for(replay.stderr.readline(), 30)).decode()
        assert "no output named: playing to the viewer" in said, said
        line = (await asyncio.wait_for(replay.stderr.readline(), 30)).decode()
        url = re.search(r"ws://127\.0\.0\.1:8765/ws", line)
        assert url, line
        async with connect(url.group(0)) as ws:
            hello = json.loads(await ws.recv())
            assert hello["live"] is False, "the viewer knows it is a replay"
            await ws.send(json.dumps({"type": "text", "text": "hi"}))
            msgs = [json.loads(await ws.recv()) for _ in range(5)]
        assert any(m["type"] == "error" and "replay" in m["message"] for m in msgs)
        assert any(m["type"] == "frame" for m in msgs)
        assert await asyncio.wait_for(replay.wait(), 30) == 0
    finally:
        if replay.returncode is None:
            replay.kill()
            await replay.wait()


def test_text_settings_from_file_and_flags(tmp_path: Path) -> None:
    from streamer.cli import build_parser
    from streamer.cli.serve_cmd import settings_from_args

    config = tmp_path / "c.toml"
    config.write_text('[text]\nlexicons = ["emotes/channel.toml"]\n', encoding="utf-8")
    parse = build_parser(["serve"]).parse_args
    settings, _ = settings_from_args(parse(["serve", "--config", str(config)]))
    assert settings.lexicons == (tmp_path / "emotes" / "channel.toml",)
    assert settings.spelling is True
    settings, _ = settings_from_args(parse(["serve", "--config", str(config), "--no-spelling",
                                            "--lexicon", "more.toml"]))
    assert settings.spelling is False
    assert settings.lexicons == (tmp_path / "emotes" / "channel.toml", Path("more.toml"))


@pytest.mark.usefixtures("_space_cached")
async def test_a_channel_lexicon_given_to_serve_reads_its_emotes(tmp_path: Path) -> None:
    lexicon = tmp_path / "channel.toml"
    lexicon.write_text('[ourHype]\nwords = ["joy", "happy"]\n', encoding="utf-8")
    async with kansei_serve("--lexicon", str(lexicon), "--no-spelling") as (proc, said):
        async with connect(_ws_url(said)) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "text", "text": "ourHype ourHype"}))
            analysis = None
            while analysis is None:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if msg["type"] == "analysis":
                    analysis = msg
        proc.send_signal(signal.SIGINT)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    assert analysis["words"], analysis
    assert max(analysis["em"], key=analysis["em"].get) == "happiness"


async def test_serve_takes_triggers_and_controls_from_the_file_and_a_flag(
        tmp_path: Path) -> None:
    config = tmp_path / "triggers.toml"
    config.write_text('[controls]\ncaps = { anger = 0.4 }\n\n[[triggers]]\nname = "hug"\n'
                      'command = "!hug"\nemotion = "happiness"\nstrength = 0.8\n',
                      encoding="utf-8")
    async with kansei_serve("--config", str(config), "--trigger", "hype=surprise") as (
            proc, said):
        assert said["triggers"] == "2 (hug, hype)" and said["controls"] == "anger at most 0.4"
        async with connect(_ws_url(said)) as ws:
            hello = json.loads(await ws.recv())
            assert hello["controls"]["caps"]["anger"] == 0.4
            await ws.send(json.dumps({"type": "text", "text": "!hug"}))
            await ws.send(json.dumps({"type": "control", "paused": True}))
            msgs = await messages_for(ws, 1.0)
        proc.send_signal(signal.SIGINT)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    assert [(m["name"], m["fired"]) for m in msgs if m["type"] == "trigger"] == [("hug", True)]
    assert [m["paused"] for m in msgs if m["type"] == "controls"] == [True]


@pytest.mark.usefixtures("_space_cached")
async def test_a_japanese_line_over_websocket_reads_its_words() -> None:
    async with kansei_serve("--no-spelling") as (proc, said):
        async with connect(_ws_url(said)) as ws:
            await ws.recv()
            await ws.send(json.dumps({"type": "text", "text": "怖すぎるｗｗ"}))
            await ws.send(json.dumps({"type": "text", "text": "ホラー怖い"}))
            analysis = None
            while analysis is None:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 10))
                if msg["type"] == "analysis" and msg["text"] == "ホラー怖い":
                    analysis = msg
        proc.send_signal(signal.SIGINT)
        assert await asyncio.wait_for(proc.wait(), 10) == 0
    assert analysis["words"] == ["怖い (afraid)"], analysis
    assert max(analysis["em"], key=analysis["em"].get) == "fear"
