"""Start at once: read with a light pipeline while the full one loads in a background thread.

``kansei serve`` listens within a second or two and reacts to lines from then on; the
full meaning model takes over when it is ready. When its word space is cached, loading
takes a second or two and lines wait for it; a first start after install builds the space
(tens of seconds, shown by progress lines), and until then lines are read by the light
reader (:mod:`streamer.meaning.light`: the affect lexicons alone, with the same text rules:
negation, intensifiers, chat slang).

:class:`StagedPipeline` is what the engine holds. Its :meth:`~StagedPipeline.with_params`
copies share one :class:`Loading`, so a parameter change made during the load applies to
the full pipeline too (the changes are replayed on it, in order).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, Final

from streamer.errors import KanseiError
from streamer.meaning.fusion import Adjust
from streamer.meaning.light import load_light
from streamer.pipeline import Expression, Pipeline
from streamer.text.analysis import check_text
from streamer.text.rules import TextRules

__all__ = ["WARM_WAIT", "Loading", "StagedPipeline", "light_pipeline"]


#: Longest wait of a line for a full model that loads from the cache (no build), in seconds;
#: past it (a machine far too busy) the light reader answers.
WARM_WAIT: Final = 30.0


class Loading:
    """The full pipeline, loaded by :meth:`start` in a thread: None until it is ready.

    ``built`` tells whether the model's space is already cached (a load of a second or two:
    lines then wait for the full model, as they would have before; otherwise a build of
    tens of seconds: the light reader answers meanwhile); ``load`` loads it. ``ready`` is
    called with the pipeline and the seconds it took, ``failed`` with the error when the
    load raised a :class:`~streamer.errors.KanseiError` (the light reader then keeps
    answering). ``hold`` (tests) is waited on before loading.
    """

    def __init__(self, load: Callable[[], Pipeline], built: Callable[[], bool], *,
                 ready: Callable[[Pipeline, float], None] | None = None,
                 failed: Callable[[KanseiError], None] | None = None,
                 hold: threading.Event | None = None) -> None:
        self._load = load
        self._built = built
        self._ready = ready
        self._failed = failed
        self._hold = hold
        self.pipeline: Pipeline | None = None
        #: whether a build is needed (None until known)
        self.building: bool | None = None
        self.known = threading.Event()
        self.done = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="kansei-model-load", daemon=True)
        self._thread.start()

    def release(self) -> None:
        """Stop lines waiting for the full model (the server is stopping)."""
        self.known.set()
        self.done.set()

    def wait(self) -> Pipeline | None:
        """The full pipeline, waited for (up to :data:`WARM_WAIT`) if it loads from the
        cache; None while a build runs (or after a failure)."""
        if self.pipeline is None and not self.done.is_set():
            self.known.wait(WARM_WAIT)
            if self.building is False:
                self.done.wait(WARM_WAIT)
        return self.pipeline

    def _run(self) -> None:
        start = time.monotonic()
        try:
            try:
                self.building = not self._built()
            finally:
                self.known.set()
            if self._hold is not None:
                self._hold.wait()
            pipeline = self._load()
            pipeline.warm()
            self.pipeline = pipeline
            if self._ready is not None:
                self._ready(pipeline, time.monotonic() - start)
        except KanseiError as exc:
            if self._failed is not None:
                self._failed(exc)
        finally:
            self.known.set()
            self.done.set()


class StagedPipeline:
    """An analyser reading with ``light`` until ``loading`` holds the full pipeline."""

    def __init__(self, light: Pipeline, loading: Loading,
                 changes: tuple[dict[str, Any], ...] = (), adjust: Adjust | None = None) -> None:
        self._light = light
        self._loading = loading
        # Each change in order: one depends on the ones before (removal "mean" drops the
        # epsilon a "fixed" removal needed), so they are replayed one by one, not merged.
        self._changes = changes
        self._adjust = adjust
        self._full: Pipeline | None = None

    @property
    def params(self) -> Any:
        # The light pipeline's: the same parameters with the same changes, and read on the
        # event loop, which must never wait for the load.
        return self._light.params

    @property
    def loading(self) -> Loading:
        return self._loading

    @property
    def current(self) -> Pipeline:
        """The pipeline that reads now: the full one once it is loaded."""
        if self._full is None:
            loaded = self._loading.wait()
            if loaded is None:
                return self._light
            for changes in self._changes:
                loaded = loaded.with_params(**changes)
            if self._adjust is not None:
                loaded = loaded.with_adjust(self._adjust)
            self._full = loaded
        return self._full

    def check(self, text: str) -> None:
        check_text(text, self._light.max_chars)

    def analyse(self, text: str) -> Expression:
        return self.current.analyse(text)

    def with_params(self, **changes: Any) -> StagedPipeline:
        return StagedPipeline(self._light.with_params(**changes), self._loading,
                              (*self._changes, dict(changes)), self._adjust)

    def with_adjust(self, adjust: Adjust | None) -> StagedPipeline:
        """The same, its full pipeline's sentence reader passing through ``adjust``
        (:meth:`Pipeline.with_adjust`; the light reader has none)."""
        return StagedPipeline(self._light, self._loading, self._changes, adjust)


def light_pipeline(params: Any, rules: TextRules, max_chars: int,
                   languages: bool = True) -> Pipeline:
    """A pipeline over the light reader (:mod:`streamer.meaning.light`)."""
    return Pipeline(load_light(), params, rules=rules, max_chars=max_chars,
                    languages=languages)
