"""Speech: words -> phones (CMUdict + fallbacks) -> timed, coarticulated visemes and jaw."""

from __future__ import annotations

import itertools
import json
import logging
import zlib
from pathlib import Path

import pytest

from streamer.animation import AnimationConfig, Animator, Target, kept_lexicon, pronunciation
from streamer.animation.articulation import parse_phone_table, phone_table
from streamer.animation.pronunciation import (
    LETTERS_PATH,
    Lexicon,
    Pause,
    Pronunciations,
    Word,
    _load_letters,
    default_lexicon,
    find_cmudict,
    read_line,
)
from streamer.animation.speech import MAX_SPEAK_SECONDS, SpeechTrack, layout
from streamer.errors import ConfigError, InputError
from streamer.tomlfile import read_toml
from streamer.vocab import VISEMES

QUIET = AnimationConfig(idle=False)
FPS = 60


def _v(track: SpeechTrack | Animator, t: float) -> dict[str, float]:
    if isinstance(track, Animator):
        return dict(track.sample(t).visemes)
    return dict(zip(VISEMES, track.sample(t).visemes, strict=True))


def _segment_of(line: object, index: int) -> tuple[float, float]:
    starts, ends = line.starts, line.ends  # type: ignore[attr-defined]
    return starts[index], ends[index]


def _words(text: str) -> list[Word]:
    return [w for w in read_line(text) if isinstance(w, Word)]


def _symbols(text: str) -> list[str]:
    return [" ".join(p.symbol for p in w.phones) for w in _words(text)]


# -- pronunciation ------------------------------------------------------------------------

def test_the_dictionary_is_cmudict_from_the_installed_package() -> None:
    path = find_cmudict()
    assert path is not None and path.name == "cmudict.dict"
    lex = default_lexicon()
    assert len(lex) > 120_000
    assert _symbols("hello world") == ["HH AH L OW", "W ER L D"]
    [hello] = _words("Hello")
    assert hello.source == "dictionary" and hello.syllables == 2
    assert [p.stress for p in hello.phones if p.is_vowel] == [0, 1]


def test_the_compact_table_answers_as_a_dict_would() -> None:
    pairs = {"read": "R IY1 D", "a": "AH0", "zebra": "Z IY1 B R AH0", "'bout": "B AW1 T",
             "read's": "R IY1 D Z"}
    table = Pronunciations(pairs)
    assert dict(table) == pairs and len(table) == 5
    assert list(table) == sorted(pairs)
    for word, phones in pairs.items():
        assert table[word] == phones and word in table
    for absent in ("", "b", "reads", "zebras", "zz", "'"):
        assert absent not in table and table.get(absent) is None
    assert len(Pronunciations({})) == 0 and Pronunciations({}).get("a") is None
    accented = Pronunciations({"café": "K AE0 F EY1", "cafe": "K AE1 F", "zoë": "Z OW1 IY0"})
    assert dict(accented) == {"café": "K AE0 F EY1", "cafe": "K AE1 F", "zoë": "Z OW1 IY0"}


def _dictionary(folder: Path) -> Path:
    path = folder / "cmudict.dict"
    path.write_text("hello HH AH0 L OW1\nread R EH1 D\nread(2) R IY1 D\nzoë Z OW1 IY0\n"
                    "abc EY1 B IY1 S IY1 # letters\n", encoding="utf-8")
    return path


