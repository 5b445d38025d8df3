"""What a benchmark asks of the operating system: a process's memory and CPU, open files.

Portable where it can be: ``/proc`` on Linux (exact, any process), the ``resource`` module
elsewhere on POSIX (this process only; peak rather than current memory), and on Windows —
where neither exists — ``None``, which the reports print as ``null`` instead of failing.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Final

__all__ = ["anonymous_mb", "cpu_seconds", "descendants", "mapped_mb", "raise_nofile", "rss_mb"]

_PROC: Final = Path("/proc")


def rss_mb(pid: int | None = None) -> float | None:
    """Resident memory of process ``pid`` (default: this one) in MiB, or None if unknown."""
    status = _PROC / str(pid or os.getpid()) / "status"
    try:
        for line in status.read_text(encoding="ascii").splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (OSError, ValueError):
        pass
    if pid not in (None, os.getpid()):
        return None
    try:
        import resource
    except ImportError:  # Windows
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024


def anonymous_mb() -> float | None:
    """This process's anonymous memory (heap, arrays: what no file backs) in MiB, or None
    where ``/proc`` has no ``smaps_rollup``."""
    try:
        for line in (_PROC / "self" / "smaps_rollup").read_text(encoding="ascii").splitlines():
            if line.startswith("Anonymous:"):
                return int(line.split()[1]) / 1024
    except (OSError, ValueError):
        pass
    return None


def mapped_mb(part: str) -> float | None:
    """Resident pages of this process's file mappings whose path holds ``part`` (a
    memory-mapped dictionary: clean, shared, dropped by the OS under pressure) in MiB, or
    None where ``/proc`` has no ``smaps``."""
    total, inside = 0, False
    try:
        with open(_PROC / "self" / "smaps", encoding="utf-8", errors="replace") as maps:
            for line in maps:
                fields = line.split()
                if not fields:
                    continue
                if not fields[0].endswith(":"):  # a mapping's header: range perms ... path
                    inside = len(fields) > 5 and part in fields[5]
                elif inside and fields[0] == "Rss:":
                    total += int(fields[1])
    except (OSError, ValueError):
        return None
    return total / 1024


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds process ``pid`` has used so far, or None if unknown.

    Linux only (``/proc``): another process's CPU time has no portable reading; the
    scheduler's nanosecond count of every thread is preferred to the 10 ms ticks of ``stat``.
    """
    tasks = _PROC / str(pid) / "task"
    try:
        total = 0
        for task in tasks.iterdir():
            total += int((task / "schedstat").read_text(encoding="ascii").split()[0])
        return total / 1e9
    except (OSError, ValueError, IndexError):
        pass
    try:
        fields = (_PROC / str(pid) / "stat").read_text(encoding="ascii").rpartition(")")[2]
        utime, stime = (int(v) for v in fields.split()[11:13])
        return (utime + stime) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, AttributeError):
        return None


def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (children, their children...), Linux only (else [])."""
    parents: dict[int, int] = {}
    try:
        entries = list(_PROC.iterdir())
    except OSError:
        return []
    for entry in entries:
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text(encoding="ascii").rpartition(")")[2].split()
            parents[int(entry.name)] = int(fields[1])
        except (OSError, ValueError, IndexError):
            continue
    found: list[int] = []
    frontier = [pid]
    while frontier:
        parent = frontier.pop()
        children = [child for child, ppid in parents.items() if ppid == parent]
        found.extend(children)
        frontier.extend(children)
    return found


def raise_nofile(want: int = 8192) -> int | None:
    """Raise this process's open-file limit towards ``want`` (a thousand sockets need it);
    the limit now, or None where there is no such limit to raise (Windows)."""
    try:
        import resource
    except ImportError:
        return None
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = want if hard == resource.RLIM_INFINITY else min(want, hard)
    if soft < target:
        resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
    return resource.getrlimit(resource.RLIMIT_NOFILE)[0]
