"""The interface between text processing and the meaning models.

Text processing (:mod:`streamer.text`) turns a line into weighted
:class:`~streamer.meaning.term.Term` s; an :class:`EmotionModel` turns those into six
non-negative correlations keyed by :data:`streamer.vocab.EMOTIONS` (the paper's ``fev``,
eq. 7).

Two models exist, chosen by name with :func:`load_model`:

``paper``
    The paper-faithful MMM (:mod:`streamer.meaning.paper`).
``default``
    The best-measuring model (:mod:`streamer.meaning.default`), still an MMM.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Final, Protocol

from streamer.errors import ConfigError
from streamer.meaning.term import Term

__all__ = ["LOADERS", "MODES", "EmotionModel", "load_model", "space_built"]


class EmotionModel(Protocol):
    """What the pipeline needs from a meaning model."""

    @property
    def name(self) -> str:
        """``"paper"`` or ``"default"``."""
        ...

    def lemmatize(self, token: str) -> str | None:
        """The headword this model can score for ``token`` (lower-case), or None."""
        ...

    @property
    def vocabulary_digest(self) -> str | None:
        """A digest of what :meth:`lemmatize` accepts, which keys what is built from it and
        kept on disk (the speller's index); None: nothing is kept."""
        ...

    def correlations(self, terms: Sequence[Term]) -> Mapping[str, float]:
        """Six non-negative correlations keyed by emotion name (eq. 7).

        ``terms`` hold only lemmas for which :meth:`lemmatize` returned a headword.
        Raises :class:`~streamer.errors.InputError` when ``terms`` is empty.
        """
        ...

    def salience(self, correlations: Mapping[str, float]) -> float:
        """How much emotion ``correlations`` carry, from 0 (none: a calm face) to 1.

        Eq. 8 normalises the correlations to a mix and so throws their level away: without
        this, "the table is brown" would pull a face as strong as "joy merry" does.
        """
        ...


# The models are imported when one is loaded, not with this module: they bring scipy and
# the space builders (0.4-0.7 s, 20 MB), which `kansei au --help` or a flag error should not
# wait for. Plain imports all the same, so the import graph (tests/test_layers.py) sees them.
def _load_default(source: Path | None, progress: bool) -> EmotionModel:
    from streamer.meaning.default import load_default

    return load_default(source, progress=progress)


def _load_paper(source: Path | None, progress: bool) -> EmotionModel:
    from streamer.meaning.paper import load_paper_model

    return load_paper_model(source, progress=progress)


def _default_entry(source: Path | None) -> Path:
    from streamer.meaning.cache import entry_path
    from streamer.meaning.default import DEFAULT_SPACE, default_space_params
    from streamer.meaning.wordnet import find_wordnet_dir

    return entry_path(DEFAULT_SPACE, default_space_params(find_wordnet_dir(source)))


def _paper_entry(source: Path | None) -> Path:
    from streamer.meaning.cache import entry_path
    from streamer.meaning.paper import PAPER_SPACE, paper_space_params
    from streamer.meaning.wordnet import find_wordnet_dir

    return entry_path(PAPER_SPACE, paper_space_params(find_wordnet_dir(source)))


_ENTRIES: Final[Mapping[str, Callable[[Path | None], Path]]] = MappingProxyType({
    "default": _default_entry,
    "paper": _paper_entry,
})


def space_built(mode: str = "default", *, source: Path | None = None) -> bool:
    """Whether the space of model ``mode`` is in the cache and looks complete (loading it
    takes a second or two; otherwise :func:`load_model` builds it first: tens of seconds).
    A glance (:func:`streamer.meaning.cache.inspect_entry`): checksums are verified only when
    it is loaded."""
    from streamer.meaning.cache import inspect_entry

    entry = _ENTRIES.get(mode)
    if entry is None:
        raise ConfigError(f"unknown model mode {mode!r}; choose one of {', '.join(MODES)}")
    return inspect_entry(entry(source)).usable


#: Each mode's loader: ``(source, progress) -> EmotionModel``.
LOADERS: Final[Mapping[str, Callable[[Path | None, bool], EmotionModel]]] = MappingProxyType({
    "default": _load_default,
    "paper": _load_paper,
})
MODES: Final[tuple[str, ...]] = tuple(LOADERS)


def load_model(
    mode: str = "default",
    *,
    source: Path | None = None,
    progress: bool = True,
) -> EmotionModel:
    """Load (building and caching on first use) the emotion model called ``mode``.

    ``source`` is a WordNet database directory (default: the bundled WordNet 3.0);
    ``progress`` shows a progress bar on stderr while a space is built.
    """
    loader = LOADERS.get(mode)
    if loader is None:
        raise ConfigError(f"unknown model mode {mode!r}; choose one of {', '.join(MODES)}")
    return loader(source, progress)
