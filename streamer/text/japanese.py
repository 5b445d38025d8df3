"""A Japanese chat line -> weighted impression words, like :mod:`streamer.text.analysis`.

A line is Japanese when it holds kana or kanji (:func:`is_japanese`). Steps:

1. **folding**: NFKC (full-width ``ｗ！？`` -> ``w!?``, half-width ``ｶﾀｶﾅ`` -> ``カタカナ``);
   elongation — a run of ``ー`` is cut to one, then to none (a single ``ー`` belongs to katakana
   words: ホラー), tildes ``～ 〜 ~`` are dropped, a kana written 3+ times in a row is
   cut to two (or one, when that reads), a clipped ``っ``/``ッ`` at the end of a run
   (``こわっ``, ``えっ``) is tried without it; last of all, without a drawn-out small
   vowel at the end (``おえぇ``), without a stressing ``っ`` inside (``きっも``), and a katakana
   run in hiragana (``ｳｿﾀﾞﾛ`` -> うそだろ); an elongated run counts x ``ELONGATION``;
2. **laughter and clapping**: a run of ``w`` after Japanese text or standing alone
   (``草ｗｗｗ``, ``www``) reads as laughter, ``888`` (pachi-pachi) as applause;
3. **segmentation** with fugashi + unidic-lite (MeCab's UniDic, loaded on the first Japanese
   line), then the longest match of up to four tokens against the slang table
   (``data/ja_slang.tsv``: 草, ワロタ, てぇてぇ, ぴえん, ...) by surface, then against the
   ML-Ask emotive dictionary (``data/ja_mlask.tsv``) by surface + dictionary form
   (``怖かった`` -> 怖い), each ML-Ask class standing for English words the model reads
   (:data:`CLASS_WORDS`, docs/quality-japanese.md);
4. **degree**: an intensifier before (:data:`INTENSIFIERS`: マジ, めっちゃ; one that is an
   affect word too, 大変, only before another: ``大変遺憾``) or ``すぎる`` after
   (``怖すぎる``, x :data:`TOO`) multiplies the affect word;
5. **negation**: ``ない`` / ``ず`` / ``ぬ`` / ``ん`` right after an affect word negates it
   (``怖くない``, ``楽しくなかった``: weight x the rules' ``negation_factor``, shown
   ``not …``), except in a confirmation question ``…くない？`` (``やばくない？``: "isn't it
   crazy?") and in set phrases of the slang table (``なんでやねん``);
6. **sentence cues**: ``!?`` adds surprise (as in English), each ``!`` raises the strength;
   a question (ends in ``？`` or the particle ``か``) without an affect marker (slang,
   laughter, elongation, ``!``, an emoji) is calm (``register`` ``question``), as are
   greetings (they read as nothing);
7. anything that is not Japanese (Latin words, emoji, emoticons, ``lol``) is read by the
   English :class:`~streamer.text.analysis.TextAnalyzer`, so mixed lines work.

Words that neither the tables nor the segmenter's dictionary know are reported in
``unknown`` (a known word outside the tables, ゲーム, is neutral, as in English).
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cache, lru_cache
from importlib import resources
from typing import Any, Final

from streamer.errors import ConfigError
from streamer.meaning.term import Term
from streamer.text.analysis import (
    ELONGATION,
    EXCLAMATION_CAP,
    EXCLAMATION_STEP,
    STRENGTH_MAX,
    Lemmatizer,
    TextAnalysis,
    TextAnalyzer,
)
from streamer.text.rules import TextRules

__all__ = [
    "CHARS_PER_RUN",
    "CLASS_WORDS",
    "INTENSIFIERS",
    "RUNS_PER_LINE",
    "TOO",
    "JaEntry",
    "JapaneseReader",
    "faces_only",
    "fold",
    "is_japanese",
    "kaomoji",
    "load_kaomoji",
    "load_mlask",
    "load_slang",
]

#: ML-Ask class -> (English words the model reads, weight). Why each: docs/quality-japanese.md.
CLASS_WORDS: Final[Mapping[str, tuple[tuple[str, ...], float]]] = {
    "喜": (("happy", "joy"), 1.0),
    "好": (("love",), 1.0),
    "昂": (("excited",), 0.8),
    "安": (("relieved",), 0.6),
    "驚": (("surprised", "astonished"), 1.0),
    "哀": (("sad",), 1.0),
    "厭": (("disgusting", "repulsive"), 1.0),
    "怖": (("afraid",), 1.0),
    "怒": (("angry",), 1.0),
    "恥": (("ashamed",), 0.8),
}

#: ML-Ask classes that yield to a word's other class.
_BROAD: Final = frozenset({"厭", "昂"})

#: Intensifiers that multiply the next affect item (マジ怖い, めっちゃかわいい).
INTENSIFIERS: Final[Mapping[str, float]] = {
    "マジ": 1.3, "まじ": 1.3, "めっちゃ": 1.4, "めちゃ": 1.3, "めちゃくちゃ": 1.4,
    "超": 1.4, "ちょう": 1.3, "すごく": 1.3, "本当に": 1.2, "ほんとに": 1.2, "とても": 1.3,
    "かなり": 1.2, "ガチ": 1.3, "ガチで": 1.3, "マジで": 1.3, "まじで": 1.3, "クソ": 1.3,
    "鬼": 1.3, "激": 1.3, "ちょっと": 0.6, "少し": 0.6, "大変": 1.3, "非常に": 1.3,
}

#: ``すぎる`` after an affect word ("too ...") multiplies it.
TOO: Final = 1.3

#: The words of a negation after an affect word (UniDic lemma).
_NEGATORS: Final = frozenset({"無い", "ない", "ず", "ぬ", "ん"})
#: Line-final particles that make a question (``か``, ``の`` before ``？`` is enough).
_QUESTION_PARTICLES: Final = frozenset({"か", "かな", "かい"})
#: Japanese runs (and w runs) read per line; a chat line has a handful.
RUNS_PER_LINE: Final = 256
#: Characters of one run that are read (a chat line is at most 500 characters; a longer run
#: without a break is a flood, and the segmenter's cost grows with it).
CHARS_PER_RUN: Final = 512
#: Distinct runs whose segmentation and table lookups are remembered (bounded: floods).
LOOKUP_CACHE: Final = 8192
#: Longest token sequence looked up as one entry.
_SPAN: Final = 4
#: UniDic conjugation types of ichidan verbs (上一段-カ行, 下一段-ラ行, ...), whose stem the
#: tables list (:attr:`_Morph.stem`).
_ICHIDAN: Final = ("上一段", "下一段")

_KANA: Final = r"\u3041-\u309f\u30a0-\u30ff\u31f0-\u31ff"
_KANJI: Final = r"\u3400-\u4dbf\u4e00-\u9fff\uf900-\ufaff\u3005\u3006"
_JAPANESE: Final = re.compile(f"[{_KANA}{_KANJI}\uff66-\uff9f]")
_RUN: Final = re.compile(f"[{_KANA}{_KANJI}ー〜～~]+")
#: w runs: after Japanese text, or standing alone (not inside a Latin word: "wow", "www.")
_W: Final = re.compile(rf"(?<=[{_KANA}{_KANJI}!?\s])w+(?![a-z.])|^w{{2,}}(?![a-z.])", re.I)
_CLAP: Final = re.compile(r"(?<!\d)8{3,}(?!\d)")
_MARKS: Final = re.compile(r"[!?]+")
_STRETCH: Final = re.compile("[ー〜～~]+")
_LONG_RUN: Final = re.compile("ー{2,}")
_TILDE: Final = re.compile("[〜～~]+")
#: elongation as chat writes it: ー twice or more, a tilde, ー after hiragana (かわいいー)
_ELONGATED: Final = re.compile("ー{2,}|[〜～~]|(?<=[\u3041-\u3096])ー")
_REPEAT: Final = re.compile(f"([{_KANA}])\\1{{2,}}")
_TAIL_TSU: Final = re.compile("[っッ]+$")
#: small vowels drawn out at the end of a run (おえぇ, かわいいぃ, うぁぁ)
_TAIL_VOWEL: Final = re.compile("[ぁぃぅぇぉァィゥェォ]+$")
#: a small っ doubling a consonant for stress inside a word (きっも, うっざ)
_STRESS_TSU: Final = re.compile(f"(?<=[{_KANA}])[っッ](?=[{_KANA}])")
_KATAKANA_RUN: Final = re.compile("[\u30a1-\u30faー]+")


#: A bracketed face with optional arms: ヽ(´▽`)ノ, (╯°□°)╯︵ ┻━┻, ((((；ﾟДﾟ)))), Σ(ﾟДﾟ).
_KAOMOJI: Final = re.compile(
    r"[ヽ\\ﾍヾ＼٩Σσ]?[(（]+[^()（）\n]{1,16}[)）]+[ノﾉ/／۶シ╯︵ ┻━彡]*")
#: Face characters: a bracketed group with one of them is a kaomoji, not a remark "(笑)".
_FACE: Final = frozenset("´｀`ωДд∀▽ﾟ゜・；≧≦＾◕◡‿ᴗ□°╯╬益ε⊙◎ＴΣ")
#: A whole line of laughter or clapping, as Japanese chat writes it (``ｗｗｗ``, ``888``).
_CHAT_ONLY: Final = re.compile(r"^\s*(?:w{2,}|8{3,})[\s!?]*$", re.I)


def is_japanese(text: str) -> bool:
    """The line holds kana or kanji (or half-width katakana), or is only a ``w`` run or
    ``888`` (Japanese laughter and clapping)."""
    if not text.isascii() and (_JAPANESE.search(text) is not None or kaomoji(text)):
        return True
    return len(text) <= 64 and _CHAT_ONLY.match(fold(text)) is not None


def fold(text: str) -> str:
    """NFKC: full-width Latin and punctuation to ASCII, half-width katakana to full width."""
    return unicodedata.normalize("NFKC", text)


@dataclass(frozen=True, slots=True)
class JaEntry:
    """One Japanese table entry: English words (empty: known and neutral) and a weight."""

    words: tuple[str, ...]
    weight: float = 1.0
    span_only: bool = False
    #: an ML-Ask entry (a plain affect word) rather than a slang/stream item (a marker)
    lexical: bool = False


def _data(name: str) -> str:
    return resources.files("streamer.text.data").joinpath(name).read_text("utf-8")


@cache
def load_slang() -> Mapping[str, JaEntry]:
    """``data/ja_slang.tsv``: form -> entry (forms folded as lines are, a katakana form also
    in hiragana unless the table has that form)."""
    table: dict[str, JaEntry] = {}
    for number, line in enumerate(_data("ja_slang.tsv").splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        cells = line.split("\t")
        if len(cells) < 3:
            raise ConfigError(f"ja_slang.tsv line {number}: needs form, words, weight")
        words = () if cells[1].strip() == "-" else tuple(cells[1].split())
        span = len(cells) > 3 and cells[3].strip() == "span"
        table[fold(cells[0].strip())] = JaEntry(words, float(cells[2]), span)
    for form, entry in list(table.items()):  # chat writes イラつく and いらつく alike
        table.setdefault(_hiragana(form), entry)
    return table


@cache
def load_kaomoji() -> tuple[tuple[str, JaEntry], ...]:
    """``data/ja_kaomoji.tsv``: (face part, entry), in the table's order (first part wins)."""
    rows: list[tuple[str, JaEntry]] = []
    for number, line in enumerate(_data("ja_kaomoji.tsv").splitlines(), 1):
        if not line.strip() or line.startswith("# ") or line == "#":  # "#<TAB>" is a row
            continue
        cells = line.split("\t")
        if len(cells) < 2 or not cells[1].split():
            raise ConfigError(f"ja_kaomoji.tsv line {number}: needs part and words")
        rows.append((cells[0], JaEntry(tuple(cells[1].split()))))
    return tuple(rows)


