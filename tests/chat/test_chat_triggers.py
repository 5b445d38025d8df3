"""Trigger specs and matching (pure), and the chat commands' parser."""

from __future__ import annotations

from pathlib import Path

import pytest

from streamer.chat.commands import parse_command
from streamer.chat.events import Message, UserNotice
from streamer.chat.twitch import chat_line
from streamer.errors import ConfigError
from streamer.triggers import Line, Matcher, line_of, parse_flag, parse_table, parse_triggers
from streamer.triggers.matcher import MAX_USERS, NAMED_KEY


def _one(**table: object) -> Matcher:
    return Matcher([parse_table({"name": "t", "emotion": "happiness", **table})])


def _fires(matcher: Matcher, line: Line, t: float = 100.0) -> bool:
    return any(d.fired for d in matcher.match(line, t))


def test_each_match_kind() -> None:
    assert _fires(_one(command="!hug"), Line("!HUG @bob"))
    assert not _fires(_one(command="!hug"), Line("give a !hug"))
    assert _fires(_one(word="hype"), Line("so much HYPE!"))
    assert not _fires(_one(word="hype"), Line("hyped"))
    assert _fires(_one(emote="PogChamp"), Line("x", emotes=("PogChamp",)))
    assert _fires(_one(emote="PogChamp"), Line("what a pogchamp"))
    assert _fires(_one(regex=r"\bgg+\b"), Line("ggggg wp"))
    assert _fires(_one(reward="abc-123"), Line("", reward="abc-123"))
    assert not _fires(_one(reward="abc-123"), Line("abc-123"))
    assert _fires(_one(bits=100), Line("Cheer", bits=500))
    assert not _fires(_one(bits=100), Line("Cheer", bits=99))
    assert _fires(_one(event="gift"), Line("", kind="submysterygift"))
    assert _fires(_one(event=["raid", "sub"]), Line("", kind="raid"))
    assert not _fires(_one(event="raid"), Line("raid!"))
    assert _fires(_one(role=["moderator", "vip"]), Line("hi", roles=frozenset({"vip"})))
    assert not _fires(_one(role="broadcaster"), Line("hi", roles=frozenset({"subscriber"})))
    both = _one(command="!so", role="moderator")
    assert not _fires(both, Line("!so x")) and _fires(both, Line("!so x",
                                                                  roles=frozenset({"moderator"})))


def test_cooldowns_per_trigger_and_per_viewer() -> None:
    m = _one(command="!hug", cooldown=10, user_cooldown=60)
    alice, bob = Line("!hug", user="alice"), Line("!hug", user="bob")
    assert [d.fired for d in m.match(alice, 0.0)] == [True]
    [held] = m.match(bob, 5.0)
    assert not held.fired and held.held == "cooldown" and held.ready_in == pytest.approx(5.0)
    assert _fires(m, bob, 10.0)
    [held] = m.match(alice, 30.0)
    assert held.held == "user_cooldown" and held.ready_in == pytest.approx(30.0)
    assert _fires(m, alice, 60.0)
    assert m.fired["t"] == 3 and m.held["t"] == 2


def test_priority_orders_triggers_and_one_line_fires_one() -> None:
    low = parse_table({"name": "low", "word": "hype", "emotion": "surprise", "priority": 1})
    high = parse_table({"name": "high", "word": "hype", "emotion": "happiness",
                        "priority": 5, "cooldown": 30})
    m = Matcher([low, high])
    assert [(d.trigger.name, d.fired) for d in m.match(Line("hype"), 0.0)] == [("high", True)]
    # high is cooling down: it is told as held, and the next one fires.
    assert [(d.trigger.name, d.fired, d.held) for d in m.match(Line("hype"), 10.0)] == [
        ("high", False, "cooldown"), ("low", True, None)]


def test_the_viewer_table_is_bounded() -> None:
    m = _one(word="x", cooldown=0.001, user_cooldown=1.0)
    for i in range(MAX_USERS + 50):
        m.match(Line("x", user=f"u{i}"), float(i))
    assert len(m._users) <= MAX_USERS


def test_a_reload_keeps_the_cooldowns_of_the_triggers_kept() -> None:
    m = _one(command="!hug", cooldown=10)
    m.match(Line("!hug"), 0.0)
    kept = m.replaced([parse_table({"name": "t", "command": "!hug", "emotion": "anger",
                                    "cooldown": 10})])
    [held] = kept.match(Line("!hug"), 5.0)
    assert held.held == "cooldown" and kept.fired["t"] == 1


def test_the_flag_form() -> None:
    hug = parse_flag("!hug=happiness:0.8:3s")
    assert (hug.name, hug.match.command, hug.action.emotion, hug.action.strength,
            hug.action.hold) == ("hug", "!hug", "happiness", 0.8, 3.0)
    assert hug.action.target is not None and hug.action.target.emotions["happiness"] == 0.8
    both = parse_flag("reward:abc=surprise+vts:Wave+vrchat:Hug:1+vmc:Joy:0.5+speak")
    assert both.match.reward == "abc" and both.action.vts_hotkey == "Wave"
    assert (both.action.vrchat, both.action.vmc, both.action.value) == ("Hug", "Joy", 0.5)
    assert both.action.speak
    assert parse_flag("bits:100=happiness").match.bits == 100
    assert parse_flag("re:^(lol)+$=happiness").match.regex is not None
    assert parse_flag("event:raid=surprise:1").match.events == frozenset({"raid"})
    assert parse_flag("hype=happiness").match.word == "hype"


