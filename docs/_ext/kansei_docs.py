"""Sphinx directives that write reference pages from the code itself.

``kansei-config``
    every config-file section and key (engine and adapters): TOML key, flag, type, default,
    what it does — from :mod:`streamer.engine.settings` and :mod:`adapters.registry`. A
    section checked as one dataclass (``[animation]``) gets a row per field, described by the
    field's ``#:`` comment (read with Sphinx's own source analyser, as autodoc reads them).
``kansei-help``
    the ``--help`` text of every ``kansei`` sub-command, as the program prints it.
``kansei-param-spec``
    the synthesis parameters' table (:mod:`streamer.expression.paramspec`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from collections.abc import Iterable
from contextlib import redirect_stdout
from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.pycode import ModuleAnalyzer

#: A dataclass field's annotation -> the TOML type a config file gives it.
_TOML_TYPES = {"float": "number", "int": "integer", "bool": "boolean", "str": "string",
               "tuple[str, ...]": "array of strings"}


def _table(headers: list[str], rows: Iterable[list[str]], widths: list[int]) -> nodes.table:
    table = nodes.table()
    group = nodes.tgroup(cols=len(headers))
    table += group
    for width in widths:
        group += nodes.colspec(colwidth=width)
    head = nodes.thead()
    group += head
    head += _row(headers)
    body = nodes.tbody()
    group += body
    for row in rows:
        body += _row(row)
    return table


def _row(cells: list[str]) -> nodes.row:
    row = nodes.row()
    for text in cells:
        entry = nodes.entry()
        para = nodes.paragraph()
        if text.startswith("`") and text.endswith("`") and len(text) > 1:
            para += nodes.literal(text=text.strip("`"))
        else:
            para += nodes.Text(text)
        entry += para
        row += entry
    return row


def _default(value: Any) -> str:
    if value is None:
        return "unset"
    if value == ():
        return "[]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return "`[" + ", ".join(f'"{v}"' for v in value) + "]`"
    return f"`{value}`"


def _serve_flags() -> dict[str, str]:
    """``kansei serve``'s own flags (not a section's) by destination: ``{"seed": "--seed"}``."""
    from streamer.cli import build_parser

    parser = build_parser(["serve"])
    serve = next(a for a in parser._actions if a.dest == "command").choices["serve"]
    return {a.dest: a.option_strings[0] for a in serve._actions if a.option_strings}


def _dataclass_rows(cls: Any) -> list[list[str]]:
    """One row per field of ``cls``: key, flag, type, default and its ``#:`` comment.

    Raises ``ValueError`` naming a field that has no comment, so a new field cannot reach
    the manual undescribed."""
    docs = ModuleAnalyzer.for_module(cls.__module__).find_attr_docs()
    flags = _serve_flags()
    rows = []
    for f in dataclasses.fields(cls):
        text = " ".join(line.strip() for line in docs.get((cls.__qualname__, f.name), ()))
        if not text.strip():
            raise ValueError(f"{cls.__qualname__}.{f.name} has no #: comment to document it")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        flag = f"`{flags[f.name]}`" if f.name in flags else "(file only)"
        rows.append([f"`{f.name}`", flag, _TOML_TYPES.get(str(f.type), str(f.type)),
                     _default(default), text.strip()])
    return rows


class KanseiConfig(Directive):
    has_content = False

    def run(self) -> list[nodes.Node]:
        from adapters.registry import specs
        from streamer.engine.settings import CORE_SECTIONS

        out: list[nodes.Node] = []
        adapters = {spec.section.name: spec for spec in specs()}
        sections = [*CORE_SECTIONS, *(s for spec in specs() for s in spec.sections)]
        for section in sections:
            title = f"[{section.name}]" if section.name else "top level"
            sect = nodes.section(ids=[nodes.make_id(f"config-{section.name or 'top'}")])
            sect += nodes.title(text=f"{title} — {section.title}")
            spec = adapters.get(section.name)
            notes = []
            if section.description:
                notes.append(section.description)
            if spec is not None:
                notes.append(f"Adapter `{spec.name}` ({spec.role}); commands: "
                             f"{', '.join(spec.commands)}.")
                if section.primary:
                    notes.append(f"Shorthand: `{section.name.rsplit('.', 1)[-1]} = ...` in the "
                                 f"parent table sets `{section.primary}`.")
            # A section checked as one dataclass (``[animation]``): its fields are the keys.
            checked_as = getattr(section.table, "__self__", None)
            fields = isinstance(checked_as, type) and dataclasses.is_dataclass(checked_as)
            if section.table is not None and not section.options and not fields:
                raise self.error(f"[{section.name}]: no options and no dataclass to list")
            if fields:
                notes.append("A value out of its range is a one-line error that gives the "
                             "range.")
            for note in notes:
                para = nodes.paragraph()
                para += nodes.Text(note)
                sect += para
            if section.options:
                rows = [[f"`{o.key}`", f"`{o.flag}`" if o.flag else "(file only)", o.toml,
                         _default(o.default), o.help] for o in section.options]
                sect += _table(["key", "flag", "type", "default", "what it does"], rows,
                               [14, 16, 10, 14, 46])
            elif fields:
                try:
                    rows = _dataclass_rows(checked_as)
                except ValueError as exc:
                    raise self.error(str(exc)) from None
                sect += _table(["key", "flag", "type", "default", "what it does"], rows,
                               [22, 10, 10, 12, 46])
            out.append(sect)
        return out


class KanseiHelp(Directive):
    has_content = False

    def run(self) -> list[nodes.Node]:
        from streamer.cli import COMMANDS, build_parser

        out: list[nodes.Node] = []
        for name in COMMANDS:
            buffer = io.StringIO()
            # What `kansei NAME --help` prints: argparse prints it and exits.
            with redirect_stdout(buffer), contextlib.suppress(SystemExit):
                build_parser([name]).parse_args([name, "--help"])
            sect = nodes.section(ids=[nodes.make_id(f"cli-{name}")])
            sect += nodes.title(text=f"kansei {name}")
            sect += nodes.literal_block(text=buffer.getvalue().rstrip())
            out.append(sect)
        return out


class KanseiParamSpec(Directive):
    has_content = False

    def run(self) -> list[nodes.Node]:
        from streamer.expression.paramspec import PARAM_SPECS

        rows = []
        for spec in PARAM_SPECS:
            bounds = "" if spec.minimum is None else \
                f"{'(' if spec.exclusive_minimum else '['}{spec.minimum:g}, {spec.maximum:g}]"
            if spec.choices:
                bounds = ", ".join(spec.choices)
            rows.append([f"`{spec.key}`", spec.label, spec.symbol, bounds,
                         _default(spec.default), spec.help])
        return [_table(["key", "plain name", "paper", "range", "default", "meaning"], rows,
                       [8, 14, 8, 12, 8, 50])]


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("kansei-config", KanseiConfig)
    app.add_directive("kansei-help", KanseiHelp)
    app.add_directive("kansei-param-spec", KanseiParamSpec)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
