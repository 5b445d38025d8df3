"""Thin I/O glue around the sans-I/O core in :mod:`streamer`.

Each module holds one peer, as an input (text events in) or an output (frames out):

- :mod:`adapters.ws_server` — WebSocket/HTTP server: frames and analyses out, text and
  params in, the web viewer's static files (one port).
- :mod:`adapters.osc_out` — OSC bundles over UDP, one per frame.
- :mod:`adapters.osc_in` — ``/kansei/text`` over UDP in.
- :mod:`adapters.stdin_in` — one text event per line of standard input.
- :mod:`adapters.recorder` — the AU timeline (JSON lines) written to a file.
- :mod:`adapters.mjpeg` — the OpenCV-rendered MJPEG preview server.
"""

__all__: list[str] = []
