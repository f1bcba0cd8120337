"""The seam report: how well d∘q joins across the teapot's patch edges and across B's edges.

The seed asks the reader to choose L (and t) so that the pattern joins continuously where two
patches meet; this measures it.  Two patches sharing an edge see the same surface points with
different (u, v), so h = d(f(q(u, v))) agrees there only for suitable L, t.  A jump is in the
units of h (object units, amplitude included).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import height, teapot
from .patch_set import edge_uv


@dataclass(frozen=True)
class SeamJump:
    patch_a: int
    edge_a: str
    patch_b: int
    edge_b: str
    max_jump: float  # max |h_a - h_b| along the edge


@dataclass(frozen=True)
class SeamReport:
    seams: tuple[SeamJump, ...]  # every shared patch edge, worst first
    period_jump_x: float  # max |d̃(a, y) - d̃(b, y)| * |amplitude|  (B's vertical edges)
    period_jump_y: float  # max |d̃(x, c) - d̃(x, d)| * |amplitude|
    amplitude: float

    @property
    def worst(self) -> SeamJump | None:
        return self.seams[0] if self.seams else None

    @property
    def max_seam_jump(self) -> float:
        return self.seams[0].max_jump if self.seams else 0.0

    def open_seams(self, tol: float) -> int:
        """Shared edges whose jump exceeds ``tol`` (object units)."""
        return sum(1 for s in self.seams if s.max_jump > tol)

    def lines(self, tol: float | None = None) -> list[str]:
        """A short human-readable summary."""
        tol = 1e-6 * max(abs(self.amplitude), 1e-30) if tol is None else tol
        out = [f"patch seams: {len(self.seams)} shared edges, {self.open_seams(tol)} open "
               f"(jump > {tol:.3g}); largest jump {self.max_seam_jump:.4g}"]
        if self.worst is not None and self.worst.max_jump > tol:
            w = self.worst
            out.append(f"  worst: patch {w.patch_a} {w.edge_a} / patch {w.patch_b} {w.edge_b}")
        out.append(f"period edges of B: jump {self.period_jump_x:.3g} across x, {self.period_jump_y:.3g} across y")
        return out


def seam_report(settings: height.HeightSettings, samples: int = 65, patch_set=None) -> SeamReport:
    """Largest jump of h across every shared patch edge (of the teapot, or of ``patch_set``)
    and across B's edges."""
    ps = teapot.patch_set_or_teapot(patch_set)
    t = np.linspace(0.0, 1.0, samples)
    edges = ps.shared_edges()
    if not edges:  # no two patches meet along an edge: only B's edges to report
        period = height.periodicity_jump(settings)
        amp = abs(float(settings.amplitude))
        return SeamReport((), amp * float(period["x"]), amp * float(period["y"]), float(settings.amplitude))
    # Both sides of every shared edge in one evaluation each: (edges, samples, ...) arrays.
    uva = np.stack([edge_uv(ea, t) for _, ea, _, _, _ in edges])
    uvb = np.stack([edge_uv(eb, t[::-1] if rev else t) for _, _, _, eb, rev in edges])
    pa = np.stack([np.broadcast_to(ps.pole_axis(ka), (samples, 3)) for ka, *_ in edges])
    pb = np.stack([np.broadcast_to(ps.pole_axis(kb), (samples, 3)) for _, _, kb, _, _ in edges])
    ha = height.evaluate(settings, uva, pa)[0]
    hb = height.evaluate(settings, uvb, pb)[0]
    worst = np.abs(ha - hb).max(axis=1)
    jumps = [SeamJump(ka, ea, kb, eb, float(j)) for (ka, ea, kb, eb, _), j in zip(edges, worst)]
    jumps.sort(key=lambda s: -s.max_jump)
    period = height.periodicity_jump(settings)
    amp = abs(float(settings.amplitude))
    return SeamReport(tuple(jumps), amp * float(period["x"]), amp * float(period["y"]), float(settings.amplitude))


def edge_map(edge_a: str, edge_b: str, reversed_: bool) -> str:
    """How a shared edge's two parametrisations relate (``patch_set.edge_uv``):

    * 'identity': the same edge of both (u0 and u0, running the same way): the same (u, v) on
      both sides, so h joins for every pattern and L;
    * 'translation': u0 against u1 (or v0 against v1) running the same way: the second side's
      (u, v) is the first's moved by one along u or v, so h joins where L maps that unit step
      onto a period of B;
    * 'reflection': running opposite ways (t against 1 - t): h joins only for patterns with
      that mirror symmetry;
    * 'swap': a u edge against a v edge (u and v exchanged across it)."""
    if edge_a[0] != edge_b[0]:
        return "swap"
    if reversed_:
        return "reflection"
    return "identity" if edge_a == edge_b else "translation"


def edge_maps(patch_set=None) -> dict[str, int]:
    """How many of the set's shared edges are of each ``edge_map`` kind."""
    ps = teapot.patch_set_or_teapot(patch_set)
    out: dict[str, int] = {}
    for _, ea, _, eb, rev in ps.shared_edges():
        kind = edge_map(ea, eb, rev)
        out[kind] = out.get(kind, 0) + 1
    return out


def crease_angles(patch_set=None, samples: int = 33) -> list[tuple[int, str, int, str, float]]:
    """Per shared edge of the set (the teapot's by default), the largest angle (degrees) between
    the two patches' normals along it: 0 where the surface is smooth across.  Where it is not (a
    crease), p + h n opens by about |h| |n_a - n_b| for any h that is not zero there, however
    well h itself joins: the displaced twin cannot close along a crease."""
    ps = teapot.patch_set_or_teapot(patch_set)
    t = np.linspace(0.0, 1.0, samples)
    out = []
    for ka, ea, kb, eb, rev in ps.shared_edges():
        a, b = edge_uv(ea, t), edge_uv(eb, t[::-1] if rev else t)
        na = ps.evaluate_points(np.full(samples, ka), a[:, 0], a[:, 1])["normal"]
        nb = ps.evaluate_points(np.full(samples, kb), b[:, 0], b[:, 1])["normal"]
        angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(na, nb), axis=1), np.sum(na * nb, axis=1)))
        out.append((ka, ea, kb, eb, float(angle.max())))
    return out


def period_warning(settings: height.HeightSettings, rtol: float = 1e-6) -> str:
    """A warning when d̃ does not agree on opposite sides of B (so d∘q has a seam wherever f
    wraps), with the size of the jump; '' when it is periodic.  Library patterns are periodic by
    construction; a user expression may not be."""
    jump = height.periodicity_jump(settings)
    tol = rtol * max(jump["scale"], 1e-12)
    if jump["x"] <= tol and jump["y"] <= tol:
        return ""
    return (f"d̃ does not agree on opposite sides of B: jumps of {jump['x']:.3g} across x and "
            f"{jump['y']:.3g} across y (max |d̃| {jump['scale']:.3g}), so d∘q has seams where it wraps")
