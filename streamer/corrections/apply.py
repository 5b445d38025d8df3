"""A pipeline reading with its channel's corrections applied
(:mod:`streamer.corrections.table`).

The lexicon reading becomes seven-class scores (:func:`scores_of`: each emotion's share of
eq. 9 times the salience, and ``neutral`` the rest), :func:`~streamer.corrections.table.
adjust` moves them, and :func:`corrected` makes the expression of the moved scores again
(eq. 8-13 on the six emotion scores, the salience their sum), keeping the words and
register of the reading (a calm rule's softening is lifted as far as the correction moved
it toward an emotion) and naming the correction in ``corrected``. :func:`with_nudge` names
the correction that nudged the sentence reader (:mod:`streamer.corrections.nearest`) in
``reader.adjusted``.
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Final

from streamer.corrections.nearest import ReaderCorrections
from streamer.corrections.table import NEUTRAL, Adjustment, CorrectionTable
from streamer.expression.synthesis import synthesise
from streamer.expression.table import default_table
from streamer.pipeline import Expression
from streamer.vocab import AU_NAMES, EMOTIONS

__all__ = ["corrected", "read_corrected", "scores_of", "with_nudge"]

#: Below this share of emotion the corrected reading is calm (no emotion to synthesise).
_CALM: Final = 1e-6


def scores_of(expr: Expression) -> dict[str, float]:
    """The seven-class scores of a reading (summing to 1)."""
    salience = min(1.0, max(0.0, float(expr.salience))) if expr.words else 0.0
    em = {e: max(0.0, float(expr.em.get(e, 0.0))) for e in EMOTIONS}
    total = sum(em.values())
    if total <= 0.0:
        salience = 0.0
    out = {e: salience * em[e] / total if total > 0.0 else 0.0 for e in EMOTIONS}
    out[NEUTRAL] = 1.0 - salience
    return out


def corrected(expr: Expression, adjustment: Adjustment) -> Expression:
    """``expr`` as ``adjustment``'s scores read it (``expr`` itself when nothing moved)."""
    if adjustment.weight <= 0.0:
        return expr
    scores = adjustment.scores
    note = MappingProxyType({"label": adjustment.label, "weight": round(adjustment.weight, 4),
                             "number": adjustment.number})
    emotional = sum(max(0.0, scores.get(e, 0.0)) for e in EMOTIONS)
    if emotional <= _CALM:
        zero = MappingProxyType(dict.fromkeys(EMOTIONS, 0.0))
        return dataclasses.replace(
            expr, correlations=zero, mix=zero, em=zero, g=zero,
            au=MappingProxyType(dict.fromkeys(AU_NAMES, 0.0)),
            intensity=MappingProxyType(dict.fromkeys(AU_NAMES, 0.0)), epsilon=0.0,
            salience=0.0, corrected=note)
    synthesis = synthesise({e: max(0.0, scores.get(e, 0.0)) for e in EMOTIONS}, expr.params,
                           default_table())
    # A calm rule ("fact", "question") softened the line; a correction toward an emotion
    # lifts that softening as far as it moved the reading (the same line: all of it).
    strength = expr.strength if expr.words else 0.0
    if adjustment.label != NEUTRAL:
        strength += adjustment.weight * (max(1.0, strength) - strength)
    return dataclasses.replace(
        expr, correlations=synthesis.correlations, mix=synthesis.mix, em=synthesis.em,
        g=synthesis.g, au=synthesis.au, intensity=synthesis.intensity,
        epsilon=synthesis.epsilon, salience=min(1.0, emotional), strength=strength,
        corrected=note)


def read_corrected(table: CorrectionTable, expr: Expression) -> Expression:
    """``expr`` with ``table``'s corrections applied (the engine's hook)."""
    if not len(table):
        return expr
    return corrected(expr, table.adjust(expr.text, scores_of(expr)))


def with_nudge(expr: Expression, nearest: ReaderCorrections | None) -> Expression:
    """``expr``, read by a pipeline whose sentence reader ``nearest`` adjusted, with
    ``reader.adjusted`` naming the correction that moved it (``label``, ``weight``,
    ``number``, ``similarity``), or without it when none did."""
    reader = expr.reader
    if not reader or reader.get("adjusted") is not True:
        return expr  # not adjusted, or named already (by a process worker's child)
    nudge = nearest.nudge(expr.text) if nearest is not None else None
    trace = {k: v for k, v in reader.items() if k != "adjusted"}
    if nudge is not None:
        trace["adjusted"] = nudge.to_dict()
    return dataclasses.replace(expr, reader=MappingProxyType(trace))
