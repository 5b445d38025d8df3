"""Rig mappings: the shipped rigs load and mean what their comments say; a bad file is one
ConfigError line at load time."""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType

import pytest

from streamer.contract.frame import Frame
from streamer.errors import ConfigError
from streamer.rigs import BUILTIN_RIGS, Rig, known_sources, load_rig
from streamer.rigs.mapping import MAX_PARAMETERS
from streamer.vocab import AU_NAMES, EMOTIONS, GAZE_AXES, HEAD_AXES, VISEMES

ARKIT_52 = {  # Apple's ARFaceAnchor.BlendShapeLocation, PascalCase as Unity names them
    "EyeBlinkLeft", "EyeLookDownLeft", "EyeLookInLeft", "EyeLookOutLeft", "EyeLookUpLeft",
    "EyeSquintLeft", "EyeWideLeft", "EyeBlinkRight", "EyeLookDownRight", "EyeLookInRight",
    "EyeLookOutRight", "EyeLookUpRight", "EyeSquintRight", "EyeWideRight", "JawForward",
    "JawLeft", "JawRight", "JawOpen", "MouthClose", "MouthFunnel", "MouthPucker", "MouthLeft",
    "MouthRight", "MouthSmileLeft", "MouthSmileRight", "MouthFrownLeft", "MouthFrownRight",
    "MouthDimpleLeft", "MouthDimpleRight", "MouthStretchLeft", "MouthStretchRight",
    "MouthRollLower", "MouthRollUpper", "MouthShrugLower", "MouthShrugUpper", "MouthPressLeft",
    "MouthPressRight", "MouthLowerDownLeft", "MouthLowerDownRight", "MouthUpperUpLeft",
    "MouthUpperUpRight", "BrowDownLeft", "BrowDownRight", "BrowInnerUp", "BrowOuterUpLeft",
    "BrowOuterUpRight", "CheekPuff", "CheekSquintLeft", "CheekSquintRight", "NoseSneerLeft",
    "NoseSneerRight", "TongueOut",
}


def frame(au: dict[str, float] | None = None, emotions: dict[str, float] | None = None,
          head: dict[str, float] | None = None, gaze: dict[str, float] | None = None,
          visemes: dict[str, float] | None = None) -> Frame:
    def full(names: tuple[str, ...], given: dict[str, float] | None) -> MappingProxyType[
            str, float]:
        values = dict.fromkeys(names, 0.0)
        values.update(given or {})
        return MappingProxyType(values)

    return Frame(0, 0.0, full(AU_NAMES, au), full(EMOTIONS, emotions), 0,
                 full(HEAD_AXES, head), full(GAZE_AXES, gaze), full(VISEMES, visemes))


@pytest.mark.parametrize("name", BUILTIN_RIGS)
def test_every_shipped_rig_loads_with_a_source_for_each_entry(name: str) -> None:
    rig = load_rig(name)
    assert rig.name == name and rig.origin == f"builtin:{name}"
    assert rig.parameters
    for p in rig.parameters:
        assert p.comment.strip(), f"{name}: {p.name} has no comment saying where it comes from"
        assert p.minimum < p.maximum and p.minimum <= p.rest <= p.maximum
        assert set(p.inputs) <= set(known_sources())
    values = rig.evaluate(frame())
    assert values == rig.rest()


def test_arkit_rig_names_the_52_shapes_and_drives_the_facs_pairs() -> None:
    rig = load_rig("arkit")
    assert set(rig.names) == ARKIT_52
    values = rig.evaluate(frame(au={"AU12": 0.8, "AU45": 1.0, "AU04": 0.5}))
    assert values["MouthSmileLeft"] == values["MouthSmileRight"] == pytest.approx(0.8)
    assert values["EyeBlinkLeft"] == 1.0 and values["BrowDownRight"] == pytest.approx(0.5)
    assert values["JawOpen"] == 0.0


