"""Nothing that runs for a user assumes a POSIX system (most streamers are on Windows).

Every module of streamer/ and adapters/ is parsed and checked for imports and attributes
that exist only on Unix; the one place that installs stop handlers is streamer/cli/stopping.py,
which falls back where the platform has none. Benchmarks may use POSIX tools, but only behind
a guard, so importing them never fails.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from conftest import ROOT

#: modules that do not exist on Windows
POSIX_MODULES = {"resource", "fcntl", "termios", "pwd", "grp", "pty", "tty", "posix"}
#: attributes that do not exist (or mean nothing) on Windows
POSIX_ATTRIBUTES = {"fork", "getuid", "geteuid", "setsid", "killpg", "SIGKILL", "SIGHUP",
                    "SIGUSR1", "SIGUSR2", "SIGALRM", "add_signal_handler"}
ALLOWED = {("streamer/cli/stopping.py", "add_signal_handler")}


def _modules() -> list[Path]:
    return sorted(p for top in ("streamer", "adapters") for p in (ROOT / top).rglob("*.py"))


def _guarded(tree: ast.Module, node: ast.AST) -> bool:
    """Inside ``try: ... except ImportError`` (an optional, POSIX-only speed-up)."""
    for parent in ast.walk(tree):
        if isinstance(parent, ast.Try) and any(
            isinstance(h.type, ast.Name) and h.type.id in {"ImportError", "ModuleNotFoundError"}
            for h in parent.handlers
        ) and any(node is n for stmt in parent.body for n in ast.walk(stmt)):
            return True
    return False


def _in_function(tree: ast.Module, node: ast.AST) -> bool:
    return any(isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef)
               and any(node is n for n in ast.walk(f)) for f in ast.walk(tree))


def test_no_posix_only_calls_in_code_users_run() -> None:
    found = []
    for path in _modules():
        rel = path.relative_to(ROOT).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"))
        # A benchmark may run a POSIX-only attack, imported inside the function that runs it.
        bench = rel.startswith("streamer/bench/")
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) \
                    else [node.module or ""]
                for name in names:
                    if name.split(".")[0] in POSIX_MODULES and not _guarded(tree, node) \
                            and not (bench and _in_function(tree, node)):
                        found.append(f"{rel}:{node.lineno} imports {name}")
            elif isinstance(node, ast.Attribute) and node.attr in POSIX_ATTRIBUTES \
                    and (rel, node.attr) not in ALLOWED:
                found.append(f"{rel}:{node.lineno} uses .{node.attr}")
    assert found == []


def test_windows_folders_are_the_documented_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    """platformdirs' Windows answers (folders faked): %APPDATA%\\kansei-face for settings
    and tokens (the VTube Studio and Twitch pages say so), not kansei-face\\kansei-face."""
    import platformdirs
    import platformdirs.windows as windows

    from streamer.meaning.cache import ENV_CACHE_DIR, cache_root
    from streamer.userconfig import config_dir

    folders = {"CSIDL_APPDATA": r"C:\Users\you\AppData\Roaming",
               "CSIDL_LOCAL_APPDATA": r"C:\Users\you\AppData\Local"}
    monkeypatch.setattr(windows, "get_win_folder", folders.__getitem__)
    monkeypatch.setattr(platformdirs, "PlatformDirs", windows.Windows)
    monkeypatch.delenv("KANSEI_CONFIG_DIR", raising=False)
    monkeypatch.delenv(ENV_CACHE_DIR, raising=False)
    parts = lambda p: str(p).replace("\\", "/").split("/")  # noqa: E731
    assert parts(config_dir()) == ["C:", "Users", "you", "AppData", "Roaming", "kansei-face"]
    assert parts(cache_root()) == ["C:", "Users", "you", "AppData", "Local", "kansei-face",
                                   "Cache"]
