"""Trigger specs: what a trigger matches, what it does, and how often it may.

In the config file, one ``[[triggers]]`` table per trigger; its match keys all have to hold
(``command = "!hug"`` with ``role = "moderator"``: the command, from a moderator)::

    [[triggers]]
    name = "hug"                 # shown in analysis messages, recordings, the control page
    command = "!hug"             # match: the line's first word (any case)
    emotion = "happiness"        # action: this emotion...
    strength = 0.8               # ...this strong (0-1)...
    hold = 3                     # ...held this many seconds
    cooldown = 30                # seconds before it fires again (anyone)
    user_cooldown = 120          # seconds before the same viewer fires it again
    priority = 1                 # 0: like a chat line; higher: tried first, not cut short

Match keys: ``command``, ``word`` (a word of the line, any case), ``emote`` (a Twitch emote
by name, or the word), ``regex`` (searched in the text), ``reward`` (a channel-point
reward's id, the IRC ``custom-reward-id`` tag), ``bits`` (at least this many),
``event`` (``sub``, ``resub``, ``gift``, ``raid``, or any USERNOTICE ``msg-id``), ``role``
(``broadcaster``, ``moderator``, ``vip``, ``subscriber``; a list: any of them).

Action keys: ``emotion`` + ``strength`` + ``hold``; ``vts_hotkey`` (a VTube Studio hotkey's
name or id); ``vts_expression`` (an expression file, e.g. ``Smile.exp3.json``, on for
``hold`` seconds); ``vrchat`` (an avatar parameter, set to ``value`` — typed by
``vrchat_type`` or the rig — and back to 0 after ``hold``); ``vmc`` (a blend-shape clip,
set to ``value`` for ``hold`` seconds); ``streamerbot`` (a Streamer.bot action's name or id,
run with ``DoAction`` through ``--chat streamerbot://...``); ``speak = true`` (read the line
as usual, and mouth it). Without ``hold``, an output action lasts
:data:`DEFAULT_ACTION_HOLD` seconds.

The flag form, for one-liners: ``--trigger MATCH=ACTION[+ACTION...]`` with MATCH one of
``!cmd``, ``word:W``, ``emote:E``, ``re:PATTERN``, ``reward:ID``, ``bits:N``, ``event:E``,
``role:R`` (a bare word: ``word:``), and ACTION one of ``EMOTION[:STRENGTH[:HOLDs]]``,
``vts:HOTKEY``, ``vts-expression:FILE``, ``vrchat:PARAM[:VALUE]``, ``vmc:CLIP[:VALUE]``,
``streamerbot:ACTION``, ``speak``; e.g. ``--trigger '!hug=happiness:0.8:3s+vts:Hug'``.
Its name is the match (``!hug`` -> ``hug``), the cooldown the default.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final

from streamer import checks
from streamer.animation.target import Target
from streamer.errors import ConfigError
from streamer.vocab import EMOTIONS

__all__ = ["DEFAULT_COOLDOWN", "EVENTS", "ROLES", "Action", "Match", "Trigger", "parse_flag",
           "parse_table", "parse_triggers"]

ROLES: Final = ("broadcaster", "moderator", "vip", "subscriber")
#: ``event`` names -> the USERNOTICE msg-ids they stand for (any other msg-id stands for
#: itself).
EVENTS: Final[Mapping[str, tuple[str, ...]]] = {
    "sub": ("sub",), "resub": ("resub",), "gift": ("subgift", "submysterygift"),
    "raid": ("raid",),
}
MATCH_KEYS: Final = ("command", "word", "emote", "regex", "reward", "bits", "event", "role")
ACTION_KEYS: Final = ("emotion", "vts_hotkey", "vts_expression", "vrchat", "vmc", "streamerbot",
                      "speak")
_OTHER_KEYS: Final = ("name", "strength", "hold", "value", "vrchat_type", "cooldown",
                      "user_cooldown", "priority")
VRCHAT_TYPES: Final = ("float", "int", "bool")
DEFAULT_COOLDOWN: Final = 5.0
#: Seconds a VTS expression, VRChat parameter or VMC clip stays set without a ``hold``.
DEFAULT_ACTION_HOLD: Final = 3.0
MAX_TRIGGERS: Final = 200
_MAX_PATTERN: Final = 500
_NAME: Final = re.compile(r"^[\w.:-]{1,60}$")


@dataclass(frozen=True, slots=True)
class Match:
    """Every set condition must hold."""

    command: str | None = None  # casefolded, with its prefix
    word: str | None = None  # casefolded
    emote: str | None = None
    regex: re.Pattern[str] | None = None
    reward: str | None = None
    bits: int = 0
    events: frozenset[str] = frozenset()
    roles: frozenset[str] = frozenset()


@dataclass(frozen=True, slots=True)
class Action:
    emotion: str | None = None
    strength: float = 1.0
    hold: float | None = None
    vts_hotkey: str | None = None
    vts_expression: str | None = None
    vrchat: str | None = None
    vmc: str | None = None
    #: a Streamer.bot action's name or id
    streamerbot: str | None = None
    value: float = 1.0
    #: the VRChat parameter's type (None: the rig's, else float)
    vrchat_type: str | None = None
    speak: bool = False
    #: the emotion's face, synthesised once (None without an emotion)
    target: Target | None = field(default=None, compare=False, repr=False)

    @property
    def outputs(self) -> tuple[tuple[str, str], ...]:
        """``(kind, name)`` of each action an output carries out."""
        return tuple((kind, name) for kind, name in (
            ("vts_hotkey", self.vts_hotkey), ("vts_expression", self.vts_expression),
            ("vrchat", self.vrchat), ("vmc", self.vmc), ("streamerbot", self.streamerbot))
            if name is not None)


@dataclass(frozen=True, slots=True)
class Trigger:
    name: str
    match: Match
    action: Action
    cooldown: float = DEFAULT_COOLDOWN
    user_cooldown: float | None = None
    priority: int = 1
    #: its place in the file (ties of priority go in file order)
    index: int = 0


def emotion_target(emotion: str, strength: float) -> Target:
    """The face of ``emotion`` alone, at ``strength`` (0-1): the paper's synthesis of a
    reading that is all this emotion."""
    from streamer.expression.synthesis import synthesise  # numpy: only when a trigger has one

    synthesis = synthesise({e: 1.0 if e == emotion else 0.0 for e in EMOTIONS})
    return Target.make(synthesis.intensity, {emotion: 1.0}, gain=strength)


def _name(value: Any, what: str) -> str:
    name = checks.text(value, what, max_len=60)
    if not _NAME.match(name):
        raise ConfigError(f"{what}: {name!r} is not a trigger name (letters, digits, _ . : -)")
    return name


def _word(value: Any, what: str) -> str:
    word = checks.text(value, what, max_len=100).strip()
    if len(word.split()) != 1:
        raise ConfigError(f"{what} must be one word, not {word!r}")
    return word


def _regex(value: Any, what: str) -> re.Pattern[str]:
    pattern = checks.text(value, what, max_len=_MAX_PATTERN)
    try:
        return re.compile(pattern)
    except re.error as exc:
        raise ConfigError(f"{what}: {pattern!r} is not a regular expression ({exc})") from None


def _events(value: Any, what: str) -> frozenset[str]:
    names = [value] if isinstance(value, str) else checks.list_of(
        lambda v, w: checks.text(v, w, max_len=60), value, what, max_items=20)
    out: set[str] = set()
    for name in names:
        name = checks.text(name, what, max_len=60).strip().lower()
        out.update(EVENTS.get(name, (name,)))
    return frozenset(out)


def _roles(value: Any, what: str) -> frozenset[str]:
    names = [value] if isinstance(value, str) else checks.list_of(
        lambda v, w: checks.text(v, w, max_len=40), value, what, max_items=len(ROLES))
    for name in names:
        if name not in ROLES:
            raise ConfigError(f"{what}: unknown role {name!r}; known: {', '.join(ROLES)}")
    return frozenset(names)


def _seconds(value: Any, what: str) -> float:
    if not checks.is_number(value) or not value > 0:
        raise ConfigError(f"{what} must be a positive number of seconds, not {value!r}")
    return checks.number(value, what, low=0.0, high=86_400.0, low_open=True)


def parse_table(table: Any, index: int = 0, what: str | None = None) -> Trigger:
    """One ``[[triggers]]`` table."""
    where = what or f"triggers[{index + 1}]"
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table (a [[triggers]] section)")
    known = (*MATCH_KEYS, *ACTION_KEYS, *_OTHER_KEYS)
    for key in table:
        if key not in known:
            kind = "action or key" if key not in MATCH_KEYS else "key"
            raise ConfigError(f"{where}: unknown {kind} {key!r}; matches: "
                              f"{', '.join(MATCH_KEYS)}; actions: {', '.join(ACTION_KEYS)}")
    get = table.get
    w = f"{where}."
    match = Match(
        command=_word(get("command"), w + "command").casefold() if "command" in table else None,
        word=_word(get("word"), w + "word").casefold() if "word" in table else None,
        emote=_word(get("emote"), w + "emote") if "emote" in table else None,
        regex=_regex(get("regex"), w + "regex") if "regex" in table else None,
        reward=checks.text(get("reward"), w + "reward", max_len=100).strip()
        if "reward" in table else None,
        bits=checks.integer(get("bits"), w + "bits", low=1, high=10_000_000, strict=True)
        if "bits" in table else 0,
        events=_events(get("event"), w + "event") if "event" in table else frozenset(),
        roles=_roles(get("role"), w + "role") if "role" in table else frozenset(),
    )
    if not any(k in table for k in MATCH_KEYS):
        raise ConfigError(f"{where} matches nothing: give one of {', '.join(MATCH_KEYS)}")
    if not any(k in table for k in ACTION_KEYS):
        raise ConfigError(f"{where} does nothing: give an action, one of "
                          f"{', '.join(ACTION_KEYS)}")
    emotion = get("emotion")
    if emotion is not None and emotion not in EMOTIONS:
        raise ConfigError(f"{w}emotion: unknown emotion {emotion!r}; known: "
                          f"{', '.join(EMOTIONS)}")
    strength = checks.number(get("strength", 1.0), w + "strength", low=0.0, high=1.0,
                             strict=True)
    hold = _seconds(get("hold"), w + "hold") if "hold" in table else None
    action = Action(
        emotion=emotion, strength=strength, hold=hold,
        vts_hotkey=checks.text(get("vts_hotkey"), w + "vts_hotkey", max_len=200)
        if "vts_hotkey" in table else None,
        vts_expression=checks.text(get("vts_expression"), w + "vts_expression", max_len=200)
        if "vts_expression" in table else None,
        vrchat=checks.text(get("vrchat"), w + "vrchat", max_len=200)
        if "vrchat" in table else None,
        vmc=checks.text(get("vmc"), w + "vmc", max_len=200) if "vmc" in table else None,
        streamerbot=checks.text(get("streamerbot"), w + "streamerbot", max_len=200).strip()
        if "streamerbot" in table else None,
        value=checks.number(get("value", 1.0), w + "value", low=-1.0, high=255.0, strict=True),
        vrchat_type=checks.choice(get("vrchat_type"), w + "vrchat_type", VRCHAT_TYPES)
        if "vrchat_type" in table else None,
        speak=checks.boolean(get("speak"), w + "speak") if "speak" in table else False,
        target=None if emotion is None else emotion_target(emotion, strength),
    )
    name = _name(get("name"), w + "name") if "name" in table else _default_name(match, index)
    return Trigger(
        name=name, match=match, action=action,
        cooldown=_seconds(get("cooldown", DEFAULT_COOLDOWN), w + "cooldown"),
        user_cooldown=_seconds(get("user_cooldown"), w + "user_cooldown")
        if "user_cooldown" in table else None,
        priority=checks.integer(get("priority", 1), w + "priority", low=0, high=100,
                                strict=True),
        index=index,
    )


def _default_name(match: Match, index: int) -> str:
    for value in (match.command and match.command.lstrip("!"), match.word, match.emote,
                  match.reward and f"reward:{match.reward}",
                  match.bits and f"bits:{match.bits}"):
        if value and _NAME.match(value):
            return value
    return f"trigger{index + 1}"


#: flag MATCH prefix -> table key
_FLAG_MATCHES: Final = {"word": "word", "emote": "emote", "re": "regex", "reward": "reward",
                        "bits": "bits", "event": "event", "role": "role"}


def parse_flag(value: Any, what: str = "--trigger", index: int = 0) -> Trigger:
    """One ``--trigger MATCH=ACTION[+ACTION...]``."""
    spec = checks.text(value, what, max_len=1000).strip()
    match_text, sep, actions = spec.rpartition("=")
    if not sep or not match_text or not actions:
        raise ConfigError(f"{what} {spec!r}: expected MATCH=ACTION, e.g. "
                          "'!hug=happiness:0.8:3s'")
    table: dict[str, Any] = {}
    if match_text.startswith("!"):
        table["command"] = match_text
    else:
        prefix, colon, rest = match_text.partition(":")
        key = _FLAG_MATCHES.get(prefix) if colon else None
        if key is None:
            table["word"] = match_text
        elif key == "bits":
            table["bits"] = checks.integer(rest, f"{what} bits", low=1)
        else:
            table[key] = rest
    for part in actions.split("+"):
        _flag_action(part.strip(), table, f"{what} {spec!r}")
    trigger = parse_table(table, index, f"{what} {spec!r}")
    return trigger


def _flag_action(part: str, table: dict[str, Any], what: str) -> None:
    kind, _, rest = part.partition(":")
    if part == "speak":
        table["speak"] = True
    elif kind == "vts" and rest:
        table["vts_hotkey"] = rest
    elif kind == "vts-expression" and rest:
        table["vts_expression"] = rest
    elif kind == "streamerbot" and rest:
        table["streamerbot"] = rest
    elif kind in ("vrchat", "vmc") and rest:
        name, _, number = rest.partition(":")
        table[kind] = name
        if number:
            table["value"] = checks.number(number, f"{what} value")
    elif kind in EMOTIONS:
        fields = rest.split(":") if rest else []
        if len(fields) > 2:
            raise ConfigError(f"{what}: {part!r} is EMOTION[:STRENGTH[:HOLDs]]")
        table["emotion"] = kind
        if fields:
            table["strength"] = checks.number(fields[0], f"{what} strength")
        if len(fields) == 2:
            table["hold"] = checks.number(fields[1].removesuffix("s"), f"{what} hold")
    else:
        raise ConfigError(f"{what}: unknown action {part!r}; actions: EMOTION[:STRENGTH"
                          "[:HOLDs]], vts:HOTKEY, vts-expression:FILE, vrchat:PARAM[:VALUE], "
                          "vmc:CLIP[:VALUE], streamerbot:ACTION, speak")


def parse_triggers(value: Any, what: str = "triggers") -> tuple[Trigger, ...]:
    """``[[triggers]]`` tables and ``--trigger`` strings, in order; names must differ."""
    items = checks.list_of(lambda v, w: v, value, what, max_items=MAX_TRIGGERS)
    out: list[Trigger] = []
    for index, item in enumerate(items):
        if isinstance(item, Trigger):
            out.append(item)  # already read (a flag merged into the file's list)
            continue
        out.append(parse_flag(item, "--trigger", index) if isinstance(item, str)
                   else parse_table(item, index))
    seen: set[str] = set()
    for trigger in out:
        if trigger.name in seen:
            raise ConfigError(f"{what}: two triggers are named {trigger.name!r}; give each "
                              "its own name")
        seen.add(trigger.name)
    # Indices in the final order (a flag's trigger comes after the file's).
    return tuple(Trigger(t.name, t.match, t.action, t.cooldown, t.user_cooldown, t.priority, i)
                 for i, t in enumerate(out))
