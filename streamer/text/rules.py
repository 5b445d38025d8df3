"""The data tables text processing reads, loaded and validated once.

Files (``streamer/text/data/``): ``stopwords.txt``, ``modifiers.toml`` (negators and the
negation rule, intensifiers, diminishers, two-word phrases, contrast words, intensifiers
that follow their word), the chat lexicon (:data:`CHAT_FILES`: ``slang.toml``,
``emotes.toml``, ``interjections.toml``, ``phrases.toml``; format in
:mod:`streamer.text.entries`), ``emoticons.toml``, ``emoji.toml`` (name scaffolding to drop,
misleading names to override), ``sentence.toml`` (line-level cues: surprise punctuation,
shouting, calm readings of questions and game talk), ``names.toml`` (games, platforms,
streaming and internet words read as known and neutral; :mod:`streamer.text.names`) and
``antonyms.tsv`` (generated from
WordNet, see :mod:`streamer.text.antonyms`). Each file documents its own rules; a malformed
file is a :class:`~streamer.errors.ConfigError`.

A user's own chat lexicon files (a channel's emotes) are read after the shipped ones and
override them key by key: :meth:`TextRules.load` ``(extra_files=[...])``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

from streamer import checks
from streamer.errors import ConfigError
from streamer.text.entries import ChatEntries, Slang, non_negative, read_entries
from streamer.text.names import Names, read_names
from streamer.tomlfile import read_toml

__all__ = [
    "CHAT_FILES",
    "DATA_DIR",
    "NEGATION_RULES",
    "CalmRules",
    "ShoutRules",
    "Slang",
    "SurpriseCues",
    "TextRules",
    "default_rules",
    "load_rules",
    "rules_with",
]

DATA_DIR = Path(__file__).with_name("data")
NEGATION_RULES = ("antonym", "weight")
#: The shipped chat lexicon, in reading order (later files override earlier keys).
CHAT_FILES: Final[tuple[str, ...]] = (
    "slang.toml", "senses.toml", "interjections.toml", "emotes.toml", "phrases.toml",
)


@dataclass(frozen=True, slots=True)
class SurpriseCues:
    """``sentence.toml [surprise]``: punctuation and shouted words read as surprise."""

    words: tuple[str, ...]
    interrobang: float
    question_run: float
    shouted: frozenset[str]
    shouted_weight: float


@dataclass(frozen=True, slots=True)
class ShoutRules:
    """``sentence.toml [shouting]``: a mostly-capitals line is shouted as a whole."""

    line_factor: float
    min_share: float
    min_letters: int


@dataclass(frozen=True, slots=True)
class CalmRules:
    """``sentence.toml [calm]``: lines that name things rather than feel them."""

    question: float
    instruction: float
    naming: float
    fact: float
    question_openers: frozenset[str]
    instruction_verbs: frozenset[str]
    modals: frozenset[str]
    determiners: frozenset[str]
    first_person: frozenset[str]
    evaluative: frozenset[str]
    linking: frozenset[str]
    #: verbs (beyond ``linking``) and contractions that predicate something of a subject
    predicates: frozenset[str] = frozenset()
    #: determiners that name a thing ("the horror dlc"); possessives ("my") are not among them
    naming_determiners: frozenset[str] = frozenset()
    #: words that end a clause ("and", "but")
    clause_breaks: frozenset[str] = frozenset()


@dataclass(frozen=True, eq=False)
class TextRules:
    stopwords: frozenset[str]
    negators: frozenset[str]
    contrast: frozenset[str]
    negation_window: int
    negation_factor: float
    negation_rule: str  # "antonym" (substitute, else weight) or "weight"
    antonyms: Mapping[str, str]
    intensifiers: Mapping[str, float]  # intensifiers and diminishers: word -> multiplier
    phrases: Mapping[tuple[str, str], float]
    slang: Mapping[str, Slang]
    emoticons: Mapping[str, tuple[str, ...]]
    emoticon_repeat: float
    emoji_filler: frozenset[str]
    emoji_overrides: Mapping[str, tuple[str, ...]]
    #: multi-word chat items ("no way", "killing me"), keys lower-case word tuples
    chat_phrases: Mapping[tuple[str, ...], Slang] = field(
        default_factory=lambda: MappingProxyType({})
    )
    #: intensifiers that follow their word ("mad af", "creepy as hell"), keys word tuples
    post_intensifiers: Mapping[tuple[str, ...], float] = field(
        default_factory=lambda: MappingProxyType({})
    )
    surprise: SurpriseCues | None = None
    shouting: ShoutRules | None = None
    calm: CalmRules | None = None
    #: the chat lexicon files read, in order (shipped first, then the user's)
    lexicon_files: tuple[Path, ...] = ()
    #: games, platforms, streaming and internet words: known, no emotion (names.toml)
    names: Names = field(
        default_factory=lambda: Names(MappingProxyType({}), frozenset())
    )

    @classmethod
    def load(
        cls, directory: Path = DATA_DIR, extra_files: Sequence[Path | str] = ()
    ) -> TextRules:
        """The tables under ``directory`` plus the user's chat lexicon ``extra_files``."""
        return load_rules(directory, extra_files)

    def is_function_word(self, word: str) -> bool:
        """Known words that are not scored themselves (stop words, negators, modifiers)."""
        return (
            word in self.stopwords
            or word in self.negators
            or word in self.intensifiers
            or word in self.contrast
        )


