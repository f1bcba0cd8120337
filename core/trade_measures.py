"""The pure measures of the speed-for-accuracy trade (scripts/trade.py): silhouette difference
against a reference coverage, the Pareto front of (cost, error) points, and a row's angle
statistics.  numpy only; the renders that feed them are made elsewhere."""

from __future__ import annotations

import numpy as np

from . import normal_error

COVERED = 0.5  # a pixel is covered when its coverage (alpha) exceeds this


def coverage_mask(alpha) -> np.ndarray:
    """Boolean coverage of an (H, W) alpha image (NaN counts as not covered)."""
    a = np.asarray(alpha, dtype=np.float64)
    return np.nan_to_num(a, nan=0.0) > COVERED


def silhouette_px(alpha, reference_alpha) -> int:
    """Pixels whose coverage differs from the reference's: covered in one image and not in the
    other (the symmetric difference of the two silhouettes).  Same-shaped images only."""
    a, r = coverage_mask(alpha), coverage_mask(reference_alpha)
    if a.shape != r.shape:
        raise ValueError(f"silhouettes of different sizes: {a.shape} and {r.shape}")
    return int(np.count_nonzero(a != r))


def pareto_front(cost, error) -> list[int]:
    """Indices of the points no other point beats: none has cost <= and error <= with one of
    them strictly smaller.  Sorted by increasing cost (so error decreases along the front).
    Points with a non-finite coordinate are never on it."""
    c = np.asarray(cost, dtype=np.float64)
    e = np.asarray(error, dtype=np.float64)
    if c.shape != e.shape or c.ndim != 1:
        raise ValueError("cost and error must be 1-D arrays of one length")
    ok = np.flatnonzero(np.isfinite(c) & np.isfinite(e))
    order = ok[np.lexsort((e[ok], c[ok]))]  # by cost, ties by error
    front, best = [], np.inf
    for i in order:  # a later point (cost >=) is on the front only if its error is smaller
        if e[i] < best:
            front.append(int(i))
            best = e[i]
    return front


def angle_stats(angles) -> dict:
    """{median, p95, max} of the finite angles in degrees (None where there are none)."""
    return normal_error.summary(angles)
