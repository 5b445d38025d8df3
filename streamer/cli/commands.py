"""The sub-commands of ``kansei``: one module ``streamer.cli.<name>_cmd`` each, with the
one-line summary ``kansei --help`` lists (written here once, so listing them needs no
module imported)."""

from __future__ import annotations

import argparse
import textwrap
from collections.abc import Mapping
from typing import Final

__all__ = ["COMMANDS", "HelpFormatter", "summary"]

#: name -> summary, in the order ``kansei --help`` lists them (the main job first).
COMMANDS: Final[Mapping[str, str]] = {
    "serve": "run the live engine: texts in, a moving face out to the viewer and avatar apps",
    "replay": "play a recording back to the viewer and avatar apps",
    "render": "draw the face for a text as an image, a video or a GIF",
    "au": "show what the face does for a text: emotions and Action Units",
    "emotions": "how strongly words relate to each basic emotion (correlations, eq. 7)",
    "evaluate": "measure the meaning model on a labelled word or chat-line file",
    "corrections": "list, undo or export the corrections of lines the face read wrong",
    "train": "rebuild the sentence reader's weights from GoEmotions and the shipped chat lines",
    "space": "build or describe the cached semantic space",
    "doctor": "check the set-up (dictionary, cache, ports, avatar apps) and say how to fix it",
    "bench": "measure speed and memory; prints JSON",
}


def summary(name: str) -> str:
    return COMMANDS[name]


class HelpFormatter(argparse.HelpFormatter):
    """Wraps descriptions like argparse does, but keeps example blocks as written: a
    paragraph whose lines are indented (``  kansei serve ...``) or that starts with a heading
    ending in ``:`` is left alone."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        out = []
        for paragraph in text.strip("\n").split("\n\n"):
            lines = paragraph.splitlines()
            if (len(lines) > 1 and lines[0].endswith(":")) or \
                    all(line.startswith("  ") for line in lines):
                out.append("\n".join(indent + line for line in lines))
            else:
                out.append(textwrap.fill(" ".join(lines), width, initial_indent=indent,
                                         subsequent_indent=indent))
        return "\n\n".join(out)
