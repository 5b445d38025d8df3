"""``kansei evaluate`` end to end on the real default model (built once per session)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import pytest

from streamer.cli import main
from streamer.meaning.model import EmotionModel
from streamer.vocab import EMOTIONS


def test_json_and_png(
    default_model: EmotionModel, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lexicon = tmp_path / "mini.tsv"
    lexicon.write_text("# tiny\ncheerful\tjoy\nterror\tfear\nfurious\tanger\nqwxzv\tsadness\n")
    png = tmp_path / "confusion.png"
    code = main(["evaluate", str(lexicon), "--json", "--confusion-png", str(png)])
    assert code == 0
    record = json.loads(capsys.readouterr().out)
    assert record["model"] == "default"
    assert record["n"] == 4 and record["n_scored"] == 3
    assert record["coverage"] == pytest.approx(0.75)
    assert set(record["over_all"]) == {"top1", "balanced_accuracy", "mean_rank", "recall"}
    assert set(record["over_all"]["recall"]) == set(EMOTIONS)
    assert record["over_all"]["top1"] == pytest.approx(record["over_scored"]["top1"] * 3 / 4)
    assert record["confusion"]["columns"][-1] == "unscored"
    assert record["confusion"]["counts"]["sadness"]["unscored"] == 1
    image = cv2.imread(str(png))
    assert image is not None and image.shape[0] > 100 and image.shape[1] > 300


def test_table_on_the_bundled_split(
    default_model: EmotionModel, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["evaluate", "bundled:dev", "--mode", "default"]) == 0
    out = capsys.readouterr().out
    assert "top-1 accuracy" in out and "balanced accuracy" in out
    for emotion in EMOTIONS:
        assert emotion in out


def test_bad_lexicon_is_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.tsv"
    bad.write_text("happy\tjoy\nno tab here\n")
    assert main(["evaluate", str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("kansei: error:") and "bad.tsv:2" in err
    assert main(["evaluate", "bundled:nope"]) == 1
    assert "unknown bundled lexicon" in capsys.readouterr().err


def test_default_model_on_another_dictionary(
    tiny_wordnet_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The default model is built from whatever dictionary --source names (here eight
    # hand-written synsets; the WordNet 3.0 roots are simply absent).
    monkeypatch.setenv("KANSEI_CACHE_DIR", str(tmp_path / "cache"))
    lexicon = tmp_path / "tiny.tsv"
    lexicon.write_text("joy\thappiness\nwonder\tsurprise\nnope\tfear\n")
    code = main(["evaluate", str(lexicon), "--json", "--source", str(tiny_wordnet_dir)])
    assert code == 0
    record = json.loads(capsys.readouterr().out)
    assert record["n"] == 3 and record["n_scored"] == 2
    assert record["confusion"]["counts"]["fear"]["unscored"] == 1
