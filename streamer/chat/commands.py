"""The broadcaster's and moderators' chat commands: ``!kansei pause`` and the like.

Off by default (``[inputs.chat] control_commands = true`` turns them on); the prefix is
``control_prefix`` (``!kansei``). Only the broadcaster and the channel's moderators are
obeyed; anyone else's command is just a command (it does not move the face either).

=====================================  ==========================================
``!kansei pause`` / ``resume``         pause the face / carry on
``!kansei cap EMOTION X``              that emotion never above X (0-1; 1: no cap)
``!kansei off EMOTION`` / ``on``       switch an emotion off / back on
``!kansei hold S`` / ``fade S``        seconds a reaction holds / fades
``!kansei mood W``                     the chat mood's weight (0-1)
``!kansei correct EMOTION [ID]``       the channel's last line read (or line ID)
                                       showed EMOTION (or ``calm``): a correction
``!kansei uncorrect``                  take back the channel's newest correction
=====================================  ==========================================

:func:`parse_command` is pure: the text and the controls as they are in, the control
changes out (checked by the engine as every other control change). :func:`parse_correction`
reads the two correction commands (docs/streaming/corrections.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from streamer.errors import ConfigError

__all__ = ["CORRECT_USAGE", "DEFAULT_PREFIX", "USAGE", "CorrectionCommand", "parse_command",
           "parse_correction"]

DEFAULT_PREFIX: Final = "!kansei"
CORRECT_USAGE: Final = "correct EMOTION [ID] | uncorrect"
USAGE: Final = ("pause | resume | cap EMOTION X | off EMOTION | on EMOTION | hold S | fade S "
                f"| mood W | {CORRECT_USAGE}")
_NUMBER_VERBS: Final = {"hold": "hold", "fade": "fade", "mood": "mood_weight"}


def _number(word: str, what: str) -> float:
    try:
        return float(word)
    except ValueError:
        raise ConfigError(f"{what}: {word!r} is not a number") from None


def parse_command(text: str, prefix: str, off: Sequence[str]) -> Mapping[str, Any] | None:
    """The control changes ``text`` asks for, or None if it is not a command of ``prefix``;
    :class:`ConfigError` for one that is, but wrong (the usage)."""
    words = text.split()
    if not words or words[0].casefold() != prefix.casefold():
        return None
    verb = words[1].casefold() if len(words) > 1 else ""
    args = words[2:]
    what = f"{prefix} {verb}".strip()
    if verb in ("pause", "resume") and not args:
        return {"paused": verb == "pause"}
    if verb == "cap" and len(args) == 2:
        return {"caps": {args[0].casefold(): _number(args[1], what)}}
    if verb in ("off", "on") and len(args) == 1:
        name = args[0].casefold()
        kept = [e for e in off if e != name]
        return {"off": [*kept, name] if verb == "off" else kept}
    if verb in _NUMBER_VERBS and len(args) == 1:
        return {_NUMBER_VERBS[verb]: _number(args[0], what)}
    raise ConfigError(f"{prefix}: expected {USAGE}")


@dataclass(frozen=True, slots=True)
class CorrectionCommand:
    """``!kansei correct EMOTION [ID]`` (``undo`` False) or ``!kansei uncorrect``."""

    emotion: str = ""
    line: int | None = None
    undo: bool = False


def parse_correction(text: str, prefix: str) -> CorrectionCommand | None:
    """The correction command ``text`` gives, or None if it is not one of ``prefix``;
    :class:`ConfigError` for one that is, but wrong (its usage). The emotion is checked
    where the correction is taken."""
    words = text.split()
    if len(words) < 2 or words[0].casefold() != prefix.casefold():
        return None
    verb, args = words[1].casefold(), words[2:]
    if verb == "uncorrect" and not args:
        return CorrectionCommand(undo=True)
    if verb == "correct" and len(args) in (1, 2):
        line = None
        if len(args) == 2:
            if not (args[1].isascii() and args[1].isdigit() and 0 < len(args[1]) <= 15):
                raise ConfigError(f"{prefix} correct: {args[1][:20]!r} is not a line id "
                                  "(the number the control page shows)")
            line = int(args[1])
        return CorrectionCommand(args[0][:40], line)
    if verb in ("correct", "uncorrect"):
        raise ConfigError(f"{prefix}: expected {CORRECT_USAGE}")
    return None
