"""Kansei Face: impression words -> six basic emotions -> FACS Action Units -> live frames.

Data flow, one sub-package per stage::

    text/        raw text -> weighted impression words (tokens, lemmas, negation, emoji)
    meaning/     impression words -> six emotion correlations (Mathematical Model of Meaning)
    expression/  correlations -> mix, em, g(em), au = T g(em), 0-1 intensities (paper section 3.2)
    pipeline.py  the three above glued together: text -> Expression
    animation/   Expression targets -> AU values as pure functions of time (envelopes, idle layer)
    engine/      the frame clock (the one place that reads time), fan-out, recording
    wire/        one serializer per wire format (JSON frames, OSC bundles, recordings)
    face/        the face model and the OpenCV renderer
    cli/         the ``kansei`` command

I/O lives in the top-level ``adapters`` package (WebSocket/HTTP, OSC, stdin, MJPEG).
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
