"""The model's own expressions on VTube Studio (issue 20): an ``.exp3.json`` per emotion,
switched with ExpressionActivationRequest by a pure chooser (threshold, least hold, fade),
listed with ExpressionStateRequest first so a file the model lacks is one error line.
"""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path
from typing import Any

import pytest
from fixtures.vts_peer import VtsPeer
from fixtures.waiting import until
from test_vts_protocol import listing, ready_client, reply, sent

from adapters.vts import VtsOutput
from streamer.contract.frame import Frame
from streamer.contract.ports import EngineInfo
from streamer.errors import ConfigError
from streamer.rigs import ExpressionMap, load_rig, parse_rig
from streamer.vocab import AU_NAMES, EMOTIONS
from streamer.wire.vts import (
    ExpressionChooser,
    ExpressionsListed,
    ExpressionSwitch,
    ExpressionSwitched,
    PluginInfo,
    VtsClient,
)

MAP = ExpressionMap({"happiness": "Smile.exp3.json", "sadness": "Tears.exp3.json"},
                    threshold=0.5, hold=2.0, fade=0.5)


@pytest.fixture(autouse=True)
def _config_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "config"
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(folder))
    return folder


def feel(**emotions: float) -> dict[str, float]:
    return dict.fromkeys(EMOTIONS, 0.0) | emotions


def chooser() -> ExpressionChooser:
    c = ExpressionChooser(MAP)
    c.listed(["Smile.exp3.json", "Tears.exp3.json", "Angry.exp3.json"])
    return c


# -- the pure decision --------------------------------------------------------------------------
def test_an_emotion_over_the_threshold_shows_its_expression_with_the_fade() -> None:
    c = chooser()
    assert c.update(feel(happiness=0.45), 0.0) == []  # under the threshold
    assert c.update(feel(happiness=0.7), 0.1) == [ExpressionSwitch("Smile.exp3.json", True,
                                                                   0.5)]
    assert c.update(feel(happiness=0.8), 0.2) == []  # already shown: nothing again


def test_the_least_hold_keeps_an_expression_then_it_goes_off() -> None:
    c = chooser()
    c.update(feel(happiness=0.7), 1.0)
    # Gone at once (a single line), but shown for 2 s at least.
    assert [c.update(feel(), t) for t in (1.5, 2.5, 2.99)] == [[], [], []]
    assert c.update(feel(), 3.0) == [ExpressionSwitch("Smile.exp3.json", False)]
    assert c.shown is None


def test_a_new_lead_swaps_the_expression_one_at_a_time() -> None:
    c = chooser()
    c.update(feel(happiness=0.7), 0.0)
    assert c.update(feel(happiness=0.2, sadness=0.9), 5.0) == [
        ExpressionSwitch("Smile.exp3.json", False), ExpressionSwitch("Tears.exp3.json", True,
                                                                     0.5)]
    # An emotion with no expression of its own takes the lead: ours goes off.
    assert c.update(feel(sadness=0.1, anger=0.9), 10.0) == [
        ExpressionSwitch("Tears.exp3.json", False)]


def test_nothing_is_switched_before_the_list_nor_a_file_the_model_lacks() -> None:
    c = ExpressionChooser(MAP)
    assert c.update(feel(happiness=0.9), 0.0) == []  # not listed yet ...
    c.listed(["Smile.exp3.json"])
    assert c.update(feel(happiness=0.9), 0.1) == [  # ... and shown once it is
        ExpressionSwitch("Smile.exp3.json", True, 0.5)]
    c = ExpressionChooser(MAP)
    c.listed(["Tears.exp3.json"])
    assert c.update(feel(happiness=0.9), 0.0) == []  # the model has no Smile
    assert c.update(feel(sadness=0.9), 5.0) == [ExpressionSwitch("Tears.exp3.json", True,
                                                                 0.5)]
    assert c.release() == [ExpressionSwitch("Tears.exp3.json", False)]
    assert c.release() == []


def test_the_mapping_file_section_and_its_one_line_errors() -> None:
    rig = parse_rig({"rig": {"extends": "vts"}, "expressions": {
        "joy": "Smile.exp3.json", "threshold": 0.6, "hold": 1.5, "fade": 0.25}}, "m.toml")
    assert rig.expressions == ExpressionMap({"happiness": "Smile.exp3.json"}, 0.6, 1.5, 0.25)
    child = parse_rig({"rig": {"extends": "vts"}, "expressions": {"sadness": "T.exp3.json"}},
                      "c.toml")
    assert dict(child.expressions.files) == {"sadness": "T.exp3.json"}
    for table, message in (
            ({"happiness": "Smile"}, r"'Smile' is not an expression file; VTube Studio's end "
                                     r"in \.exp3\.json"),
            ({"glee": "Smile.exp3.json"}, "neither an emotion"),
            ({"fade": 3.0}, "fade"),
            ({"hold": -1}, "hold"),
            ({"threshold": 1.5}, "threshold")):
        with pytest.raises(ConfigError, match=message):
            parse_rig({"rig": {"extends": "vts"}, "expressions": table}, "m.toml")


