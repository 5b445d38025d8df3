"""The speller's index kept on disk (streamer/text/spelling_index.py): read back it reads
like the one built, a change of model or words builds anew, a file not ours is rebuilt."""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from streamer.meaning.term import Term
from streamer.pipeline import build_speller
from streamer.text import spelling_index
from streamer.text.rules import TextRules, rules_with
from streamer.text.spelling import Speller
from streamer.vocab import EMOTIONS

WORDS = [("happy", 900), ("terrified", 800), ("disgusting", 700), ("surprised", 600),
         ("hay", 500), ("the", 5000), ("day", 400), ("best", 300), ("ever", 200),
         ("tired", 150), ("sleepy", 100)]
KNOWN = {"happy", "terrified", "disgusting", "surprised", "hay", "day", "best", "tired",
         "sleepy", "ever"}
TYPOS = ["hapy", "happpy", "terified", "disgustng", "suprised", "tird", "slepy", "hay"]
RUNS = ["bestdayever", "sohappy", "happyday", "tiredsleepy"]


def readings(speller: Speller) -> list[object]:
    return ([speller.correct(t) for t in TYPOS] + [speller.segment(r) for r in RUNS]
            + [speller.prefers(w) for w, _ in WORDS] + [speller.is_real(w) for w in TYPOS]
            + [speller.candidates])


def test_a_speller_from_a_kept_index_reads_as_the_one_that_built_it(tmp_path: Path) -> None:
    built = Speller(KNOWN.__contains__, affect={"happy", "terrified"}, words=WORDS,
                    glue={"so"})
    spelling_index.write_index(tmp_path, "k", built.index())
    kept = spelling_index.read_index(tmp_path, "k")
    assert kept is not None

    def never(word: str) -> bool:
        raise AssertionError(f"the model was asked about {word!r}")

    again = Speller(never, affect={"happy", "terrified"}, index=kept)
    assert readings(again) == readings(built)
    assert built.correct("hapy") == "happy" and built.segment("bestdayever") is not None


class Model:
    """A model that knows a few words and counts the questions it is asked."""

    name = "counting"

    def __init__(self, digest: str | None, words: frozenset[str] = frozenset(KNOWN)) -> None:
        self.vocabulary_digest = digest
        self.words = words
        self.asked = 0

    def lemmatize(self, token: str) -> str | None:
        self.asked += 1
        return token if token in self.words else None

    def correlations(self, terms: Sequence[Term]) -> Mapping[str, float]:
        return dict.fromkeys(EMOTIONS, 0.0)

    def salience(self, correlations: Mapping[str, float]) -> float:
        return 0.0


@pytest.fixture(scope="module")
def rules() -> TextRules:
    return rules_with(())


def test_the_second_start_reads_the_index_instead_of_asking_the_model(
        tmp_path: Path, rules: TextRules) -> None:
    first = Model("v1")
    built = build_speller(first, rules, kept_in=tmp_path)
    assert first.asked > 10_000  # the whole frequency list
    assert len(list(tmp_path.glob("spelling-*.idx"))) == 1
    second = Model("v1")
    kept = build_speller(second, rules, kept_in=tmp_path)
    assert second.asked == 0
    assert readings(kept) == readings(built)


def test_another_model_or_other_words_build_a_new_index(tmp_path: Path,
                                                         rules: TextRules) -> None:
    build_speller(Model("v1"), rules, kept_in=tmp_path)
    other = Model("v2", frozenset({"happy"}))
    speller = build_speller(other, rules, kept_in=tmp_path)
    assert other.asked > 10_000 and speller.correct("terified") is None
    lexicon = tmp_path / "emotes.toml"
    lexicon.write_text('[kanseiPog]\nwords = ["flabbergasted"]\n', encoding="utf-8")
    with_emotes = Model("v1")
    build_speller(with_emotes, rules_with((lexicon,)), kept_in=tmp_path)
    assert with_emotes.asked > 10_000, "a user's lexicon changes the affect words"
    assert len(list(tmp_path.glob("spelling-*.idx"))) == 3


def test_a_model_without_a_digest_keeps_nothing(tmp_path: Path, rules: TextRules) -> None:
    build_speller(Model(None), rules, kept_in=tmp_path)
    assert list(tmp_path.iterdir()) == []


def _kept_file(folder: Path) -> Path:
    (path,) = folder.glob("spelling-*.idx")
    return path


def _sections(raw: bytes) -> tuple[dict[str, Any], dict[str, bytes]]:
    """The header and the sections of an index file, by name."""
    end = raw.index(b"\n")
    head = json.loads(raw[:end])
    sections, at = {}, end + 1
    for name in spelling_index._SECTIONS:
        sections[name] = raw[at:at + head["sizes"][name]]
        at += head["sizes"][name]
    return head, sections


def _joined(head: dict[str, Any], sections: dict[str, bytes]) -> bytes:
    head["sizes"] = {name: len(sections[name]) for name in spelling_index._SECTIONS}
    line = json.dumps(head, sort_keys=True, separators=(",", ":")).encode()
    line += b" " * (-(len(line) + 1) % 8) + b"\n"
    return line + b"".join(sections[name] for name in spelling_index._SECTIONS)


def _int32(values: list[int]) -> bytes:
    return np.array(values, dtype="<i4").tobytes()


