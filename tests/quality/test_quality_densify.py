"""The densification's damped second step and per-synset scaling, on a three-synset
dictionary built in place."""

from __future__ import annotations

import numpy as np
import pytest

from streamer.meaning.densify import DensifyParams, densified_matrix
from streamer.meaning.vocabulary import Vocabulary
from streamer.meaning.wordnet import Pointer, Synset, WordNet


def _synset(offset: str, lemma: str, gloss: str, *pointers: tuple[str, str]) -> Synset:
    return Synset(
        id=f"{offset}-a", pos="a", lexname=0, lemmas=(lemma,),
        pointers=tuple(Pointer(symbol, target, 0, 0) for symbol, target in pointers),
        gloss=gloss,
    )


# eerie -&-> spooky -+-> ghost: only ghost's definition holds the basic word "fear".
DICTIONARY = WordNet.from_synsets([
    _synset("00000001", "eerie", "strange", ("&", "00000002-a")),
    _synset("00000002", "spooky", "weird", ("+", "00000003-a")),
    _synset("00000003", "ghost", "causing fear"),
    # The basic words must be lemmas of the dictionary for the definitions to use them.
    *(_synset(f"0000001{i}", word, "a basic word") for i, word in
      enumerate(("fear", "strange", "weird"))),
])
VOCABULARY = Vocabulary(name="test", words=("fear", "strange", "weird"), source="test")
RELATIONS = (("&", 1.0), ("+", 1.0))


def _rows(second_hop: float, synset_norm: float = 0.0) -> dict[str, np.ndarray]:
    params = DensifyParams(relations=RELATIONS, second_hop=second_hop,
                           second_relations=RELATIONS, synset_norm=synset_norm)
    headwords = ["eerie", "spooky", "ghost"]
    matrix = densified_matrix(DICTIONARY, VOCABULARY, headwords, params).toarray()
    return dict(zip(headwords, matrix, strict=True))


def test_one_step_reaches_only_direct_neighbours() -> None:
    rows = _rows(0.0)
    fear = VOCABULARY.index("fear")
    assert rows["spooky"][fear] == pytest.approx(1.0)
    assert rows["eerie"][fear] == 0.0
    assert rows["eerie"][VOCABULARY.index("weird")] == pytest.approx(1.0)


def test_second_step_adds_the_neighbours_neighbour_damped() -> None:
    one, two = _rows(0.0), _rows(0.1)
    fear = VOCABULARY.index("fear")
    assert two["eerie"][fear] == pytest.approx(0.1)
    # A synset's own and direct-neighbour evidence is unchanged by the second step.
    assert two["spooky"] == pytest.approx(one["spooky"])
    assert two["ghost"] == pytest.approx(one["ghost"])


def test_second_step_is_part_of_the_cache_key() -> None:
    assert DensifyParams(second_hop=0.1).to_dict() != DensifyParams().to_dict()


def test_synset_scaling_divides_each_sense_by_its_norm_to_the_power() -> None:
    plain, scaled = _rows(0.1), _rows(0.1, synset_norm=0.5)
    # spooky: "weird" from its definition + "fear" from ghost's; ‖F‖ = √2.
    assert scaled["spooky"] == pytest.approx(plain["spooky"] * 2 ** -0.25)
    # eerie: strange + weird + 0.1·fear, ‖F‖² = 2.01.
    assert scaled["eerie"] == pytest.approx(plain["eerie"] * 2.01 ** -0.25)
    # A unit row (ghost: "fear" alone) is left as it is.
    assert scaled["ghost"] == pytest.approx(plain["ghost"])
    assert DensifyParams(synset_norm=0.5).to_dict() != DensifyParams().to_dict()
