"""Corrections in the engine: the next line of the channel is read with them, at once."""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType

import pytest
from fixtures.doubles import ListOutput

from streamer.animation import AnimationConfig
from streamer.contract.frame import TextEvent
from streamer.corrections.desk import LOCAL, REMEMBERED
from streamer.corrections.files import CorrectionFiles
from streamer.engine import Engine, FakeClock
from streamer.engine.analysis import InlineWorker
from streamer.errors import ConfigError
from streamer.pipeline import Pipeline
from streamer.vocab import EMOTIONS

DOOR = "don't open that door don't open that door"


def _engine(pipeline: Pipeline, folder: Path | None) -> tuple[Engine, ListOutput]:
    out = ListOutput()
    engine = Engine(pipeline, clock=FakeClock(), fps=60, worker=InlineWorker(),
                    animation=AnimationConfig(idle=False), outputs=[out],
                    corrections=None if folder is None else CorrectionFiles(folder))
    return engine, out


def _chat(text: str, channel: str) -> TextEvent:
    return TextEvent(text, source="twitch", client=f"{channel}/u",
                     meta=MappingProxyType({"chat": channel}))


def _top(analysis: dict[str, object]) -> str:
    em = analysis["em"]
    assert isinstance(em, dict)
    return max(EMOTIONS, key=lambda e: em[e])


def test_a_correction_by_id_changes_the_next_identical_and_similar_lines_of_its_channel(
        pipeline: Pipeline, tmp_path: Path) -> None:
    engine, out = _engine(pipeline, tmp_path)
    first = engine.submit(_chat(DOOR, "twitch:#aki"))
    assert first is not None and _top(dict(first.analysis)) != "surprise"
    assert engine.corrections is not None
    made = engine.corrections.correct("surprise", line=first.id, source="ws", user="me")
    assert made.channel == "twitch:#aki" and made.shown == _top(dict(first.analysis))
    assert [(e.action, e.correction["label"], e.source) for e in out.corrections] == [
        ("added", "surprise", "ws")]
    again = engine.submit(_chat(DOOR, "twitch:#aki"))
    assert again is not None and _top(dict(again.analysis)) == "surprise" and again.moved
    assert again.analysis["corrected"] == {"label": "surprise", "weight": 1.0, "number": 1}
    similar = engine.submit(_chat("don't open that door!!", "twitch:#aki"))
    assert similar is not None
    assert similar.analysis["em"]["surprise"] > first.analysis["em"]["surprise"]
    other = engine.submit(_chat(DOOR, "twitch:#other"))
    assert other is not None and "corrected" not in other.analysis
    assert _top(dict(other.analysis)) == _top(dict(first.analysis))
    unrelated = engine.submit(_chat("so happy to see you", "twitch:#aki"))
    assert unrelated is not None and "corrected" not in unrelated.analysis
    # Undone: the line reads as before.
    engine.corrections.undo("twitch:#aki", source="ws")
    assert out.corrections[-1].action == "undone"
    after = engine.submit(_chat(DOOR, "twitch:#aki"))
    assert after is not None and "corrected" not in after.analysis


def test_the_newest_line_of_a_channel_by_text_and_errors_that_say_the_fix(
        pipeline: Pipeline, tmp_path: Path) -> None:
    engine, _ = _engine(pipeline, tmp_path)
    desk = engine.corrections
    assert desk is not None
    with pytest.raises(ConfigError, match="no line of twitch:#aki has been read yet"):
        desk.correct("surprise", channel="twitch:#aki")
    engine.submit(_chat("this is fine", "twitch:#aki"))
    engine.submit(TextEvent("a local line"))
    assert desk.correct("anger", channel="twitch:#aki").text == "this is fine"
    assert desk.correct("calm", text="so tense", source="cli").channel == LOCAL
    with pytest.raises(ConfigError, match="not among the last"):
        desk.correct("surprise", line=999_999)
    with pytest.raises(ConfigError, match="unknown emotion"):
        desk.correct("hungry", text="x")
    assert desk.refused == 3
    assert sorted(c["text"] for c in desk.listed()) == ["so tense", "this is fine"]
    assert [c["text"] for c in desk.listed("twitch:#aki")] == ["this is fine"]


