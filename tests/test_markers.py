"""The markers are found from what a test uses, and a test that launches Chromium or a peer
program without its marker fails (tests/fixtures/markers.py)."""

from __future__ import annotations

import itertools
import os
import stat
from pathlib import Path
from typing import cast

import pytest
from conftest import ROOT
from fixtures import markers

#: What the inner pytest runs load: the plugin they check, and none of the environment's other
#: plugins, which these runs never use: Hypothesis's imports all of Hypothesis for its
#: terminal summary, and pytest-benchmark loads in every worker (an inner run of two tests on
#: four workers took 3.8 s of CPU with both, 2.2 s without).
INNER = ("-p", "fixtures.markers", "-p", "no:cacheprovider", "-p", "no:hypothesispytest",
         "-p", "no:benchmark")

PEER_MODULE = '''
import shutil
import subprocess

OSCDUMP = shutil.which("oscdump") or "/usr/bin/oscdump"


def _listen(port):
    return subprocess.Popen([OSCDUMP, "-L", str(port)])


def helper_without_peers():
    return 1


def test_uses_the_peer_through_a_helper():
    _listen(0)


def test_uses_nothing():
    assert helper_without_peers() == 1


def test_names_ffprobe_inline():
    subprocess.run(["/usr/bin/ffprobe", "-version"])
'''

BROWSER_MODULE = '''
from playwright.sync_api import sync_playwright


def page():
    return sync_playwright()


def test_drives_a_browser():
    page()


def test_does_not():
    pass


def browser():
    from playwright import sync_api

    return sync_api.sync_playwright()


def test_uses_a_fixture_that_imports_playwright_in_its_body(browser):
    pass
'''


def test_peer_and_browser_uses_are_found_per_test(tmp_path: Path) -> None:
    (tmp_path / "peers_mod.py").write_text(PEER_MODULE, encoding="utf-8")
    (tmp_path / "browser_mod.py").write_text(BROWSER_MODULE, encoding="utf-8")
    (tmp_path / "importer.py").write_text(
        "from peers_mod import _listen\n\n\ndef test_imports_the_helper():\n    _listen(1)\n",
        encoding="utf-8")
    peers = markers._Module(tmp_path / "peers_mod.py")
    assert peers.uses("test_uses_the_peer_through_a_helper") == {"peers"}
    assert peers.uses("test_names_ffprobe_inline") == {"peers"}
    assert peers.uses("test_uses_nothing") == frozenset()
    browser = markers._Module(tmp_path / "browser_mod.py")
    assert browser.uses("test_drives_a_browser") == {"browser"}
    assert browser.uses("test_does_not") == frozenset()
    assert browser.uses("browser") == {"browser"}  # playwright imported inside the function
    assert markers._Module(tmp_path / "importer.py").uses("test_imports_the_helper") == {"peers"}


def test_the_controllers_scan_is_what_a_worker_finds_and_a_changed_file_is_scanned_again(
        tmp_path: Path) -> None:
    """Under xdist the controller scans the files once (``scan_ahead``); a worker reads its
    answers for the files unchanged since (``read_scan``) and scans the others itself."""
    (tmp_path / "peers_mod.py").write_text(PEER_MODULE)
    module = tmp_path / "test_importer.py"
    module.write_text("from peers_mod import _listen\n\n\ndef test_imports_the_helper():\n"
                      "    _listen(1)\n\n\ndef test_plain():\n    pass\n")
    shared = tmp_path / "shared"
    shared.mkdir()
    markers.scan_ahead(shared, [module])
    read = markers.read_scan(shared)
    assert read[str(module)]["test_imports_the_helper"] == {"peers"}
    assert read[str(module)]["test_plain"] == frozenset()
    scanned = markers._Module(module)
    assert read[str(module)] == {name: scanned.uses(name)
                                 for name in [*scanned.defs, *scanned.imported]}
    assert read[str(module)]["_listen"] == {"peers"}  # imported from the peer module
    module.write_text(module.read_text() + "\n# changed\n")
    assert str(module) not in markers.read_scan(shared)
    assert markers.read_scan(tmp_path / "nowhere") == {}


