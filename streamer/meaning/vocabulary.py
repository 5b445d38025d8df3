"""The basic vocabulary: the ~2,000 words whose presence in a definition are the features.

The paper used LDOCE's closed defining vocabulary (~2,000 words), which is not open. Our
default, ``"gloss-frequency"``, is derived from the open dictionary itself:

1. every definition (WordNet gloss without its quoted examples) is tokenised with
   :func:`gloss_tokens` and each word lemmatised with :func:`canonical_lemma` (morphy);
2. lemmas are ranked by *document frequency*: the number of synset definitions using them;
3. function words (:data:`STOPWORDS`) and the negation cues (:data:`NEGATION_CUES`)
   are left out (they carry no meaning of their own; negation is encoded as −1 instead);
4. the affect words in :data:`AFFECT_WORDS` are always included, because a pure frequency
   pick holds only "fear" of the six emotion words (METHOD.md §4), and the emotion words'
   own columns are what makes their rows distinct;
5. the rest is filled by rank up to ``size`` (default :data:`DEFAULT_SIZE` = 2,000) and the
   columns are sorted alphabetically.

Other vocabularies plug in by name (:data:`VOCABULARIES`, :func:`register_vocabulary`) or
from a word list file, one word per line (:func:`vocabulary_from_file`); words that are
not dictionary lemmas are dropped.
"""

from __future__ import annotations

import hashlib
import re
import weakref
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from streamer.errors import ConfigError, DictionaryError
from streamer.meaning.wordnet import DETACHMENT_RULES, POS_ORDER, WordNet
from streamer.vocab import EMOTIONS

__all__ = [
    "AFFECT_WORDS",
    "DEFAULT_SIZE",
    "DEFAULT_VOCABULARY",
    "NEGATION_CUES",
    "STOPWORDS",
    "VOCABULARIES",
    "VOCABULARY_VERSION",
    "Vocabulary",
    "canonical_lemma",
    "definition_lemma",
    "definition_tokens",
    "gloss_frequency_vocabulary",
    "gloss_tokens",
    "make_vocabulary",
    "register_vocabulary",
    "vocabulary_from_file",
]

DEFAULT_SIZE: Final = 2000
DEFAULT_VOCABULARY: Final = "gloss-frequency"

#: Always in the default vocabulary: the six emotions and the core words of affect.
AFFECT_WORDS: Final[tuple[str, ...]] = (
    *EMOTIONS,
    "happy", "joy", "joyful", "glad", "cheerful", "merry", "delight", "pleasure", "pleased",
    "enjoy", "laugh", "smile", "love", "surprised", "astonishment", "amazement", "wonder",
    "startle", "unexpected", "afraid", "fright", "terror", "dread", "anxiety", "worry",
    "nervous", "danger", "angry", "rage", "fury", "annoyance", "irritation", "hostile",
    "disgusted", "revulsion", "loathing", "hate", "hatred", "dislike", "nausea", "sad",
    "sorrow", "grief", "unhappy", "misery", "depression", "cry", "tears", "gloom", "emotion",
    "feeling", "mood", "excitement", "calm", "pain", "suffering", "comfort",
)

#: Words that put the next few definition words in a negated sense (see
#: :func:`streamer.meaning.paper.gloss_row`); never basic words themselves.
NEGATION_CUES: Final[frozenset[str]] = frozenset(
    {"not", "no", "never", "without", "lacking", "nor", "neither", "non", "cannot", "nothing"}
)

#: English function words: never basic words.
STOPWORDS: Final[frozenset[str]] = frozenset(
    {
        "a", "about", "above", "across", "after", "again", "against", "all", "almost", "along",
        "already", "also", "although", "always", "am", "among", "an", "and", "another", "any",
        "anyone", "anything", "are", "around", "as", "at", "be", "because", "been", "before",
        "being", "below", "between", "both", "but", "by", "can", "could", "did", "do", "does",
        "doing", "done", "down", "during", "each", "either", "else", "etc", "even", "ever",
        "every", "for", "from", "further", "had", "has", "have", "having", "he", "her", "here",
        "hers", "herself", "him", "himself", "his", "how", "however", "i", "if", "in", "into",
        "is", "it", "its", "itself", "just", "least", "less", "let", "like", "many", "may", "me",
        "might", "more", "most", "much", "must", "my", "myself", "neither", "nor", "of", "off",
        "often", "on", "once", "one", "only", "onto", "or", "other", "others", "otherwise", "our",
        "ours", "ourselves", "out", "over", "own", "per", "perhaps", "quite", "rather", "same",
        "several", "shall", "she", "should", "since", "so", "some", "someone", "something",
        "somewhat", "such", "than", "that", "the", "their", "theirs", "them", "themselves", "then",
        "there", "these", "they", "this", "those", "though", "through", "thus", "to", "together",
        "too", "toward", "towards", "under", "unless", "until", "up", "upon", "us", "usually",
        "very", "via", "was", "we", "were", "what", "whatever", "when", "where", "whether",
        "which", "while", "who", "whom", "whose", "why", "will", "with", "within", "would", "yet",
        "you", "your", "yours", "yourself", "yourselves", "s", "t", "e", "g", "i.e.", "e.g.",
        "especially", "esp", "particularly"
    }
)