def test_corrections_are_rate_limited(pipeline: Pipeline, tmp_path: Path) -> None:
    engine, _ = _engine(pipeline, tmp_path)
    assert engine.corrections is not None
    for i in range(10):
        engine.corrections.correct("surprise", text=f"line {i}")
    with pytest.raises(ConfigError, match="too many corrections at once"):
        engine.corrections.correct("surprise", text="one more")
    engine.clock.jump(2.5)  # type: ignore[attr-defined]
    engine.corrections.correct("surprise", text="one more")


def test_remembered_lines_are_bounded(pipeline: Pipeline, tmp_path: Path) -> None:
    engine, _ = _engine(pipeline, tmp_path)
    ids = [engine.submit(TextEvent(f"happy {i}", client=str(i))) for i in range(REMEMBERED + 5)]
    assert engine.corrections is not None and all(a is not None for a in ids)
    with pytest.raises(ConfigError, match="not among the last"):
        engine.corrections.correct("surprise", line=ids[0].id)  # type: ignore[union-attr]
    engine.corrections.correct("surprise", line=ids[-1].id)  # type: ignore[union-attr]


def test_without_corrections_the_engine_reads_as_before(pipeline: Pipeline) -> None:
    engine, _ = _engine(pipeline, None)
    assert engine.corrections is None
    accepted = engine.submit(TextEvent(DOOR))
    assert accepted is not None and "corrected" not in accepted.analysis


def test_a_list_holds_the_newest_corrections_oldest_first(tmp_path: Path) -> None:
    from streamer.corrections import desk as desk_module

    files = CorrectionFiles(tmp_path)
    clock = iter(range(100, 10_000))
    desk = desk_module.CorrectionDesk(files, lambda: 0.0, lambda event: None,
                                      wall=lambda: float(next(clock)))
    for i in range(8):
        desk.correct("surprise", text=f"line {i}", channel="twitch:#b" if i % 2 else "local")
    old, desk_module.LISTED = desk_module.LISTED, 5
    try:
        assert [c["text"] for c in desk.listed()] == [f"line {i}" for i in range(3, 8)]
    finally:
        desk_module.LISTED = old


PLEASE = "please don't open the door"


def test_a_correction_nudges_the_reader_for_similar_lines_at_once_and_undo_restores(
        pipeline: Pipeline, tmp_path: Path) -> None:
    engine, _ = _engine(pipeline, tmp_path)
    desk = engine.corrections
    assert desk is not None
    before = engine.submit(_chat(PLEASE, "twitch:#aki"))
    calm_before = engine.submit(_chat("so happy to see you", "twitch:#aki"))
    assert before is not None and calm_before is not None
    assert _top(dict(before.analysis)) == "fear" and "adjusted" not in before.analysis["reader"]
    desk.correct("surprise", text="don't open that door", channel="twitch:#aki")
    after = engine.submit(_chat(PLEASE, "twitch:#aki"))
    assert after is not None and _top(dict(after.analysis)) == "surprise"
    adjusted = after.analysis["reader"]["adjusted"]
    assert adjusted["label"] == "surprise" and adjusted["number"] == 1
    assert 0.0 < adjusted["weight"] < 1.0 and adjusted["similarity"] > 0.6
    model = after.analysis["reader"]["model"]
    assert model["surprise"] > model["fear"]  # the reader itself reads it differently
    assert before.analysis["reader"]["model"]["surprise"] < 0.05
    unrelated = engine.submit(_chat("so happy to see you", "twitch:#aki"))
    assert unrelated is not None and unrelated.analysis == calm_before.analysis
    other = engine.submit(_chat(PLEASE, "twitch:#other"))
    assert other is not None and other.analysis == before.analysis
    desk.undo("twitch:#aki")
    undone = engine.submit(_chat(PLEASE, "twitch:#aki"))
    assert undone is not None and undone.analysis == before.analysis


def test_the_nudged_analyser_is_made_once_per_table_and_follows_a_params_change(
        pipeline: Pipeline, tmp_path: Path) -> None:
    engine, _ = _engine(pipeline, tmp_path)
    desk = engine.corrections
    assert desk is not None
    event = _chat(PLEASE, "twitch:#aki")
    assert desk.analyser_for(event, engine.analyser) is engine.analyser  # no corrections
    desk.correct("surprise", text="don't open that door", channel="twitch:#aki")
    first = desk.analyser_for(event, engine.analyser)
    assert first is not engine.analyser and desk.analyser_for(event, engine.analyser) is first
    assert first.fusion.adjust is not None
    changed = engine.analyser.with_params(k=4.0)
    again = desk.analyser_for(event, changed)
    assert again is not first and again.params.k == 4.0
    assert again.fusion.adjust is first.fusion.adjust  # the same corrections, not rebuilt
    desk.correct("anger", text="leave me alone", channel="twitch:#aki")
    assert desk.analyser_for(event, changed).fusion.adjust is not again.fusion.adjust


