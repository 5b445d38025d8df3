"""Issue 12, rows 7b, 13, 14 and 15: files from outside — recordings into ``kansei replay``,
config files into ``kansei serve``, corrupt entries of the space cache (in-process, and under
a starting ``kansei au``). Each is a one-line error (or a rebuild), never a traceback, and a
long recording is streamed, not loaded."""

from __future__ import annotations

import json
import logging
import os
import struct
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from attack.battery import attacks as attack

from streamer.errors import RecordingError
from streamer.meaning import cache
from streamer.meaning.space import build_space
from streamer.wire.recording import RecordingReader, read_recording


@pytest.mark.parametrize("name", sorted(attack.corrupt_recordings()))
def test_13_a_corrupt_recording_is_one_line_naming_the_line(name: str, tmp_path: Path) -> None:
    path = tmp_path / f"{name}.jsonl"
    path.write_text("\n".join(attack.corrupt_recordings()[name]) + "\n", encoding="utf-8")
    with pytest.raises(RecordingError) as info:
        read_recording(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    result = attack.run_cli(["replay", str(path), "--ws", "127.0.0.1:0", "--speed", "100"],
                            tmp_path, timeout=30)
    assert result["exit"] == 1 and not result["traceback"], result
    assert result["last_line"].startswith(f"kansei: error: {path}")


def test_13_a_bad_line_mid_replay_stops_it_after_the_good_lines(tmp_path: Path) -> None:
    lines = attack.corrupt_recordings()["analysis_not_object"]
    path = tmp_path / "late.jsonl"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with RecordingReader(path) as reader:
        items = reader.items()
        good = [next(items) for _ in range(3)]  # the header read at once; lines as reached
        assert [f.seq for f in good] == [0, 1, 2]  # type: ignore[union-attr]
        with pytest.raises(RecordingError, match=r":5: malformed recording: 'analysis'"):
            next(items)


def _recording(path: Path, frames: int) -> None:
    template = json.dumps(attack.frame_line(0, au=0.123456))
    with path.open("w", encoding="utf-8") as fh:
        fh.write(json.dumps(attack.header_line()) + "\n")
        for i in range(frames):
            fh.write(template.replace('"seq": 0', f'"seq": {i}', 1)
                     .replace('"t": 0.0', f'"t": {i / 60:.6f}', 1) + "\n")


def test_13_a_long_recording_is_streamed_not_loaded(tmp_path: Path) -> None:
    small, large = tmp_path / "small.jsonl", tmp_path / "large.jsonl"
    _recording(small, 100)
    _recording(large, 60_000)  # ~22 MB
    assert large.stat().st_size > 18 * 2**20
    args = ["--ws", "127.0.0.1:0", "--speed", "100000"]
    base = attack.run_cli(["replay", str(small), *args], tmp_path, timeout=60)
    big = attack.run_cli(["replay", str(large), *args], tmp_path, timeout=120)
    assert base["exit"] == 0 and big["exit"] == 0, (base, big)
    assert big["last_line"] == "kansei: replayed 60000 frames"
    if big["peak_mb"] is not None:
        # Loaded whole it took ~13x the file (a 72 MB file peaked at 922 MB); streamed, the
        # peak is the small file's.
        assert big["peak_mb"] - base["peak_mb"] < 25, (base, big)


def test_7_synthesis_out_of_range_in_the_config_file_is_one_line(tmp_path: Path) -> None:
    result = attack.toml_synthesis_huge(attack.Context(None, 1.0, tmp_path))  # type: ignore[arg-type]
    assert result["exit"] == 1 and not result["traceback"], result
    assert "k (expressiveness)" in result["last_line"]


def test_15_a_config_nested_3000_deep_is_one_line(tmp_path: Path) -> None:
    result = attack.toml_deep(attack.Context(None, 1.0, tmp_path))  # type: ignore[arg-type]
    assert result["exit"] == 1 and not result["traceback"], result
    assert result["last_line"].endswith("is nested deeper than 16 levels")


def test_15_an_oversized_config_file_is_refused_unread(tmp_path: Path) -> None:
    from streamer.errors import ConfigError
    from streamer.tomlfile import MAX_BYTES, read_toml

    big = tmp_path / "big.toml"
    big.write_text("# padding\n" * (MAX_BYTES // 10 + 1), encoding="utf-8")
    with pytest.raises(ConfigError, match="larger than"):
        read_toml(big, "config")


def _tiny() -> cache.BuiltSpace:
    space = build_space(np.array([[1, 1, 0], [1, 0, 1], [0, 0, 1]], float), ["a", "b", "c"],
                        ["x", "y", "z"])
    return cache.BuiltSpace(space, extras={"blob": np.arange(5, dtype=np.int64)})


def _meta(text: str) -> Callable[[Path], None]:
    def write(entry: Path) -> None:
        (entry / "meta.json").write_text(text, encoding="utf-8")
    return write


def _unknown_extra(entry: Path) -> None:
    meta = json.loads((entry / "meta.json").read_text(encoding="utf-8"))
    meta["extras"].append("ghost")
    (entry / "meta.json").write_text(json.dumps(meta), encoding="utf-8")


def _claims_745_gib(entry: Path) -> None:
    path = entry / "basis.npy"
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (100000000000,), }"
    blob = b"\x93NUMPY\x01\x00" + struct.pack("<H", 118) + header.ljust(117).encode() + b"\n"
    path.write_bytes(blob + path.read_bytes()[128:])


@pytest.mark.parametrize("corrupt", [
    _meta("null"), _meta("[]"), _meta("[" * 100_000 + "]" * 100_000), _meta('{"format": 1}'),
    _meta('{"format": 1, "arrays": {"m_data": {"shape": "x"}}}'), _meta("NaN"),
    _unknown_extra, _claims_745_gib,
], ids=["null", "list", "deep", "no_arrays", "bad_shape", "nan", "unknown_extra", "745_gib"])
def test_14_a_corrupt_cache_entry_is_rebuilt_with_a_warning(
        corrupt: Callable[[Path], None], tmp_path: Path,
        caplog: pytest.LogCaptureFixture) -> None:
    built = cache.load_or_build("t", {"n": 1}, _tiny, root=tmp_path)
    corrupt(built.path)
    with caplog.at_level(logging.WARNING, logger="streamer.meaning.cache"):
        again = cache.load_or_build("t", {"n": 1}, _tiny, root=tmp_path)
    assert again.built, "rebuilt, not loaded and not a traceback"
    assert any("rebuilding" in r.getMessage() for r in caplog.records)
    assert cache.load_or_build("t", {"n": 1}, _tiny, root=tmp_path).built is False


@pytest.mark.parametrize("corrupt", [_meta("null"), _claims_745_gib],
                         ids=["meta_null", "mapped_745_gib"])
def test_14_kansei_au_starting_on_a_corrupt_entry_warns_rebuilds_and_answers(
        corrupt: Callable[[Path], None], tiny_wordnet_dir: Path, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A real ``kansei au`` on a corrupt entry of the default model's space (built from the
    eight-synset test dictionary: real layout, a memory-mapped basis, a build of milliseconds)
    warns once, rebuilds, answers, and leaves a whole entry behind."""
    from streamer.meaning.default import load_default_space
    from streamer.meaning.wordnet import ENV_WORDNET_DIR

    env = {cache.ENV_CACHE_DIR: str(tmp_path / "cache"), ENV_WORDNET_DIR: str(tiny_wordnet_dir)}
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    entry = load_default_space(progress=False).path
    corrupt(entry)
    assert not cache.inspect_entry(entry).usable, "a corruption a load must notice"
    done = subprocess.run([sys.executable, "-m", "streamer", "au", "--json", "joy"],
                          capture_output=True, text=True, timeout=120, env=os.environ.copy())
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Traceback" not in done.stderr, done.stderr[-2000:]
    warnings = [line for line in done.stderr.splitlines() if "rebuilding the space" in line]
    assert len(warnings) == 1 and warnings[0].startswith("kansei: warning: "), \
        done.stderr[-2000:]
    answer = json.loads(done.stdout)
    assert answer["words"] == ["joy"] and answer["correlations"]["happiness"] > 0.5, answer
    assert cache.inspect_entry(entry).usable, "the rebuilt entry replaced the corrupt one"
