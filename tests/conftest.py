"""Shared test setup.

The semantic space is built once per cache directory. CI points ``KANSEI_CACHE_DIR`` at a
fresh directory; a developer's runs reuse ``.pytest_cache/kansei-cache`` so that only the
first run pays for the build. Tests never touch the user's own cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
from fnmatch import fnmatch
from pathlib import Path

import pytest
from fixtures.heap import kept

ROOT = Path(__file__).resolve().parent.parent

os.environ.setdefault("KANSEI_CACHE_DIR", str(ROOT / ".pytest_cache" / "kansei-cache"))

# Every worker collects the whole suite, and every `kansei` a test starts imports the
# package: with PYTHONDONTWRITEBYTECODE set, each of them rewrote and compiled every module
# it imported again (7-8 s of CPU per worker's collection). The suite writes its bytecode
# (to the __pycache__ folders git ignores), for itself and, set before the workers start,
# for every process it starts. (A cache prefix would not do: with one, Python looks for
# every installed package's bytecode there too, and compiles all of them again.)
if os.environ.pop("PYTHONDONTWRITEBYTECODE", None) is not None:
    sys.dont_write_bytecode = False

# Session-wide fixtures, one module per area (meaning: the paper model and WordNet;
# pipeline: the text -> Expression pipeline; default_model: the shipped model).
# markers: the markers (browser, peers, docs, slow, timing), found and checked, and the
# parallel run's grouping and order. timings: each test's wall and CPU time, when asked.
pytest_plugins = ["fixtures.meaning", "fixtures.pipeline", "fixtures.default_model",
                  "fixtures.markers", "fixtures.timings", "pytester"]


def pytest_collection_finish(session: pytest.Session) -> None:
    """The collected suite lives as long as the process: out of the collector's reach
    (fixtures/heap.py)."""
    kept(session)


def pytest_sessionstart(session: pytest.Session) -> None:
    """Under pytest-xdist, the controller builds the spaces the session fixtures load before
    the workers start (both at once, one process each), so that two workers never build the
    same space side by side (the cache would keep one of them; the other's minute is lost).
    While they build, it rewrites the test files ahead (:func:`_rewrite_ahead`): the paper
    space is done in half the default's time, and the core it leaves would idle."""
    config = session.config
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    from streamer.errors import DictionaryError
    from streamer.meaning.cache import entry_path, inspect_entry
    from streamer.meaning.default import DEFAULT_SPACE, default_space_params
    from streamer.meaning.paper import PAPER_SPACE, paper_space_params
    from streamer.meaning.wordnet import find_wordnet_dir

    try:
        directory = find_wordnet_dir(None)
    except DictionaryError:
        _rewrite_ahead(config)
        _scan_ahead(config)
        return  # the tests that need the dictionary say so themselves
    missing = [mode for mode, path in (
        ("default", entry_path(DEFAULT_SPACE, default_space_params(directory))),
        ("paper", entry_path(PAPER_SPACE, paper_space_params(directory))),
    ) if not inspect_entry(path).usable]
    builds = [subprocess.Popen([sys.executable, "-m", "streamer", "space", "build",
                                "--mode", mode, "--no-progress"], stdout=subprocess.DEVNULL)
              for mode in missing]
    _rewrite_ahead(config)
    _scan_ahead(config)
    for build in builds:
        build.wait()


def _test_sources() -> list[Path]:
    """Every Python file of the suite (not the npm packages' or the manual's build)."""
    tests = ROOT / "tests"
    skipped = {"node_modules", "_build", "__pycache__"}
    return [path for path in sorted(tests.rglob("*.py"))
            if not any(f in skipped or f.startswith(".")
                       for f in path.relative_to(tests).parts[:-1])]


def _scan_ahead(config: pytest.Config) -> None:
    """Under pytest-xdist, the controller scans the test files for the ``browser`` and
    ``peers`` marks before the workers start (fixtures/markers.py: ``scan_ahead``), while
    the spaces build; the workers read its answers instead of each parsing every file."""
    from fixtures.markers import scan_ahead, shared_folder

    scan_ahead(shared_folder(config), _test_sources())


def _rewrite_ahead(config: pytest.Config) -> None:
    """Under pytest-xdist, the controller writes the assertion-rewritten bytecode of the test
    files, conftests and fixture plugins before the workers start. On a clean clone every
    worker rewrote and compiled all of them itself, the four side by side (3.4 s of CPU
    each); now they read the controller's, as on a second run. It is pytest's own rewrite
    (the same code, the same cache file); with a pytest whose internals moved, the workers
    rewrite as before."""
    if sys.dont_write_bytecode:
        return
    try:
        from _pytest.assertion.rewrite import (
            PYC_TAIL,
            _read_pyc,
            _rewrite_test,
            _write_pyc,
            assertstate_key,
            get_cache_dir,
        )
        state = config.stash[assertstate_key]
    except (ImportError, KeyError):
        return
    tests = ROOT / "tests"
    patterns = [*config.getini("python_files"), "conftest.py"]
    plugins = {tests / (name.replace(".", "/") + ".py") for name in pytest_plugins}
    for path in _test_sources():
        if path not in plugins and not any(fnmatch(path.name, p) for p in patterns):
            continue
        try:
            cache = get_cache_dir(path)
            pyc = cache / (path.name[:-3] + PYC_TAIL)
            if _read_pyc(path, pyc, state.trace) is not None:
                continue
            cache.mkdir(exist_ok=True)
            source_stat, code = _rewrite_test(path, config)
            _write_pyc(state, code, source_stat, pyc)
        except (OSError, SyntaxError):
            continue  # the worker that imports it says why
        except Exception:  # pytest private helpers, whose signatures may move
            return  # the workers rewrite as before
