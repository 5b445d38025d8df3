"""Curves through control points: uniform Catmull-Rom, as web_viewer/face.js draws them.

Both renderers must produce the same outline from the same points, so the subdivision rule
is fixed here and mirrored line for line in JavaScript (``sampleCurve`` in face.js).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["sample_curve"]

FloatArray = npt.NDArray[np.float64]


def sample_curve(points: FloatArray, *, closed: bool, smooth: bool, samples: int) -> FloatArray:
    """Polyline (m, 2) through ``points`` (n, 2).

    Unsmoothed: the points themselves. Smoothed: ``samples`` points per segment of a uniform
    Catmull-Rom spline; open curves repeat their end points as phantom neighbours.
    """
    n = len(points)
    if not smooth or n < 3:
        return points.copy()
    if closed:
        padded = np.vstack([points[-1:], points, points[:2]])
        segments = n
    else:
        padded = np.vstack([points[:1], points, points[-1:]])
        segments = n - 1
    t = np.arange(samples, dtype=np.float64) / samples
    t2, t3 = t * t, t * t * t
    # Catmull-Rom basis (tension 0.5), one row per sample.
    basis = 0.5 * np.stack(
        [-t3 + 2 * t2 - t, 3 * t3 - 5 * t2 + 2, -3 * t3 + 4 * t2 + t, t3 - t2], axis=1
    )
    out = [basis @ padded[i : i + 4] for i in range(segments)]
    if not closed:
        out.append(points[-1:])
    return np.vstack(out)