def kaomoji(text: str) -> list[tuple[re.Match[str], JaEntry | None]]:
    """The kaomoji of ``text`` (as typed, before folding) and their reading (None: a
    face the table does not read)."""
    if text.isascii():
        return []
    out: list[tuple[re.Match[str], JaEntry | None]] = []
    for match in _KAOMOJI.finditer(text):
        face = match.group()
        if not any(ch in _FACE for ch in face):
            continue
        entry = next((e for part, e in load_kaomoji() if part in face), None)
        out.append((match, entry))
        if len(out) >= RUNS_PER_LINE:
            break
    return out


def faces_only(text: str) -> bool:
    """Whether ``text`` is kaomoji and nothing else that reads (spaces and punctuation aside):
    a face is the tables' to read, not the sentence reader's, which knows faces only by their
    characters (``( ﾟ∀ﾟ)`` shares ``ﾟ`` with the surprised ``Σ(ﾟДﾟ)``)."""
    found = kaomoji(text)
    if not found:
        return False
    rest, end = [], 0
    for match, _ in found:
        rest.append(text[end:match.start()])
        end = match.end()
    rest.append(text[end:])
    return not any(ch.isalnum() for ch in "".join(rest))


@cache
def load_mlask() -> Mapping[str, tuple[str, ...]]:
    """``data/ja_mlask.tsv``: word -> its ML-Ask classes."""
    table: dict[str, list[str]] = {}
    for line in _data("ja_mlask.tsv").splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        word, _, label = line.partition("\t")
        if label in CLASS_WORDS:
            table.setdefault(fold(word), []).append(label)
    return {w: tuple(dict.fromkeys(c)) for w, c in table.items()}