# -- the protocol core --------------------------------------------------------------------------
def test_the_client_lists_then_switches_as_the_readme_spells_it() -> None:
    client = VtsClient(PluginInfo(), ("MouthSmile",), token="t", list_expressions=True)
    client.connect(0.0)
    [state] = sent(client)
    client.receive(reply(state, {"active": True, "currentSessionAuthenticated": True}), 0.1)
    [inputs] = sent(client)
    client.receive(reply(inputs, listing()), 0.2)
    asked = [m for m in sent(client) if m["messageType"] == "ExpressionStateRequest"]
    assert [m["data"] for m in asked] == [{"details": False}]
    events = client.receive(reply(asked[0], {"modelLoaded": True, "expressions": [
        {"name": "Smile", "file": "Smile.exp3.json", "active": True},
        {"name": "Tears", "file": "Tears.exp3.json", "active": False}, {"file": 3}]}), 1.0)
    assert events == [ExpressionsListed(("Smile.exp3.json", "Tears.exp3.json"),
                                        ("Smile.exp3.json",))]
    assert client.switch_expression(ExpressionSwitch("Smile.exp3.json", True, 0.5), 1.1)
    assert client.switch_expression(ExpressionSwitch("Smile.exp3.json", False), 1.2)
    on, off = [m for m in sent(client) if m["messageType"] == "ExpressionActivationRequest"]
    assert on["data"] == {"expressionFile": "Smile.exp3.json", "active": True,
                          "fadeTime": 0.5}
    assert off["data"] == {"expressionFile": "Smile.exp3.json", "active": False}
    assert client.receive(reply(on, {}), 1.3) == [ExpressionSwitched("Smile.exp3.json", True)]
    assert client.counters.expressions == 2


def test_without_an_expression_map_nothing_is_listed() -> None:
    client = ready_client()
    assert not [m for m in sent(client) if m["messageType"] == "ExpressionStateRequest"]


# -- against the peer ---------------------------------------------------------------------------
def face(seq: int, **emotions: float) -> Frame:
    return Frame(seq, seq / 60, dict.fromkeys(AU_NAMES, 0.0), feel(**emotions), 1)


def _rig(**table: Any) -> Any:
    return parse_rig({"rig": {"extends": "vts"}, "expressions": table}, "model.toml")


async def test_happiness_shows_the_models_smile_then_lets_it_go_and_close_clears_it() -> None:
    rig = _rig(happiness="Smile.exp3.json", sadness="Tears.exp3.json", hold=0.5, fade=0.4)
    async with VtsPeer() as peer:
        out = VtsOutput(peer.url, rig, backoff=(0.02, 0.2))
        await out.start(EngineInfo(fps=60))
        try:
            assert "2 expressions" in out.describe()
            await until(lambda: out.expressions is not None
                        and out.expressions.usable is not None)
            for seq in range(3):
                out.send_frame(face(seq, happiness=0.8))
            await until(lambda: bool(peer.active_expressions))
            assert peer.active_expressions == {"Smile.exp3.json": 0.4}
            for seq in range(3, 30):  # still within the hold at 0.5 s: stays
                out.send_frame(face(seq))
            assert peer.activations == [("Smile.exp3.json", True, 0.4)]
            out.send_frame(face(31))  # t = 0.52 s: past the hold
            await until(lambda: not peer.active_expressions)
            for seq in range(100, 103):
                out.send_frame(face(seq, sadness=0.9))
            await until(lambda: "Tears.exp3.json" in peer.active_expressions)
        finally:
            await out.close()
        await until(lambda: not peer.active_expressions)  # close left the model as rigged
        assert [a[:2] for a in peer.activations] == [
            ("Smile.exp3.json", True), ("Smile.exp3.json", False),
            ("Tears.exp3.json", True), ("Tears.exp3.json", False)]


async def test_an_expression_the_model_lacks_is_one_line_with_did_you_mean(
        caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="adapters.vts")
    rig = _rig(happiness="Smlie.exp3.json")
    async with VtsPeer() as peer:
        out = VtsOutput(peer.url, rig, backoff=(0.02, 0.2))
        await out.start(EngineInfo(fps=60))
        try:
            await until(lambda: "has no expression" in caplog.text)
            for seq in range(5):
                out.send_frame(face(seq, happiness=0.9))
            await asyncio.sleep(0.2)
        finally:
            await out.close()
    lines = [r for r in caplog.records if "has no expression" in r.getMessage()]
    assert len(lines) == 1 and lines[0].levelno == logging.ERROR
    message = lines[0].getMessage()
    assert "'Smlie.exp3.json'" in message and "did you mean 'Smile.exp3.json'?" in message
    assert "expressions.happiness in model.toml" in message
    assert peer.activations == []  # never asked VTS for a file it does not have


async def test_an_expression_left_on_by_an_earlier_session_goes_off() -> None:
    async with VtsPeer() as peer:
        peer.active_expressions["Smile.exp3.json"] = 0.25  # Kansei Face crashed mid-smile
        out = VtsOutput(peer.url, _rig(happiness="Smile.exp3.json"), backoff=(0.02, 0.2))
        await out.start(EngineInfo(fps=60))
        try:
            await until(lambda: not peer.active_expressions)
        finally:
            await out.close()
        assert peer.activations == [("Smile.exp3.json", False, 0.25)]


def test_the_example_mapping_shows_expressions() -> None:
    from conftest import ROOT

    rig = load_rig(ROOT / "examples" / "vts-model.toml")
    assert rig.expressions.files and all(f.endswith(".exp3.json")
                                         for f in rig.expressions.files.values())
