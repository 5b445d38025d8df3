"""The shared --k/--alpha/--removal/--epsilon flags."""

from __future__ import annotations

import argparse

import pytest

from streamer.errors import ConfigError
from streamer.expression.params import add_synthesis_flags, params_from_args
from streamer.expression.synthesis import SynthesisParams


def _parse(*argv: str) -> SynthesisParams:
    parser = argparse.ArgumentParser()
    add_synthesis_flags(parser)
    return params_from_args(parser.parse_args(list(argv)))


def test_defaults_are_the_papers() -> None:
    assert _parse() == SynthesisParams(k=10.0, alpha=18.0, removal="mean", epsilon=None)


def test_flags_set_params() -> None:
    assert _parse("--k", "14", "--alpha", "16") == SynthesisParams(k=14, alpha=16)
    assert _parse("--removal", "none").removal == "none"
    assert _parse("--removal", "fixed", "--epsilon", "12.5") == SynthesisParams(
        removal="fixed", epsilon=12.5
    )
    # --epsilon alone implies the fixed rule
    assert _parse("--epsilon", "20") == SynthesisParams(removal="fixed", epsilon=20)


def test_nonsense_is_a_config_error() -> None:
    for argv in (
        ["--k", "0"],
        ["--k", "nan"],
        ["--alpha", "1"],
        ["--removal", "fixed"],
        ["--removal", "mean", "--epsilon", "10"],
        ["--epsilon", "250"],
    ):
        with pytest.raises(ConfigError):
            _parse(*argv)


def test_unknown_rule_is_an_argparse_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        _parse("--removal", "median")
    assert "invalid choice" in capsys.readouterr().err
