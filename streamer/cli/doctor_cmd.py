"""``kansei doctor``: check the set-up and print the fix for each problem.

The checks are :mod:`streamer.doctor`'s; this module says which addresses ``kansei serve``
would listen on and which avatar apps to look for (from the adapters' own tables, and from
``--config FILE`` when given), prints the report as a table (or ``--json``) and exits 0 when
nothing failed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import re
import shutil
import sys
import textwrap
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final, TextIO

from streamer.cli.commands import HelpFormatter, summary
from streamer.contract.registry import AdapterSpec
from streamer.doctor import Finding, Listener, Setup, Status, UdpApp, report, run_checks
from streamer.doctor.checks import UDP_APPS
from streamer.doctor.probes import VTS_URL, Transport
from streamer.endpoint import Endpoint
from streamer.errors import ConfigError

__all__ = ["MARKS", "build_setup", "register", "render_table", "run"]

_EXAMPLES = """\
examples:
  kansei doctor                          check everything; the fix for each problem
  kansei doctor --fix                    also repair what can be: build the semantic space
  kansei doctor --config serve.toml      check the ports and apps that file uses
  kansei doctor --json                   the same as JSON, for scripts
"""

#: status -> its mark in the table, and a plain-ASCII one for consoles that lack the first.
MARKS: Final[Mapping[Status, tuple[str, str]]] = {
    "ok": ("✓", "+"),
    "info": ("·", "-"),
    "warn": ("!", "!"),
    "fail": ("✗", "x"),
}
_FIX_ARROW: Final = ("→", "->")
_COMMAND: Final = re.compile(r"`[^`]*`")
_NBSP: Final = "\u00a0"
#: Adapters that listen on UDP (the others listen on TCP); AdapterSpec does not say.
_UDP_LISTENERS: Final = frozenset({"osc_in"})


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "doctor",
        help=summary("doctor"),
        description="Check the set-up — the dictionary, the semantic space cache, the config "
                    "folder, free ports, optional parts, whether the avatar apps answer — and "
                    "print the fix for each problem. Exits 1 if anything failed.",
        epilog=_EXAMPLES,
        formatter_class=HelpFormatter,
    )
    p.add_argument("--fix", action="store_true",
                   help="repair what can be repaired: build (or rebuild) the default "
                        "semantic space, make secret files private")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--config", type=Path, metavar="FILE",
                   help="a `kansei serve` settings file: check it, and the ports and apps "
                        "it uses")
    p.add_argument("--source", type=Path, metavar="DIR",
                   help="check this WordNet database folder instead of the one found")
    p.add_argument("--vts-url", default=VTS_URL, metavar="URL",
                   help=f"where VTube Studio's API is asked (default {VTS_URL})")
    p.add_argument("--timeout", type=float, default=1.0, metavar="S",
                   help="seconds each network probe may take (default 1)")
    p.set_defaults(func=run)


def _endpoint(value: Any, what: str) -> Endpoint | None:
    if isinstance(value, Endpoint):
        return value
    if isinstance(value, str):
        return Endpoint.parse(value, what)
    return None


def _listeners(specs: Sequence[AdapterSpec],
               configured: Mapping[str, Mapping[str, Any]] | None) -> tuple[Listener, ...]:
    """Where ``kansei serve`` would listen: with a settings file, every server it turns on
    (each required); without, the servers that are always on (required) and the optional
    ones' default addresses (not required)."""
    out: list[Listener] = []
    for spec in specs:
        values = configured.get(spec.name) if configured is not None else None
        if configured is not None and values is None:
            continue
        for key in spec.listens:
            option = spec.section.option(key)
            flag = option.flag or spec.section.where(key)
            if values is not None:
                raw, required = values.get(key), True
            elif "serve" in spec.always:
                raw, required = option.default, True
            else:
                raw, required = option.default if option.default is not None \
                    else option.const, False
            endpoint = _endpoint(raw, flag)
            if endpoint is None or endpoint.port == 0:  # port 0: any free port will do
                continue
            transport: Transport = "udp" if spec.name in _UDP_LISTENERS else "tcp"
            out.append(Listener(spec.name, f"{spec.name} port", endpoint, flag, transport,
                                required))
    return tuple(out)


