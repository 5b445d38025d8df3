"""tests/fixtures/timings.py: with KANSEI_TEST_TIMES set, each test's wall and CPU time (a
child's included, reaped or still running) is written, and the ranking reads it."""

from __future__ import annotations

import json
import os

import pytest
from conftest import ROOT
from fixtures.timings import rank

BURNING = """
import subprocess
import sys
import time

import pytest

BURN = "import time\\nend = time.process_time() + 0.4\\nwhile time.process_time() < end: pass"


def test_child_reaped():
    subprocess.run([sys.executable, "-c", BURN], check=True)


@pytest.fixture(scope="module")
def server():
    child = subprocess.Popen([sys.executable, "-c", BURN + "\\nprint(flush=True)\\ntime.sleep(60)"],
                             stdout=subprocess.PIPE)
    yield child
    child.kill()
    child.wait()


def test_child_still_running(server):
    server.stdout.readline()  # the module-scoped child has burnt its CPU, and lives on


def test_waits():
    time.sleep(0.5)


def test_fails():
    assert False
"""


@pytest.mark.skipif(os.name != "posix", reason="children's CPU is counted on POSIX only")
def test_each_test_gets_its_wall_and_cpu_with_its_childrens(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    out = pytester.path / "times.jsonl"
    pytester.makepyfile(test_burn=BURNING)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    monkeypatch.setenv("KANSEI_TEST_TIMES", str(out))
    result = pytester.runpytest_subprocess("-p", "fixtures.timings", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=3, failed=1)
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    spent = {line["test"].split("::")[1]: line for line in lines}
    assert {name: line["outcome"] for name, line in spent.items()} == {
        "test_child_reaped": "passed", "test_child_still_running": "passed",
        "test_waits": "passed", "test_fails": "failed"}
    assert spent["test_child_reaped"]["children"] >= 0.35
    assert spent["test_child_still_running"]["children"] >= 0.35  # alive, read from /proc
    waits = spent["test_waits"]
    assert waits["wall"] >= 0.5 and waits["cpu"] + waits["children"] < 0.3
    assert set(waits["phases"]) == {"setup", "call", "teardown"}
    report = rank(lines)
    assert report.startswith("4 tests:")
    hogs, waiters = report.split("waiters")
    assert "test_child_" in hogs.split("CPU hogs")[1].splitlines()[1]  # the biggest first
    assert all(name in waiters for name in spent)