#: Bump when tokenising, lemmatising or selection changes (part of every space's cache key).
VOCABULARY_VERSION: Final = 2

_TOKEN: Final = re.compile(r"[a-z]+(?:-[a-z]+)*(?:'[a-z]*)?|[^\sa-z]")


def gloss_tokens(text: str) -> list[str]:
    """Lower-case word tokens (hyphenated words kept whole) and one-character punctuation.

    Clitics are cut (``man's`` -> ``man``) and a contracted negation becomes ``not``
    (``doesn't`` -> ``not``: the auxiliary is a function word anyway).
    """
    tokens: list[str] = _TOKEN.findall(text.lower())
    if "'" not in text:  # most definitions: no clitic to cut
        return tokens
    out: list[str] = []
    for token in tokens:
        base, apostrophe, suffix = token.partition("'")
        if not apostrophe or not base:
            out.append(token)
        elif suffix == "t" and base.endswith("n"):
            out.append("not")
        else:
            out.append(base)
    return out


_INFLECTIONS: Final[tuple[str, ...]] = ("s", "ed", "ing", "er", "est")
# Plural-looking words that are not plurals: "boss", "bus", "thesis", "physics", "species".
_NOT_PLURAL: Final[tuple[str, ...]] = ("ss", "us", "is", "ics", "ies")


def _regular_base(wordnet: WordNet, token: str) -> str | None:
    """The base form of an inflected ``token`` (``-s -ed -ing -er -est``): from the
    exception lists (``running`` -> ``run``) or a detachment rule, never shorter than 3."""
    if not token.endswith(_INFLECTIONS):
        return None
    for pos in POS_ORDER:
        listed = wordnet.exceptions.get(pos, {}).get(token)
        if listed is not None:
            if token in listed:  # "feed feed fee": the form is a base form itself
                continue
            for base in listed:
                if base != token and len(base) >= 3 and wordnet.has_lemma(base, pos):
                    return base
            continue
        for suffix, replacement in DETACHMENT_RULES[pos]:
            if not token.endswith(suffix) or (suffix == "s" and token.endswith(_NOT_PLURAL)):
                continue
            if suffix == "ed" and token.endswith("eed"):  # "feed", "seed" are not past tenses
                continue
            base = token[: len(token) - len(suffix)] + replacement
            if len(base) >= 3 and wordnet.has_lemma(base, pos):
                return base
    return None


def canonical_lemma(wordnet: WordNet, token: str) -> str | None:
    """The one lemma a definition word counts as, like a defining vocabulary's base forms.

    An inflected form is reduced to its base even when it is a lemma of its own
    (``showing`` -> ``show``, ``things`` -> ``thing``, ``expressed`` -> ``express``,
    ``running`` -> ``run``); otherwise the token itself if it is a lemma (``born``, ``data``,
    ``physics``, ``species`` stay), else morphy's first base form (``geese`` -> ``goose``),
    else None.
    """
    regular = _regular_base(wordnet, token)
    if regular is not None:
        return regular
    if wordnet.has_lemma(token):
        return token
    forms = wordnet.morphy(token)
    return forms[0] if forms else None


def definition_tokens(wordnet: WordNet) -> Mapping[str, tuple[str, ...]]:
    """Every synset's definition as :func:`gloss_tokens` splits it, by synset id; split once
    per parse (the vocabulary and the rows of a build both read every definition)."""
    return wordnet.derived(_tokenised_definitions)


def _tokenised_definitions(wordnet: WordNet) -> dict[str, tuple[str, ...]]:
    # One string for each kind of token (45,000 kinds, 1.4 million tokens): they are kept
    # as long as the parse, in a fourth of the memory.
    kinds: dict[str, str] = {}
    out: dict[str, tuple[str, ...]] = {}
    for synset in wordnet.synsets.values():
        tokens = gloss_tokens(synset.definition)
        out[synset.id] = tuple(map(kinds.setdefault, tokens, tokens))
    return out


def _is_content(token: str) -> bool:
    # Function words are not lemmatised as definition words ("has" is not the noun "ha").
    return token[0].isalpha() and token not in STOPWORDS


class _ContentLemmas(dict[str, str | None]):
    """Definition token -> its canonical lemma (None for a function word or punctuation),
    worked out once per token and parse: the vocabulary and the rows look up the same
    tokens."""

    def __init__(self, wordnet: WordNet) -> None:
        super().__init__()
        # Kept by the parse itself (WordNet.derived): a strong reference back would make a
        # cycle, and the parse's millions of objects would wait for the cyclic collector
        # (a second of CPU to walk them) instead of going when the build lets go of them.
        self._wordnet = weakref.ref(wordnet)

    def __missing__(self, token: str) -> str | None:
        wordnet = self._wordnet()
        if wordnet is None:
            raise ReferenceError("the parse these lemmas belong to is gone")
        lemma = self[token] = canonical_lemma(wordnet, token) if _is_content(token) else None
        return lemma


