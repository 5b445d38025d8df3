"""Pipeline.warm leaves the process ready for a stream: the model's long-lived objects are
out of the garbage collector's passes (a full one walking them stopped the process for tens
of ms)."""

from __future__ import annotations

import gc

from streamer.pipeline import Pipeline


def test_warm_freezes_what_was_loaded(pipeline: Pipeline) -> None:
    gc.unfreeze()
    try:
        assert gc.get_freeze_count() == 0
        walked = len(gc.get_objects())  # what a full collection walks
        assert walked > 10_000  # the model's tables, the speller's index
        pipeline.warm()
        assert gc.get_freeze_count() > 10_000
        assert len(gc.get_objects()) < walked / 10
    finally:
        gc.unfreeze()
