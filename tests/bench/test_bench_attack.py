"""The attack battery runs and reports its figures (their values are not asserted here: the
rows' tests in tests/attack assert the behaviour)."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import types
from pathlib import Path
from typing import Any

import pytest
from attack.battery import attacks as attack
from attack.battery.attacks import ATTACKS, report

from streamer.pipeline import Pipeline


def test_kansei_bench_attack_says_where_the_battery_is_now() -> None:
    from streamer.cli.bench_cmd import run
    from streamer.errors import ConfigError

    with pytest.raises(ConfigError, match=r"python3 -m tests\.attack\.battery"):
        run(argparse.Namespace(reports=["attack"], quick=True, seconds=None))


def test_the_battery_runs_as_a_module_of_the_checkout() -> None:
    root = Path(__file__).resolve().parents[2]
    result = subprocess.run([sys.executable, "-m", "tests.attack.battery", "--help"], cwd=root,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "python3 -m tests.attack.battery" in result.stdout, \
        result.stderr


def test_battery_smoke_run_reports_figures(pipeline: Pipeline) -> None:
    out = report(argparse.Namespace(quick=True, attacks=("0", "10", "15")))
    json.dumps(out)
    rows = out["attacks"]
    assert set(rows) == {"0 idle", "10 http_bad_paths", "15 toml_deep", "ctrl_c_after_battery"}
    for key in ("fps", "worst_fps", "rss_mb", "log_kb", "alive", "server_cpu"):
        assert key in rows["0 idle"], key
    assert "exit" in rows["15 toml_deep"]
    names = [a.name for a in ATTACKS]
    assert len(names) == len(set(names))
    assert {n.split()[0].rstrip("abcde") for n in names} >= {str(i) for i in range(16)}, \
        "every row of issue 12 is in the battery"
    assert out["memory_source"] is not None or "note" in out, "null figures say why"


def test_memory_and_cpu_come_from_proc_else_psutil_else_null(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Without /proc (macOS, Windows) psutil is asked, and without it the figures are None."""
    me = os.getpid()
    if attack.memory_source() == "/proc":
        assert attack._rss_mb(me) > 1 and attack._cpu_seconds(me) > 0  # type: ignore[operator]
    monkeypatch.setattr(attack, "_PROC", tmp_path / "no-proc")

    class Process:
        def __init__(self, pid: int) -> None:
            if pid != me:
                raise Error(pid)

        def memory_info(self) -> Any:
            return types.SimpleNamespace(rss=300 * 2**20)

        def cpu_times(self) -> Any:
            return types.SimpleNamespace(user=1.5, system=0.25)

    class Error(Exception):
        pass

    fake = types.SimpleNamespace(Process=Process, Error=Error)
    monkeypatch.setitem(sys.modules, "psutil", fake)
    assert attack.memory_source() == "psutil"
    assert (attack._rss_mb(me), attack._cpu_seconds(me)) == (300.0, 1.75)
    assert attack._rss_mb(me + 1) is None, "a process that is gone has no figure"
    monkeypatch.setitem(sys.modules, "psutil", None)  # not installed: import fails
    assert attack.memory_source() is None
    assert (attack._rss_mb(me), attack._cpu_seconds(me)) == (None, None)


def test_ctrl_c_reaches_a_child_the_portable_way(tmp_path: Path) -> None:
    """:func:`attack.interrupt` is SIGINT on Unix, Ctrl-Break to the child's own process
    group on Windows: either way Python in the child stops as on Ctrl-C."""
    ready = tmp_path / "ready"
    child = subprocess.Popen(
        [sys.executable, "-c", "import pathlib, signal, sys, time\n"
         "signal.signal(getattr(signal, 'SIGBREAK', signal.SIGINT), signal.default_int_handler)\n"
         f"pathlib.Path({str(ready)!r}).touch()\n"
         "try:\n    time.sleep(60)\nexcept KeyboardInterrupt:\n    sys.exit(7)\n"],
        creationflags=attack._NEW_GROUP)
    try:
        deadline = time.monotonic() + 30
        while not ready.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        attack.interrupt(child)
        assert child.wait(10) == 7, "the child got Ctrl-C, not a kill"
    finally:
        child.kill()
        child.wait()
    attack.interrupt(child)  # a child that has ended: nothing to do, no error
