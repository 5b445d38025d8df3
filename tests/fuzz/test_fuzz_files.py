"""User files: config, rig mapping and lexicon files of any content are a value or a one-line
ConfigError / LexiconError — never a traceback.

TOML documents are generated as text of random bytes, and as tables of the keys each file
has (and typos of them) holding values of every TOML type: strings, booleans, huge and tiny
numbers, ``nan`` and ``inf``, dates, arrays and nested tables. A rig that loads is evaluated
on frames at the edges, and every value must lie in its parameter's range.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import re
from pathlib import Path
from typing import Any

import pytest
from fuzzkit import bounded_memory, examples, one_in
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from adapters.registry import specs
from streamer.animation import AnimationConfig
from streamer.contract.frame import Frame
from streamer.engine.settings import CORE_SECTIONS, load_settings
from streamer.errors import ConfigError, LexiconError
from streamer.meaning.lexicon import parse_lexicon
from streamer.rigs.mapping import BUILTIN_RIGS, known_sources, load_rig
from streamer.text.entries import read_entries
from streamer.tomlfile import read_toml
from streamer.vocab import AU_NAMES, EMOTIONS, GAZE_AXES, HEAD_AXES, VISEMES

pytestmark = pytest.mark.fuzz

_ONE_PATH = settings(suppress_health_check=[HealthCheck.function_scoped_fixture,
                                            HealthCheck.too_slow,
                                            HealthCheck.data_too_large])

# -- TOML text from values ---------------------------------------------------------------------
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _string(text: str) -> str:
    """A TOML basic string: printable ASCII as is, everything else escaped."""
    return '"' + "".join(c if " " <= c <= "~" and c not in '"\\' else f"\\U{ord(c):08x}"
                         for c in text) + '"'


def _key(key: str) -> str:
    return key if _BARE.match(key) else _string(key)


def _value(value: Any) -> str:
    """A TOML value, inline (tables as ``{...}``, which TOML allows anywhere)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, datetime.date | datetime.time):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def _document(table: dict[str, Any]) -> str:
    """TOML text of ``table``: one ``key = value`` line per top-level key."""
    return "".join(f"{_key(k)} = {_value(v)}\n" for k, v in table.items())


#: Numbers at the edges (TOML has no integers beyond 64 bits: tomllib raises for them).
NUMBERS = st.sampled_from([0, 1, -1, 0.5, 1e308, -1e308, 5e-324, 2**63 - 1, -2**63,
                           math.inf, -math.inf, math.nan, 1e6, 1e-9, 240, 241, 10_000])
toml_scalars = (st.booleans() | st.integers(-2**63, 2**63 - 1) | st.floats() | NUMBERS
                | st.text(max_size=12) | st.dates() | st.times())


def toml_values(keys: st.SearchStrategy[str]) -> st.SearchStrategy[Any]:
    return st.recursive(
        toml_scalars,
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4),
        max_leaves=10)


def _typo(key: str) -> st.SearchStrategy[str]:
    return st.sampled_from([key, key, key, key + "s", key[:-1], key.upper()])


# -- tomlfile: any bytes ---------------------------------------------------------------------
@_ONE_PATH
@given(st.binary(max_size=400) | st.text(max_size=400).map(
    lambda s: s.encode("utf-8", "surrogatepass")))
