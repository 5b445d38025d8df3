"""Writes ``data/langid_latin.npz``, the language identifier's model, from an installed
py3langid.

Run at build time only, never imported by Kansei Face: ``python3 -m streamer.text.langid_build``
(py3langid 0.4 installed; about a minute). py3langid's model (langid.py's byte n-gram naive
Bayes, 142 classes) is cut to what :mod:`streamer.text.language` uses:

1. **languages**: only the columns of :data:`~streamer.text.language.LANGUAGES`, kept as the
   model stores them (float16);
2. **states**: its byte automaton keeps the states whose byte string can occur in Latin-script
   text (:data:`LATIN`: ASCII, Latin-1, Latin Extended, combining marks, Vietnamese, general
   punctuation). The lines given to the model are Latin-script ones (kana, kanji, Hangul,
   Cyrillic, ... are decided before it, :mod:`streamer.text.scripts`), and on a line of those
   characters every state the full automaton visits is a kept one, so the cut automaton
   visits the same states and counts the same features: its scores are py3langid's. A byte
   of another script (an emoji) moves it to the longest kept suffix instead, which is where
   the full automaton returns a few bytes later;
3. **layout**: bytes that move every kept state alike share a class (a 256-byte table), the
   transition rows are deduplicated, and a state fits in 16 bits (65,188 states).

The licence of py3langid (BSD-3-Clause) travels beside the file as ``data/LICENSE.py3langid``.
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path
from typing import Any, Final

import numpy as np

from streamer.text.language import LANGUAGES

#: Code points whose UTF-8 bytes the kept states may hold.
LATIN: Final = ((0x0000, 0x036F), (0x1E00, 0x1EFF), (0x2000, 0x206F), (0x20A0, 0x20CF))
OUT: Final = Path(__file__).parent / "data" / "langid_latin.npz"


def _encodings() -> set[bytes]:
    return {chr(c).encode() for a, b in LATIN for c in range(a, b + 1)}


def _plausible(chars: set[bytes]) -> Any:
    """Whether a byte string is a substring of the UTF-8 of a string of ``chars``."""
    inner: set[bytes] = set()
    tails, heads = {b""}, {b""}
    for e in chars:
        for i in range(len(e)):
            inner.update(e[i:j] for j in range(i + 1, len(e) + 1))
        tails.update(e[i:] for i in range(1, len(e)))
        heads.update(e[:i] for i in range(1, len(e)))

    def whole(rest: bytes) -> bool:  # whole characters, then the start of one
        if rest in heads or rest in chars:
            return True
        return any(len(rest) > n and rest[:n] in chars and whole(rest[n:]) for n in (1, 2, 3))

    def plausible(s: bytes) -> bool:
        return s in inner or any(s.startswith(t) and whole(s[len(t):]) for t in tails)

    return plausible


def build() -> dict[str, Any]:
    from py3langid.langid import MODEL_DIR, MODEL_FILE
    from py3langid.modelio import load_model

    ptc, pc, classes, nextmove, row, output = load_model(MODEL_DIR / MODEL_FILE)
    table = np.frombuffer(nextmove, dtype=np.uint32).reshape(-1, 256)[
        np.frombuffer(row, dtype=np.uint16)]  # state x byte -> state
    out = np.asarray(output, dtype=np.int64)
    states = len(out)
    # each state's byte string: the automaton's trie, breadth first from the root
    strings: list[bytes | None] = [None] * states
    strings[0] = b""
    queue = collections.deque([0])
    while queue:
        s = queue.popleft()
        prefix = strings[s]
        assert prefix is not None
        for byte, t in enumerate(table[s].tolist()):
            if strings[t] is None:
                strings[t] = prefix + bytes([byte])
                queue.append(t)
    plausible = _plausible(_encodings())
    keep = np.array([plausible(s) for s in strings])

    def walk(data: bytes) -> int:
        state = 0
        for byte in data:
            state = int(table[state, byte])
        return state

    # the nearest kept state on each state's suffix (failure) chain
    nearest = np.arange(states)
    for s in sorted(range(states), key=lambda i: len(strings[i] or b"")):
        if not keep[s]:
            nearest[s] = nearest[walk((strings[s] or b"")[1:])]
    kept = np.flatnonzero(keep)
    number = np.full(states, -1)
    number[kept] = np.arange(len(kept))
    moves = number[nearest[table[kept]]]  # kept state x byte -> kept state, renumbered
    # bytes that move every state alike share a class
    columns, byte_class = np.unique(moves.T, axis=0, return_inverse=True)
    rows, row_of = np.unique(columns.T, axis=0, return_inverse=True)
    features = out[kept]
    used = np.unique(features[features >= 0])
    feature_number = np.full(len(ptc), -1)
    feature_number[used] = np.arange(len(used))
    columns_of = [classes.index(lang) for lang in LANGUAGES]
    return {
        "languages": np.array(LANGUAGES),
        "byte_class": byte_class.ravel().astype(np.uint8),
        "rows": rows.astype(np.uint16),
        "row_of": row_of.ravel().astype(np.uint16),
        "feature": np.where(features >= 0, feature_number[np.maximum(features, 0)], -1)
        .astype(np.int32),
        "ptc": np.ascontiguousarray(np.asarray(ptc)[used][:, columns_of], dtype=np.float16),
        "pc": np.asarray(pc, dtype=np.float32)[columns_of],
    }


def main() -> int:
    arrays = build()
    np.savez_compressed(OUT, **arrays)
    print(f"{OUT}: {len(arrays['row_of'])} states, {len(arrays['rows'])} rows of "
          f"{arrays['rows'].shape[1]} byte classes, {len(arrays['ptc'])} features, "
          f"{OUT.stat().st_size / 1e6:.1f} MB", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
