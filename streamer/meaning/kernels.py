"""Which of numpy's SIMD kernels a training may use, so that its bytes do not depend on the CPU.

numpy picks, when it is imported, the widest kernels the CPU has for its element-wise
functions (``exp`` and ``log`` among them; its "dispatch targets"). Kernels of different
widths may round differently in the last bit, so the same fit run with AVX-512 kernels gives
other weights, byte for byte, than with AVX2 ones (on an AMD EPYC with AVX-512 the shipped
bytes came back only with the wider targets off). The shipped weights are built with at most
AVX2 (numpy's ``X86_V3``), which most x86-64 CPUs of the last ten years have: training turns
the wider targets off with ``NPY_DISABLE_CPU_FEATURES``, which numpy reads only when it is
imported, so in a fresh process (:func:`pinned_environment`).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping
from typing import Final

__all__ = ["DISABLE", "pinned_environment", "wider_kernels"]

#: numpy's environment variable for dispatch targets it must not use.
DISABLE: Final = "NPY_DISABLE_CPU_FEATURES"
#: Dispatch targets wider than AVX2, in numpy 2 (``X86_V4``, ``AVX512_ICL``, ...) and in
#: numpy 1 (``AVX512F``, ``AVX512_SKX``, ...).
_WIDER: Final = ("X86_V4", "AVX512", "AVX10")


def _features() -> tuple[tuple[str, ...], Mapping[str, bool]]:
    try:
        umath = importlib.import_module("numpy._core._multiarray_umath")
    except ImportError:  # numpy 1
        umath = importlib.import_module("numpy.core._multiarray_umath")
    return tuple(umath.__cpu_dispatch__), dict(umath.__cpu_features__)


def wider_kernels() -> list[str]:
    """The dispatch targets wider than AVX2 that numpy uses in this process."""
    targets, found = _features()
    return [t for t in targets if t.startswith(_WIDER) and found.get(t)]


def pinned_environment(environ: Mapping[str, str] | None = None) -> dict[str, str]:
    """``environ`` (by default this process's) with numpy's wider targets turned off too."""
    env = dict(os.environ if environ is None else environ)
    targets, _ = _features()
    off = env.get(DISABLE, "").replace(",", " ").split()
    off += [t for t in targets if t.startswith(_WIDER) and t not in off]
    env[DISABLE] = " ".join(off)
    return env