@pytest.mark.parametrize(("value", "words"), [
    ({"command": "!hug", "dance": "yes"}, "unknown action or key 'dance'"),
    ({"command": "!hug"}, "does nothing: give an action"),
    ({"emotion": "happiness"}, "matches nothing"),
    ({"regex": "([a-z", "emotion": "happiness"}, "is not a regular expression"),
    ({"command": "!a", "emotion": "happiness", "cooldown": 0}, "cooldown must be a positive"),
    ({"command": "!a", "emotion": "happiness", "cooldown": -3}, "cooldown must be a positive"),
    ({"command": "!a", "emotion": "happiness", "cooldown": "5"}, "cooldown must be a positive"),
    ({"command": "!a", "emotion": "glee"}, "unknown emotion 'glee'"),
    ({"role": "king", "emotion": "happiness"}, "unknown role 'king'"),
    ("!hug=dance", "unknown action 'dance'"),
    ("!hug", "expected MATCH=ACTION"),
])
def test_bad_triggers_are_one_line_errors(value: object, words: str) -> None:
    with pytest.raises(ConfigError, match=words) as caught:
        parse_triggers([value])
    assert "\n" not in str(caught.value)


def test_a_trigger_asked_for_by_name_fires_whatever_its_match_keeps_its_cooldown() -> None:
    matcher = Matcher(parse_triggers([{"name": "hug", "command": "!hug", "emotion": "happiness",
                                       "cooldown": 10},
                                      {"name": "other", "word": "hi", "emotion": "anger"}]))
    (fired,) = matcher.match(line_of("", "bot", {NAMED_KEY: "hug"}), 100.0)
    assert fired.fired and fired.trigger.name == "hug"
    (held,) = matcher.match(Line("hi there", named="hug"), 105.0)
    assert (held.fired, held.held) == (False, "cooldown")  # "hi" does not fire "other"
    assert matcher.match(Line("hi", named="nope"), 200.0) == []


def test_the_streamerbot_action_in_a_table_and_a_flag() -> None:
    table = parse_table({"reward": "Hug me", "streamerbot": "Confetti"})
    assert table.action.outputs == (("streamerbot", "Confetti"),)
    flag = parse_flag("!hug=happiness+streamerbot:Hug me")
    assert flag.action.streamerbot == "Hug me" and flag.action.emotion == "happiness"
    with pytest.raises(ConfigError, match="streamerbot must not be empty"):
        parse_table({"command": "!x", "streamerbot": "  "})


def test_two_triggers_with_one_name_are_refused() -> None:
    with pytest.raises(ConfigError, match="two triggers are named 'hug'"):
        parse_triggers(["!hug=happiness", {"command": "!hug", "emotion": "anger"}])


def test_a_chat_lines_tags_reach_the_matcher() -> None:
    tags = {"badges": "vip/1,subscriber/6", "custom-reward-id": "r-42", "bits": "250",
            "display-name": "Alice", "emotes": "25:0-4"}
    line = chat_line(Message("#c", "alice", "Kappa !hug", tags))
    assert line.reward == "r-42" and line.roles == ("vip", "subscriber")
    from streamer.chat.bridge import text_event
    from streamer.chat.policy import Verdict

    event = text_event(line, Verdict(True, "taken", line.text), "twitch", "twitch:#c")
    seen = line_of(event.text, event.client, event.meta)
    assert seen == Line("Kappa !hug", "alice", "message", 250, "r-42",
                        frozenset({"vip", "subscriber"}), ("Kappa",))
    raid = chat_line(UserNotice("#c", "", {"msg-id": "raid", "login": "bob"}))
    assert line_of("", "", text_event(raid, Verdict(True, "taken", ""), "twitch",
                                      "twitch:#c").meta).kind == "raid"


def test_chat_commands() -> None:
    assert parse_command("!kansei pause", "!kansei", ()) == {"paused": True}
    assert parse_command("!KANSEI resume", "!kansei", ()) == {"paused": False}
    assert parse_command("!kansei cap anger 0.4", "!kansei", ()) == {"caps": {"anger": 0.4}}
    assert parse_command("!kansei off disgust", "!kansei", ("anger",)) == {
        "off": ["anger", "disgust"]}
    assert parse_command("!kansei on anger", "!kansei", ("anger",)) == {"off": []}
    assert parse_command("!kansei hold 3", "!kansei", ()) == {"hold": 3.0}
    assert parse_command("!kansei mood 0.5", "!kansei", ()) == {"mood_weight": 0.5}
    assert parse_command("!hug", "!kansei", ()) is None
    with pytest.raises(ConfigError, match="expected pause"):
        parse_command("!kansei dance", "!kansei", ())
    with pytest.raises(ConfigError, match="not a number"):
        parse_command("!kansei cap anger lots", "!kansei", ())


def test_the_manuals_examples_load(tmp_path: Path) -> None:
    """Every TOML example of the triggers page is a config file that loads."""
    import re

    from adapters.registry import specs
    from streamer.engine.settings import load_settings

    page = Path(__file__).resolve().parents[2] / "docs" / "streaming" / "triggers.md"
    blocks = re.findall(r"```toml\n(.*?)```", page.read_text(), re.S)
    names: list[str] = []
    for n, block in enumerate(blocks):
        text = "\n".join(line.strip() for line in block.splitlines())
        if "[inputs.chat]" in text:
            text += '\nchannels = ["twitch:somechannel"]\n'
        config = tmp_path / f"example{n}.toml"
        config.write_text(text)
        settings = load_settings(config, None, specs())
        names += [t.name for t in settings.triggers]
    assert {"hug", "glow", "cheer", "subs", "raid", "pog", "laugh", "vip-wave"} <= set(names)
