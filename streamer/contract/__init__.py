"""The contract between the engine and everything around it: what adapters, wire formats and
chat sources use — the frame and events (:mod:`.frame`), the input/output ports
(:mod:`.ports`), the adapter registry's spec (:mod:`.registry`), rate limits
(:mod:`.ratelimit`), the latest-wins fan-out (:mod:`.fanout`) and the live controls
(:mod:`.controls`). It imports nothing of the runtime (:mod:`streamer.engine`).
"""