def test_the_suites_browser_and_peer_fixtures_and_tests_are_found() -> None:
    found = {
        ("viewer/test_viewer_browser.py", "viewer"): {"browser"},  # a fixture
        ("viewer/test_viewer_browser.py", "Server"): set(),
        ("viewer/test_viewer_cjk.py", "browser"): {"browser"},  # imports playwright in its body
        ("chat/test_chat_serve.py", "ngircd"): {"peers"},  # a fixture imported from chatpeers
        ("adapters/test_adapters_vmc.py", "test_vmcp_marionette_parses_our_stream"): {"peers"},
        ("adapters/test_adapters_vmc.py", "test_golden_datagram_of_a_small_frame"): set(),
        ("face/test_face_mjpeg.py", "test_ffprobe_reads_the_stream"): {"peers"},
    }
    for (module, name), kinds in found.items():
        assert markers._Module(ROOT / "tests" / module).uses(name) == kinds, (module, name)


FAKE_PEER_TEST = """
import subprocess

import pytest


def test_launches_a_peer_unmarked():
    subprocess.run([{peer!r}], check=True)


@pytest.mark.peers
def test_launches_a_peer_marked():
    subprocess.run([{peer!r}], check=True)
"""


def test_a_test_that_launches_a_peer_unmarked_fails(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    peer = pytester.path / "bin" / "oscdump"
    peer.parent.mkdir()
    peer.write_text("#!/bin/sh\nexit 0\n", encoding="utf-8")
    peer.chmod(peer.stat().st_mode | stat.S_IXUSR)
    pytester.makepyfile(FAKE_PEER_TEST.format(peer=str(peer)))
    pytester.makeini("[pytest]\nmarkers =\n    peers: x\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    result = pytester.runpytest_subprocess(*INNER)
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*launches peers programs but is not marked peers*"])


NOTE = """
import os
import time
from pathlib import Path

import pytest

LOG = Path({log!r})


def _note(name):
    start = time.monotonic()
    time.sleep({sleep})
    with LOG.open("a") as fh:
        nice = os.getpriority(os.PRIO_PROCESS, 0)
        fh.write(f"{{name}} {{start}} {{time.monotonic()}} {{nice}}\\n")

"""


def _noting(log: Path, sleep: float | str, tests: str) -> str:
    """A test file whose tests call ``_note(name)``: it sleeps ``sleep`` seconds (a number, or
    an expression of ``name``) and appends the name and its span to ``log``."""
    return NOTE.format(log=str(log), sleep=sleep) + tests


ALONE_TESTS = """
@pytest.mark.timing
def test_timed():
    _note("timed")


@pytest.mark.parametrize("n", range(6))
def test_other(n):
    _note(f"other{n}")


@pytest.mark.browser
@pytest.mark.parametrize("n", range(2))
def test_browser(n):
    _note(f"browser{n}")
"""


def _spans(log: Path) -> dict[str, tuple[float, float]]:
    return {name: (float(a), float(b)) for name, a, b, _ in
            (line.split() for line in log.read_text().splitlines())}


def _nice(log: Path) -> dict[str, int]:
    return {name: int(nice) for name, _, _, nice in
            (line.split() for line in log.read_text().splitlines())}


def _overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] < b[1] and b[0] < a[1]


def _most_at_once(spans: list[tuple[float, float]], within: tuple[float, float]) -> int:
    """The most of ``spans`` running at one moment inside ``within``."""
    inside = [(max(a, within[0]), min(b, within[1])) for a, b in spans if _overlap((a, b), within)]
    edges = sorted([(a, 1) for a, _ in inside] + [(b, -1) for _, b in inside])
    most = running = 0
    for _, step in edges:
        running += step
        most = max(most, running)
    return most


def test_a_timing_test_has_a_core_to_itself_under_xdist(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    """Beside a timing test, at most BESIDE_SLOTS other tests run at a time (a browser's
    too), niced; the last worker waits."""
    log = pytester.path / "spans.txt"
    pytester.makepyfile(_noting(log, '2.0 if name == "timed" else 0.3', ALONE_TESTS))
    pytester.makeini("[pytest]\nmarkers =\n    timing: x\n    browser: x\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    result = pytester.runpytest_subprocess(*INNER, "-n", str(markers.BESIDE_SLOTS + 2))
    result.assert_outcomes(passed=9)
    spans = _spans(log)
    timed = spans.pop("timed")
    assert len(spans) == 8
    others = list(spans.values())
    assert any(_overlap(o, timed) for o in others), f"the other core idled: {timed} {spans}"
    assert 1 <= _most_at_once(others, timed) <= markers.BESIDE_SLOTS, (timed, spans)
    nice = _nice(log)
    # niced from their start: the tests that started while the timing test ran. One begun
    # just before it (its slot taken before the timing test held the gate, up to a setup's
    # time before its body) is lowered by its watcher within BESIDE_POLL: the long test's
    # check.
    beside = [name for name, span in spans.items()
              if _overlap(span, timed) and span[0] >= timed[0] + 0.1]
    lowered = min(nice["timed"] + markers.BESIDE_NICE, 19)  # 19: the lowest there is
    assert all(nice[name] == lowered for name in beside), (beside, timed, nice, spans)
    # and away from the timing test they ran side by side
    ordered = sorted(others)
    assert any(b[0] < a[1] for a, b in itertools.pairwise(ordered)), ordered


LOWERING = """
import os, subprocess, sys, threading, time
from fixtures import markers

def nice(pid):
    return os.getpriority(os.PRIO_PROCESS, pid)

def group(pid):
    found = markers._autogroup(pid)
    return -1 if found is None else found[1]

SLEEP = [sys.executable, "-c", "import time; time.sleep(30)"]
before = nice(0)
older = subprocess.Popen(SLEEP)
session = subprocess.Popen(SLEEP, start_new_session=True)  # as Playwright starts Chromium
time.sleep(0.3)
lowering = markers._Lowering(nice(threading.get_native_id()))
lowering.lower()
born = subprocess.Popen(SLEEP)
time.sleep(0.3)
lowered = (nice(0), nice(older.pid), nice(born.pid), group(session.pid))
lowering.restore()
own, apart = markers._autogroup(os.getpid()), markers._autogroup(session.pid)
print(before, *lowered, nice(0), nice(older.pid), nice(born.pid), group(session.pid),
      ",".join(lowering.refused) or "-", int(own is not None and apart is not None
                                                and own[0] != apart[0]))
for p in (older, session, born):
    p.kill()
"""


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="the process tree is read from /proc")
def test_lowering_takes_the_processes_started_before_and_puts_them_back() -> None:
    """A test beside a timing test is lowered with every process it started before (a
    module's browser) and after, and the scheduling group of one in a session of its own
    (Chromium, where Linux groups by session); put back when the timing test ends (as root:
    raising a priority needs it)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", LOWERING], capture_output=True, text=True,
                         check=True, timeout=60,
                         env={**os.environ, "PYTHONPATH": str(ROOT / "tests")}).stdout
    *figures, refused, apart = out.split()
    before, me, older, born, group, me_after, older_after, born_after, group_after = map(
        int, figures)
    low = min(before + markers.BESIDE_NICE, 19)
    assert (me, older, born) == (low, low, low), out
    grouped = Path("/proc/self/autogroup").is_file()
    # "try again" (another worker changed a group within the kernel's tenth of a second) is
    # asked again; only a refusal for good (no right to, as in some containers) leaves the
    # group as it was, and is said
    assert "EAGAIN" not in refused, out
    lowered_group = grouped and refused == "-" and apart == "1"  # its own group to lower
    if grouped:
        assert group == (markers.BESIDE_NICE if lowered_group else 0), out
    if os.geteuid() == 0:
        assert (me_after, older_after, born_after) == (before, before, before), out
        assert group_after == (0 if grouped else -1), out
    else:
        assert (me_after, older_after, born_after) == (low, low, low), out


BESIDE = """
import os, sys, time
from pathlib import Path
from fixtures import markers

gate, slot = Path(sys.argv[1]), Path(sys.argv[2])
with markers._try_slot((slot,)) as held, markers._lowered(gate, held):
    print(os.getpriority(os.PRIO_PROCESS, 0), flush=True)
    time.sleep(30)
"""


@pytest.mark.skipif(os.name != "posix", reason="flock is POSIX")
def test_a_timing_test_starts_once_the_tests_beside_it_are_lowered(tmp_path: Path) -> None:
    """A test already running in a beside slot when a timing test takes the gate notices it
    only at its next look, and then lowers its processes: the timing test waits until it
    says it is lowered, rather than share the cores meanwhile."""
    import subprocess
    import sys
    import time

    gate, slot = tmp_path / "gate", tmp_path / "beside0"
    beside = subprocess.Popen([sys.executable, "-c", BESIDE, str(gate), str(slot)],
                              stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT / "tests")})
    try:
        assert beside.stdout is not None
        before = int(beside.stdout.readline())  # running, at its own priority
        assert not markers._low_mark(slot).exists()
        with markers._flock(gate, True):  # a timing test's turn
            assert markers._beside_lowered((slot,), timeout=30)
            now = os.getpriority(os.PRIO_PROCESS, beside.pid)
            assert now == min(before + markers.BESIDE_NICE, 19), (before, now)
        # and once the timing test is over, it says so
        for _ in range(200):
            if not markers._low_mark(slot).exists():
                break
            time.sleep(0.05)
        assert not markers._low_mark(slot).exists()
        assert beside.poll() is None  # still running, put back
    finally:
        beside.kill()
        beside.wait()
    # a free slot is not waited for
    assert markers._beside_lowered((slot,), timeout=0)


LONG_TESTS = """
@pytest.mark.long
def test_long():
    _note("long")
    _note("outlasting")
"""


def test_the_tests_that_compare_their_own_runs_priorities_take_no_beside_slot(
        request: pytest.FixtureRequest) -> None:
    """A test of :data:`~fixtures.markers.UNLOWERED` waits for the timing block rather than
    run lowered beside it; the test next to it in this module may take a slot."""
    assert markers.UNLOWERED["test_markers.py"]
    for name in markers.UNLOWERED["test_markers.py"]:
        assert not markers.slot_allowed("test_markers.py", name), name
    assert markers.takes_slot(request.node)
    assert markers.slot_allowed("test_markers.py", request.node.name)


def test_the_tests_that_take_no_beside_slot_are_handed_out_last(
        request: pytest.FixtureRequest) -> None:
    """Handed out while the timing tests run, such a test holds its worker idle until they
    end; last, it finds them over, and every test before it could run in a slot meanwhile."""
    items = request.session.items
    unlowered = [i for i, item in enumerate(items) if not markers.takes_slot(item)]
    assert unlowered == list(range(len(items) - len(unlowered), len(items)))
    assert markers.takes_slot(request.node)
    assert request.node in items[:len(items) - len(unlowered)]


def test_the_waits_tests_are_spread_through_the_builds_and_slow_tests() -> None:
    """Handed out all at once after the timing and long tests, the waits tests left the cores
    half idle while the timing block began; spread, each comes after its share of the slow
    tests, the timing, long and other tests keeping their places."""
    ranks = {"timed0": 0, "timed1": 0, "long": 1, "waits0": 2, "waits1": 2, "waits2": 2,
             **{f"slow{n}": 4 for n in range(9)}, "fast": 5, "unlowered": 6}
    names = sorted(ranks, key=lambda name: ranks[name])
    spread = markers._spread_waits(cast(list[pytest.Item], names),
                                   lambda item: ranks[cast(str, item)])
    assert cast(list[str], spread) == [
        "timed0", "timed1", "long", "slow0", "slow1", "waits0", "slow2", "slow3", "slow4",
        "waits1", "slow5", "slow6", "slow7", "waits2", "slow8", "fast", "unlowered"]
    without_slow = [name for name in names if ranks[name] != 4]
    kept = markers._spread_waits(cast(list[pytest.Item], without_slow),
                                 lambda item: ranks[cast(str, item)])
    assert cast(list[str], kept) == without_slow


def test_a_long_test_runs_beside_the_timing_tests_under_xdist(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    """A long test (a training), collected last, is handed out first after the timing
    tests: it runs beside them, niced, before the plain tests that were collected first;
    handed out in collection order it would start after them and stretch the run's end.
    Once the timing tests are over, it goes on at its old priority."""
    log = pytester.path / "spans.txt"
    pytester.makepyfile(
        test_a_plain=_noting(log, 0.3, BESIDE_TESTS.format(mark="", name="plain", count=8)),
        test_b_timed=_noting(log, 0.6, RUN_OF_TIMING_TESTS.replace("range(6)", "range(3)")),
        test_z_long=_noting(log, '1.0 if name == "long" else 3.0', LONG_TESTS))
    pytester.makeini("[pytest]\nmarkers =\n    timing: x\n    long: x\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    result = pytester.runpytest_subprocess(*INNER, "-n", "2", "--dist", "loadgroup")
    result.assert_outcomes(passed=12)
    spans, nice = _spans(log), _nice(log)
    timed = [spans.pop(f"timed{n}") for n in range(3)]
    run = min(s for s, _ in timed), max(e for _, e in timed)
    long, outlasting = spans.pop("long"), spans.pop("outlasting")
    assert _overlap(long, run), f"the long test did not run beside the timing tests: {spans}"
    assert all(long[0] < start for start, _ in spans.values()), (long, spans)
    assert nice["long"] == min(nice["timed0"] + markers.BESIDE_NICE, 19), nice
    assert outlasting[1] > run[1] + 4 * markers.BESIDE_POLL, (outlasting, run)
    if os.geteuid() == 0:  # root may raise a priority again
        assert nice["outlasting"] == nice["timed0"], nice
    else:
        assert nice["outlasting"] == nice["long"], nice
    # a test in a slot once no timing test runs is not lowered at all (what it starts would
    # keep the lower priority): the plain tests after the timing block
    after = [name for name, (start, _) in spans.items() if start > run[1] + 0.2]
    assert after, spans
    assert all(nice[name] == nice["timed0"] for name in after), (after, nice)


RUN_OF_TIMING_TESTS = """
@pytest.mark.timing
@pytest.mark.xdist_group("timed")  # as a module sharing a module-scoped fixture is
@pytest.mark.parametrize("n", range(6))
def test_timed(n):
    _note(f"timed{n}")
"""


def test_timing_tests_in_a_row_on_one_worker_let_nothing_in_between(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    """A module of timing tests (one group, one worker) holds the lock from its first to its
    last: beside the tests the beside slots may run, the last worker's tests wait, rather
    than cutting in before each one."""
    log = pytester.path / "spans.txt"
    pytester.makepyfile(
        # the first one long: the third worker is waiting by the time it ends
        test_timed=_noting(log, '1.5 if name == "timed0" else 0.3', RUN_OF_TIMING_TESTS),
        test_other=_noting(log, 0.6, ALONE_TESTS.replace("@pytest.mark.timing", "").replace(
            '_note("timed")', "pass")))
    pytester.makeini("[pytest]\nmarkers =\n    timing: x\n    browser: x\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    result = pytester.runpytest_subprocess(*INNER, "-n", str(markers.BESIDE_SLOTS + 2),
                                           "--dist", "loadgroup")
    result.assert_outcomes(passed=15)
    spans = _spans(log)
    timed = [spans.pop(f"timed{n}") for n in range(6)]
    run = min(s for s, _ in timed), max(e for _, e in timed)
    assert len(spans) == 8
    assert 1 <= _most_at_once(list(spans.values()), run) <= markers.BESIDE_SLOTS, (timed, spans)




ORDER_TESTS = """
{mark}
@pytest.mark.parametrize("n", range({count}))
def test_{name}(n):
    _note(f"{name}{{n}}")
"""


def test_timing_tests_start_first_under_xdist(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever the collection order and the groups' sizes, the timing tests are handed out
    first: started late, each would wait for whatever long test the other worker is in."""
    log = pytester.path / "spans.txt"
    pytester.makepyfile(
        test_a_single=_noting(log, 0.3, ORDER_TESTS.format(mark="", name="single", count=6)),
        test_b_group=_noting(log, 0.3, ORDER_TESTS.format(
            mark="@pytest.mark.xdist_group('g')", name="group", count=6)),
        test_z_timed=_noting(log, 0.3, ORDER_TESTS.format(
            mark="@pytest.mark.timing", name="timed", count=1)))
    pytester.makeini("[pytest]\nmarkers =\n    timing: x\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    result = pytester.runpytest_subprocess(*INNER, "-n", "2", "--dist", "loadgroup")
    result.assert_outcomes(passed=13)
    spans = _spans(log)
    timed = spans.pop("timed0")
    assert len(spans) == 12
    before = sorted(name for name, (start, _) in spans.items() if start < timed[0])
    assert len(before) <= 1, f"{before} ran before the timing test"


BESIDE_TESTS = """
import os

{mark}
@pytest.mark.parametrize("n", range({count}))
def test_{name}(n):
    _note(f"{name}{{n}}@" + os.environ["PYTEST_XDIST_WORKER"])
"""


def test_waits_tests_run_beside_the_timing_tests_which_run_on_one_worker(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    """The timing tests of two modules run on one worker, one after another; another worker
    meanwhile runs the waits tests (they hardly load the machine), and beside them one other
    test at a time: a plain test of a module with timing tests, handed out before the waits
    tests, does not hold a worker waiting for the lock while the waits tests queue."""
    log = pytester.path / "spans.txt"
    pytester.makepyfile(
        test_a_timed=_noting(log, 1.0, BESIDE_TESTS.format(
            mark="@pytest.mark.timing", name="timed", count=2) + BESIDE_TESTS.format(
            mark="", name="plain", count=3).replace("import os\n", "")),
        test_b_timed=_noting(log, 1.0, BESIDE_TESTS.format(
            mark="@pytest.mark.timing", name="late", count=1)),
        test_c_other=_noting(log, 0.3, BESIDE_TESTS.format(mark="", name="other", count=4)),
        test_d_waits=_noting(log, 0.5, BESIDE_TESTS.format(
            mark="@pytest.mark.waits", name="waits", count=1)))
    pytester.makeini("[pytest]\nmarkers =\n    timing: x\n    waits: x\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    result = pytester.runpytest_subprocess(*INNER, "-n", "2", "--dist", "loadgroup")
    result.assert_outcomes(passed=11)
    spans: dict[str, tuple[float, float]] = {}
    workers: dict[str, str] = {}
    for line in log.read_text().splitlines():
        tag, start, end, _ = line.split()
        name, worker = tag.split("@")
        spans[name], workers[name] = (float(start), float(end)), worker
    timed = ["timed0", "timed1", "late0"]
    assert len({workers[name] for name in timed}) == 1, workers
    first, last = min(spans[n][0] for n in timed), max(spans[n][1] for n in timed)
    waits = spans["waits0"]
    assert waits[0] < last and waits[1] > first, f"the waits test waited: {spans}"
    assert workers["waits0"] != workers["timed0"]
    # beside them it is lowered, as a test in a slot is (its work, a model's load or a
    # server's start, would else take the timing tests' core)
    nice = {line.split()[0].split("@")[0]: int(line.split()[3])
            for line in log.read_text().splitlines()}
    assert first < waits[1] < last, spans  # it noted its priority while they ran
    assert nice["waits0"] == min(nice["timed0"] + markers.BESIDE_NICE, 19), nice
    rest = [spans[f"other{n}"] for n in range(4)] + [spans[f"plain{n}"] for n in range(3)]
    assert _most_at_once(rest, (first, last)) <= 1, spans


SHARED_CONFTEST = """
import pytest


@pytest.fixture(scope="session")
def wordnet():
    return "parsed once per worker"


@pytest.fixture(scope="session")
def through(wordnet):
    return wordnet
"""

SHARED_TESTS = """
import os

import pytest


@pytest.fixture(scope="module")
def room():
    return 1


@pytest.mark.parametrize("n", range({count}))
def test_{name}(n, {fixture}):
    _note(f"{name}{{n}}@" + os.environ["PYTEST_XDIST_WORKER"])


def test_{name}_room(room):
    _note("{name}room@" + os.environ["PYTEST_XDIST_WORKER"])
"""


def test_the_users_of_a_costly_session_fixture_share_one_worker(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    """The tests that use WordNet (markers.SHARED), directly or through another fixture, in
    any module, run on one worker, which parses it once, with their modules' other tests of
    a module fixture; the rest are spread."""
    assert "wordnet" in markers.SHARED
    log = pytester.path / "spans.txt"
    pytester.makeconftest(SHARED_CONFTEST)
    pytester.makepyfile(
        test_a=_noting(log, 0.05, SHARED_TESTS.format(name="a", count=4, fixture="wordnet")),
        test_b=_noting(log, 0.05, SHARED_TESTS.format(name="b", count=4, fixture="through")),
        test_c=_noting(log, 0.05, BESIDE_TESTS.format(mark="", name="plain", count=12)))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "tests"), str(ROOT)]))
    result = pytester.runpytest_subprocess(*INNER, "-n", "3", "--dist", "loadgroup")
    result.assert_outcomes(passed=22)
    workers = {tag.split("@")[0]: tag.split("@")[1]
               for tag, *_ in (line.split() for line in log.read_text().splitlines())}
    users = [f"{m}{n}" for m in "ab" for n in range(4)] + ["aroom", "broom"]
    assert len({workers[name] for name in users}) == 1, workers
    assert len({workers[f"plain{n}"] for n in range(12)}) > 1, workers