def test_the_dictionary_is_kept_compact_in_the_cache_and_read_back(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    source = _dictionary(tmp_path)
    cache = tmp_path / "cache"
    parsed = pronunciation._kept_cmudict(source, cache)
    assert dict(parsed) == dict(pronunciation.load_cmudict(source))
    kept = kept_lexicon.copy_path(cache, source)
    assert kept is not None and list(cache.iterdir()) == [kept]

    def no_parse(path: Path) -> Pronunciations:
        raise AssertionError("parsed again")

    monkeypatch.setattr(pronunciation, "load_cmudict", no_parse)
    assert dict(pronunciation._kept_cmudict(source, cache)) == dict(parsed)


@pytest.mark.parametrize("damage", ["truncated", "a byte changed", "another key",
                                    "a phone line fewer", "not ours", "nested too deep"])
def test_a_copy_that_is_not_ours_is_parsed_again_and_replaced(
        tmp_path: Path, damage: str, caplog: pytest.LogCaptureFixture) -> None:
    source = _dictionary(tmp_path)
    cache = tmp_path / "cache"
    expected = dict(pronunciation._kept_cmudict(source, cache))
    path = kept_lexicon.copy_path(cache, source)
    assert path is not None
    raw = path.read_bytes()
    head, _, body = raw.partition(b"\n")
    fields = json.loads(head)
    if damage == "truncated":
        raw = raw[:-5]
    elif damage == "a byte changed":
        raw = raw.replace(b"HH", b"HX")
    elif damage == "another key":
        raw = json.dumps({**fields, "key": "0" * 20}).encode() + b"\n" + body
    elif damage == "a phone line fewer":  # a CRC-32 of its own: the line count is checked
        body = body.removesuffix(b"\n").rpartition(b"\n")[0] + b"\n"
        fields["crc32"] = zlib.crc32(body)
        raw = json.dumps(fields).encode() + b"\n" + body
    elif damage == "not ours":
        raw = b"\x80\x04 a pickle, perhaps"
    elif damage == "nested too deep":
        raw = b"[" * 500 + b"]" * 500 + b"\n" + body
    path.write_bytes(raw)
    with caplog.at_level(logging.WARNING, logger="streamer.animation"):
        assert dict(pronunciation._kept_cmudict(source, cache)) == expected
    assert "parsing the dictionary again" in caplog.text
    assert kept_lexicon.read_copy(cache, source) is not None, "replaced"


def test_a_changed_dictionary_gets_a_new_copy_and_a_folder_not_written_costs_the_parse(
        tmp_path: Path) -> None:
    source = _dictionary(tmp_path)
    cache = tmp_path / "cache"
    pronunciation._kept_cmudict(source, cache)
    source.write_text("hello HH EH1 L OW0\n", encoding="utf-8")
    assert dict(pronunciation._kept_cmudict(source, cache)) == {"hello": "HH EH1 L OW0"}
    blocked = tmp_path / "file-not-folder"
    blocked.write_text("x", encoding="utf-8")
    assert dict(pronunciation._kept_cmudict(source, blocked / "cache")) == {
        "hello": "HH EH1 L OW0"}


@pytest.mark.parametrize(
    ("token", "phones", "source"),
    [
        ("kekw", "K EH K W", "letters"),  # a chat word no dictionary holds
        ("sooooo", "S OW", "dictionary"),  # elongation undone
        ("goooood", "G UH D", "dictionary"),
        ("GG", "JH IY JH IY", "spelled"),  # unknown all-caps acronym: spelt out
        ("2", "T UW", "dictionary"),  # digits read as words
        ("PogChamp", "P AA G CH AE M P", "dictionary"),  # CamelCase emote name
        ("café", "K AH F EY", "dictionary"),  # accents stripped
        ("zorbleflux", "Z AO R B L EH F L AH K S", "letters"),
    ],
)
def test_unknown_words_fall_back(token: str, phones: str, source: str) -> None:
    [word] = _words(token)
    assert " ".join(p.symbol for p in word.phones) == phones
    assert word.source == source
    assert sum(p.stress == 1 for p in word.phones) >= 1


def test_lines_keep_pauses_and_drop_what_is_not_said() -> None:
    items = read_line("Hi, chat! 🎉 @mod see https://x.io")
    kinds = [type(i).__name__ if isinstance(i, Pause) else i.text for i in items]
    assert kinds[:4] == ["Hi", "Pause", "chat", "Pause"]
    assert [i.kind for i in items if isinstance(i, Pause)][:2] == ["comma", "sentence"]
    assert read_line("🎉🎉 !!! ...") == ()


def test_kana_are_read_by_their_vowels_and_other_scripts_babble() -> None:
    [word] = _words("あいうえお")
    assert [p.symbol for p in word.phones] == ["AA", "IY", "UW", "EH", "OW"]
    assert word.source == "kana" and word.syllables == pytest.approx(5 * 6.19 / 7.84)
    [kya] = _words("きゃー")
    assert [p.symbol for p in kya.phones] == ["K", "Y", "AA", "AA"]
    [kanji] = _words("草")
    assert kanji.source == "babble" and kanji.syllables > 0
    assert _words("草") == _words("草"), "babble is deterministic"


def test_the_spelling_rules_file_is_checked(tmp_path: Path) -> None:
    assert _load_letters(LETTERS_PATH).graphemes
    bad = tmp_path / "letters.toml"
    bad.write_text('[graphemes]\nx = "KS"\n[names]\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="not ARPAbet"):
        _load_letters(bad)


def test_without_the_dictionary_every_word_still_speaks() -> None:
    empty = Lexicon({})
    [word] = read_line("hello", empty)
    assert isinstance(word, Word) and word.source == "letters" and word.phones


def test_the_phone_table_covers_cmudict_and_refuses_nonsense() -> None:
    table = phone_table()
    assert all(s.duration > 0 for s in table.values())
    data = read_toml(Path(__file__).parents[2] / "streamer/animation/phones.toml", "phones")
    with pytest.raises(ConfigError, match="no entry"):
        parse_phone_table({k: v for k, v in data.items() if k != "UW"})
    with pytest.raises(ConfigError, match="unknown viseme"):
        parse_phone_table({**data, "AA": {**data["AA"], "visemes": {"Q": 1.0}}})
    with pytest.raises(ConfigError, match="duration"):
        parse_phone_table({**data, "AA": {**data["AA"], "duration": 0}})


# -- timing -----------------------------------------------------------------------------

def test_default_rate_is_syllables_per_second() -> None:
    text = "remarkable television programmes are entertaining"  # 16 syllables, no pauses
    syllables = sum(w.syllables for w in _words(text))
    line = layout(text, 2.0, QUIET)
    assert line.end - 2.0 == pytest.approx(syllables / QUIET.speech_rate)
    fast = layout(text, 2.0, AnimationConfig(idle=False, speech_rate=QUIET.speech_rate * 2))
    assert fast.end - 2.0 == pytest.approx((line.end - 2.0) / 2)


def test_pauses_add_silence_and_the_mouth_rests_in_them() -> None:
    plain = layout("yes no", 0.0, QUIET)
    paused = layout("yes. no", 0.0, QUIET)
    assert paused.end - plain.end == pytest.approx(QUIET.speech_pause_sentence)
    track = SpeechTrack(QUIET)
    track.speak("yes. no", 0.0)
    gap = [i for i, target in enumerate(paused.targets) if not any(target)
           and paused.ends[i] - paused.starts[i] == pytest.approx(QUIET.speech_pause_sentence)]
    start, end = _segment_of(paused, gap[0])
    assert sum(_v(track, (start + end) / 2).values()) < 0.05


def test_duration_stretches_the_line_to_end_on_time() -> None:
    track = SpeechTrack(QUIET)
    line = track.speak("hello everybody, welcome back to the stream", 10.0, duration=7.25)
    assert line.end == pytest.approx(17.25)
    assert line.ends[-1] == pytest.approx(17.25)
    assert max(sum(_v(track, t).values()) for t in (17.25 - i / FPS for i in range(6, 30))) > 0.1
    assert set(_v(track, 17.25).values()) == {0.0}
    assert set(_v(track, 17.25 + 1 / FPS).values()) == {0.0}
    squeezed = layout("hello everybody, welcome back to the stream", 0.0, QUIET, duration=0.5)
    assert squeezed.end == pytest.approx(0.5)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), MAX_SPEAK_SECONDS + 1])
