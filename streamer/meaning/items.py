"""Emotion items from WordNet's own structure (no external labels, WordNet licence).

Each basic emotion is a *composite media item* (paper §2.3) described by many impression
words. The words come from the dictionary itself:

1. **Roots**: the ``noun.feeling`` synsets of each emotion (WordNet 3.0 offsets in
   :data:`ROOTS`, e.g. ``fear, fearfulness, fright``) and a few core verb and adjective
   synsets (:data:`CORE`: ``rejoice``, ``afraid``, ``angry`` ...).
2. **Hyponym trees**: every noun/verb below a root (``~`` and ``~i`` pointers), e.g.
   fear -> panic, terror, horror, dread, apprehension, stage fright ...
3. **Links out of the trees**: derivationally related forms (``+``) of those synsets; then,
   from there, adjective clusters (``&`` similar to), pertainyms (``\\``) and the adjectives
   and adverbs derived from adjectives and verbs. Attribute pointers (``=``) are *not*
   followed: they join a quality to both of its poles ("fearless" under fear).
4. A word claimed by two emotions is dropped (a six-way label needs one answer); multiword
   and hyphenated lemmas are left out.

:func:`emotion_lexicon` returns the words with their emotion; :func:`split_of` puts each
word in a fixed ``train``/``dev``/``test`` split from a SHA-256 of its *group* (the smallest
id of its labelled synsets), so that words sharing a definition never straddle two splits. The
bundled ``data/wordnet_emotions_*.tsv`` files are the output of :func:`write_splits`.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Final

from streamer.meaning.lexicon import LexiconEntry, format_lexicon
from streamer.meaning.wordnet import Synset, WordNet
from streamer.vocab import EMOTIONS

__all__ = [
    "CORE",
    "GLOSS_KEYWORDS",
    "ROOTS",
    "SEED_WORDS",
    "SPLIT_SALT",
    "emotion_lexicon",
    "emotion_synsets",
    "gloss_labels",
    "gloss_lexicon",
    "split_lexicon",
    "split_of",
    "write_splits",
]

#: noun.feeling (and noun.state) synsets heading each emotion's hyponym tree (WordNet 3.0).
ROOTS: Final[Mapping[str, tuple[str, ...]]] = {
    "happiness": ("07526757-n", "13987423-n"),  # happiness; happiness, felicity
    "surprise": ("07510348-n", "07509572-n"),  # surprise; astonishment, amazement
    "fear": ("07519253-n",),  # fear, fearfulness, fright
    "anger": ("07516354-n", "14036539-n"),  # anger, choler, ire; anger, angriness
    "disgust": ("07503260-n",),  # disgust
    "sadness": ("07532440-n", "07534430-n", "13989051-n"),  # sadness; sorrow; sadness, sorrow
}

#: Core verb and adjective synsets of each emotion (their troponyms and clusters join too).
CORE: Final[Mapping[str, tuple[str, ...]]] = {
    "happiness": ("01813884-v", "01813499-v", "01148283-a", "01363613-a", "01367211-s"),
    "surprise": (
        "00725274-v", "02357479-a", "02357810-s", "02359464-a", "02359789-s", "02359958-s",
        "07510625-n", "07509996-n",
    ),
    "fear": ("01780202-v", "01780729-v", "00077645-a", "00079485-a", "00193799-s"),
    "anger": ("01785971-v", "01787106-v", "00113818-a"),
    "disgust": (
        "01808374-v", "02194913-v", "01806677-s", "01625893-s", "02560035-s", "01625063-s",
        "00421590-s",
    ),
    "sadness": ("01797347-v", "01361863-a", "01366277-a"),
}

SPLIT_SALT: Final = "kansei-split-v1:"
_HYPONYMS: Final = frozenset({"~", "~i"})


def _present(wordnet: WordNet, ids: Iterable[str]) -> list[str]:
    # Satellite ids are "-s" in data files but a pointer may name them "-a" (and vice versa).
    out = []
    for synset_id in ids:
        offset = synset_id.partition("-")[0]
        for candidate in (synset_id, f"{offset}-s", f"{offset}-a"):
            if candidate in wordnet.synsets:
                out.append(candidate)
                break
    return out


def _is_adjective(synset: Synset) -> bool:
    return synset.pos in ("a", "s")


def emotion_synsets(wordnet: WordNet) -> dict[str, set[str]]:
    """Synset ids belonging to each emotion (steps 1-3 of the module docstring)."""
    out: dict[str, set[str]] = {}
    for emotion in EMOTIONS:
        tree: set[str] = set()
        stack = _present(wordnet, (*ROOTS[emotion], *CORE[emotion]))
        while stack:
            synset_id = stack.pop()
            if synset_id in tree:
                continue
            tree.add(synset_id)
            stack.extend(
                p.target for p in wordnet.synsets[synset_id].pointers if p.symbol in _HYPONYMS
            )
        linked = set(tree)
        for synset_id in tree:
            linked.update(
                p.target for p in wordnet.synsets[synset_id].pointers if p.symbol == "+"
            )
        linked = set(_present(wordnet, linked))
        reached = set(linked)
        for synset_id in linked:
            synset = wordnet.synsets[synset_id]
            for p in synset.pointers:
                similar = p.symbol == "&" and _is_adjective(synset)
                pertainym = p.symbol == "\\"
                derived_modifier = (
                    p.symbol == "+"
                    and synset.pos in ("a", "s", "v")
                    and p.target.endswith(("-a", "-s", "-r"))
                )
                if similar or pertainym or derived_modifier:
                    reached.add(p.target)
        out[emotion] = set(_present(wordnet, reached))
    return out


def emotion_lexicon(wordnet: WordNet) -> dict[str, str]:
    """Single-word lemma -> emotion, for lemmas claimed by exactly one emotion."""
    claims: dict[str, set[str]] = {}
    for emotion, ids in emotion_synsets(wordnet).items():
        for synset_id in ids:
            for lemma in wordnet.synsets[synset_id].lemmas:
                if lemma.isalpha():
                    claims.setdefault(lemma, set()).add(emotion)
    return {w: next(iter(e)) for w, e in sorted(claims.items()) if len(e) == 1}


def _group(wordnet: WordNet, word: str, labelled: set[str]) -> str:
    # The smallest labelled synset id: independent of the order senses are listed in.
    ids = sorted(s.id for s in wordnet.synsets_of(word) if s.id in labelled)
    return ids[0] if ids else word


def split_of(group: str) -> str:
    """``train`` (60 %), ``dev`` (20 %) or ``test`` (20 %), fixed by a SHA-256 of ``group``."""
    bucket = int(hashlib.sha256((SPLIT_SALT + group).encode()).hexdigest(), 16) % 10
    return "train" if bucket < 6 else "dev" if bucket < 8 else "test"


def split_lexicon(wordnet: WordNet) -> dict[str, list[LexiconEntry]]:
    """The emotion lexicon cut into its train/dev/test splits (sorted by word)."""
    labels = emotion_lexicon(wordnet)
    labelled = set().union(*emotion_synsets(wordnet).values())
    out: dict[str, list[LexiconEntry]] = {"train": [], "dev": [], "test": []}
    for word, emotion in labels.items():
        out[split_of(_group(wordnet, word, labelled))].append(LexiconEntry(word, emotion))
    return out


HEADER: Final = (
    "Kansei Face WordNet-derived emotion lexicon, split '{split}' (streamer/meaning/items.py:\n"
    "noun.feeling hyponym trees + derivation/similar-to/pertainym links; seeded SHA-256 split).\n"
    "WordNet 3.0 Copyright 2006 by Princeton University; WordNet licence (use, copy, modify,\n"
    "distribute for any purpose, with its notice)."
)


def write_splits(wordnet: WordNet, directory: Path) -> dict[str, int]:
    """Write ``wordnet_emotions_{split}.tsv`` into ``directory``; returns the sizes."""
    sizes = {}
    for split, entries in split_lexicon(wordnet).items():
        text = format_lexicon(entries, HEADER.format(split=split))
        (directory / f"wordnet_emotions_{split}.tsv").write_text(text, encoding="utf-8")
        sizes[split] = len(entries)
    return sizes


#: A handful of plain words per emotion: the §2.3 composite item each emotion starts from.
SEED_WORDS: Final[Mapping[str, tuple[str, ...]]] = {
    "happiness": ("happiness", "joy", "glad", "cheerful", "delight", "laugh", "smile", "love"),
    "surprise": ("surprise", "astonishment", "amazement", "startle", "wonder"),
    "fear": ("fear", "afraid", "fright", "terror", "dread"),
    "anger": ("anger", "angry", "rage", "fury", "annoy"),
    "disgust": ("disgust", "revulsion", "loathing", "repulsive", "nausea"),
    "sadness": ("sadness", "sad", "sorrow", "grief", "unhappy", "cry", "weep"),
}


#: Words whose presence in a definition names an emotion (gloss pseudo-labels, round 4).
GLOSS_KEYWORDS: Final[Mapping[str, tuple[str, ...]]] = {
    "happiness": (
        "happiness", "happy", "joy", "joyful", "joyous", "delight", "delighted", "delightful",
        "glad", "gladness", "cheerful", "cheerfulness", "merry", "merriment", "elation",
        "elated",
    ),
    "surprise": (
        "surprise", "surprised", "surprising", "astonish", "astonished", "astonishing",
        "astonishment", "amaze", "amazed", "amazing", "amazement", "startle", "startled",
        "startling", "unexpected", "unexpectedly",
    ),
    "fear": (
        "fear", "fearful", "afraid", "fright", "frighten", "frightened", "frightening",
        "terror", "terrify", "terrified", "dread", "scare", "scared", "alarm", "alarmed",
        "panic",
    ),
    "anger": (
        "anger", "angry", "rage", "fury", "furious", "wrath", "irate", "annoy", "annoyed",
        "annoyance", "resentment", "indignation",
    ),
    "disgust": (
        "disgust", "disgusted", "disgusting", "revulsion", "repugnance", "repugnant",
        "loathing", "loathe", "repulsive", "revolting", "nausea", "nauseating", "distaste",
        "abhorrence",
    ),
    "sadness": (
        "sadness", "sad", "sorrow", "sorrowful", "grief", "grieve", "unhappy", "unhappiness",
        "misery", "miserable", "melancholy", "mourn", "mourning", "gloom", "gloomy", "despair",
        "dejection",
    ),
}
_KEYWORD_EMOTION: Final = {w: e for e, words in GLOSS_KEYWORDS.items() for w in words}
# "free from fear", "without joy": a keyword within three words after one of these is skipped.
_NEGATORS: Final = frozenset(
    {"not", "no", "without", "lacking", "lack", "free", "absence", "devoid", "never", "less", "non"}
)
_NEGATION_WINDOW: Final = 3
_TOKEN: Final = re.compile(r"[a-z]+")


def gloss_labels(definition: str) -> set[str]:
    """The emotions a definition names by keyword (negated mentions left out)."""
    tokens = _TOKEN.findall(definition.lower())
    found = set()
    for i, token in enumerate(tokens):
        emotion = _KEYWORD_EMOTION.get(token)
        if emotion and not _NEGATORS.intersection(tokens[max(0, i - _NEGATION_WINDOW):i]):
            found.add(emotion)
    return found


def gloss_lexicon(wordnet: WordNet, excluded: Iterable[str]) -> dict[str, str]:
    """Gloss pseudo-labels: single-word lemma -> emotion, for lemmas whose definitions name
    exactly one emotion (and no other emotion through another of their labelled synsets).

    A synset sharing a lemma with ``excluded`` (every dev/test word of any evaluation set)
    is skipped whole, so no labelled word's definition reaches training through a synonym.
    """
    skip = set(excluded)
    claims: dict[str, set[str]] = {}
    for synset in wordnet.synsets.values():
        labels = gloss_labels(synset.definition)
        if len(labels) != 1:
            continue
        lemmas = [lemma for lemma in synset.lemmas if lemma.isalpha()]
        if any(lemma in skip for lemma in lemmas):
            continue
        for lemma in lemmas:
            claims.setdefault(lemma.lower(), set()).update(labels)
    return {w: next(iter(e)) for w, e in sorted(claims.items()) if len(e) == 1 and w not in skip}
