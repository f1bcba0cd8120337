"""Where the exact displaced surface p^ = p + h n folds or turns grazing, as a fraction of the
teapot's area (float64, no bpy): the panel's warning and the comparison's metrics.

* Folded: 1 + h k <= 0 for a principal curvature k (``core.shape.principal_curvatures``): the
  parallel surface p + h n turns inside out there, so no normal of p^ is right.
* Grazing: the exact normal of p^ is tilted GRAZING_TILT_DEG or more from n: p^ is seen nearly
  edge-on where p is not, and shading p with it is far from what the displaced surface shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import bump, height, shape, teapot

# Tilt of the exact normal from n above which it counts as grazing (p^ seen nearly edge-on); the
# exact bump's accuracy targets hold below it (tests/blender/test_exact_bump.py, the baked errors
# in docs/comparison.md), so the two measures meet at one threshold.
GRAZING_TILT_DEG = 60.0
# Smallest fractions of the teapot's area worth a warning: what a user would see.  A teapot
# filling a 1920 x 1080 frame shows about 4e5 pixels of its surface, so 0.1% folded is some 400
# pixels where no normal is right; grazing (steep but not folded: a scratch's wall) is where bump
# and displacement look different, shown from 1%.  The defaults stay below both (Waves at
# amplitude 0.01: folded 0.003%, grazing 0.02%; Scratches: grazing 0.5-0.7%), Waves at 0.05
# folds on 0.7% (tests/core/test_exact_normal.py, tests/blender/test_panel_guidance.py).
FOLD_WARN_FRACTION = 1e-3
GRAZING_WARN_FRACTION = 1e-2
# Segments per patch edge of the sampling grid: 32 x 33^2 = 34,848 points, ~0.1 s for most patterns.
RESOLUTION = 32


@dataclass(frozen=True)
class FoldReport:
    folded: float  # area fraction where 1 + h k <= 0 for some principal curvature k
    grazing: float  # area fraction (not folded) where the exact normal is tilted >= GRAZING_TILT_DEG
    samples: int

    @property
    def total(self) -> float:
        return self.folded + self.grazing

    def warning(self) -> str:
        """'' unless a visible fraction folds or grazes (``FOLD_WARN_FRACTION``,
        ``GRAZING_WARN_FRACTION``), else one line for the user."""
        if not self.worth_a_warning:
            return ""
        return (f"The displaced surface folds on {100 * self.folded:.2g}% and turns grazing on "
                f"{100 * self.grazing:.2g}% of the teapot: no normal is right there (lower the amplitude)")

    @property
    def worth_a_warning(self) -> bool:
        return self.folded >= FOLD_WARN_FRACTION or self.grazing >= GRAZING_WARN_FRACTION

    def as_dict(self) -> dict:
        return {"folded": self.folded, "grazing": self.grazing, "total": self.total,
                "grazing_tilt_deg": GRAZING_TILT_DEG, "samples": self.samples}


def classify(d: dict, n_u, n_v, h, h_u, h_v) -> tuple[np.ndarray, np.ndarray]:
    """Per point: (folded, grazing) masks for the height h (with its gradient in (u, v))."""
    h = np.asarray(h, dtype=np.float64)
    k1, k2 = shape.principal_curvatures(d["dp_du"], d["dp_dv"], n_u, n_v)
    with np.errstate(invalid="ignore"):
        folded = (1.0 + h * k1 <= 0.0) | (1.0 + h * k2 <= 0.0)  # NaN (degenerate tangents): no
    exact = bump.displaced_normal(d, h, h_u, h_v, n_u, n_v)
    grazing = ~folded & (bump.angle_deg(exact, d["normal"]) >= GRAZING_TILT_DEG)
    return folded, grazing


def fold_report(settings: height.HeightSettings, resolution: int = RESOLUTION, size: float = 1.0,
                patch_set=None) -> FoldReport:
    """Area fractions of the whole teapot (all 32 patches, each weighted by |p_u x p_v| on its
    (N+1)^2 grid) where p + h n folds or grazes, for a teapot of ``size`` (h in the same units);
    ``patch_set``: another set's patches (all of them) instead of the teapot's."""
    ps = teapot.patch_set_or_teapot(patch_set)
    ids = np.arange(len(ps))
    grid = ps.evaluate_grid(resolution, ids, second=True)
    P = ps.patches()[ids]
    n_u, n_v = shape.grid_derivatives(grid, P, resolution)
    if size != 1.0:  # n, and so n_u and n_v, do not change with the size
        for key in ("position", "dp_du", "dp_dv", "d2p_du2", "d2p_dudv", "d2p_dv2"):
            grid[key] = grid[key] * size
    uv = np.broadcast_to(grid["uv"], grid["dp_du"].shape[:-1] + (2,))
    pole = np.broadcast_to(ps.pole_axes()[:, None, None, :], uv.shape[:-1] + (3,))
    h, hu, hv = height.evaluate(settings, uv, pole)
    folded, grazing = classify(grid, n_u, n_v, h, hu, hv)
    area = np.linalg.norm(np.cross(grid["dp_du"], grid["dp_dv"]), axis=-1)
    total = float(area.sum())
    return FoldReport(folded=float(area[folded].sum() / total), grazing=float(area[grazing].sum() / total),
                      samples=int(area.size))