def test_impossible_durations_are_refused(bad: float) -> None:
    with pytest.raises(InputError, match="duration"):
        SpeechTrack(QUIET).speak("hello", 0.0, duration=bad)


# -- shapes -----------------------------------------------------------------------------

def test_mouth_opens_on_vowels_and_closes_at_bilabials_and_the_end() -> None:
    track = SpeechTrack(QUIET)
    line = track.speak("papa mama", 1.0)
    # P AA1 P AH0 M AA1 M AH0: vowels open (A), every p/m shuts the lips.
    kinds = ["P", "AA", "P", "AH", "M", "AA", "M", "AH"]
    assert len(line.starts) == len(kinds)
    for index, kind in enumerate(kinds):
        start, end = _segment_of(line, index)
        v = _v(track, (start + end) / 2)
        if kind in ("P", "M"):
            assert sum(v.values()) < 0.05, f"lips shut at {kind} #{index}"
        elif kind == "AA":
            assert v["A"] > 0.6 and v["A"] == max(v.values())
        else:
            assert v["A"] > 0.15
    assert set(_v(track, line.end).values()) == {0.0}
    assert set(_v(track, 1.0).values()) == {0.0}


def test_each_vowel_reaches_its_own_viseme() -> None:
    track = SpeechTrack(QUIET)
    line = track.speak("ah ee oo eh oh", 0.0)
    vowels = [i for i, t in enumerate(line.targets) if max(t) > 0.5]
    peaks = []
    for i in vowels:
        start, end = _segment_of(line, i)
        v = _v(track, (start + end) / 2)
        peaks.append(max(v, key=lambda k: v[k]))
    assert [p for p, _ in itertools.groupby(peaks)] == ["A", "I", "U", "E", "O", "U"]


