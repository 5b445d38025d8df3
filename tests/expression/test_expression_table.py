"""The T table (EMFACS prototypes as data) and its validation."""

from __future__ import annotations

from pathlib import Path

import pytest

from streamer.errors import ConfigError
from streamer.expression.table import DEFAULT_TABLE_PATH, default_table, load_table
from streamer.vocab import AU_NAMES, EMOTIONS

#: EMFACS prototypes restated in METHOD.md: weight 1.0, except 5B at intensity B = 0.4.
PROTOTYPES = {
    "happiness": {"AU06": 1.0, "AU12": 1.0},
    "sadness": {"AU01": 1.0, "AU04": 1.0, "AU15": 1.0},
    "surprise": {"AU01": 1.0, "AU02": 1.0, "AU05": 0.4, "AU26": 1.0},
    "fear": {a: 1.0 for a in ("AU01", "AU02", "AU04", "AU05", "AU07", "AU20", "AU26")},
    "anger": {"AU04": 1.0, "AU05": 1.0, "AU07": 1.0, "AU23": 1.0},
    "disgust": {"AU09": 1.0, "AU15": 1.0, "AU16": 1.0},
}
#: Secondary AUs from the EMFACS variants, at half weight.
VARIANTS = {
    "happiness": {"AU25"},
    "surprise": {"AU25"},
    "fear": {"AU25"},
    "anger": {"AU10", "AU17"},
    "disgust": {"AU10", "AU17"},
    "sadness": {"AU17"},
}


def test_shipped_table_is_the_emfacs_prototypes_plus_variants() -> None:
    table = default_table()
    assert table.matrix.shape == (len(AU_NAMES), len(EMOTIONS))
    for emotion in EMOTIONS:
        expected = dict(PROTOTYPES[emotion]) | dict.fromkeys(VARIANTS[emotion], 0.5)
        assert table.column(emotion) == expected, emotion
    assert "EMFACS" in table.source and "Friesen" in table.source
    assert table.au_labels["AU12"] == "lip corner puller"
    # blink and dimpler drive no emotion
    assert all(table.cell("AU45", e) == 0 for e in EMOTIONS)
    assert all(table.cell("AU14", e) == 0 for e in EMOTIONS)
    assert not table.matrix.flags.writeable


def test_every_cell_of_the_file_carries_a_reason() -> None:
    # every non-zero cell in the data file has a comment naming its source combination
    for line in DEFAULT_TABLE_PATH.read_text(encoding="utf-8").splitlines():
        key = line.split("=")[0].strip()
        if key in EMOTIONS:
            assert "#" in line, f"undocumented cell: {line!r}"


def _write(tmp_path: Path, body: str, rows: bool = True) -> Path:
    path = tmp_path / "t.toml"
    filler = "".join(f'\n[{au}]\nname = "x"\n' for au in AU_NAMES if au != "AU01") if rows else ""
    path.write_text(body + filler, encoding="utf-8")
    return path


def test_valid_custom_table_loads(tmp_path: Path) -> None:
    table = load_table(_write(tmp_path, 'source = "me"\n[AU01]\nname = "brow"\nfear = 2\n'))
    assert table.cell("AU01", "fear") == 2.0
    assert table.column("fear") == {"AU01": 2.0}


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('source = "me"\n[AU01]\nname = "b"\nfear = -0.5\n', "finite and >= 0"),
        ('source = "me"\n[AU01]\nname = "b"\njoy = 1\n', "unknown emotion 'joy'"),
        ('source = "me"\n[AU01]\nname = "b"\nfear = "high"\n', "is not a number"),
        ('source = "me"\n[AU01]\nname = "b"\nfear = true\n', "is not a number"),
        ('source = "me"\n[AU01]\nname = "b"\nfear = nan\n', "finite"),
        ('source = "me"\n[AU01]\nname = "b"\n[AU99]\nname = "x"\n', "unknown Action Unit 'AU99'"),
        ('[AU01]\nname = "b"\n', "missing 'source'"),
        ('source = "me"\n[AU01]\nfear = 1\n', "needs a name"),
        ('source = "me"\n[AU01\n', "not valid TOML"),
    ],
)
def test_bad_tables_are_refused(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_table(_write(tmp_path, body))


def test_missing_rows_and_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no row for AU02"):
        load_table(_write(tmp_path, 'source = "me"\n[AU01]\nname = "b"\n', rows=False))
    with pytest.raises(ConfigError, match="cannot read AU table"):
        load_table(tmp_path / "absent.toml")
    latin1 = tmp_path / "latin1.toml"
    latin1.write_bytes('source = "café"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match=r"AU table .* is not UTF-8"):
        load_table(latin1)