def _hiragana(text: str) -> str:
    return text.translate(_TO_HIRAGANA)


_TO_HIRAGANA: Final = {code: code - 0x60 for code in range(ord("ァ"), ord("ヶ") + 1)}


@cache
def _mlask_entry(classes: tuple[str, ...]) -> JaEntry:
    # 厭 (dislike) and 昂 (agitation) are ML-Ask's broadest classes (残念, 切ない are in 厭
    # beside 哀; 泣く, どきどき in 昂 beside 哀, 怖): a word in another class too is read by it.
    broad = tuple(c for c in classes if c not in _BROAD)
    if broad:
        classes = broad
    words: list[str] = []
    weight = 0.0
    for label in classes:
        class_words, class_weight = CLASS_WORDS[label]
        words.extend(class_words)
        weight += class_weight
    return JaEntry(tuple(dict.fromkeys(words)), weight / len(classes), lexical=True)


@dataclass(frozen=True, slots=True)
class _Morph:
    surface: str
    base: str  # dictionary form as written (orthBase), else the surface
    lemma: str  # UniDic lemma (canonical kanji), else the surface
    pos: str
    #: not in the segmenter's dictionary either (reported in ``unknown``)
    unknown: bool = False
    #: an ichidan verb's stem (ふざける -> ふざけ, キレる -> キレ), the form the tables list
    #: such a verb by, so that every conjugation of it matches; "" for other words
    stem: str = ""

    @property
    def content(self) -> bool:
        """A word that could carry meaning (not a particle, auxiliary or symbol)."""
        return self.pos in ("名詞", "動詞", "形容詞", "形状詞", "副詞", "感動詞")


