"""``[viewer] avatar`` (issue 25's name for the key): read from the config file through
streamer/options.py like every key, with ``--avatar`` as its flag; the old ``[ws] avatar``
is one line naming the new place."""

from __future__ import annotations

from pathlib import Path

import pytest

from adapters.registry import specs
from streamer.cli import build_parser
from streamer.engine.settings import load_settings
from streamer.errors import ConfigError


def _config(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "kansei.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_viewer_table_sets_the_model_relative_to_the_config_file(tmp_path: Path) -> None:
    config = _config(tmp_path, '[viewer]\navatar = "models/me.vrm"\navatar_rig = "vrm0"\n')
    settings = load_settings(config, None, specs())
    ws = settings.adapters["ws"]
    assert ws["avatar"] == tmp_path / "models" / "me.vrm"
    assert ws["avatar_rig"] == "vrm0"
    assert ws["listen"].port == 8765, "the [ws] keys keep their defaults beside it"


@pytest.mark.parametrize("key", ["avatar", "avatar_rig"])
def test_the_old_ws_key_names_the_new_one(tmp_path: Path, key: str) -> None:
    config = _config(tmp_path, f'[ws]\n{key} = "me.vrm"\n')
    with pytest.raises(ConfigError) as caught:
        load_settings(config, None, specs())
    message = str(caught.value)
    assert f"ws.{key} is now [viewer] {key}" in message and "\n" not in message


def test_the_flag_still_sets_it(tmp_path: Path) -> None:
    args = build_parser(["serve"]).parse_args(["serve", "--avatar", str(tmp_path / "me.vrm")])
    settings = load_settings(None, args, specs())
    assert settings.adapters["ws"]["avatar"] == tmp_path / "me.vrm"