def _words(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(w, str) and w for w in value):
        raise ConfigError(f"{where}: expected a list of words, got {value!r}")
    return tuple(w.lower() for w in value)


def _number(table: Mapping[str, Any], key: str, where: str) -> float:
    return non_negative(table.get(key), f"{where} {key}")


def _table(data: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    value = data.get(key)
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: missing table [{key}]")
    return value


def _sentence_rules(path: Path) -> tuple[SurpriseCues, ShoutRules, CalmRules]:
    data = read_toml(path, "text rules")
    where = str(path)
    sur = _table(data, "surprise", where)
    surprise = SurpriseCues(
        words=_words(sur.get("words"), f"{where} [surprise] words"),
        interrobang=_number(sur, "interrobang", f"{where} [surprise]"),
        question_run=_number(sur, "question_run", f"{where} [surprise]"),
        shouted=frozenset(_words(sur.get("shouted"), f"{where} [surprise] shouted")),
        shouted_weight=_number(sur, "shouted_weight", f"{where} [surprise]"),
    )
    sh = _table(data, "shouting", where)
    letters = sh.get("min_letters")
    if not checks.is_whole(letters) or letters < 1:
        raise ConfigError(f"{where} [shouting] min_letters must be an integer >= 1")
    shouting = ShoutRules(
        line_factor=_number(sh, "line_factor", f"{where} [shouting]"),
        min_share=_number(sh, "min_share", f"{where} [shouting]"),
        min_letters=letters,
    )
    c = _table(data, "calm", where)

    def words(key: str) -> frozenset[str]:
        return frozenset(_words(c.get(key), f"{where} [calm] {key}"))

    calm = CalmRules(
        question=_number(c, "question", f"{where} [calm]"),
        instruction=_number(c, "instruction", f"{where} [calm]"),
        naming=_number(c, "naming", f"{where} [calm]"),
        fact=_number(c, "fact", f"{where} [calm]"),
        question_openers=words("question_openers"),
        instruction_verbs=words("instruction_verbs"),
        modals=words("modals"),
        determiners=words("determiners"),
        first_person=words("first_person"),
        evaluative=words("evaluative"),
        linking=words("linking"),
        predicates=words("predicates"),
        naming_determiners=words("naming_determiners"),
        clause_breaks=words("clause_breaks"),
    )
    return surprise, shouting, calm


def load_rules(directory: Path = DATA_DIR, extra_files: Iterable[Path | str] = ()) -> TextRules:
    """Read every table under ``directory``, then the user's chat lexicon ``extra_files``."""
    stop_path = directory / "stopwords.txt"
    try:
        lines = stop_path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ConfigError(f"cannot read {stop_path}: {exc.strerror or exc}") from exc
    stopwords = frozenset(
        ln.strip().lower() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")
    )

    mods = read_toml(directory / "modifiers.toml", "text rules")
    where = str(directory / "modifiers.toml")
    window = mods.get("negation_window")
    if not checks.is_whole(window) or window < 1:
        raise ConfigError(f"{where}: negation_window must be an integer >= 1")
    factor = mods.get("negation_factor")
    if not checks.is_number(factor) or factor > 0:
        raise ConfigError(f"{where}: negation_factor must be a number <= 0")
    rule = mods.get("negation_rule", "antonym")
    if rule not in NEGATION_RULES:
        raise ConfigError(f"{where}: negation_rule must be one of {', '.join(NEGATION_RULES)}")
    intensifiers: dict[str, float] = {}
    for table in ("intensifiers", "diminishers"):
        for word, value in dict(mods.get(table, {})).items():
            intensifiers[word.lower()] = non_negative(value, f"{where} [{table}] {word}")
    phrases: dict[tuple[str, str], float] = {}
    for phrase, value in dict(mods.get("phrases", {})).items():
        parts = phrase.lower().split()
        if len(parts) != 2:
            raise ConfigError(f"{where} [phrases] {phrase!r}: phrases have two words")
        phrases[(parts[0], parts[1])] = non_negative(value, f"{where} [phrases] {phrase}")

    post: dict[tuple[str, ...], float] = {}
    for phrase, value in dict(mods.get("post_intensifiers", {})).items():
        parts = tuple(phrase.lower().split())
        if not parts:
            raise ConfigError(f"{where} [post_intensifiers]: empty key")
        post[parts] = non_negative(value, f"{where} [post_intensifiers] {phrase}")

    files = [directory / name for name in CHAT_FILES]
    for extra in extra_files:
        path = Path(extra)
        if not path.is_file():
            raise ConfigError(f"chat lexicon {path}: no such file")
        files.append(path)
    chat: ChatEntries = read_entries(files)
    names = read_names(directory / "names.toml")
    # a multi-word name is a neutral phrase; the chat tables' own phrases win
    name_phrase = Slang((), 1.0, "names.toml")
    phrases_read = {**dict.fromkeys(names.phrases, name_phrase), **chat.phrases}

    emo_path = directory / "emoticons.toml"
    emo = read_toml(emo_path, "text rules")
    emoticons = {
        face: _words(words, f"{emo_path} {face!r}")
        for face, words in dict(emo.get("emoticons", {})).items()
    }
    if not emoticons:
        raise ConfigError(f"{emo_path}: no [emoticons] table")

    emoji_path = directory / "emoji.toml"
    emj = read_toml(emoji_path, "text rules")
    overrides = {
        name: _words(words, f"{emoji_path} {name!r}")
        for name, words in dict(emj.get("overrides", {})).items()
    }
    # Imported here so that `python3 -m streamer.text.antonyms` (which regenerates the table)
    # does not import itself through the package.
    from streamer.text.antonyms import read_antonyms

    surprise, shouting, calm = _sentence_rules(directory / "sentence.toml")
    return TextRules(
        stopwords=stopwords,
        negators=frozenset(_words(mods.get("negators"), f"{where} negators")),
        contrast=frozenset(_words(mods.get("contrast"), f"{where} contrast")),
        negation_window=window,
        negation_factor=float(factor),
        negation_rule=rule,
        antonyms=MappingProxyType(read_antonyms(directory / "antonyms.tsv")),
        intensifiers=MappingProxyType(intensifiers),
        phrases=MappingProxyType(phrases),
        slang=MappingProxyType(dict(chat.tokens)),
        emoticons=MappingProxyType(emoticons),
        emoticon_repeat=non_negative(emo.get("repeat_emphasis"), f"{emo_path} repeat_emphasis"),
        emoji_filler=frozenset(_words(emj.get("filler"), f"{emoji_path} filler")),
        emoji_overrides=MappingProxyType(overrides),
        chat_phrases=MappingProxyType(phrases_read),
        post_intensifiers=MappingProxyType(post),
        surprise=surprise,
        shouting=shouting,
        calm=calm,
        lexicon_files=tuple(files),
        names=names,
    )


@cache
def default_rules() -> TextRules:
    """The shipped tables, read once per process."""
    return load_rules()


def rules_with(extra_files: Sequence[Path | str] = ()) -> TextRules:
    """The shipped tables plus the user's chat lexicon files (the shipped ones when none)."""
    return load_rules(DATA_DIR, extra_files) if extra_files else default_rules()