def test_a_reader_less_analyser_is_used_as_it_is_a_process_stand_in_carries_the_file(
        paper_pipeline: Pipeline, tmp_path: Path) -> None:
    from streamer.pipeline import ParamsOnly

    engine = Engine(paper_pipeline, clock=FakeClock(), worker=InlineWorker(),
                    corrections=CorrectionFiles(tmp_path))
    desk = engine.corrections
    assert desk is not None
    desk.correct("surprise", text="don't open that door")
    assert desk.analyser_for(TextEvent(PLEASE), paper_pipeline) is paper_pipeline
    stand_in = desk.analyser_for(TextEvent(PLEASE), ParamsOnly())
    assert stand_in.adjust is not None and stand_in.params == ParamsOnly().params
    assert stand_in.adjust.source == (str(tmp_path), LOCAL)
    assert stand_in.with_params(k=4.0).adjust is stand_in.adjust


def test_a_channels_corrections_pickle_as_their_file_and_arrive_read_afresh(
        tmp_path: Path) -> None:
    import pickle

    from streamer.corrections.nearest import ReaderCorrections, from_file

    files = CorrectionFiles(tmp_path)
    files.add("twitch:#aki", "don't open that door", "surprise")
    source = (str(tmp_path), "twitch:#aki")
    sent = pickle.dumps(ReaderCorrections(files.table("twitch:#aki"), source=source))
    assert len(sent) < 500  # the folder and the channel, not the corrections
    arrived = pickle.loads(sent)
    assert arrived is from_file(*source) and arrived.source == source
    nudge = arrived.nudge(PLEASE)
    assert nudge is not None and nudge.label == "surprise"
    assert pickle.loads(sent) is arrived  # the file unchanged: the vectors are kept
    files.undo("twitch:#aki")
    assert pickle.loads(sent).nudge(PLEASE) is None  # undone: read afresh
    with pytest.raises(TypeError, match="another process"):
        pickle.dumps(ReaderCorrections(files.table("twitch:#aki")))


async def test_a_process_workers_child_reads_with_the_channels_corrections(
        tmp_path: Path) -> None:
    import asyncio
    import functools

    from streamer.engine.analysis import ProcessWorker
    from streamer.pipeline import ParamsOnly, load_pipeline

    worker = ProcessWorker(functools.partial(load_pipeline, "default", progress=False))
    out = ListOutput()
    engine = Engine(ParamsOnly(), clock=FakeClock(), fps=60, worker=worker, outputs=[out],
                    animation=AnimationConfig(idle=False),
                    corrections=CorrectionFiles(tmp_path))
    task = asyncio.create_task(engine.run())
    try:
        await engine.clock.step()  # type: ignore[attr-defined]
        assert worker.ready is not None and await asyncio.wrap_future(worker.ready)

        async def read(text: str) -> dict[str, object]:
            count = len(out.events)
            engine.submit(_chat(text, "twitch:#aki"))
            for _ in range(3000):
                if len(out.events) > count:
                    return dict(out.events[-1].analysis)
                await asyncio.sleep(0.01)
            raise AssertionError(f"{text!r} never came back")

        before = await read(PLEASE)
        assert engine.corrections is not None
        engine.corrections.correct("surprise", text="don't open that door",
                                   channel="twitch:#aki")
        after = await read(PLEASE)
        reader = after["reader"]
        assert isinstance(reader, dict) and reader["adjusted"]["label"] == "surprise"
        assert reader["adjusted"]["number"] == 1 and _top(after) == "surprise"
        engine.corrections.undo("twitch:#aki")
        undone = await read(PLEASE)
        assert undone["em"] == before["em"] and "adjusted" not in undone["reader"]  # type: ignore[operator]
    finally:
        engine.stop()
        await engine.clock.step()  # type: ignore[attr-defined]
        await task
        worker.close()
