"""``kansei space build|info``: build the semantic space once, or describe the cached one.

::

    kansei space build [--mode default|paper] [--force] [--source DIR] [--vocabulary NAME|FILE]
                       [--size N]
    kansei space info [--json] [--mode default|paper] [--source DIR]

``--mode default`` (the default) is the space ``kansei emotions`` uses by default: the
default model's, through ``streamer.meaning.default.load_default_space(source, *, progress,
force) -> LoadedSpace`` once that exists, else the paper space.

``build`` loads the cached paper space or builds it (progress bar on stderr) and says which;
``--force`` rebuilds even when a valid cache entry exists. ``info`` reports the dictionary
source and its licence file, headword and basic-word counts, rank ν, the cache entry (path,
size), the build parameters and the recorded build time (building first if needed).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from streamer.cli.commands import HelpFormatter, summary
from streamer.meaning.cache import LoadedSpace, entry_size
from streamer.meaning.default import load_default_space
from streamer.meaning.model import MODES
from streamer.meaning.paper import load_paper_space
from streamer.meaning.vocabulary import DEFAULT_SIZE, DEFAULT_VOCABULARY, VOCABULARIES

__all__ = ["register", "run_build", "run_info", "space_summary"]


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--source", type=Path, default=None, metavar="DIR",
        help="WordNet database directory (default: the bundled WordNet 3.0)",
    )
    parser.add_argument(
        "--vocabulary", default=DEFAULT_VOCABULARY, metavar="NAME|FILE",
        help=f"the words the paper space is built on: {', '.join(VOCABULARIES)} or a word "
        f"list file (default {DEFAULT_VOCABULARY}; the paper's basic vocabulary)",
    )
    parser.add_argument(
        "--size", type=int, default=DEFAULT_SIZE, metavar="N",
        help=f"how many of those words (default {DEFAULT_SIZE})",
    )
    parser.add_argument(
        "--mode", choices=MODES, default="default",
        help="whose space: the default model's or "
        "the paper model's (--vocabulary/--size apply to the paper space)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "space",
        help=summary("space"),
        description="Build or describe the semantic space the meaning model reads words in "
        "(the paper's Mathematical Model of Meaning over WordNet's definitions). It is built "
        "once, on first use, and kept in your cache folder; `kansei serve` and `kansei au` "
        "build it themselves, so you only need this to prepare a machine or to rebuild.",
        epilog="""examples:
  kansei space build                 the default model's space (about a minute, once)
  kansei space build --mode paper    the paper-faithful space
  kansei space info --json           where it is, its size, how long it took
""",
        formatter_class=HelpFormatter,
    )
    actions = parser.add_subparsers(dest="space_action", metavar="ACTION", required=True)
    build = actions.add_parser(
        "build", help="build the space (cached; --force to rebuild)",
        description="Build the semantic space now and keep it in your cache folder, so the "
        "first `kansei serve` or `kansei au` starts at once (building takes about a minute, "
        "once; later runs load it in a fraction of a second). Says whether it was built or "
        "already there. (The space is the paper's Mathematical Model of Meaning over "
        "WordNet's definitions.)",
        epilog="""examples:
  kansei space build                          the default model's space
  kansei space build --force                  build it again, even if cached
  kansei space build --mode paper             the paper-faithful space
  kansei space build --no-progress            in a script: no progress bar
""",
        formatter_class=HelpFormatter,
    )
    _common(build)
    build.add_argument("--force", action="store_true", help="rebuild even if cached")
    build.set_defaults(func=run_build)
    info = actions.add_parser(
        "info", help="describe the cached space",
        description="Say where the cached space is, how big it is, how long it took to "
        "build and which dictionary it was built from (building it first if it is not "
        "there). (Also: its headwords, basic words and rank ν, and the parameters it was "
        "built with.)",
        epilog="""examples:
  kansei space info                           a short table
  kansei space info --json                    everything, as JSON
  kansei space info --mode paper              the paper-faithful space
""",
        formatter_class=HelpFormatter,
    )
    _common(info)
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(func=run_info)


def _license_of(source: object) -> str | None:
    """The dictionary's licence file, for entries cached before they recorded it."""
    if not isinstance(source, str):
        return None
    candidate = Path(source) / "LICENSE"
    return str(candidate) if candidate.is_file() else None


def space_summary(loaded: LoadedSpace) -> dict[str, Any]:
    """The JSON-ready description ``kansei space info --json`` prints."""
    space = loaded.space
    params = dict(loaded.meta.get("params", {}))
    info = dict(loaded.meta.get("info", {}))
    with_rows = int((space.matrix.indptr[1:] > space.matrix.indptr[:-1]).sum())
    return {
        "space": params.get("space"),
        "source": params.get("source"),
        "license": info.get("license") or _license_of(params.get("source")),
        "vocabulary": params.get("vocabulary"),
        "vocabulary_source": info.get("vocabulary_source"),
        "headwords": len(space.headwords),
        "headwords_with_rows": with_rows,
        "basic_words": len(space.basic_words),
        "nonzeros": int(space.matrix.nnz),
        "rank": space.rank,
        "cache_path": str(loaded.path),
        "cache_bytes": entry_size(loaded.path),
        "build_seconds": loaded.meta.get("build_seconds"),
        "load_seconds": loaded.load_seconds,
        "built_now": loaded.built,
        "params": params,
    }


def _load(args: argparse.Namespace, force: bool) -> LoadedSpace:
    if args.mode == "default":
        return load_default_space(args.source, progress=not args.no_progress, force=force)
    return load_paper_space(
        args.source,
        progress=not args.no_progress,
        force=force,
        vocabulary=args.vocabulary,
        size=args.size,
    )


def run_build(args: argparse.Namespace) -> int:
    loaded = _load(args, args.force)
    summary = space_summary(loaded)
    verb = f"built in {summary['build_seconds']:.1f} s" if loaded.built else "already cached"
    print(
        f"space {verb}: {summary['headwords']} headwords × {summary['basic_words']} basic "
        f"words, rank {summary['rank']}, {summary['cache_bytes'] / 1e6:.1f} MB at "
        f"{summary['cache_path']}"
    )
    return 0


def run_info(args: argparse.Namespace) -> int:
    summary = space_summary(_load(args, False))
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return 0
    mb = summary["cache_bytes"] / 1e6
    rows = [
        ("source", summary["source"]),
        ("licence", summary["license"]),
        ("vocabulary", f"{summary['vocabulary']} ({summary['vocabulary_source']})"),
        ("headwords", f"{summary['headwords']} ({summary['headwords_with_rows']} with a row)"),
        ("basic words", summary["basic_words"]),
        ("non-zeros of M", summary["nonzeros"]),
        ("rank ν", summary["rank"]),
        ("cache", f"{summary['cache_path']} ({mb:.1f} MB)"),
        ("build time", f"{summary['build_seconds']:.1f} s"),
        ("load time", f"{summary['load_seconds']:.3f} s"),
    ]
    # Each space records the parameters its rows were built with: the paper space its
    # negation rule, the default space its relation weights.
    for key, label in (("negation", "negation rule"), ("densify", "relations")):
        if key in summary["params"]:
            rows.append((label, json.dumps(summary["params"][key])))
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"{name:<{width}}  {value}")
    return 0
