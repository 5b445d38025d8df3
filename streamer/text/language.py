"""Which language a Latin-script chat line is in, for the readers of :mod:`streamer.pipeline`.

English is the default: a line is called another language only when all of these hold
(measured on the English chat dev set and a table of chat lines in eight languages,
docs/research/languages.md):

1. it has at least :data:`MIN_WORDS` words and :data:`MIN_LETTERS` letters (``gg``, ``pog``,
   ``KEKW``, ``hi chat`` stay English: short lines carry too little to tell);
2. the language model — py3langid's (langid.py's naive Bayes on byte n-grams, BSD-3), cut
   to :data:`LANGUAGES` and to Latin-script text by :mod:`streamer.text.langid_build` and
   shipped as ``data/langid_latin.npz`` (:func:`load_model`: the same scores on Latin-script
   lines) — gives English at most :data:`MAX_ENGLISH`;
3. the line holds at least one word of a candidate language's :data:`CONFIRM` table (its
   commonest function words that are not English words, and its affect words): ``jaw
   dropped`` or ``rotten eggs smell`` may score as Dutch, but have no Dutch word in them;
   of the candidates (:data:`MIN_CANDIDATE`), the one with the most such words wins.

A line these rules leave English may still be *rescued* (:meth:`Identifier.rescue`) by the
readers' affect phrases when most of its words are not English: ``que asco``, ``nojento``.

The model is loaded on the first line that reaches rule 2 (about 0.1 s, +11 MB), or by
:meth:`Identifier.load`.
"""

from __future__ import annotations

import io
import math
import re
import threading
import unicodedata
from array import array
from collections import Counter
from collections.abc import Callable, Mapping
from functools import lru_cache
from importlib import resources
from typing import Final

from streamer.text.memo import CACHED_CHARS

__all__ = [
    "CONFIRM",
    "LANGUAGES",
    "MAX_ENGLISH",
    "MIN_CANDIDATE",
    "MIN_LETTERS",
    "MIN_WORDS",
    "MODEL",
    "Identifier",
    "fold",
    "load_model",
    "variants",
    "words_of",
]

#: The languages a line is told apart among: those of a VTuber's Latin-script chat
#: (Malay is read as Indonesian, its lexicon is nearly the same).
LANGUAGES: Final = ("en", "es", "pt", "id", "ms", "fr", "de", "it", "tl", "nl", "pl", "tr",
                    "vi", "sv")
#: Languages folded onto another (the reader of the second reads them).
FOLDED: Final[Mapping[str, str]] = {"ms": "id"}
MIN_WORDS: Final = 2
MIN_LETTERS: Final = 6
#: The English probability at or under which the model's best language is believed.
MAX_ENGLISH: Final = 0.1
#: A language the model gives at least this is a candidate; the candidate with the most
#: words of its :data:`CONFIRM` table wins (``que asco`` is Spanish, not Portuguese), the
#: model's order breaking ties.
MIN_CANDIDATE: Final = 0.02
#: Longest affect phrase looked for by :meth:`Identifier.rescue`, in words.
_SPAN: Final = 4
#: Characters of a line given to the model (bounded work for long text).
_CHARS: Final = 300

_WORD: Final = re.compile(r"[^\W\d_]+(?:'[^\W\d_]+)?")
_RUN: Final = re.compile(r"([^\W\d_])\1{2,}")
_DOUBLE: Final = re.compile(r"([^\W\d_])\1+")


def _words(text: str) -> frozenset[str]:
    return frozenset(text.split())