def definition_lemma(wordnet: WordNet, token: str) -> str | None:
    """:func:`canonical_lemma` of ``token``, kept with the parse for a content word."""
    if not _is_content(token):
        return canonical_lemma(wordnet, token)
    return wordnet.derived(_ContentLemmas)[token]


@dataclass(frozen=True, slots=True)
class Vocabulary:
    """An ordered set of basic words (the columns of M)."""

    name: str
    words: tuple[str, ...]
    source: str
    _index: dict[str, int] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(set(self.words)) != len(self.words):
            raise ConfigError(f"vocabulary {self.name!r} lists a word twice")
        self._index.update((word, i) for i, word in enumerate(self.words))

    def __len__(self) -> int:
        return len(self.words)

    def __contains__(self, word: object) -> bool:
        return word in self._index

    def __iter__(self) -> Iterator[str]:
        return iter(self.words)

    def index(self, word: str) -> int:
        return self._index[word]

    def get(self, word: str) -> int | None:
        return self._index.get(word)

    @property
    def digest(self) -> str:
        """A short hash of the word list (part of the cache key)."""
        return hashlib.sha256("\n".join(self.words).encode()).hexdigest()[:16]


def _definition_lemma_counts(wordnet: WordNet) -> Counter[str]:
    lemmas = wordnet.derived(_ContentLemmas)  # content words only, as in the rows
    counts: Counter[str] = Counter()
    for tokens in definition_tokens(wordnet).values():
        counts.update({lemma for token in tokens if (lemma := lemmas[token]) is not None})
    return counts


def gloss_frequency_vocabulary(
    wordnet: WordNet,
    size: int = DEFAULT_SIZE,
    *,
    excluded: Iterable[str] = (),
) -> Vocabulary:
    """The default vocabulary (see the module docstring)."""
    if size < len(AFFECT_WORDS):
        raise ConfigError(f"vocabulary size must be at least {len(AFFECT_WORDS)}")
    skip = STOPWORDS | NEGATION_CUES | frozenset(excluded)
    chosen: dict[str, None] = {w: None for w in AFFECT_WORDS if wordnet.has_lemma(w)}
    for lemma, _count in sorted(
        _definition_lemma_counts(wordnet).items(), key=lambda item: (-item[1], item[0])
    ):
        if len(chosen) >= size:
            break
        if lemma in skip or len(lemma) < 2 or not lemma.isalpha():
            continue
        chosen[lemma] = None
    if not chosen:
        raise DictionaryError("the dictionary's definitions use none of its own lemmas")
    return Vocabulary(
        name=DEFAULT_VOCABULARY,
        words=tuple(sorted(chosen)),
        source=(
            f"WordNet definitions: {size} base-form lemmas by document frequency, function "
            "words removed, affect words forced in (streamer.meaning.vocabulary)"
        ),
    )


def vocabulary_from_file(path: Path, wordnet: WordNet) -> Vocabulary:
    """A vocabulary from a word list (one word per line, ``#`` comments); non-lemmas dropped."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read vocabulary file {path}: {exc}") from exc
    words: dict[str, None] = {}
    for line in lines:
        word = line.split("#", 1)[0].strip().lower().replace(" ", "_")
        if word and wordnet.has_lemma(word):
            words[word] = None
    if not words:
        raise ConfigError(f"vocabulary file {path} holds no dictionary lemmas")
    return Vocabulary(name=f"file:{path}", words=tuple(words), source=f"word list {path}")


VocabularyBuilder = Callable[[WordNet, int], Vocabulary]

#: Named vocabularies; ``make_vocabulary`` also accepts a path to a word list.
VOCABULARIES: dict[str, VocabularyBuilder] = {
    DEFAULT_VOCABULARY: lambda wordnet, size: gloss_frequency_vocabulary(wordnet, size),
}


def register_vocabulary(name: str, builder: VocabularyBuilder) -> None:
    VOCABULARIES[name] = builder


def make_vocabulary(wordnet: WordNet, name: str = DEFAULT_VOCABULARY,
                    size: int = DEFAULT_SIZE) -> Vocabulary:
    """The vocabulary called ``name`` (or read from the word list file ``name``)."""
    builder = VOCABULARIES.get(name)
    if builder is not None:
        return builder(wordnet, size)
    path = Path(name)
    if path.is_file():
        return vocabulary_from_file(path, wordnet)
    raise ConfigError(
        f"unknown vocabulary {name!r}; choose one of {', '.join(VOCABULARIES)} or a word list file"
    )
