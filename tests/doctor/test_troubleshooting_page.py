"""The Troubleshooting page quotes only messages the code can print.

Every definition-list term of docs/troubleshooting.md written as code is a message. It must
match, as a whole, one string of the source (streamer/, adapters/, web_viewer/*.js) in which
the variable parts — f-string fields, ``%s`` of log calls, ``${…}`` of JS templates, names
concatenated in — may be anything, the page's examples or ``...``. The wrappers the code puts
around messages are taken off first: ``kansei: error:`` and ``kansei: warning:`` (the command
line, and the log records it prints), ``kansei: line
N:`` (a refused stdin line), a log line's ``LEVEL logger:`` (the logger must be a module) and
the viewer's ``code:`` (a wire error code). A message that only matches a string with little
fixed text proves nothing, so such strings (under 8 fixed characters besides a leading
``kansei:``) are not used.
"""

from __future__ import annotations

import ast
import itertools
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import ROOT

from streamer.wire.messages import ERROR_CODES

PAGE = ROOT / "docs" / "troubleshooting.md"
_MIN_FIXED = 8
_WILD = "\0"
_PERCENT = re.compile(r"%[-#0 +]*\d*(?:\.\d+)?[sdrfgx]")
_JS_STRING = re.compile(r'"((?:[^"\\\n]|\\.)*)"|\'((?:[^\'\\\n]|\\.)*)\'|`((?:[^`\\]|\\.)*)`')
_JS_FIELD = re.compile(r"\$\{[^}]*\}")
_TERM = re.compile(r"^(`+) ?(.+?) ?\1$")
_LOG = re.compile(r"^(?:DEBUG|INFO|WARNING|ERROR|CRITICAL) ([a-z_][a-z0-9_.]*): ")


def _pieces(node: ast.AST) -> Iterator[str]:
    """A string expression as fixed text with ``_WILD`` where a value goes."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        yield _PERCENT.sub(_WILD, node.value)
    elif isinstance(node, ast.JoinedStr):
        for value in node.values:
            yield from _pieces(value) if isinstance(value, ast.Constant) else _WILD
    elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        yield from _pieces(node.left)
        yield from _pieces(node.right)
    else:
        yield _WILD


def _python_strings(path: Path) -> Iterator[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    inner: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr | ast.BinOp):
            inner.update(id(child) for child in ast.walk(node) if child is not node)
    for node in ast.walk(tree):
        if id(node) not in inner and (isinstance(node, ast.JoinedStr | ast.BinOp) or (
                isinstance(node, ast.Constant) and isinstance(node.value, str))):
            text = "".join(_pieces(node))
            if text.strip(_WILD):
                yield text


def _js_strings(path: Path) -> Iterator[str]:
    for match in _JS_STRING.finditer(path.read_text(encoding="utf-8")):
        yield _JS_FIELD.sub(_WILD, next(g for g in match.groups() if g is not None))


@pytest.fixture(scope="module")
def patterns() -> tuple[re.Pattern[str], ...]:
    """Every source string as a pattern. A module fixture, not a cache of each worker: the
    tests that use it then run on one worker (tests/fixtures/markers.py), and the source is
    parsed once (1.6 s of CPU), not in each of the four workers that ran some of them."""
    texts: set[str] = set()
    for folder in ("streamer", "adapters"):
        for path in (ROOT / folder).rglob("*.py"):
            texts.update(_python_strings(path))
    for path in (ROOT / "web_viewer").glob("*.js"):
        texts.update(_js_strings(path))
    out = []
    for text in texts:
        # "kansei: {line}" (how start-up lines are printed) would match any such line.
        fixed = text.removeprefix("kansei: ").replace(_WILD, "")
        if len(fixed) >= _MIN_FIXED:
            parts = [re.escape(part) for part in re.sub(f"{_WILD}+", _WILD, text).split(_WILD)]
            out.append(re.compile(".+?".join(parts), re.DOTALL))
    return tuple(out)


def _unwrap(message: str) -> str:
    for prefix in ("kansei: error: ", "kansei: warning: ",
                   *(f"{code}: " for code in ERROR_CODES)):
        if message.startswith(prefix):
            return message[len(prefix):]
    log = _LOG.match(message)
    if log:
        module = log.group(1).replace(".", "/")
        assert (ROOT / f"{module}.py").is_file(), f"no logger {log.group(1)}"
        return message[log.end():]
    return message


def quoted_messages(text: str) -> list[str]:
    """The code-formatted terms of the page's definition lists."""
    lines = text.splitlines()
    out = []
    for line, following in itertools.pairwise(lines):
        term = _TERM.match(line.strip())
        if following.startswith(": ") and term:
            out.append(term.group(2))
    return out


MESSAGES = quoted_messages(PAGE.read_text(encoding="utf-8"))


def test_the_page_quotes_many_messages() -> None:
    assert len(MESSAGES) >= 40
    assert len(MESSAGES) == len(set(MESSAGES)), "a message is listed twice"


@pytest.mark.parametrize("message", MESSAGES)
def test_each_quoted_message_is_one_the_code_prints(
        message: str, patterns: tuple[re.Pattern[str], ...]) -> None:
    body = _unwrap(message)
    assert any(p.fullmatch(body) for p in patterns), f"not in the source: {message}"


@pytest.mark.parametrize("invented", [
    "kansei: error: cannot bind 127.0.0.1:8765, the port is busy",
    "kansei: error: --osc 127.0.0.1:9000 refused",
    "kansei: error: the dictionary exploded",
    "WARNING streamer.nowhere: something odd",
    "bad_text: this text made the engine sad",
])
def test_an_invented_message_is_caught(invented: str,
                                       patterns: tuple[re.Pattern[str], ...]) -> None:
    try:
        body = _unwrap(invented)
    except AssertionError:
        return  # an unknown logger is caught too
    assert not any(p.fullmatch(body) for p in patterns)


def test_the_page_explains_kansei_doctor_and_leaves_room_for_the_adapters() -> None:
    text = PAGE.read_text(encoding="utf-8")
    assert "`kansei doctor`" in text and "kansei doctor --fix" in text
    for heading in ("### VTube Studio", "### VMC apps", "### VRChat", "### Chat"):
        assert heading in text