#: Words that confirm a language (accents folded, lower case): common function words that
#: are not English function or chat words, so an English line rarely holds one by chance.
#: The readers' own tables (streamer/text/data/lang_*.tsv) confirm their languages too.
CONFIRM: Final[Mapping[str, frozenset[str]]] = {
    "es": _words("que el los las del una unos muy pero por esta estoy este eso esto eres "
                 "mucho muchos tambien hoy ahora aqui porque pues donde cuando tengo tiene "
                 "puedo puede quiero vamos todos mas usted ustedes nosotros ella ellos mis "
                 "contigo jajaja jaja"),
    "pt": _words("que nao muito voce vc vcs pra uma isso essa esse esta estou tambem hoje "
                 "agora aqui porque quando tenho tem ela ele eles mas meu minha nossa nosso "
                 "gente mano tudo nada bem kkk kkkk rsrs das pelo pela obrigado obrigada"),
    "id": _words("aku kamu dia yang ini itu gak nggak ga tidak bukan sangat banget bgt "
                 "sekali sih deh kok nya juga sama udah sudah belum lagi mau bisa gw gue lu "
                 "kak wkwk wkwkwk ampun apa kenapa dari untuk"),
    "fr": _words("je il elle nous vous ils des est suis trop tres c'est j'ai mais avec dans "
                 "une qui quoi merci bonne bonjour salut mdr ptdr vraiment tellement"),
    "de": _words("ich du sie wir ihr ist nicht das der und mit auf ein eine sehr voll wie "
                 "warum schon auch noch mich dich danke gute nacht"),
    "it": _words("che sono sei il della una molto troppo cosi ciao grazie buonanotte tutti "
                 "questo questa perche anche"),
    "tl": _words("ang mga ng naman talaga po ako ikaw ka siya kita sa yan ito grabe "
                 "nakakatakot nakakatawa salamat hala ba lang kasi"),
    "nl": _words("ik jij het een niet zijn echt maar ook deze"),
    "pl": _words("jest nie tak bardzo jak ja sie mnie"),
    "tr": _words("bir bu cok sen var yok ama gibi icin"),
    "vi": _words("toi khong cua va nhung qua roi"),
    "sv": _words("jag du det att och inte en har som sa"),
}

Classifier = Callable[[str], Mapping[str, float]]


def fold(word: str) -> str:
    """Lower case without accents (``está`` -> ``esta``, ``não`` -> ``nao``)."""
    decomposed = unicodedata.normalize("NFD", word.lower())
    return "".join(ch for ch in decomposed if not unicodedata.combining(ch))


#: Words whose folded form is remembered: at most this many, of at most
#: :data:`CACHED_CHARS` characters (chat repeats its words).
FOLD_CACHE: Final = 16_384
_folded = lru_cache(maxsize=FOLD_CACHE)(fold)


def words_of(text: str) -> list[str]:
    """The folded words of ``text`` (letters, with an inner apostrophe: ``c'est``)."""
    return [_folded(w) if len(w) <= CACHED_CHARS else fold(w) for w in _WORD.findall(text)]


def variants(word: str) -> list[tuple[str, bool]]:
    """``word`` and its forms without elongation (``triisteee`` -> ``triistee``, ``triste``,
    then every double letter single): (form, elongated)."""
    out = [(word, False)]
    if _RUN.search(word):
        out += [(_RUN.sub(r"\1\1", word), True), (_RUN.sub(r"\1", word), True)]
        out.append((_DOUBLE.sub(r"\1", word), True))
    return out


#: The model: py3langid's, cut to :data:`LANGUAGES` and to the states Latin-script text
#: visits (made by :mod:`streamer.text.langid_build`; same scores on Latin-script lines).
MODEL: Final = "langid_latin.npz"


def _encode(text: str) -> bytes:
    """The bytes the model reads, as py3langid makes them: an all-capitals line in lower
    case, NFC, UTF-8."""
    if text.isupper():
        text = text.lower()
    return unicodedata.normalize("NFC", text).encode("utf-8", errors="surrogatepass")


def load_model() -> Classifier:
    """py3langid's naive Bayes over byte n-grams, on :data:`MODEL`: a walk of its byte
    automaton counts the features, each language's score is its prior plus the features'
    log-probabilities weighted by log(1 + count), over the square root of the length, and
    a softmax makes them probabilities (py3langid's ``norm_probs``)."""
    import numpy as np

    data = np.load(io.BytesIO(resources.files("streamer.text.data").joinpath(MODEL)
                              .read_bytes()))
    languages = [str(lang) for lang in data["languages"]]
    byte_class = bytes(data["byte_class"].tolist())
    width = int(data["rows"].shape[1])
    moves = array("H", data["rows"].tobytes())
    rowbase = array("I", (data["row_of"].astype(np.uint32) * width).tobytes())
    feature = array("i", data["feature"].astype(np.int32).tobytes())
    ptc = data["ptc"].astype(np.float32)
    pc = data["pc"].astype(np.float32)

    def classify(text: str) -> Mapping[str, float]:
        encoded = _encode(text)
        state, seen = 0, []
        for symbol in encoded.translate(byte_class):
            state = moves[rowbase[state] + symbol]
            found = feature[state]
            if found >= 0:
                seen.append(found)
        if seen:
            counts = Counter(seen)
            index = np.fromiter(counts.keys(), dtype=np.intp, count=len(counts))
            weights = np.fromiter(counts.values(), dtype=np.float32, count=len(counts))
            scores = np.log1p(weights) @ ptc[index] + pc
        else:
            scores = np.zeros(len(languages), dtype=np.float32)
        scores *= 1.0 / math.sqrt(len(encoded) or 1)
        np.exp(scores - scores.max(), out=scores)
        scores /= scores.sum()
        return dict(zip(languages, scores.tolist(), strict=True))

    return classify


