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


def test_au_with_a_channel_reads_with_its_corrections_and_names_the_one_that_moved_it(
        kept: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = "please don't open the door"
    assert main(["au", "--json", line]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert "adjusted" not in plain["reader"] and "corrected" not in plain
    assert main(["au", "--json", "--channel", "twitch:#aki", line]) == 0
    record = json.loads(capsys.readouterr().out)
    # the newest correction of "don't open that door" (2: surprise) moved the reader
    assert record["reader"]["adjusted"]["label"] == "surprise"
    assert record["reader"]["adjusted"]["number"] == 2
    assert record["reader"]["model"]["surprise"] > plain["reader"]["model"]["surprise"]
    assert record["em"]["surprise"] > plain["em"]["surprise"] + 10  # percent
    assert main(["au", "--json", "--channel", "twitch:#other", line]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["em"] == plain["em"]
    assert "no corrections kept for twitch:#other" in captured.err
    batch = kept / "lines.txt"
    batch.write_text(f"{line}\nso happy to see you\n", encoding="utf-8")
    assert main(["au", "--batch", str(batch), "--channel", "twitch:#aki"]) == 0
    first, second = (json.loads(r) for r in capsys.readouterr().out.splitlines())
    assert first["reader"]["adjusted"]["number"] == 2 and "adjusted" not in second["reader"]
    assert main(["au", "--mode", "paper", "--channel", "local", "joy"]) != 0
    assert "--mode paper takes no corrections" in capsys.readouterr().err
