"""The pure measures of the speed-for-accuracy trade (bench/trade.py): silhouette difference
against a reference coverage, the Pareto front of (cost, error) points, image-error statistics,
the crop window as a border and Cycles' dicing rule.  numpy only; the renders that feed them are
made elsewhere, the angle statistics are the add-on's (core.normal_error.summary)."""

from __future__ import annotations

import numpy as np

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


def image_error_stats(error_map) -> dict:
    """{mean, p95} of a per-pixel image error map (ꟻLIP's, in [0, 1]) over its finite pixels;
    None for both where there are none."""
    e = np.asarray(error_map, dtype=np.float64).ravel()
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"mean": None, "p95": None}
    return {"mean": float(e.mean()), "p95": float(np.percentile(e, 95))}


def crop_border(frame, crop) -> dict:
    """Blender's border fractions (``render.border_min_x`` ...: 0..1, y up from the bottom) of a
    pixel window ``crop`` = (x, y, width, height) of ``frame`` = (width, height), x right and y
    down from the frame's top-left corner (as an image is read).  ValueError when the window
    is empty or leaves the frame."""
    fw, fh = (int(v) for v in frame)
    x, y, w, h = (int(v) for v in crop)
    if w < 1 or h < 1 or x < 0 or y < 0 or x + w > fw or y + h > fh:
        raise ValueError(f"crop {x},{y} {w}x{h} is not a window inside the {fw}x{fh} frame")
    return {"min_x": x / fw, "max_x": (x + w) / fw, "min_y": (fh - y - h) / fh, "max_y": (fh - y) / fh}


def edge_segments(p0, p1, world_to_camera, focal_px, tolerance_px) -> np.ndarray:
    """Cycles' dicing rule for one edge per row of ``p0``, ``p1`` (world points, (N, 3)): the
    edge's length in pixels at its midpoint's depth (world length x focal / depth: Cycles'
    world_to_raster_size, which does not foreshorten a tilted edge), split into segments of at
    most ``tolerance_px``: ceil(length / tolerance), at least 1.  Perspective cameras."""
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    m = np.asarray(world_to_camera, dtype=np.float64)
    mid = 0.5 * (p0 + p1) @ m[:3, :3].T + m[:3, 3]
    depth = np.maximum(-mid[:, 2], 1e-12)
    length_px = np.linalg.norm(p1 - p0, axis=1) * float(focal_px) / depth
    return np.maximum(np.ceil(length_px / float(tolerance_px) - 1e-9), 1).astype(np.int64)


def diced_triangles(vertices, faces, world_to_camera, focal_px, tolerance_px) -> int:
    """The triangles Cycles' adaptive subdivision dices a base mesh into (an estimate from its
    rule, as Cycles reports no count): each quad patch becomes a grid of max(T of its two u
    edges) x max(T of its two v edges) cells, two triangles each, with T = ``edge_segments``;
    a face of n != 4 corners is first split into n quads (corner, the two edge midpoints and
    the centre), as Cycles does.  ``vertices``: (V, 3) world points; ``faces``: corner indices."""
    v = np.asarray(vertices, dtype=np.float64)
    quads = []
    for face in faces:
        corners = v[list(face)]
        if len(face) == 4:
            quads.append(corners)
            continue
        centre = corners.mean(axis=0)
        n = len(face)
        for i in range(n):
            prev_mid = 0.5 * (corners[i - 1] + corners[i])
            next_mid = 0.5 * (corners[i] + corners[(i + 1) % n])
            quads.append(np.stack([corners[i], next_mid, centre, prev_mid]))
    if not quads:
        return 0
    q = np.asarray(quads)  # (Q, 4, 3), corners in order round the quad
    t = [edge_segments(q[:, i], q[:, (i + 1) % 4], world_to_camera, focal_px, tolerance_px) for i in range(4)]
    mu, mv = np.maximum(t[0], t[2]), np.maximum(t[1], t[3])
    return int(np.sum(2 * mu * mv))
