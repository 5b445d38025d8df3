"""How long a piece of chat text may be and still be remembered.

Chat repeats its words, emoji and emotes, so the text layer keeps what it computed for each
(folded forms, emoji names, letter counts, lemmas) in bounded caches. A pasted run of
letters thousands long is computed each time instead: it would fill a cache entry that no
later line reuses.
"""

from __future__ import annotations

from typing import Final

__all__ = ["CACHED_CHARS"]

#: A word or piece at most this many characters long is remembered.
CACHED_CHARS: Final = 40
