"""``kansei train``: rebuild the sentence reader's weights (:mod:`streamer.meaning.train`).

Needs GoEmotions' Ekman folder (``--goemotions DIR``: train.tsv, dev.tsv, labels.txt, plain
or .gz; the source checkout has a copy in ``tests/data/goemotions``) and nothing beyond the
run-time dependencies (numpy, scipy). Prints progress, the reader's own dev figures and the
SHA-256 of the arrays, and says whether they are the shipped ones, bit for bit. Where numpy
would use kernels wider than the shipped weights were built with (AVX-512), the training runs
in a child process with them turned off (:mod:`streamer.meaning.kernels`), its output passed
through.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, Final

from streamer.cli.commands import HelpFormatter, summary

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "train",
        help=summary("train"),
        description=(
            "Train the sentence reader that is fused with the lexicon (the default model) "
            "from GoEmotions' train split and the chat lines shipped with Kansei Face, "
            "write its weights, print its dev figures (GoEmotions dev, the reader's chat, "
            "styles and situations dev sets, the bundled chat dev set) and whether the "
            "weights equal the shipped ones bit for bit."
        ),
        epilog="""examples:
  kansei train --goemotions tests/data/goemotions              writes reader.npz here
  kansei train --goemotions DIR --out my_reader.npz
""",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--goemotions", type=Path, required=True, metavar="DIR",
                        help="GoEmotions Ekman folder (train.tsv, dev.tsv, labels.txt)")
    parser.add_argument("--out", type=Path, default=Path("reader.npz"), metavar="FILE",
                        help="where to write the weights (default reader.npz)")
    parser.set_defaults(func=run)


def _package_data() -> Traversable:
    """Where the shipped weights and the dev sets are (the package's ``data``)."""
    return resources.files("streamer.meaning.data")


def _figures(name: str, f1: dict[str, float]) -> str:
    classes = "  ".join(f"{k} {100 * v:.1f}" for k, v in f1.items() if k != "macro")
    return f"  {name}: macro-F1 {100 * f1['macro']:.1f}  ({classes})"


#: Set in the child that trains with numpy's kernels pinned, so it never starts another.
_PINNED: Final = "KANSEI_TRAIN_PINNED"


def _kernels_to_pin() -> list[str]:
    """numpy's kernels in this process that the shipped weights were not built with."""
    from streamer.meaning.kernels import wider_kernels

    return [] if os.environ.get(_PINNED) else wider_kernels()


def _run_pinned(args: argparse.Namespace, wider: list[str]) -> int:
    """Train in a child whose numpy uses no kernel wider than AVX2, passing its output on."""
    from streamer.meaning.kernels import pinned_environment

    print(f"kansei: numpy here uses {', '.join(wider)} kernels, which round differently "
          "from the AVX2 ones the shipped weights were built with; training in a child "
          "process with them turned off", file=sys.stderr, flush=True)
    env = {**pinned_environment(), _PINNED: "1", "PYTHONIOENCODING": "utf-8"}
    command = [sys.executable, "-m", "streamer", "train", "--goemotions",
               str(args.goemotions), "--out", str(args.out)]
    with subprocess.Popen(command, env=env, stdout=subprocess.PIPE, encoding="utf-8",
                          errors="replace") as child:
        assert child.stdout is not None
        try:
            # Passed on line by line through sys.stdout, which a caller may have replaced;
            # the progress lines go to the inherited stderr directly.
            for line in child.stdout:
                sys.stdout.write(line)
                sys.stdout.flush()
        except KeyboardInterrupt:
            # The console gave the child the same Ctrl-C: let it end before we do.
            child.wait()
            raise
    return child.returncode


def run(args: argparse.Namespace) -> int:
    wider = _kernels_to_pin()
    if wider:
        return _run_pinned(args, wider)
    from streamer.meaning.reader import READER_FILE, reader_from_arrays
    from streamer.meaning.train import (
        arrays_digest,
        chat_train,
        read_goemotions,
        read_labelled,
        reader_f1,
        train_arrays,
        write_arrays,
    )

    start = time.monotonic()

    def progress(message: str) -> None:
        print(f"[{time.monotonic() - start:6.1f} s] {message}", file=sys.stderr, flush=True)

    progress(f"reading {args.goemotions}")
    examples = read_goemotions(args.goemotions, "train") + chat_train()
    arrays = train_arrays(examples, progress=progress)
    data = _package_data()
    shipped = data.joinpath(READER_FILE)
    # read before writing: --out may be the shipped file itself (a checkout's rebuild)
    before = shipped.read_bytes() if shipped.is_file() else None
    write_arrays(args.out, arrays)
    digest = arrays_digest(arrays)
    progress(f"wrote {args.out} (arrays sha256 {digest})")
    reader = reader_from_arrays(arrays)
    print("the reader alone, top class, on dev sets:")
    dev = read_goemotions(args.goemotions, "dev", single_only=True)
    print(_figures(f"GoEmotions dev ({len(dev)} single-label lines)", reader_f1(reader, dev)))
    for name in ("reader_chat_dev.tsv", "reader_chat_styles_dev.tsv",
                 "reader_chat_situations_dev.tsv", "chat_dev.tsv"):
        lines = read_labelled(data.joinpath(name).read_text("utf-8"))
        print(_figures(f"{name} ({len(lines)} lines)", reader_f1(reader, lines)))
    same = before is not None and before == args.out.read_bytes()
    print(f"same as the shipped weights, byte for byte: {'yes' if same else 'no'}")
    return 0
