"""``python3 -m tests.attack.battery [ROWS] [--quick]``: the battery's figures as JSON."""

from __future__ import annotations

import sys

from .attacks import main

sys.exit(main(sys.argv[1:]))