@pytest.fixture(scope="module")
def kept_index(rules: TextRules, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, bytes]:
    """The name and bytes of the index file a first start keeps: built once for the damage
    cases, each of which then builds it again from its damaged copy."""
    folder = tmp_path_factory.mktemp("kept-index")
    build_speller(Model("v1"), rules, kept_in=folder)
    path = _kept_file(folder)
    return path.name, path.read_bytes()


@pytest.mark.parametrize("damage", [
    "truncated", "not ours", "a delete of a word outside the index", "another key",
    "a count of zero", "candidates outside the index", "starts out of order",
    "a word listed twice", "sizes that do not add up", "a text without its last newline",
    "too large", "nested too deep", "a header field more"])
def test_a_file_that_is_not_an_index_of_ours_is_built_again_and_replaced(
        tmp_path: Path, rules: TextRules, damage: str, caplog: pytest.LogCaptureFixture,
        monkeypatch: pytest.MonkeyPatch, kept_index: tuple[str, bytes]) -> None:
    name, raw = kept_index
    path = tmp_path / name
    path.write_bytes(raw)
    head, sections = _sections(raw)
    assert _joined(dict(head), dict(sections)) == raw, "the test's reading of the layout"
    words = sections["words"].decode().splitlines()
    if damage == "truncated":
        raw = raw[: len(raw) // 2]
    elif damage == "not ours":
        raw = b"\x80\x04 a pickle, perhaps"
    elif damage == "a delete of a word outside the index":
        items = np.frombuffer(sections["items"], dtype="<i4").copy()
        items[-1] = len(words)
        sections["items"] = items.tobytes()
    elif damage == "another key":
        head["key"] = "0" * 20
    elif damage == "a count of zero":
        sections["counts"] = bytes(8) + sections["counts"][8:]
    elif damage == "candidates outside the index":
        sections["candidates"] += _int32([-1])
    elif damage == "starts out of order":
        starts = np.frombuffer(sections["starts"], dtype="<i8").copy()
        starts[1], starts[2] = starts[2], starts[1] - 1
        sections["starts"] = starts.tobytes()
    elif damage == "a word listed twice":
        sections["words"] = "".join(f"{w}\n" for w in [words[1], *words[1:]]).encode()
    elif damage == "sizes that do not add up":
        raw += b"\0" * 8
    elif damage == "a text without its last newline":
        sections["unindexed"] = sections["unindexed"][:-1]
    elif damage == "too large":
        monkeypatch.setattr(spelling_index, "MAX_BYTES", len(raw) - 1)
    elif damage == "nested too deep":
        raw = b"[" * 100_000 + b"]" * 100_000 + b"\n"
    elif damage == "a header field more":
        head["words"] = {}
    if damage not in ("truncated", "not ours", "too large", "nested too deep",
                      "sizes that do not add up"):
        raw = _joined(head, sections)
    path.write_bytes(raw)
    model = Model("v1")
    with caplog.at_level(logging.WARNING, logger="streamer.text.spelling_index"):
        speller = build_speller(model, rules, kept_in=tmp_path)
    assert model.asked > 10_000, "built again"
    assert speller.correct("terified") == "terrified"
    assert "building it again" in caplog.text
    monkeypatch.setattr(spelling_index, "MAX_BYTES", 64 * 1024 * 1024)
    assert spelling_index.read_index(tmp_path, path.stem.removeprefix("spelling-")) is not None


def test_a_kept_index_holds_empty_words_and_deletes(tmp_path: Path) -> None:
    """A delete of every letter is the empty string, and a glue word may be one: each word is
    a line of its own, so an empty one is kept too."""
    built = Speller(KNOWN.__contains__, words=[*WORDS, ("ab", 50)], glue={"", "so"})
    assert "" in built.index().deletes
    spelling_index.write_index(tmp_path, "k", built.index())
    kept = spelling_index.read_index(tmp_path, "k")
    assert kept is not None and "" in kept.glue
    assert dict(kept.deletes) == built.index().deletes
    assert kept.words == built.index().words


def test_an_index_with_a_newline_in_a_word_is_not_kept(tmp_path: Path) -> None:
    speller = Speller(KNOWN.__contains__, words=WORDS, glue={"so\nthe"})
    spelling_index.write_index(tmp_path, "k", speller.index())
    assert list(tmp_path.iterdir()) == []


def test_the_oldest_index_files_beyond_the_kept_number_are_removed(tmp_path: Path) -> None:
    speller = Speller(KNOWN.__contains__, words=WORDS)
    for n in range(spelling_index.KEPT + 2):
        spelling_index.write_index(tmp_path, f"k{n}", speller.index())
        os.utime(spelling_index.index_path(tmp_path, f"k{n}"), (1000 + n, 1000 + n))
    (tmp_path / "spelling-format1.json").write_text("{}", encoding="utf-8")
    spelling_index.write_index(tmp_path, "newest", speller.index())
    left = sorted(p.name for p in tmp_path.iterdir())
    kept = [f"k{n}" for n in range(3, spelling_index.KEPT + 2)] + ["newest"]
    assert left == sorted(spelling_index.index_path(tmp_path, k).name for k in kept), (
        "the newest files and no file of format 1")


def test_a_folder_that_cannot_be_written_costs_only_the_build(
        tmp_path: Path, rules: TextRules) -> None:
    blocked = tmp_path / "file-not-folder"
    blocked.write_text("x", encoding="utf-8")
    speller = build_speller(Model("v1"), rules, kept_in=blocked / "cache")
    assert speller.correct("terified") == "terrified"