@example(b"a = " + b"[" * 5000)  # tomllib recurses per level: RecursionError
@example(b"\xff\xfe a = 1")  # not UTF-8: tomllib's own UnicodeDecodeError
@example(b"a = 99999999999999999999")  # past 64 bits
def test_toml_bytes(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "f.toml"
    path.write_bytes(data)
    with bounded_memory(len(data)):
        try:
            table = read_toml(path, "config")
        except ConfigError as exc:
            assert "\n" not in str(exc)
        else:
            assert isinstance(table, dict)


# -- config ----------------------------------------------------------------------------------
_SPECS = specs()
#: Every table of the config file and its keys, from the sections themselves.
CONFIG_KEYS: dict[str, list[str]] = {
    section.name: [o.key for o in section.options]
    for section in [*CORE_SECTIONS, *(spec.section for spec in _SPECS)]}
CONFIG_KEYS["animation"] = [f.name for f in dataclasses.fields(AnimationConfig)]
#: Values a user would write (so checks past the type test are reached), beside any value.
PLAUSIBLE = st.sampled_from(["127.0.0.1:0", "localhost:9000", "0.0.0.0:1", "[::1]:0", "vrm0",
                             "arkit", "x.toml", "#kansei", "default", "anime", "auto",
                             "thread", "mean", "none", "broadcast", "ws://127.0.0.1:1", "",
                             " ", "a" * 300, ["#a", "#b"], [384, 384], [16, 10_000]])


@st.composite
def config_tables(draw: st.DrawFn) -> dict[str, Any]:
    table: dict[str, Any] = {}
    for section in draw(st.lists(st.sampled_from(sorted(CONFIG_KEYS)), min_size=1,
                                 max_size=3, unique=True)):
        keys = CONFIG_KEYS[section] or ["x"]
        key = st.sampled_from(keys).flatmap(_typo)
        body: Any = draw(st.dictionaries(key, PLAUSIBLE | NUMBERS | toml_values(key),
                                         max_size=4))
        if draw(one_in(8)):
            body = draw(PLAUSIBLE | toml_scalars)  # a bare value where the table goes
        if not section:
            table.update(body if isinstance(body, dict) else {"mode": body})
            continue
        node = table
        *parents, last = section.split(".")
        for part in parents:
            child = node.setdefault(part, {})
            node = child if isinstance(child, dict) else {}
        node[last] = body
    return table




def _check_config(path: Path) -> None:
    try:
        load_settings(path, None, _SPECS, "serve")
    except ConfigError as exc:
        assert "\n" not in str(exc).strip()


@settings(_ONE_PATH, max_examples=examples(0.5))
@given(config_tables())
@example({"fps": math.nan, "inputs": {"rate": 1e308, "burst": 2**63 - 1}})
def test_config_files(tmp_path: Path, table: dict[str, Any]) -> None:
    path = tmp_path / "kansei.toml"
    path.write_text(_document(table), encoding="utf-8")
    _check_config(path)


# -- rigs ------------------------------------------------------------------------------------
SOURCES = list(known_sources())
PARAMETER_KEYS = ["range", "rest", "inputs", "curve", "kind", "type", "threshold", "custom",
                  "comment"]


@st.composite
def parameters(draw: st.DrawFn) -> dict[str, Any]:
    entry: dict[str, Any] = {}
    if draw(st.booleans()):
        low = draw(st.floats(-1e6, 1e6) | NUMBERS)
        entry["range"] = [low, draw(st.floats(-1e6, 1e6) | NUMBERS)]
    if draw(st.booleans()):
        entry["rest"] = draw(st.floats(-2, 2) | NUMBERS)
    inputs = st.dictionaries(st.sampled_from([*SOURCES, "Happiness", "AU99", "head.x"])
                             | st.text(max_size=6),
                             st.floats(-10, 10) | NUMBERS, max_size=4)
    entry["inputs"] = draw(inputs)
    for key, values in (("curve", ["linear", "ease-in", "ease-out", "smooth", "cubic"]),
                        ("kind", ["sum", "dominant", "max"]),
                        ("type", ["float", "int", "bool", "str"])):
        if draw(one_in(3)):
            entry[key] = draw(st.sampled_from(values))
    if draw(one_in(4)):
        entry["threshold"] = draw(NUMBERS)
    if draw(one_in(4)):  # any key, any value
        entry[draw(st.sampled_from(PARAMETER_KEYS).flatmap(_typo))] = draw(
            toml_values(st.sampled_from(PARAMETER_KEYS)))
    return entry


@st.composite
def rig_tables(draw: st.DrawFn) -> dict[str, Any]:
    head: dict[str, Any] = {}
    if draw(st.booleans()):
        head["name"] = draw(st.text(max_size=70))
    if draw(one_in(3)):
        head["extends"] = draw(st.sampled_from(BUILTIN_RIGS))  # never a path: no file reads
        if draw(st.booleans()):
            head["remove"] = draw(st.lists(st.sampled_from(["Joy", "MouthSmile", "jawOpen",
                                                            "A", "nothing"]), max_size=2))
    if draw(one_in(4)):
        head["dominant_threshold"] = draw(NUMBERS)
    names = st.text(min_size=1, max_size=12) | st.sampled_from(["Joy", "MouthSmile"])
    table: dict[str, Any] = {"rig": head,
                             "parameters": draw(st.dictionaries(names, parameters(),
                                                                max_size=4))}
    if draw(one_in(3)):
        table["hotkeys"] = draw(st.dictionaries(st.sampled_from([*EMOTIONS, "joy", "glee"])
                                                | st.text(max_size=6),
                                                st.text(max_size=10), max_size=2))
    if draw(one_in(6)):
        table[draw(st.sampled_from(["rig", "parameters", "hotkeys"]).flatmap(_typo))] = \
            draw(toml_scalars)
    return table


def _edge_frames() -> list[Frame]:
    def frame(unit: float, degrees: float) -> Frame:
        return Frame(0, 0.0, dict.fromkeys(AU_NAMES, unit), dict.fromkeys(EMOTIONS, unit), 0,
                     dict.fromkeys(HEAD_AXES, degrees), dict.fromkeys(GAZE_AXES, degrees),
                     dict.fromkeys(VISEMES, unit))
    return [frame(0.0, 0.0), frame(1.0, 180.0), frame(1.0, -180.0), frame(0.5, 30.0)]


def _check_rig(path: Path) -> None:
    try:
        rig = load_rig(path)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    for frame in _edge_frames():
        values = rig.evaluate(frame)
        for p in rig.parameters:
            value = values[p.name]
            assert math.isfinite(value), (p, value)
            assert p.minimum <= value <= p.maximum or p.kind == "dominant", (p, value)
    rig.rest()
    rig.dominant(_edge_frames()[1])


@settings(_ONE_PATH, max_examples=examples(0.5))
@given(rig_tables())
# Found (with the lexicon's case): a hotkeys key holding a line break, as is in the message.
@example({"parameters": {"Joy": {"inputs": {"happiness": 1.0}}}, "hotkeys": {"a\nb": "x"}})
def test_rig_files(tmp_path: Path, table: dict[str, Any]) -> None:
    path = tmp_path / "my-rig.toml"
    path.write_text(_document(table), encoding="utf-8")
    _check_rig(path)


# -- lexicons --------------------------------------------------------------------------------
ENTRY_KEYS = ["words", "weight", "source"]


@st.composite
def chat_lexicons(draw: st.DrawFn) -> dict[str, Any]:
    keys = st.text(max_size=12) | st.sampled_from(["KEKW", "lol", "so happy", "a b c d e f"])
    entry = st.fixed_dictionaries(
        {"words": st.lists(st.text(max_size=8), max_size=3)},
        optional={"weight": st.floats() | NUMBERS, "source": st.text(max_size=8)}) \
        | st.dictionaries(st.sampled_from(ENTRY_KEYS).flatmap(_typo),
                          toml_values(st.sampled_from(ENTRY_KEYS)), max_size=3)
    return draw(st.dictionaries(keys, entry | toml_scalars, max_size=5))


@settings(_ONE_PATH, max_examples=examples(0.5))
@given(chat_lexicons())
# Found: a key holding a line break went into the message as is (a two-line error).
@example({"\n0": {}})
def test_chat_lexicon_files(tmp_path: Path, table: dict[str, Any]) -> None:
    path = tmp_path / "emotes.toml"
    path.write_text(_document(table), encoding="utf-8")
    try:
        entries = read_entries([path])
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    for slang in [*entries.tokens.values(), *entries.phrases.values()]:
        assert math.isfinite(slang.weight) and slang.weight >= 0.0


@given(st.lists(st.tuples(st.text(max_size=10), st.sampled_from(["\t", "\t\t", " ", ""]),
                          st.sampled_from([*EMOTIONS, "joy", "Joy ", "glee", ""])
                          | st.text(max_size=6)).map("".join)
                | st.sampled_from(["# comment", "", "\ufeffword\thappiness"]), max_size=8)
       .map("\n".join))
def test_evaluation_lexicon_text(text: str) -> None:
    try:
        lexicon = parse_lexicon(text, "fuzz.tsv")
    except LexiconError as exc:
        assert "\n" not in str(exc).replace("\\n", "")
        return
    assert lexicon.entries
    assert all(e.word and e.emotion in EMOTIONS for e in lexicon.entries)
