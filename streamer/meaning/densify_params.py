"""How the default space's rows are densified (:mod:`streamer.meaning.densify` builds them).

Apart from the builder because the parameters are part of a running model's cache key while
the builder needs scipy, which a running engine does not import (:mod:`streamer.meaning.rows`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["DensifyParams"]


@dataclass(frozen=True, slots=True)
class DensifyParams:
    """How rows are densified (part of the space's cache key)."""

    #: (pointer symbol, weight): ``&`` similar to, ``+`` derivation, ``\\`` pertainym,
    #: ``@``/``@i`` hypernym, ``^`` also see, ``$`` verb group, ``!`` antonym.
    relations: tuple[tuple[str, float], ...] = (
        ("&", 1.0),
        ("+", 1.0),
        ("\\", 1.0),
        ("@", 0.5),
        ("@i", 0.5),
        ("^", 0.5),
        ("$", 0.5),
        ("!", -1.0),
    )
    #: Each headword keeps at most this many basic words (largest |value|).
    top_k: int = 64
    #: Definition expansion: weight of the second level, where every basic word of a row is
    #: replaced by that basic word's own (unit, top-``expand_k``) row. 0 turns it off.
    expand: float = 0.0
    expand_k: int = 16
    #: Sense weighting: a headword's n-th sense (per part of speech, WordNet's frequency
    #: order) weighs ``n ** -sense_decay``; 0 weighs all senses alike.
    sense_decay: float = 0.0
    #: Weight of the basic words of a synset's quoted usage examples (0: definitions only,
    #: as the paper).
    examples: float = 0.0
    #: γ of the damped second step (0 turns it off) and the pointers R₂ it follows.
    second_hop: float = 0.0
    second_relations: tuple[tuple[str, float], ...] = ()
    #: p of the per-synset scaling ``F / ‖F‖^p`` before senses are summed (0: none).
    synset_norm: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "relations": [list(r) for r in self.relations],
            "top_k": self.top_k,
            "expand": self.expand,
            "expand_k": self.expand_k,
            "sense_decay": self.sense_decay,
            "examples": self.examples,
            "second_hop": [self.second_hop, [list(r) for r in self.second_relations]],
            "synset_norm": self.synset_norm,
        }
