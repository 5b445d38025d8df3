"""The adapter registry and the command line built from it."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from conftest import ROOT

from adapters.registry import for_command, specs
from streamer.cli import COMMANDS, build_parser, main
from streamer.engine.settings import CORE_SECTIONS


def test_every_adapter_declares_a_unique_name_section_and_flags() -> None:
    found = specs()
    assert {"ws", "stdin", "osc_in", "osc", "record", "preview"} <= {s.name for s in found}
    sections = [s.section.name for s in found] + [s.name for s in CORE_SECTIONS]
    assert len(sections) == len(set(sections))
    flags = [o.flag for sec in [*(s.section for s in found), *CORE_SECTIONS]
             for o in sec.options if o.flag]
    assert len(flags) == len(set(flags)), "two options share a flag"
    for spec in found:
        assert spec.section.primary is not None or spec.always, spec.name
        for option in spec.section.options:
            assert option.help and option.key.isidentifier(), (spec.name, option.key)


def test_serve_and_replay_take_their_flags_from_the_registry() -> None:
    serve = build_parser(["serve"])
    text = serve.parse_args(["serve", "--osc", "127.0.0.1:9001", "--preview"])
    assert text.opt__outputs__osc__target == "127.0.0.1:9001"
    assert text.opt__outputs__preview__listen == "127.0.0.1:8766"
    replay_names = {s.name for s in for_command("replay")}
    assert "stdin" not in replay_names and {"ws", "osc", "record"} <= replay_names


def test_bare_kansei_prints_where_to_start(capsys: object) -> None:
    assert main([]) == 0
    out = capsys.readouterr().out  # type: ignore[attr-defined]
    assert "kansei serve" in out and "http://127.0.0.1:8765/" in out


def test_listing_commands_loads_no_adapter_or_model() -> None:
    probe = ("import sys; from streamer.cli import build_parser; "
             "build_parser(['--help']); "
             "print(sorted(m for m in sys.modules if m.startswith(('adapters', 'scipy', 'cv2'))))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "[]"
    assert next(iter(COMMANDS)) == "serve"


def test_serve_imports_a_chat_services_reader_only_for_its_targets() -> None:
    # adapters._services keeps their addresses and secrets' names: 60 ms of every start
    readers = ("adapters._youtube", "adapters._eventsub", "adapters._streamerbot")
    probe = ("import sys; from streamer.cli import build_parser; "
             "build_parser(['serve', '--help']); from adapters.chat import ChatInput; "
             f"print(sorted(m for m in sys.modules if m in {readers!r}))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert out.strip() == "[]"


def test_status_lines_print_once_and_still_reach_log_capture(
        capsys: object, caplog: object) -> None:
    import logging

    from streamer.logs import status

    assert main(["au", "joy"]) == 0  # the command line installs its status handler
    capsys.readouterr()  # type: ignore[attr-defined]
    caplog.set_level(logging.INFO, logger="kansei.status")  # type: ignore[attr-defined]
    status("vts: driving %d parameters", 15)
    err = capsys.readouterr().err  # type: ignore[attr-defined]
    assert err.count("kansei: vts: driving 15 parameters") == 1
    assert "driving 15 parameters" in caplog.text  # type: ignore[attr-defined]


_HELP_PAGES = [[name] for name in COMMANDS] + [["space", "build"], ["space", "info"]]


@pytest.mark.parametrize("words", _HELP_PAGES, ids=" ".join)
def test_every_help_says_what_it_does_then_ends_with_examples(
        words: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main([*words, "--help"])
    out = capsys.readouterr().out
    head, examples_heading, examples = out.partition("\nexamples:\n")
    assert examples_heading, f"kansei {' '.join(words)} --help has no examples"
    lines = [line for line in examples.splitlines() if line.strip()]
    assert lines and all(line.startswith("  ") for line in lines)
    assert any(f"kansei {' '.join(words)}" in line for line in lines)
    description = head.split("\n\n")[1]  # after the usage block
    # Plain words first: the paper's terms, if any, come later in brackets.
    assert not re.search(r"eq\.|ε|G⁺|correlation", description.split(".")[0]), description


def test_serve_says_where_to_read_next_and_the_pages_exist() -> None:
    from streamer.cli.serve_cmd import NEXT_STEPS

    assert NEXT_STEPS.startswith("next: ") and "\n" not in NEXT_STEPS
    assert "kansei doctor" in NEXT_STEPS
    pages = re.findall(r"docs/\S+\.md", NEXT_STEPS)
    assert "docs/streaming/obs.md" in pages
    for page in pages:
        assert (ROOT / page).is_file(), page


def test_ctrl_c_outside_the_event_loop_is_exit_130_without_a_traceback(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """Where no stop handler is installed yet (loading the model, reading a file) Ctrl-C is
    a KeyboardInterrupt: ``main`` ends with the shell's 130, one line, no traceback."""
    from streamer.cli import au_cmd

    def interrupted(_args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(au_cmd, "run", interrupted)
    assert main(["au", "so happy"]) == 130
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "KeyboardInterrupt" not in captured.err
    assert captured.err.splitlines() == ["kansei: interrupted"], captured.err
    assert captured.out == ""