def _udp_apps(specs: Sequence[AdapterSpec],
              configured: Mapping[str, Mapping[str, Any]] | None) -> tuple[UdpApp, ...]:
    """The UDP avatar apps, at the address the settings file sends to when it says."""
    by_flag = {spec.section.option(spec.section.primary).flag: spec for spec in specs
               if spec.section.primary is not None}
    out: list[UdpApp] = []
    for app in UDP_APPS:
        spec = by_flag.get(app.flag)
        values = configured.get(spec.name) if configured is not None and spec else None
        target = _endpoint(values.get(spec.section.primary), app.flag) \
            if values is not None and spec is not None and spec.section.primary else None
        out.append(dataclasses.replace(app, endpoint=target) if target else app)
    return tuple(out)


def build_setup(args: argparse.Namespace) -> tuple[Setup, list[Finding]]:
    """What to check, and the finding about the settings file (when one is given)."""
    from adapters.registry import for_command
    from streamer.engine.settings import load_settings

    specs = for_command("serve")
    configured: dict[str, Mapping[str, Any]] | None = None
    findings: list[Finding] = []
    if args.config is not None:
        try:
            settings = load_settings(args.config, None, specs, "serve")
        except ConfigError as exc:
            findings.append(Finding(
                "config-file", "settings file", "fail", f"{args.config}: {exc}",
                "correct the file (the message names the key; every key is in the manual's "
                "Configuration page); the ports below are the defaults"))
        else:
            configured = dict(settings.adapters)
            findings.append(Finding("config-file", "settings file", "ok",
                                    f"{args.config} reads; on: {', '.join(configured)}"))
    setup = Setup(
        wordnet_source=args.source,
        listeners=_listeners(specs, configured),
        vts_url=args.vts_url,
        udp_apps=_udp_apps(specs, configured),
        timeout=args.timeout,
    )
    return setup, findings


def _can_write(stream: TextIO, text: str) -> bool:
    try:
        text.encode(stream.encoding or "ascii")
    except (UnicodeEncodeError, LookupError):
        return False
    return True


def _wrap(text: str, width: int) -> list[str]:
    """Lines of at most ``width``, except that paths and `commands` stay whole, so they can
    be copied (the spaces inside backticks are held by no-break spaces while wrapping)."""
    held = _COMMAND.sub(lambda m: m.group(0).replace(" ", _NBSP), text)
    lines = textwrap.wrap(held, width, break_long_words=False, break_on_hyphens=False)
    return [line.replace(_NBSP, " ") for line in lines] or [""]


def render_table(findings: Sequence[Finding], header: str, *, width: int = 100,
                 unicode: bool = True) -> str:
    """The report as people read it: a mark, what, what was found, and the fix."""
    pick = 0 if unicode else 1
    name_width = max((len(f.title) for f in findings), default=0)
    indent = " " * (name_width + 4)
    text_width = max(width - len(indent), 30)
    lines = [header, ""]
    for finding in findings:
        mark = MARKS[finding.status][pick]
        found = _wrap(finding.found, text_width)
        lines.append(f"{mark} {finding.title:<{name_width}}  {found[0]}")
        lines.extend(indent + line for line in found[1:])
        if finding.fix and finding.status != "ok":
            fix = _wrap(f"{_FIX_ARROW[pick]} {finding.fix}", text_width)
            lines.extend(indent + line for line in fix)
    fails = sum(f.status == "fail" for f in findings)
    warns = sum(f.status == "warn" for f in findings)
    lines.append("")
    if fails or warns:
        lines.append(f"{fails} problem{'s' * (fails != 1)} ({MARKS['fail'][pick]}), "
                     f"{warns} warning{'s' * (warns != 1)} ({MARKS['warn'][pick]}).")
    else:
        lines.append("Nothing to fix.")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    if not 0 < args.timeout <= 30:
        raise ConfigError(f"--timeout must be within (0, 30] seconds, not {args.timeout}")
    start = time.perf_counter()
    setup, findings = build_setup(args)
    findings.extend(run_checks(setup, fix=args.fix))
    seconds = time.perf_counter() - start
    where = f"{platform.platform(terse=True)}, Python {platform.python_version()}"
    if args.json:
        print(json.dumps(report(findings, seconds, where), indent=2))
    else:
        unicode = _can_write(sys.stdout, "".join(m[0] for m in MARKS.values()) + _FIX_ARROW[0])
        width = min(shutil.get_terminal_size().columns, 120)
        print(render_table(findings, f"kansei doctor: {where}", width=width, unicode=unicode),
              end="")
    return 1 if any(f.status == "fail" for f in findings) else 0