def test_arkit_gaze_moves_the_left_eye_out_and_the_right_eye_in_when_looking_left() -> None:
    values = load_rig("arkit").evaluate(frame(gaze={"yaw": 15.0, "pitch": -30.0}))
    assert values["EyeLookOutLeft"] == pytest.approx(0.5, abs=1e-4)
    assert values["EyeLookInRight"] == pytest.approx(0.5, abs=1e-4)
    assert values["EyeLookInLeft"] == 0.0 and values["EyeLookOutRight"] == 0.0
    assert values["EyeLookDownLeft"] == pytest.approx(1.0, abs=1e-4)
    assert values["EyeLookUpLeft"] == 0.0


def test_visemes_open_the_jaw_in_perfect_sync_and_move_the_vrm_mouth_presets() -> None:
    speaking = frame(visemes={"A": 1.0})
    assert load_rig("arkit").evaluate(speaking)["JawOpen"] == pytest.approx(0.6)
    assert load_rig("vrm0").evaluate(speaking)["A"] == 1.0
    assert load_rig("vrm1").evaluate(frame(visemes={"O": 0.7}))["oh"] == pytest.approx(0.7)


def test_values_are_clamped_to_each_range() -> None:
    values = load_rig("vts").evaluate(frame(head={"yaw": 80.0, "roll": -200.0},
                                            au={"AU45": 1.0, "AU05": 1.0}))
    assert values["FaceAngleX"] == 30.0 and values["FaceAngleZ"] == -90.0
    assert values["EyeOpenLeft"] == 0.0
    wide = load_rig("vts").evaluate(frame(au={"AU05": 1.0}))
    assert wide["EyeOpenLeft"] == 1.0
    assert load_rig("vrm0").evaluate(frame(visemes={"A": 1.0}, au={"AU26": 1.0}))["A"] == 1.0


def test_vrchat_emotion_int_is_the_dominant_emotion_above_the_threshold() -> None:
    rig = load_rig("vrchat")
    assert rig.evaluate(frame())["Kansei/Emotion"] == 0
    assert rig.evaluate(frame(emotions={"happiness": 0.29}))["Kansei/Emotion"] == 0
    assert rig.evaluate(frame(emotions={"anger": 0.5, "fear": 0.4}))["Kansei/Emotion"] == 4
    assert rig.evaluate(frame(emotions={"sadness": 0.9}))["Kansei/Emotion"] == 6
    values = rig.evaluate(frame(emotions={"surprise": 0.6}))
    assert values["Kansei/Surprise"] == pytest.approx(0.6) and values["Kansei/Emotion"] == 2
    assert rig.parameter("Kansei/Emotion").type == "int"
    assert rig.dominant(frame(emotions={"disgust": 0.31})) == "disgust"
    assert rig.dominant(frame(emotions={"disgust": 0.2})) is None


