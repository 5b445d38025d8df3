"""Installed like any tool: the wheel and sdist build (`python -m build`) and pass `twine
check`; the wheel, installed into a fresh virtual environment with nothing else of this
checkout, runs `kansei doctor` and serves a line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
import zipfile
from pathlib import Path

from conftest import ROOT

from streamer.meaning.cache import ENV_CACHE_DIR, cache_root
from streamer.meaning.wordnet import ENV_WORDNET_DIR, find_wordnet_dir


def _run(*argv: str | Path, **kwargs: object) -> subprocess.CompletedProcess[str]:
    result = subprocess.run([str(a) for a in argv], capture_output=True, text=True,
                            timeout=900, **kwargs)  # type: ignore[call-overload]
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result


def test_the_test_extra_carries_the_build_backend() -> None:
    """The install test builds with this environment's backend: the test extra must name
    every [build-system] requirement as pyproject.toml writes it."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    extra = set(project["project"]["optional-dependencies"]["test"])
    assert set(project["build-system"]["requires"]) <= extra


def test_the_wheel_installs_into_a_fresh_venv_and_serves_a_face(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    # This environment's setuptools (the test extra): build checks that it meets
    # [build-system] requires, and is spared installing it into two fresh environments.
    _run(sys.executable, "-m", "build", "--no-isolation", "--outdir", dist, ROOT)
    wheels, sdists = sorted(dist.glob("*.whl")), sorted(dist.glob("*.tar.gz"))
    assert len(wheels) == 1 and len(sdists) == 1, sorted(dist.iterdir())
    _run(sys.executable, "-m", "twine", "check", "--strict", wheels[0], sdists[0])
    with zipfile.ZipFile(wheels[0]) as wheel:
        shipped = set(wheel.namelist())
    # The contract ships; developers' tools that attack a server (tests/attack/battery) don't.
    assert "streamer/contract/frame.py" in shipped and "streamer/engine/engine.py" in shipped
    assert not [name for name in shipped if "attack" in name or name.startswith("tests/")], \
        sorted(name for name in shipped if "attack" in name or name.startswith("tests/"))

    # Nothing of the checkout: not on the path (pip would take its egg-info for an installed
    # kansei-face), not the working folder. The spaces this session built are reused (the
    # same dictionary files, so the same cache entries).
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env[ENV_CACHE_DIR] = str(cache_root())
    env[ENV_WORDNET_DIR] = str(find_wordnet_dir(None))
    venv = tmp_path / "venv"
    # --without-pip, and this environment's pip installs into it (--python): ensurepip's own
    # install of pip into the fresh environment took 4.6 s of CPU, for a pip used once.
    _run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=tmp_path, env=env)
    scripts = venv / ("Scripts" if os.name == "nt" else "bin")
    # --no-compile: pip would byte-compile every module of numpy, scipy, OpenCV... (the install
    # took 17 s of CPU with it, 10 s without); Python compiles the few that doctor and serve
    # import.
    _run(sys.executable, "-m", "pip", "--python", scripts / "python", "install", "-q",
         "--disable-pip-version-check", "--no-compile", wheels[0], cwd=tmp_path, env=env)
    kansei = scripts / ("kansei.exe" if os.name == "nt" else "kansei")
    located = _run(scripts / "python", "-c", "import streamer; print(streamer.__file__)",
                   cwd=tmp_path, env=env)
    assert Path(located.stdout.strip()).is_relative_to(venv), located.stdout
    doctor = _run(kansei, "doctor", "--json", cwd=tmp_path, env=env)
    report = json.loads(doctor.stdout)
    assert not [f for f in report["findings"] if f["status"] == "fail"], report

    record = tmp_path / "line.jsonl"
    serve = subprocess.Popen(
        [str(kansei), "serve", "--stdin", "--ws", "127.0.0.1:0", "--record", str(record)],
        stdin=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    try:
        assert serve.stdin is not None and serve.stderr is not None
        for line in serve.stderr:
            if "listening" in line:
                break
        else:
            raise AssertionError("serve exited before listening")
        serve.stdin.write("joy merry\n")
        serve.stdin.flush()
        deadline = time.monotonic() + 60
        happy = 0.0
        while time.monotonic() < deadline and happy < 0.3:
            time.sleep(0.5)
            lines = record.read_text(encoding="utf-8").splitlines() if record.exists() else []
            if not lines:
                continue
            column = json.loads(lines[0])["emotions"].index("happiness")
            for raw in lines[1:]:
                entry = json.loads(raw) if raw.endswith("}") else {}
                if entry.get("type") == "frame":
                    happy = max(happy, entry["emotions"][column])
        assert happy >= 0.3, "the served line did not reach the face"
    finally:
        serve.send_signal(signal.CTRL_C_EVENT if os.name == "nt" else signal.SIGINT)
        serve.wait(60)
