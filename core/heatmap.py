"""A heat-map colour scale for angle errors (pure numpy): logarithmic, dark blue for tiny
errors through purple, red and yellow to near-white for large ones."""

from __future__ import annotations

import numpy as np

# Anchor colours (display sRGB, 0..1), evenly spaced along the scale; chosen by hand.
ANCHORS = np.array([
    [0.05, 0.06, 0.28],
    [0.36, 0.09, 0.52],
    [0.75, 0.20, 0.36],
    [0.96, 0.50, 0.13],
    [0.99, 0.86, 0.33],
    [1.00, 1.00, 0.88],
])
BACKGROUND = (0.12, 0.12, 0.13)


def scale_position(values, lo: float, hi: float) -> np.ndarray:
    """Position 0..1 of values on a log scale from lo to hi (clamped)."""
    v = np.asarray(values, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (np.log10(np.maximum(v, lo)) - np.log10(lo)) / (np.log10(hi) - np.log10(lo))
    return np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)


def colorize(values, lo: float = 0.01, hi: float = 10.0, mask=None) -> np.ndarray:
    """RGB (..., 3) for the values; where ``mask`` is False (or the value is NaN) the
    background colour."""
    t = scale_position(values, lo, hi) * (len(ANCHORS) - 1)
    i = np.minimum(np.floor(t).astype(int), len(ANCHORS) - 2)
    f = (t - i)[..., None]
    rgb = ANCHORS[i] * (1 - f) + ANCHORS[i + 1] * f
    valid = np.isfinite(np.asarray(values, dtype=np.float64))
    if mask is not None:
        valid &= np.asarray(mask, dtype=bool)
    return np.where(valid[..., None], rgb, np.array(BACKGROUND))


def ticks(lo: float, hi: float) -> list[float]:
    """Decades between lo and hi, inclusive."""
    out = []
    e = int(np.floor(np.log10(lo)))
    while 10.0 ** e <= hi * 1.0001:
        if 10.0 ** e >= lo * 0.9999:
            out.append(10.0 ** e)
        e += 1
    return out
