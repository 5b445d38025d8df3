"""What text processing hands to a meaning model: one weighted impression word.

A module of its own because both sides of the seam need it — :mod:`streamer.text` makes
terms, the models (:mod:`streamer.meaning.paper`, :mod:`streamer.meaning.default`) score
them — while :mod:`streamer.meaning.model` imports the models to load them by name.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Term"]


@dataclass(frozen=True, slots=True)
class Term:
    """One impression word of a context.

    ``weight`` scales the word's contribution: 1 for a plain word, above 1 when intensified
    ("very happy"), between 0 and 1 when softened ("slightly sad"), negative when negated
    ("not happy").
    """

    lemma: str
    weight: float = 1.0