Segmenter = Callable[[str], tuple[_Morph, ...]]


@cache
def _fugashi() -> Segmenter:
    """fugashi's MeCab with unidic-lite, made once (about 10 ms, mmap'd dictionary)."""
    try:
        import fugashi
    except ImportError as exc:  # pragma: no cover - a dependency
        raise ConfigError(
            "Japanese lines need fugashi and unidic-lite: pip install fugashi unidic-lite"
        ) from exc
    tagger: Any = fugashi.Tagger()

    @lru_cache(maxsize=LOOKUP_CACHE)  # chat repeats itself: 草, ｗｗｗ, かわいい
    def segment(text: str) -> tuple[_Morph, ...]:
        out: list[_Morph] = []
        for word in tagger(text):
            feature = word.feature
            base = getattr(feature, "orthBase", None) or word.surface
            lemma = getattr(feature, "lemma", None) or word.surface
            ctype = getattr(feature, "cType", None) or ""
            stem = base[:-1] if ctype.startswith(_ICHIDAN) and base.endswith("る") else ""
            out.append(_Morph(word.surface, base, lemma, word.pos.split(",")[0],
                              bool(word.is_unk), stem))
        return tuple(out)

    return segment


@lru_cache(maxsize=LOOKUP_CACHE)
def _entry(morphs: tuple[_Morph, ...], i: int) -> tuple[int, JaEntry] | None:
    """The longest table entry starting at token ``i`` of a run: (its tokens, the entry)."""
    slang, mlask = load_slang(), load_mlask()
    for size in range(min(_SPAN, len(morphs) - i), 0, -1):
        part = morphs[i : i + size]
        surface = "".join(m.surface for m in part)
        head = "".join(m.surface for m in part[:-1])
        forms = [surface, head + part[-1].base, head + part[-1].lemma]
        if part[-1].stem:
            forms.append(head + part[-1].stem)
        plain = _TAIL_TSU.sub("", surface)
        if plain != surface and plain:
            forms += [plain, plain + "い"]
        forms += [h for f in forms[:2] if (h := _hiragana(f)) != f]  # イライラ: いらいら
        for form in forms:
            entry = slang.get(form)
            if entry is not None and (not entry.span_only or size == len(morphs)):
                return size, entry
        for form in forms:
            classes = mlask.get(form)
            if classes:
                return size, _mlask_entry(classes)
    return None


