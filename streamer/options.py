"""Settings as tables: each option is written once and becomes a flag, a config-file key and a
line of the configuration reference.

A :class:`Section` is one TOML table (``outputs.vmc``; ``""`` is the file's top level) with its
:class:`Option` s. The same table builds the ``argparse`` flags (:meth:`Section.add_flags`),
reads the flags back (:meth:`Section.from_args`) and reads the file (:func:`read_sections`),
so a key, its flag, its check and its help cannot drift apart. Adapters declare their own
section (:mod:`streamer.contract.registry`); the engine's are in
:mod:`streamer.engine.settings`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from streamer.checks import Check
from streamer.errors import ConfigError
from streamer.suggest import closest

__all__ = ["TAKES", "Option", "Section", "read_sections"]

#: How a flag takes its value -> the argparse keywords that say so.
TAKES: Final[Mapping[str, Mapping[str, Any]]] = {
    "value": {},
    "switch": {"action": "store_true", "default": None},
    # a flag that turns a default-on setting off (--no-spelling): False when given
    "negate": {"action": "store_false", "default": None},
    "append": {"action": "append"},
    "optional": {"nargs": "?"},
}


@dataclass(frozen=True, slots=True)
class Option:
    """One setting. ``check`` turns a raw value (a TOML value, or a flag's string) into the
    setting's type or raises :class:`ConfigError`; ``default`` is what applies when neither
    the file nor a flag sets it (documented, never checked)."""

    key: str
    check: Check
    help: str
    default: Any = None
    flag: str | None = None
    metavar: str | None = None
    takes: str = "value"
    #: the value of a ``takes="optional"`` flag given bare (``--preview``)
    const: Any = None
    #: a path in a config file is relative to that file's folder
    relative_path: bool = False
    #: the TOML type, for the reference ("string", "number", "boolean", "array of strings"…)
    toml: str = "string"
    #: the flag's own help where it reads differently from the key's (a ``negate`` flag
    #: says what turning the setting off does); None: ``help``
    flag_help: str | None = None

    def __post_init__(self) -> None:
        if self.takes not in TAKES:
            raise ValueError(f"option {self.key}: unknown takes {self.takes!r}")


@dataclass(frozen=True, slots=True)
class Section:
    """One TOML table of options. With ``primary``, a bare value where the table would be
    (``[outputs] record = "x.jsonl"``) is shorthand for ``{primary = value}``. ``table``
    replaces per-option checks with one check of the whole table (``[animation]``)."""

    name: str
    title: str
    options: tuple[Option, ...] = ()
    primary: str | None = None
    table: Callable[[Mapping[str, Any]], Any] | None = None
    description: str = ""
    #: keys that moved to another table: (old key, where it is now: ``"[viewer] avatar"``)
    moved: tuple[tuple[str, str], ...] = ()

    def option(self, key: str) -> Option:
        for option in self.options:
            if option.key == key:
                return option
        raise KeyError(key)

    def where(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def dest(self, option: Option) -> str:
        return "opt__" + self.where(option.key).replace(".", "__")

    # -- command line ---------------------------------------------------------------------
    def add_flags(self, parser: argparse.ArgumentParser,
                  only: Sequence[str] | None = None) -> None:
        """Add the section's flags (``only`` these keys, if given) as an argument group."""
        flagged = [o for o in self.options if o.flag is not None
                   and (only is None or o.key in only)]
        if not flagged:
            return
        group = parser.add_argument_group(self.title)
        for option in flagged:
            assert option.flag is not None
            kwargs: dict[str, Any] = dict(TAKES[option.takes])
            kwargs.setdefault("default", None)
            if option.takes == "optional":
                kwargs["const"] = option.const
            if option.takes not in ("switch", "negate") and option.metavar is not None:
                kwargs["metavar"] = option.metavar
            group.add_argument(option.flag, dest=self.dest(option), help=_flag_help(option),
                               **kwargs)

    def from_args(self, args: argparse.Namespace) -> dict[str, Any]:
        """The checked values of the flags given (others absent)."""
        out: dict[str, Any] = {}
        for option in self.options:
            if option.flag is None:
                continue
            raw = getattr(args, self.dest(option), None)
            if raw is not None:
                out[option.key] = option.check(raw, option.flag)
        return out

    # -- config file ----------------------------------------------------------------------
    def from_table(self, value: Any, base: Path | None,
                   tables: Iterable[str] = ()) -> dict[str, Any]:
        """The checked values of one TOML table (or of its shorthand); ``tables`` are the
        tables inside it, named in the message about an unknown key."""
        if not isinstance(value, dict):
            if self.primary is None:
                raise ConfigError(f"config: [{self.name}] must be a table")
            value = {self.primary: value}
        if self.table is not None:
            return {"": self.table(value)}
        known = {o.key: o for o in self.options}
        out: dict[str, Any] = {}
        for key, raw in value.items():
            option = known.get(key)
            moved = dict(self.moved).get(key)
            if option is None and moved is not None:
                raise ConfigError(f"config: {self.where(key)} is now {moved}: move it there")
            if option is None:
                raise _unknown(self.where(key), known, tables)
            checked = option.check(raw, self.where(key))
            if option.relative_path and base is not None:
                checked = _relative_to(base, checked)
            out[key] = checked
        return out


def _relative_to(base: Path, value: Any) -> Any:
    """A config file's relative path(s), taken from the file's folder."""
    if isinstance(value, Path):
        return value if value.is_absolute() else base / value
    if isinstance(value, tuple):
        return tuple(_relative_to(base, item) for item in value)
    return value


def _flag_help(option: Option) -> str:
    text = option.help if option.flag_help is None else option.flag_help
    if option.default is None or option.takes in ("switch", "negate") or option.default == ():
        return text
    return f"{text} (default {option.default})".replace("%", "%%")


def _lookup(data: Mapping[str, Any], name: str) -> tuple[bool, Any]:
    node: Any = data
    for part in name.split("."):
        if not isinstance(node, dict) or part not in node:
            return False, None
        node = node[part]
    return True, node


def read_sections(data: Mapping[str, Any], sections: Sequence[Section],
                  base: Path | None) -> dict[str, dict[str, Any]]:
    """Every section present in ``data`` (a parsed TOML file), checked; unknown keys and
    tables anywhere are a :class:`ConfigError` (typos never pass silently)."""
    _check_known(data, sections)
    out: dict[str, dict[str, Any]] = {}
    for section in sections:
        if section.name == "":
            top = {k: v for k, v in data.items() if not _is_parent(k, sections)}
            out[""] = section.from_table(top, base, _children("", sections))
            continue
        found, value = _lookup(data, section.name)
        if found:
            if isinstance(value, dict) and section.primary is None and section.table is None:
                value = {k: v for k, v in value.items() if not _is_parent(
                    f"{section.name}.{k}", sections)}
            out[section.name] = section.from_table(value, base)
    return out


def _is_parent(name: str, sections: Iterable[Section]) -> bool:
    """Whether ``name`` is a section or holds one (``outputs`` holds ``outputs.vmc``)."""
    return any(s.name == name or s.name.startswith(name + ".") for s in sections if s.name)


def _check_known(data: Mapping[str, Any], sections: Sequence[Section], prefix: str = "") -> None:
    names = {s.name for s in sections}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if name in names:
            continue  # a section: its own table checks its keys
        if _is_parent(name, sections):
            if not isinstance(value, dict):
                raise ConfigError(f"config: [{name}] must be a table")
            _check_known(value, sections, name + ".")
            continue
        enclosing = prefix[:-1]
        if enclosing in names:
            continue  # a plain key of the enclosing section, checked there
        raise _unknown(name, (), _children(prefix, sections))


def _children(prefix: str, sections: Iterable[Section]) -> list[str]:
    """The tables directly inside the table ``prefix`` (``""``: the file's top level, whose
    tables include ``outputs``, ``ws``...)."""
    return sorted({s.name[len(prefix):].split(".")[0] for s in sections
                   if s.name and s.name.startswith(prefix) and s.name != prefix[:-1]})


def _unknown(name: str, keys: Iterable[str], tables: Iterable[str]) -> ConfigError:
    """The one-line error for an unknown key: the closest name, then every known one."""
    keys, tables = sorted(keys), sorted(tables)
    prefix, _, key = name.rpartition(".")
    known = [*keys, *(f"[{prefix + '.' if prefix else ''}{t}]" for t in tables)]
    close = closest(key, [*keys, *tables])
    hint = f" (did you mean {prefix + '.' if prefix else ''}{close}?)" if close else ""
    return ConfigError(f"config: unknown key {name}{hint}; known: {', '.join(known) or '(none)'}")
