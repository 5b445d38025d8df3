"""Impression words -> six basic-emotion correlations, in the Mathematical Model of Meaning.

See :mod:`streamer.meaning.model` for the interface every emotion model implements.
"""

__all__: list[str] = []
