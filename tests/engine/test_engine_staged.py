"""Start at once (issue 21): ``kansei serve`` listens and reads lines before its full model
is loaded. A hook (``hold``) keeps the load back, so nothing here depends on timing."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import socket
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import pytest
from websockets.asyncio.client import ClientConnection, connect

from adapters.registry import for_command
from streamer.cli import serve_cmd
from streamer.endpoint import Endpoint
from streamer.engine.settings import load_settings
from streamer.expression.synthesis import SynthesisParams
from streamer.meaning import model as model_module
from streamer.pipeline import Pipeline
from streamer.staged import Loading, StagedPipeline


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@asynccontextmanager
async def _served(pipeline: Pipeline, hold: threading.Event,
                  monkeypatch: pytest.MonkeyPatch) -> AsyncIterator[
                      tuple[ClientConnection, StagedPipeline]]:
    """``kansei serve``'s analyser and server in this process, the full pipeline standing
    for the load (the shared test pipeline, handed over once ``hold`` is set)."""
    monkeypatch.setattr("streamer.pipeline.load_pipeline", lambda *a, **k: pipeline)
    settings = load_settings(None, None, for_command("serve"))
    port = _free_port()
    ws = {**settings.adapters["ws"], "listen": Endpoint("127.0.0.1", port)}
    settings = dataclasses.replace(settings, adapters={"ws": ws})
    analyser, worker = serve_cmd.analysis(settings, SynthesisParams(), hold=hold)
    assert isinstance(analyser, StagedPipeline)
    server = asyncio.create_task(serve_cmd.serve(settings, analyser, worker=worker))
    try:
        for _ in range(400):
            try:
                client = await connect(f"ws://127.0.0.1:{port}/ws", compression=None)
                break
            except OSError:
                await asyncio.sleep(0.05)
        else:
            raise AssertionError("serve never listened")
        async with client:
            await client.recv()  # hello
            yield client, analyser
    finally:
        hold.set()
        server.cancel()
        with pytest.raises(asyncio.CancelledError):
            await server


async def _analysis(client: ClientConnection, text: str) -> dict[str, Any]:
    await client.send(json.dumps({"type": "text", "text": text}))
    while True:
        msg = json.loads(await asyncio.wait_for(client.recv(), 120))
        if msg["type"] == "analysis":
            return dict(msg)


async def test_a_first_start_reads_lines_with_the_light_reader_until_the_model_is_built(
        pipeline: Pipeline, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("KANSEI_CACHE_DIR", str(tmp_path / "empty-cache"))  # nothing built
    hold = threading.Event()
    async with _served(pipeline, hold, monkeypatch) as (client, analyser):
        early = await _analysis(client, "so happy")
        assert early["model"] == "light" and early["words"] == ["happy"]
        assert early["intensity"]["AU12"] > 0  # the face smiles already
        assert analyser.loading.building is True and analyser.loading.pipeline is None
        hold.set()
        await asyncio.to_thread(analyser.loading.done.wait)
        later = await _analysis(client, "so happy")
        assert later["model"] == "default" and later["words"] == ["happy"]
    said = capsys.readouterr().err
    assert f"kansei: {serve_cmd.LOADING}" in said
    assert "kansei: meaning model ready (default) after" in said
    assert said.index("kansei: listening:") < said.index("meaning model ready")


async def test_with_the_space_cached_the_first_line_waits_for_the_full_model(
        pipeline: Pipeline, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(model_module, "space_built", lambda *a, **k: True)
    hold = threading.Event()
    waiting = threading.Event()
    wait = Loading.wait

    def noted(self: Loading) -> Pipeline | None:
        waiting.set()
        return wait(self)

    monkeypatch.setattr(Loading, "wait", noted)
    async with _served(pipeline, hold, monkeypatch) as (client, analyser):
        reply = asyncio.create_task(_analysis(client, "so happy"))
        await asyncio.to_thread(waiting.wait)  # the line is in the worker, waiting
        assert analyser.loading.building is False and not reply.done()
        hold.set()
        assert (await reply)["model"] == "default"


def test_params_changed_during_the_load_apply_to_the_full_pipeline(
        pipeline: Pipeline) -> None:
    from streamer.staged import light_pipeline
    from streamer.text.rules import rules_with

    hold = threading.Event()
    loading = Loading(lambda: pipeline, lambda: False, hold=hold)
    staged = StagedPipeline(light_pipeline(None, rules_with(()), 10_000), loading)
    # As the viewer's controls send them: each change depends on the one before (removal
    # "mean" drops the epsilon removal "fixed" needed), so merged they would be refused.
    changed = (staged.with_params(k=4.0).with_params(removal="fixed", epsilon=30.0)
               .with_params(removal="mean"))
    loading.start()
    assert changed.analyse("so happy").model == "light"
    assert changed.params.k == 4.0
    hold.set()
    loading.done.wait()
    full = changed.analyse("so happy")
    assert full.model == "default" and full.params == changed.params
    assert full.params.k == 4.0 and full.params.removal == "mean"
    assert staged.params.k == pipeline.params.k


def test_a_failed_load_leaves_the_light_reader_answering(pipeline: Pipeline) -> None:
    from streamer.errors import SpaceCacheError
    from streamer.staged import light_pipeline
    from streamer.text.rules import rules_with

    errors: list[str] = []

    def broken() -> Pipeline:
        raise SpaceCacheError("kansei: cannot write the space cache")

    loading = Loading(broken, lambda: False, failed=lambda exc: errors.append(str(exc)))
    staged = StagedPipeline(light_pipeline(None, rules_with(()), 10_000), loading)
    loading.start()
    loading.done.wait()
    assert errors == ["kansei: cannot write the space cache"]
    assert staged.analyse("so sad").model == "light"


async def test_a_correction_over_the_websocket_nudges_the_full_readers_next_similar_line(
        pipeline: Pipeline, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # kansei serve's own analyser (staged) and worker (a thread), its corrections in the
    # config folder: the nudge reaches the full pipeline the thread reads with.
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path / "config"))
    monkeypatch.setattr(model_module, "space_built", lambda *a, **k: True)
    hold = threading.Event()
    hold.set()
    async with _served(pipeline, hold, monkeypatch) as (client, _):
        before = await _analysis(client, "please don't open the door")
        assert before["model"] == "default" and "adjusted" not in before["reader"]
        await client.send(json.dumps({"type": "correct", "text": "don't open that door",
                                      "emotion": "surprise"}))
        after = await _analysis(client, "please don't open the door")
        assert after["reader"]["adjusted"]["label"] == "surprise"
        assert after["reader"]["adjusted"]["number"] == 1
        assert after["reader"]["model"]["surprise"] > before["reader"]["model"]["surprise"]
        assert max(after["em"], key=after["em"].get) == "surprise"
        await client.send(json.dumps({"type": "undo_correction"}))
        undone = await _analysis(client, "please don't open the door")
        assert "adjusted" not in undone["reader"] and undone["em"] == before["em"]
    kept = list((tmp_path / "config" / "corrections").glob("*.jsonl"))
    assert len(kept) == 1 and kept[0].read_text(encoding="utf-8") == ""
