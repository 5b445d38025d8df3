"""``kansei corrections list|undo|export``: the file export writes is one ``kansei evaluate``
reads."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from streamer.cli import main
from streamer.corrections.files import user_files
from streamer.meaning.sentences import read_sentences


@pytest.fixture
def kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path / "config"))
    files = user_files()
    files.add("twitch:#aki", "don't open that door", "fear", source="chat", user="mod")
    files.add("twitch:#aki", "DON'T open that door!", "surprise", source="ws")
    files.add("local", "rip the goldfish 😢", "sadness", source="control")
    files.add("local", "what game is this", "calm", source="control")
    return tmp_path


def test_list_shows_every_channel_or_one(kept: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["corrections", "list"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4 and out[0].startswith("local") and "twitch:#aki" in out[-1]
    assert main(["corrections", "list", "--channel", "twitch:#aki", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [(c["number"], c["label"], c["user"]) for c in listed] == [
        (1, "fear", "mod"), (2, "surprise", "")]


def test_undo_takes_back_the_newest_or_a_numbered_one(
        kept: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["corrections", "undo"]) == 0
    assert "took back correction 2 of local" in capsys.readouterr().out
    assert main(["corrections", "undo", "--channel", "twitch:#aki", "1"]) == 0
    assert [c.label for c in user_files().table("twitch:#aki").corrections] == ["surprise"]
    assert main(["corrections", "undo", "--channel", "twitch:#aki", "9"]) == 1
    assert "kansei: error: twitch:#aki has no correction 9" in capsys.readouterr().err


def test_export_writes_a_file_evaluate_reads(kept: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    target = kept / "mine.tsv"
    assert main(["corrections", "export", str(target)]) == 0
    assert "wrote 3 lines" in capsys.readouterr().out
    lines = read_sentences(target)
    # The newest correction of a line only; calm is the evaluation file's neutral.
    assert [(line.label, line.text) for line in lines] == [
        ("sadness", "rip the goldfish 😢"), ("neutral", "what game is this"),
        ("surprise", "DON'T open that door!")]
    assert main(["evaluate", str(target)]) == 0
    assert "top-1" in capsys.readouterr().out


def test_export_of_nothing_says_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path))
    assert main(["corrections", "export", "-"]) == 1
    assert "no corrections to export; see kansei corrections list" in capsys.readouterr().err
    assert main(["corrections", "list"]) == 0
    assert "no corrections kept" in capsys.readouterr().out


def test_serve_keeps_corrections_in_the_config_folder_and_none_in_paper_mode(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from streamer.cli.serve_cmd import corrections_for

    monkeypatch.setenv("KANSEI_CONFIG_DIR", str(tmp_path))
    files = corrections_for("default")
    assert files is not None and files.folder == tmp_path / "corrections"
    assert corrections_for("paper") is None
