"""The speed-for-accuracy trade (not a test): true displacement at growing resolution against
the analytic bump, for one height pattern.

    python scripts/trade.py [--pattern DIMPLES] [--resolutions 16 32 64 128 256]
    blender -b --python-exit-code 1 -P scripts/trade.py -- [options]

For each resolution of the displaced twin: its build time (the operator: mesh and modifier
set-up), its Geometry Nodes evaluation time (the modifier re-run alone), its triangles and memory (the evaluated mesh's float data), and the error of its shading
normals -- Blender's normals of the displaced mesh at the vertices -- against the exact normal of
p + d n there (float64, core.bump).  The analytic bump's row is the first-order formula at the
same points: its error does not depend on the mesh (that is the point of bump mapping), only on
the dropped term d Dn.  Prints a table; times are medians of --repeat runs.
"""

import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _bootstrap  # noqa: E402

PATTERNS = ("WAVES", "DIMPLES", "SCALES", "TILES", "SCRATCHES", "ROUGH")


def parser():
    p = _bootstrap.ArgumentParser(prog="trade.py", description="Bump vs displacement: time and memory against error.")
    p.add_argument("--pattern", type=str.upper, choices=PATTERNS, default="DIMPLES")
    p.add_argument("--amplitude", type=_bootstrap.finite_float, default=0.01)
    p.add_argument("--resolutions", type=_bootstrap.int_in(2, 512), nargs="+", default=[16, 32, 64, 128, 256])
    p.add_argument("--repeat", type=_bootstrap.int_in(1, 50), default=3)
    return p


def _bilinear(grid, k, u, v, n, np):
    """Vertex values of (32, n+1, n+1, 3) grids interpolated at (patch k, u, v)."""
    x, y = u * n, v * n
    i, j = np.minimum(x.astype(int), n - 1), np.minimum(y.astype(int), n - 1)
    fx, fy = (x - i)[:, None], (y - j)[:, None]
    return ((1 - fx) * (1 - fy) * grid[k, j, i] + fx * (1 - fy) * grid[k, j, i + 1]
            + (1 - fx) * fy * grid[k, j + 1, i] + fx * fy * grid[k, j + 1, i + 1])


def main(argv=None) -> int:
    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    addon = _bootstrap.enable_addon()
    import bpy
    import numpy as np

    core = addon.core
    hs = core.height.HeightSettings(pattern=args.pattern, amplitude=args.amplitude)
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.mesh.primitive_bezier_teapot_add(resolution=8)
    source = bpy.context.active_object
    bpy.ops.analytic_bump.add_bump_material(pattern=args.pattern, amplitude=args.amplitude)
    # Random surface points away from seams and poles (where mesh normals are one-sided by
    # construction), the same for every method; the twin's smooth normals are interpolated
    # there bilinearly within the grid cell, as shading does (to second order).
    rng = np.random.default_rng(1)
    pk = rng.integers(0, 32, 20000)
    pu, pv = rng.uniform(0.02, 0.98, (2, 20000))
    exact = core.normal_error.exact_normals(hs, pk, pu, pv)
    rows = []
    for n in args.resolutions:
        builds, evals = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            bpy.context.view_layer.objects.active = source
            bpy.ops.analytic_bump.add_displaced_twin(resolution=n)
            builds.append(time.perf_counter() - t0)
            twin = next(o for o in bpy.data.objects if o.analytic_bump.source == source)
            dg = bpy.context.evaluated_depsgraph_get()
            twin.update_tag(refresh={"DATA"})  # re-run the modifier alone: the Geometry Nodes displacement
            t0 = time.perf_counter()
            dg.update()
            evals.append(time.perf_counter() - t0)
        ev = twin.evaluated_get(dg)
        mesh = ev.to_mesh()
        count = len(mesh.vertices)
        normals = np.empty(count * 3, np.float32)
        mesh.vertex_normals.foreach_get("vector", normals) if hasattr(mesh, "vertex_normals") else \
            mesh.vertices.foreach_get("normal", normals)
        mesh.calc_loop_triangles()
        triangles = len(mesh.loop_triangles)
        ev.to_mesh_clear()
        grid = normals.reshape(32, n + 1, n + 1, 3).astype(np.float64)
        got = _bilinear(grid, pk, pu, pv, n, np)
        err = core.bump.angle_deg(got / np.linalg.norm(got, axis=-1, keepdims=True), exact)
        # float data of the evaluated mesh: positions, dp_du, dp_dv, patch_normal, pole_axis,
        # patch_uv, vertex normals (3+3+3+3+3+2+3 floats a vertex) and corner indices
        floats = count * 20 + triangles * 3
        rows.append((f"displacement {n}", statistics.median(builds), statistics.median(evals), triangles,
                     4 * floats / 2**20, np.median(err), np.percentile(err, 95)))
    # the analytic bump: the first-order formula at the same points
    d = core.teapot.evaluate_points(pk, pu, pv)
    pole = np.array([core.teapot.pole_axis(k) for k in range(32)])[pk]
    h, hu, hv = core.height.evaluate(hs, np.stack([pu, pv], -1), pole)
    nb = core.bump.first_order_normal(d["dp_du"], d["dp_dv"], d["normal"], hu, hv)
    err = core.bump.angle_deg(nb, exact)
    bump_tris = len(source.data.polygons) * 2
    rows.insert(0, ("analytic bump", float("nan"), 0.0, bump_tris, float("nan"), np.median(err), np.percentile(err, 95)))
    print(f"pattern {args.pattern}, amplitude {args.amplitude}, Blender {bpy.app.version_string}")
    head = f"{'method':<18}{'build s':>9}{'GN eval s':>11}{'triangles':>12}{'MiB':>8}{'median°':>10}{'p95°':>9}"
    print(head)
    for name, b, e, t, mib, med, p95 in rows:
        bs = "—" if b != b else f"{b:.3f}"
        ms = "—" if mib != mib else f"{mib:.1f}"
        print(f"{name:<18}{bs:>9}{e:>11.3f}{t:>12,}{ms:>8}{med:>10.4f}{p95:>9.4f}")
    return 0


if __name__ == "__main__":
    _bootstrap.run(main)