@dataclass(slots=True)
class _Read:
    terms: list[Term] = field(default_factory=list)
    words: list[str] = field(default_factory=list)
    unknown: list[str] = field(default_factory=list)
    emphases: list[float] = field(default_factory=list)
    markers: int = 0
    lexical: int = 0  # plain affect words (ML-Ask) read


class JapaneseReader:
    """Reads Japanese lines for a model's ``lemmatize``; ``latin`` reads the rest."""

    def __init__(self, lemmatize: Lemmatizer, latin: TextAnalyzer, rules: TextRules,
                 segment: Segmenter | None = None) -> None:
        self._lemmatize = lemmatize
        self._latin = latin
        self._rules = rules
        self._segment = segment

    def _segmenter(self) -> Segmenter:
        if self._segment is None:
            self._segment = _fugashi()
        return self._segment

    # -- lookups ---------------------------------------------------------------------------

    def _add(self, read: _Read, shown: str, entry: JaEntry, emphasis: float,
             negated: bool) -> None:
        lemmas = [lem for w in entry.words if (lem := self._lemmatize(w)) is not None]
        if not lemmas:
            return
        sign = self._rules.negation_factor if negated else 1.0
        weight = sign * emphasis * entry.weight / len(lemmas)
        for lemma in lemmas:
            read.terms.append(Term(lemma, weight))
            read.words.append(f"{shown} (not {lemma})" if negated else f"{shown} ({lemma})")
        read.emphases.append(emphasis * entry.weight)
        if entry.lexical:
            read.lexical += 1
        else:
            read.markers += 1

    # -- one Japanese run --------------------------------------------------------------------

    def _variants(self, run: str) -> Iterator[tuple[str, bool]]:
        """The run folded of elongation, gentlest first: (form, elongated). A single ``ー``
        is part of katakana words (ホラー, ゲーム) and kept in the first forms."""
        elongated = _ELONGATED.search(run) is not None or _REPEAT.search(run) is not None
        kept = _TILDE.sub("", _LONG_RUN.sub("ー", run))
        stripped = _STRETCH.sub("", run)
        seen: set[str] = set()
        for base in (kept, stripped):
            for form in (_REPEAT.sub(r"\1\1", base), _REPEAT.sub(r"\1", base)):
                if form not in seen:
                    seen.add(form)
                    yield form, elongated
        # last, only when the forms above read nothing: without a drawn-out small vowel
        # (ひぇ and うぇ are words), without a stressing っ (きっも), and a katakana run in
        # hiragana (ｳｿﾀﾞﾛ is うそだろ written for effect)
        for base in (kept, stripped):
            form = _TAIL_VOWEL.sub("", base)
            if form and form not in seen:
                seen.add(form)
                yield form, True
        for base in (kept, stripped):
            form = _STRESS_TSU.sub("", base)
            if form and form not in seen:
                seen.add(form)
                yield form, True
        if _KATAKANA_RUN.fullmatch(stripped):
            form = _hiragana(stripped)
            if form not in seen:
                yield form, False

    def _run(self, read: _Read, run: str, question: bool) -> None:
        run = run[:CHARS_PER_RUN]
        best: tuple[tuple[_Morph, ...], bool] | None = None
        for form, elongated in self._variants(run):
            morphs = self._segmenter()(form) if form else ()
            if best is None:
                best = (morphs, elongated)
            if any(_entry(morphs, i) for i in range(len(morphs))):
                best = (morphs, elongated)
                break
        if best is None:
            return
        morphs, elongated = best
        stretch = ELONGATION if elongated else 1.0
        read.markers += elongated
        pending = 1.0
        i = 0
        while i < len(morphs):
            morph = morphs[i]
            found = _entry(morphs, i)
            if (found is not None and found[0] == 1 and morph.surface in INTENSIFIERS
                    and i + 1 < len(morphs) and _entry(morphs, i + 1) is not None):
                found = None  # 大変 before an affect word is "very" (大変遺憾), not "awful"
            if found is None:
                factor = INTENSIFIERS.get(morph.surface)
                if factor is not None:
                    pending *= factor
                    read.markers += factor > 1.0
                elif morph.unknown and morph.content:
                    read.unknown.append(morph.surface)
                i += 1
                continue
            size, entry = found
            shown = "".join(m.surface for m in morphs[i : i + size])
            i += size
            negated = False
            if entry.words and i < len(morphs) and morphs[i].lemma in _NEGATORS:
                # "…くない？" asks for agreement ("isn't it crazy?"): not a negation
                last = i + 1 >= len(morphs)
                negated = not (last and question)
                shown += morphs[i].surface
                i += 1
            if entry.words and i < len(morphs) and morphs[i].lemma == "過ぎる":
                pending *= TOO  # 怖すぎる, かわいすぎ: "too scary"
                read.markers += 1
                shown += morphs[i].surface
                i += 1
            if entry.words:
                self._add(read, shown, entry, pending * stretch, negated)
            pending = 1.0

    # -- the line ----------------------------------------------------------------------------

    def analyse(self, text: str) -> TextAnalysis:
        """Read one Japanese line (see the module docstring)."""
        read = _Read()
        faces = kaomoji(text)
        for match, entry in faces:
            if entry is not None:
                self._add(read, match.group().strip(), entry, 1.0, False)
                read.markers += 1
        for match, _ in reversed(faces):  # the faces are read: the rest of the line is not them
            text = text[: match.start()] + " " + text[match.end():]
        line = fold(text)
        laughs = list(_W.finditer(line))
        line = _W.sub(" ", line)
        claps = len(_CLAP.findall(line))
        line = _CLAP.sub(" ", line)
        bangs = line.count("!")
        interrobang = any("!" in m.group() and "?" in m.group() for m in _MARKS.finditer(line))
        stripped = line.rstrip(" 。.…")
        question = stripped.endswith("?") and not interrobang
        runs = list(_RUN.finditer(line))
        if runs:
            last_morphs = self._segmenter()(_STRETCH.sub("", runs[-1].group()[-8:]))
            if last_morphs and last_morphs[-1].surface in _QUESTION_PARTICLES:
                question = question or not bangs
        # bounded work for a flood line (10,000 characters of 草w): later runs read as nothing
        for m in runs[:RUNS_PER_LINE]:
            self._run(read, m.group(), question and m is runs[-1])
        slang = load_slang()
        for m in laughs[:RUNS_PER_LINE]:
            entry = slang["草"]
            size = len(m.group())
            self._add(read, m.group(), entry, ELONGATION if size >= 3 else 1.0, False)
        for _ in range(claps):
            self._add(read, "888", slang["888"], 1.0, False)
        if interrobang:
            surprise = self._rules.surprise
            if surprise is not None:
                self._add(read, "!?", JaEntry(surprise.words, surprise.interrobang), 1.0, False)
        rest = _MARKS.sub(" ", _RUN.sub(" ", line)).strip()
        if rest:
            latin = self._latin.analyse(rest)
            read.terms.extend(latin.terms)
            read.words.extend(latin.words)
            read.unknown.extend(latin.unknown)
            if latin.terms:
                read.emphases.append(latin.strength)
                read.markers += 1
        base = sum(read.emphases) / len(read.emphases) if read.emphases else 1.0
        boost = 1.0 + EXCLAMATION_STEP * min(bangs, EXCLAMATION_CAP)
        register, calm = "statement", 1.0
        calm_rules = self._rules.calm
        if question and not read.markers and not bangs and calm_rules is not None:
            register, calm = "question", calm_rules.question
        return TextAnalysis(
            terms=tuple(read.terms),
            words=tuple(read.words),
            unknown=tuple(dict.fromkeys(read.unknown)),
            strength=min(max(base * boost * calm, 0.0), STRENGTH_MAX),
            register=register,
        )
