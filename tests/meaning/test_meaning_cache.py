"""The space cache: round trip, corruption and truncation -> warning + rebuild, force."""

from __future__ import annotations

import json
import logging
import zlib

import numpy as np
import pytest

from streamer.errors import SpaceCacheError
from streamer.meaning.cache import (
    ENV_CACHE_DIR,
    BuiltSpace,
    cache_key,
    cache_root,
    entry_path,
    load_or_build,
    load_space,
    read_rows,
)
from streamer.meaning.space import build_space

PARAMS = {"space": "test", "source": "/nowhere", "n": 1}


class CountingBuilder:
    def __init__(self) -> None:
        self.calls = 0

    def __call__(self) -> BuiltSpace:
        self.calls += 1
        space = build_space(
            np.array([[1, 1, 0], [1, 0, 1], [0, 0, 1]], float),
            ["héllo", "ice_cream", "x"],
            ["a", "b", "c"],
        )
        return BuiltSpace(space, extras={"blob": np.arange(5, dtype=np.int64)}, info={"k": 1})


def test_round_trip_and_reuse(tmp_path) -> None:
    builder = CountingBuilder()
    first = load_or_build("t", PARAMS, builder, root=tmp_path)
    assert first.built and builder.calls == 1
    second = load_or_build("t", PARAMS, builder, root=tmp_path)
    assert not second.built and builder.calls == 1
    assert second.space.headwords == ("héllo", "ice_cream", "x")
    assert second.space.basic_words == ("a", "b", "c")
    np.testing.assert_array_equal(second.space.basis, first.space.basis)
    np.testing.assert_array_equal(second.space.matrix.toarray(), first.space.matrix.toarray())
    np.testing.assert_array_equal(second.extras["blob"], np.arange(5))
    assert second.meta["info"] == {"k": 1}
    assert second.meta["params"] == PARAMS
    assert second.meta["build_seconds"] >= 0


def test_other_params_are_another_entry(tmp_path) -> None:
    builder = CountingBuilder()
    load_or_build("t", PARAMS, builder, root=tmp_path)
    load_or_build("t", {**PARAMS, "n": 2}, builder, root=tmp_path)
    assert builder.calls == 2
    assert cache_key(PARAMS) != cache_key({**PARAMS, "n": 2})


@pytest.mark.parametrize("mapped", [(), ("basis",)], ids=["read", "mapped"])
@pytest.mark.parametrize("damage", ["flip", "truncate", "meta", "delete"])
def test_damaged_entry_warns_and_rebuilds(tmp_path, caplog, damage, mapped) -> None:
    builder = CountingBuilder()
    path = load_or_build("t", PARAMS, builder, root=tmp_path).path
    basis = path / "basis.npy"
    if damage == "flip":
        raw = bytearray(basis.read_bytes())
        raw[-3] ^= 0xFF
        basis.write_bytes(bytes(raw))
    elif damage == "truncate":
        basis.write_bytes(basis.read_bytes()[:40])
    elif damage == "meta":
        (path / "meta.json").write_text("{not json", encoding="utf-8")
    else:
        basis.unlink()
    with pytest.raises(SpaceCacheError):
        load_space(path, mapped)
    with caplog.at_level(logging.WARNING, logger="streamer.meaning.cache"):
        again = load_or_build("t", PARAMS, builder, root=tmp_path, mapped=mapped)
    assert again.built and builder.calls == 2
    assert any("rebuilding" in r.getMessage() for r in caplog.records)
    assert not load_or_build("t", PARAMS, builder, root=tmp_path).built