class Identifier:
    """``identify(line)`` -> an ISO 639-1 code, ``"en"`` unless the rules above say not.

    ``confirm`` adds words to :data:`CONFIRM` (the readers' lexicons); ``phrases`` are the
    readers' affect phrases, for :meth:`rescue`; ``classifier`` stands in for the model in
    tests."""

    def __init__(self, confirm: Mapping[str, frozenset[str]] | None = None,
                 classifier: Classifier | None = None, *,
                 phrases: Mapping[str, frozenset[tuple[str, ...]]] | None = None) -> None:
        self._phrases = dict(phrases or {})
        tables = dict(CONFIRM)
        for lang, words in (confirm or {}).items():
            tables[lang] = tables.get(lang, frozenset()) | words
        self._confirm = tables
        self._classifier = classifier
        self._lock = threading.Lock()

    @property
    def loaded(self) -> bool:
        """Whether the model is loaded (the first line that needs it will not wait)."""
        return self._classifier is not None

    def load(self) -> Classifier:
        """The model, loaded once (thread-safe: a worker may warm it)."""
        if self._classifier is None:
            with self._lock:
                if self._classifier is None:
                    self._classifier = load_model()
        return self._classifier

    def identify(self, text: str, english: Callable[[str], bool] | None = None) -> str:
        """The line's language. With ``english`` (is this folded word an English word or
        chat word?), a line of English words only is English without the model, and a line
        the rules leave English is given to :meth:`rescue`."""
        words = words_of(text[:_CHARS])
        known = None if english is None else [english(w) for w in words]
        if known is not None and all(known):
            return "en"  # every word an English one: no need to ask the model
        language = self._identify(text, words)
        if language == "en" and known is not None:
            return self.rescue(words, known)
        return language

    def _identify(self, text: str, words: list[str]) -> str:
        if len(words) < MIN_WORDS or sum(map(len, words)) < MIN_LETTERS:
            return "en"
        scores = self.load()(text[:_CHARS])
        if scores.get("en", 0.0) > MAX_ENGLISH:
            return "en"
        best, hits = "en", 0
        for lang, score in sorted(scores.items(), key=lambda item: -item[1]):
            if score < MIN_CANDIDATE:
                break
            language = FOLDED.get(lang, lang)
            confirm = self._confirm.get(language, frozenset())
            count = sum(w in confirm for w in words)
            if count > hits:
                best, hits = language, count
        return best

    def rescue(self, words: list[str], known: list[bool]) -> str:
        """A short line the model cannot tell (``que asco``, ``nojento``, ``no manches``) is
        in a reader's language when it holds one of that reader's affect phrases with a word
        English does not know, and no more English words than other ones; the language with
        the most such phrases wins, the first in ``phrases`` order on a tie. ``known`` says
        which of ``words`` are English."""
        if not words or not self._phrases:
            return "en"
        if 2 * sum(known) > len(words):
            return "en"
        best, hits = "en", 0
        for language, phrases in self._phrases.items():
            count = 0
            for i in range(len(words)):
                if not known[i] and any((form,) in phrases for form, _ in variants(words[i])):
                    count += 1
                    continue
                for size in range(2, min(_SPAN, len(words) - i) + 1):
                    if tuple(words[i : i + size]) in phrases and not all(known[i : i + size]):
                        count += 1
            if count > hits:
                best, hits = language, count
        return best
