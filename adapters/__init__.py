"""Thin I/O glue around the sans-I/O core in :mod:`streamer`.

Each module holds one peer: WebSocket/HTTP server, OSC out, OSC in, stdin, MJPEG preview.
"""

__all__: list[str] = []