def _rig_file(tmp_path: Path, text: str, name: str = "mine.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_a_user_file_extends_a_shipped_rig_changes_and_removes_entries(tmp_path: Path) -> None:
    path = _rig_file(tmp_path, """
[rig]
extends = "vrm0"
remove = ["LookUp", "LookDown"]

[hotkeys]
joy = "SmileHotkey"

[parameters.Joy]
inputs = { happiness = 0.5, AU12 = 0.5 }

[parameters.Fun]
inputs = { happiness = 0.4 }
curve = "smooth"
comment = "my model's Fun clip"
""")
    rig = load_rig(str(path))
    assert rig.name == "vrm0" and rig.origin == str(path)
    assert "LookUp" not in rig.names and "Fun" in rig.names and "A" in rig.names
    assert rig.hotkeys == {"happiness": "SmileHotkey"}
    values = rig.evaluate(frame(emotions={"happiness": 1.0}, au={"AU12": 0.4}))
    assert values["Joy"] == pytest.approx(0.7)
    assert values["Fun"] == pytest.approx(0.352)  # smoothstep(0.4)
    assert rig.parameter("Joy").comment == load_rig("vrm0").parameter("Joy").comment


def test_extends_a_relative_file_and_refuses_a_loop(tmp_path: Path) -> None:
    _rig_file(tmp_path, '[parameters.X]\ninputs = { AU12 = 1.0 }\n', "base.toml")
    child = _rig_file(tmp_path, '[rig]\nextends = "base.toml"\n[parameters.Y]\n'
                                'inputs = { AU01 = 1.0 }\n', "child.toml")
    assert load_rig(str(child)).names == ("X", "Y")
    loop = _rig_file(tmp_path, '[rig]\nextends = "loop.toml"\n', "loop.toml")
    with pytest.raises(ConfigError, match="nests deeper"):
        load_rig(str(loop))


@pytest.mark.parametrize(("text", "message"), [
    ('[parameters.Joy]\ninputs = { hapiness = 1.0 }\n',
     "parameter 'Joy': unknown input 'hapiness' \\(did you mean 'happiness'\\?\\)"),
    ('[parameters.Joy]\ninputs = { AU99 = 1.0 }\n', "unknown input 'AU99'"),
    ('[parameters.Joy]\ninputs = { "head.yew" = 1.0 }\n', "did you mean 'head.yaw'"),
    ('[parameters.Joy]\nrange = [1.0, 0.0]\n', "range \\[1, 0\\] is impossible"),
    ('[parameters.Joy]\nrange = [0.5, 0.5]\n', "is impossible"),
    ('[parameters.Joy]\nrange = [0.0, 1.0]\nrest = 2.0\n', "rest 2 is outside its range"),
    ('[parameters.Joy]\nrange = [0.0, nan]\n', "finite number"),
    ('[parameters.Joy]\nrange = "0-1"\n', "range must be \\[minimum, maximum\\]"),
    ('[parameters.Joy]\ninputs = { AU12 = true }\n', "inputs.AU12 must be a finite number"),
    ('[parameters.Joy]\nrnage = [0, 1]\n', "unknown key 'rnage' \\(did you mean 'range'\\?\\)"),
    ('[parameters.Joy]\ncurve = "bouncy"\n', "curve must be one of linear"),
    ('[parameters.E]\nkind = "dominant"\n', "needs inputs"),
    ('[parameters.E]\nkind = "dominant"\ninputs = { anger = 1.0, fear = 1.0 }\n'
     'range = [0, 1]\n', "cannot hold 0-2"),
    ('[parameters.E]\nkind = "dominant"\ntype = "float"\ninputs = { anger = 1.0 }\n',
     "is an int, not float"),
    ('[hotkeys]\nglee = "x"\n[parameters.Joy]\n', "hotkeys.glee: unknown emotion"),
    ('[rig]\nremove = ["Nope"]\n[parameters.Joy]\n', "rig.remove names 'Nope'"),
    ('[rig]\nname = "x"\n', "no parameters"),
    ('[rigg]\nname = "x"\n', "unknown key 'rigg'"),
    ('[parameters]\nJoy = 1\n', "parameter 'Joy' must be a table"),
    # every number has a range (issue 19, row 11): 1e308 overflowed sums and int casts
    ('[parameters.Joy]\ninputs = { AU12 = 1e308 }\n',
     "parameter 'Joy': inputs.AU12 must be in \\[-1e\\+06, 1e\\+06\\], not 1e\\+308"),
    ('[parameters.Joy]\ninputs = { AU12 = -1e308 }\n', "inputs.AU12 must be in"),
    ('[parameters.Joy]\ninputs = { AU12 = nan }\n', "inputs.AU12 must be a finite number"),
    ('[parameters.Joy]\ninputs = { AU12 = inf }\n', "inputs.AU12 must be a finite number"),
    ('[parameters.Joy]\ninputs = { AU12 = "0.5" }\n', "inputs.AU12 must be a finite number"),
    ('[parameters.Joy]\nrange = [0.0, 1e308]\n', "range maximum must be in"),
    ('[parameters.Joy]\nrange = [-1e9, 0]\n', "range minimum must be in"),
    ('[parameters.Joy]\nrange = [0, 1]\nrest = 1e308\n', "rest must be in"),
    ('[parameters.E]\nkind = "dominant"\ninputs = { anger = 1.0 }\nthreshold = -1\n',
     "threshold must be in \\[0, 1e\\+06\\]"),
    ('[parameters.E]\nkind = "dominant"\ninputs = { anger = 1.0 }\nthreshold = 1e308\n',
     "threshold must be in"),
    ('[rig]\ndominant_threshold = 1e308\n[parameters.Joy]\n',
     "rig.dominant_threshold must be in \\[0, 1\\]"),
])
def test_a_bad_rig_file_is_one_config_error_line(tmp_path: Path, text: str,
                                                 message: str) -> None:
    path = _rig_file(tmp_path, text)
    with pytest.raises(ConfigError, match=message) as info:
        load_rig(str(path))
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_unknown_rig_names_and_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError,
                       match="unknown rig 'vrm2' \\(did you mean 'vrm1'\\?\\): choose arkit, vrm0"):
        load_rig("vrm2")
    with pytest.raises(ConfigError, match="cannot read rig file"):
        load_rig(str(tmp_path / "missing.toml"))
    bad = _rig_file(tmp_path, "[parameters.Joy\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_rig(str(bad))


def test_a_typo_in_extends_or_remove_names_the_file_and_the_fix(tmp_path: Path) -> None:
    typo = _rig_file(tmp_path, '[rig]\nextends = "vtube"\n', "mine.toml")
    with pytest.raises(ConfigError) as info:
        load_rig(str(typo))
    assert str(info.value).startswith(f"rig {typo}: rig.extends: unknown rig 'vtube'")
    assert "choose arkit, vrm0, vrm1, vts, vrchat" in str(info.value)
    gone = _rig_file(tmp_path, '[rig]\nextends = "vts"\nremove = ["FaceAngleXX"]\n', "rm.toml")
    with pytest.raises(ConfigError) as info:
        load_rig(str(gone))
    assert "rig.remove names 'FaceAngleXX', which the rig it extends does not have " \
        "(did you mean 'FaceAngleX'?)" in str(info.value)


def test_evaluate_is_pure_and_never_returns_nan() -> None:
    rig: Rig = load_rig("arkit")
    f = frame(au={"AU12": float("nan")}, gaze={"yaw": float("inf")})
    first = rig.evaluate(f)
    assert first == rig.evaluate(f)
    assert all(v == v for v in first.values())
    assert first["MouthSmileLeft"] == 0.0


def test_a_rig_holds_at_most_max_parameters(tmp_path: Path) -> None:
    # 20,000 parameters took every frame's whole period (issue 19, row 3): refused at load,
    # in one line naming the file and the limit, before reading the entries.
    huge = "".join(f'[parameters.P{i}]\ninputs = {{ AU12 = 1.0 }}\n' for i in range(20_000))
    path = _rig_file(tmp_path, huge)
    with pytest.raises(ConfigError) as info:
        load_rig(str(path))
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert f"20000 parameters; a rig holds at most {MAX_PARAMETERS}" in message
    at_limit = "".join(f'[parameters.P{i}]\n' for i in range(MAX_PARAMETERS))
    assert len(load_rig(str(_rig_file(tmp_path, at_limit, "full.toml"))).parameters) \
        == MAX_PARAMETERS
    # extending a rig counts its parameters too
    more = '[rig]\nextends = "arkit"\n' + "".join(
        f'[parameters.Q{i}]\n' for i in range(MAX_PARAMETERS - 51))
    with pytest.raises(ConfigError, match=f"{MAX_PARAMETERS + 1} parameters"):
        load_rig(str(_rig_file(tmp_path, more, "more.toml")))
