"""`kansei train` rebuilds the shipped sentence reader byte for byte from the data in the
repository (GoEmotions train in tests/data/goemotions and the shipped chat lines)."""

from __future__ import annotations

import hashlib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from streamer.cli import main
from streamer.meaning.reader import READER_FILE
from streamer.meaning.train import Example, arrays_digest, train_arrays, write_arrays

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow  # fits a 2^18-feature regression twice: seconds
def test_the_same_examples_give_the_same_bytes(tmp_path: Path) -> None:
    examples = [Example("so scared of the dark", "fear"), Example("i love this", "happiness"),
                Example("what game is this", "neutral"), Example("go away", "anger")] * 3
    first, second = train_arrays(examples), train_arrays(examples)
    assert arrays_digest(first) == arrays_digest(second)
    write_arrays(tmp_path / "a.npz", first)
    write_arrays(tmp_path / "b.npz", second)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with np.load(tmp_path / "a.npz") as loaded:
        assert arrays_digest({k: loaded[k] for k in loaded.files}) == arrays_digest(first)


@pytest.mark.slow
def test_kansei_train_rebuilds_the_shipped_weights(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "reader.npz"
    assert main(["train", "--goemotions", str(ROOT / "tests" / "data" / "goemotions"),
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "GoEmotions dev" in printed and "macro-F1" in printed
    shipped = resources.files("streamer.meaning.data").joinpath(READER_FILE).read_bytes()
    assert hashlib.sha256(out.read_bytes()).hexdigest() == hashlib.sha256(shipped).hexdigest()
    assert "byte for byte: yes" in printed
