"""Wire formats, sans-I/O: one serializer module per format.

* :mod:`streamer.wire.messages` — the WebSocket JSON protocol.
* :mod:`streamer.wire.osc` — OSC bundles out, ``/kansei/text`` in (python-osc codecs).
* :mod:`streamer.wire.recording` — the JSON Lines recording format (schema beside it).
"""

from __future__ import annotations

__all__: list[str] = []
