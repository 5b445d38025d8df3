"""The attack battery: a short, bounded battery of attacks on a real ``kansei serve``
(:mod:`.attacks`). A developer's tool, not part of the installed package; run it from a
checkout's root as ``python3 -m tests.attack.battery [ROWS] [--quick]``."""