def test_stressed_vowels_open_wider_than_unstressed() -> None:
    track = SpeechTrack(QUIET)
    line = track.speak("banana", 0.0)  # B AH0 N AE1 N AH0
    opens = [max(_v(track, (s + e) / 2).values())
             for s, e, t in zip(line.starts, line.ends, line.targets, strict=True) if max(t) > 0.3]
    assert opens[1] > opens[0] and opens[1] > opens[2]


def test_consonants_take_the_shape_of_their_vowel() -> None:
    def at_t(word: str) -> dict[str, float]:
        track = SpeechTrack(QUIET)
        line = track.speak(word, 0.0)
        _, end = _segment_of(line, 0)  # the T
        return _v(track, end - 0.01)

    too, tea = at_t("too"), at_t("tea")
    assert too["U"] > 0.2 and too["U"] > too["I"]
    assert tea["I"] > 0.2 and tea["I"] > tea["U"]


def test_visemes_move_smoothly_never_snap() -> None:
    track = SpeechTrack(QUIET)
    line = track.speak("Well, hello there! Papa bought a big blue balloon. Wow.", 0.0)
    frames = [tuple(_v(track, i / FPS).values()) for i in range(int(line.end * FPS) + 10)]
    steps = [max(abs(b - a) for a, b in zip(f0, f1, strict=True))
             for f0, f1 in itertools.pairwise(frames)]
    assert max(steps) < 0.45  # a snap would be ~0.9 (a full vowel) in one frame
    assert max(max(f) for f in frames) > 0.6


def test_a_new_line_supersedes_the_old_without_a_jump() -> None:
    c = QUIET
    track = SpeechTrack(c)
    track.speak("aaaah this is a long first line that keeps going", 0.0)
    track.speak("oh", 0.5)
    before, after = _v(track, 0.5 - 1e-6), _v(track, 0.5 + 1e-6)
    assert max(abs(before[k] - after[k]) for k in VISEMES) < 1e-3
    fresh = SpeechTrack(c)
    fresh.speak("oh", 0.5)
    t = 0.5 + c.speech_crossfade + 0.02
    assert _v(track, t) == _v(fresh, t), "after the cross-fade only the new line remains"
    assert track.speaking_until == fresh.speaking_until
    track.speak("", 5.0)  # nothing to say: the old line is faded out too
    assert len(track.lines) <= 3


def test_speech_drops_the_jaw_and_parts_the_lips_blended_with_the_expression() -> None:
    a = Animator(QUIET)
    line = a.speak("ah", 0.0)
    mid = (line.starts[0] + line.ends[0]) / 2
    au = a.sample(mid).au
    assert au["AU25"] > 0.5 and au["AU26"] > 0.2
    assert a.sample(line.end + 0.01).au["AU26"] == 0.0
    b = Animator(QUIET)
    b.trigger(Target.make({"AU26": 0.5}), -1.0)
    b.speak("ah", 0.0)
    jaw_expr = 0.5
    jaw_speech = au["AU26"]
    assert b.sample(mid).au["AU26"] == pytest.approx(1 - (1 - jaw_expr) * (1 - jaw_speech))


def test_speaking_leaves_the_other_aus_and_emotions_alone() -> None:
    a, b = Animator(AnimationConfig(seed=3)), Animator(AnimationConfig(seed=3))
    for x in (a, b):
        x.trigger(Target.make({"AU12": 0.8}, {"happiness": 1.0}), 0.0)
    b.speak("happy happy joy joy", 0.0)
    for t in (0.3, 0.6, 0.9):
        sa, sb = a.sample(t), b.sample(t)
        assert {k: v for k, v in sa.au.items() if k not in ("AU25", "AU26")} == \
            {k: v for k, v in sb.au.items() if k not in ("AU25", "AU26")}
        assert sa.emotions == sb.emotions