def test_a_mapped_array_is_read_from_its_file(tmp_path) -> None:
    builder = CountingBuilder()
    path = load_or_build("t", PARAMS, builder, root=tmp_path).path
    read, _, _ = load_space(path)
    mapped, _, _ = load_space(path, ("basis",))
    assert isinstance(mapped.basis, np.memmap) and not isinstance(read.basis, np.memmap)
    np.testing.assert_array_equal(np.asarray(mapped.basis), read.basis)
    # in blocks from the file, whatever the block size; an array in memory the same way
    for rows in (1, 2, 5):
        np.testing.assert_array_equal(np.vstack(list(read_rows(mapped.basis, rows))), read.basis)
        np.testing.assert_array_equal(np.vstack(list(read_rows(read.basis, rows))), read.basis)
    assert not isinstance(mapped.matrix.data, np.memmap)


def test_directory_without_meta_is_rebuilt(tmp_path, caplog) -> None:
    builder = CountingBuilder()
    entry_path("t", PARAMS, tmp_path).mkdir(parents=True)
    with caplog.at_level(logging.WARNING, logger="streamer.meaning.cache"):
        loaded = load_or_build("t", PARAMS, builder, root=tmp_path)
    assert loaded.built and "incomplete" in caplog.text


def test_wrong_format_version_is_refused(tmp_path) -> None:
    path = load_or_build("t", PARAMS, CountingBuilder(), root=tmp_path).path
    meta = json.loads((path / "meta.json").read_text())
    meta["format"] = 999
    (path / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(SpaceCacheError, match="format"):
        load_space(path)


def test_force_rebuilds(tmp_path) -> None:
    builder = CountingBuilder()
    load_or_build("t", PARAMS, builder, root=tmp_path)
    assert load_or_build("t", PARAMS, builder, root=tmp_path, force=True).built
    assert builder.calls == 2
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_cache_root_honours_env(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv(ENV_CACHE_DIR, str(tmp_path / "c"))
    assert cache_root() == tmp_path / "c"
    monkeypatch.delenv(ENV_CACHE_DIR)
    assert "kansei-face" in str(cache_root())


def _rewrite(path, name: str, array: np.ndarray) -> None:
    """Replace one array of an entry and fix its checksum in meta.json: a crafted entry
    that every integrity check passes."""
    np.save(path / f"{name}.npy", array, allow_pickle=False)
    meta = json.loads((path / "meta.json").read_text(encoding="utf-8"))
    meta["arrays"][name]["crc32"] = zlib.crc32(np.ascontiguousarray(array).view(np.uint8).data)
    (path / "meta.json").write_text(json.dumps(meta), encoding="utf-8")


@pytest.mark.parametrize(("name", "craft", "message"), [
    ("m_indices", lambda a: np.where(np.arange(len(a)) == 0, 7, a).astype(a.dtype),
     "column index lies outside 0..2"),
    ("m_indices", lambda a: np.where(np.arange(len(a)) == 1, -1, a).astype(a.dtype),
     "column index lies outside"),
    ("m_indptr", lambda a: np.array([0, 3, 1, a[-1]], dtype=a.dtype), "never decrease"),
    ("m_indptr", lambda a: np.array([1, 2, 3, a[-1]], dtype=a.dtype), "start at 0"),
    ("m_data", lambda a: np.where(np.arange(len(a)) == 0, np.nan, a), "not finite"),
])
def test_a_crafted_entry_with_a_valid_checksum_is_rebuilt_not_a_traceback(
        tmp_path, caplog, name, craft, message) -> None:
    # issue 19, row 12: out-of-range indices with the checksum fixed were an IndexError
    builder = CountingBuilder()
    path = load_or_build("t", PARAMS, builder, root=tmp_path).path
    _rewrite(path, name, craft(np.load(path / f"{name}.npy")))
    with pytest.raises(SpaceCacheError, match=message):
        load_space(path)
    with caplog.at_level(logging.WARNING, logger="streamer.meaning.cache"):
        again = load_or_build("t", PARAMS, builder, root=tmp_path)
    assert again.built and builder.calls == 2
    warnings = [r.getMessage() for r in caplog.records]
    assert len(warnings) == 1 and message.split()[0] in warnings[0] \
        and "rebuilding the space" in warnings[0]
    for i in range(3):
        again.space.matrix.dense_row(i)


def test_the_callers_check_of_its_extras_makes_an_entry_corrupt(tmp_path, caplog) -> None:
    def check(space, extras) -> None:
        if int(extras["blob"].max()) >= space.matrix.shape[0] + 2:
            raise ValueError("blob indexes rows the space lacks")

    builder = CountingBuilder()
    path = load_or_build("t", PARAMS, builder, root=tmp_path, check=check).path
    _rewrite(path, "blob", np.arange(5, dtype=np.int64) * 100)
    with caplog.at_level(logging.WARNING, logger="streamer.meaning.cache"):
        again = load_or_build("t", PARAMS, builder, root=tmp_path, check=check)
    assert again.built and builder.calls == 2
    assert "extras unusable: blob indexes rows the space lacks; rebuilding" in caplog.text
    np.testing.assert_array_equal(again.extras["blob"], np.arange(5))


def test_what_the_check_makes_of_the_extras_comes_with_the_space(tmp_path) -> None:
    # the default model reads its items and steering once, in its check, not twice
    def check(space, extras) -> tuple[int, int]:
        return space.matrix.shape[0], int(extras["blob"].sum())

    builder = CountingBuilder()
    built = load_or_build("t", PARAMS, builder, root=tmp_path, check=check)
    loaded = load_or_build("t", PARAMS, builder, root=tmp_path, check=check)
    assert built.built and not loaded.built and builder.calls == 1
    assert built.checked == loaded.checked == (3, 10)
    assert load_or_build("t", PARAMS, builder, root=tmp_path).checked is None


def _default_extras(space, **changes) -> dict[str, np.ndarray]:
    extras = {
        "items": np.ones((6, space.rank)),
        "exceptions": np.frombuffer(json.dumps({"n": {"geese": ["goose"]}}).encode(), np.uint8),
        "steer_indices": np.array([0, 2], dtype=np.int64),
        "steer_targets": np.eye(6)[:2],
    }
    extras.update(changes)
    return extras


@pytest.mark.parametrize(("changes", "message"), [
    ({"steer_indices": np.array([0, 3], dtype=np.int64)}, "steered rows outside"),
    ({"steer_indices": np.array([-1, 2], dtype=np.int64)}, "steered rows outside"),
    ({"steer_indices": np.array([2, 0], dtype=np.int64)}, "sorted and distinct"),
    ({"steer_targets": np.full((2, 6), np.inf)}, "targets are not finite"),
    ({"items": np.ones((6, 1))}, "emotion items of shape"),
    ({"exceptions": np.frombuffer(b'{"n": {"geese": 5}}', np.uint8)}, "exception lists"),
    ({"exceptions": np.frombuffer(b'[1]', np.uint8)}, "exception lists"),
])
def test_the_default_models_extras_are_checked_against_its_space(changes, message) -> None:
    from streamer.meaning.default import _extras

    space = CountingBuilder()().space
    _extras(space, _default_extras(space))
    with pytest.raises(ValueError, match=message):
        _extras(space, _default_extras(space, **changes))


def test_an_entry_cached_by_another_process_during_the_build_is_kept(tmp_path) -> None:
    """Two builders of one entry at once (two test workers, two first `kansei serve`s): the
    second to finish keeps the first's entry, which the first may be reading, not replaces it."""
    other = CountingBuilder()
    meta_before: list[int] = []

    def racing_builder() -> BuiltSpace:
        # while this build runs, another process builds and caches the same entry
        other_path = load_or_build("t", PARAMS, other, root=tmp_path).path
        meta_before.append((other_path / "meta.json").stat().st_ino)
        return CountingBuilder()()

    loaded = load_or_build("t", PARAMS, racing_builder, root=tmp_path)
    assert other.calls == 1
    assert (loaded.path / "meta.json").stat().st_ino == meta_before[0]
    assert loaded.space.headwords == ("héllo", "ice_cream", "x")
