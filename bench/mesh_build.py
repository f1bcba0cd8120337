"""Benchmark: how fast the Bézier teapot mesh is built (not a test).

    python bench/mesh_build.py [--resolutions 15 64 256] [--repeat 5]     # with the bpy module
    blender -b --factory-startup --python-exit-code 1 -P bench/mesh_build.py -- [options]

Prints a table per resolution: the median (or ``--stat min``) over ``--repeat`` runs, after one
warm-up run, of the build's steps as ``mesh.build.teapot_mesh`` times them -- evaluation (Bézier
grids and their float32 copies), topology (index arrays; positions, edges, corners, faces into
the mesh), attributes (UV map, named attributes), normals (custom normals, smooth shading) --
and their sum ("build"); "first": the first build at that resolution in the process (the
warm-up: a user's first teapot or twin of that size, before the allocator holds the pages it
needs; see "huge pages" in the header line and the README's Mesh build); then the whole
``mesh.primitive_bezier_teapot_add`` call as a script makes it ("operator": build, object, placement) with vertices per second through it, and as the
Add menu makes it ("+undo": with the undo push, which writes the undo step).  Times in ms.
Last, at the largest resolution, the build with the faces' starts written in place
(``mesh.face_offsets``, the default) against through ``polygons.foreach_set`` (the API path it
falls back to), interleaved: what writing them in place saves.
"""

import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402
import harness  # noqa: E402

# The build's targets on a 2-core machine, through the operator (ms): a slider on Resolution stays
# interactive up to 64 segments (docs/build.md).
TARGETS_MS = {15: 15.0, 64: 120.0, 256: 2000.0}
STEPS = ("evaluation", "topology", "attributes", "normals")


def parser():
    p = _bootstrap.ArgumentParser(prog="mesh_build.py", description="Time the Bézier teapot mesh build.")
    p.add_argument("--resolutions", type=_bootstrap.int_in(1, 512), nargs="+", default=[15, 64, 256],
                   help="segments per patch edge (default 15 64 256)")
    p.add_argument("--repeat", type=_bootstrap.int_in(1, 1000), default=5,
                   help="timed runs per resolution (default 5)")
    p.add_argument("--stat", choices=("median", "min"), default="median",
                   help="statistic over the runs (default median; min is steadier on a busy machine)")
    return p


def time_build(build, resolution):
    """Step timings (s) of one mesh build, and its total; the mesh is removed afterwards."""
    import bpy

    steps = {}
    t0 = time.perf_counter()
    mesh = build.teapot_mesh(resolution, timings=steps)
    steps["build"] = time.perf_counter() - t0
    steps["vertices"] = len(mesh.vertices)
    bpy.data.meshes.remove(mesh)
    return steps


def time_operator(resolution, undo=False):
    """Seconds for one operator call ('EXEC_DEFAULT'; ``undo`` pushes an undo step like the UI);
    the object and mesh are removed afterwards."""
    import bpy

    if undo:  # a fresh file: an empty undo stack, started explicitly (headless has none)
        bpy.ops.wm.read_homefile(use_empty=True)
        bpy.ops.ed.undo_push(message="bench")
    t0 = time.perf_counter()
    result = bpy.ops.mesh.primitive_bezier_teapot_add("EXEC_DEFAULT", undo, resolution=resolution)
    elapsed = time.perf_counter() - t0
    if result != {"FINISHED"}:
        raise _bootstrap.ScriptError(f"the operator failed at resolution {resolution}: {result}")
    obj = bpy.context.active_object
    mesh = obj.data
    bpy.data.objects.remove(obj)
    bpy.data.meshes.remove(mesh)
    return elapsed


def main(argv=None) -> int:
    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    addon = _bootstrap.enable_addon()
    import importlib

    import bpy
    import numpy as np

    build = importlib.import_module(addon.__name__ + ".mesh.build")
    bpy.ops.wm.read_homefile(use_empty=True)

    stat = statistics.median if args.stat == "median" else min
    print(f"Blender {bpy.app.version_string}, Python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"{os.cpu_count()} CPUs, load {_load()}, huge pages {_huge_pages(np)}; {args.stat} of {args.repeat} runs "
          f"after a warm-up, ms")
    head = ("N", "vertices", *STEPS, "build", "first", "operator", "Mvert/s", "+undo", "target")
    print(" ".join(f"{h:>10}" for h in head))
    for n in args.resolutions:
        first = time_build(build, n)["build"]  # warm-up: caches, allocator, first-touch pages
        time_operator(n)
        runs = [time_build(build, n) for _ in range(args.repeat)]
        ops = [time_operator(n) for _ in range(args.repeat)]
        undos = [time_operator(n, undo=True) for _ in range(args.repeat)]
        bpy.ops.wm.read_homefile(use_empty=True)  # drop the undo steps
        med = {k: stat(r[k] for r in runs) for k in (*STEPS, "build")}
        op, undo = stat(ops), stat(undos)
        verts = runs[0]["vertices"]
        target = TARGETS_MS.get(n)
        verdict = "" if target is None else f"{'ok' if op * 1e3 <= target else 'SLOW'} <={target:g}"
        cells = [f"{n:>10}", f"{verts:>10,}"] + [f"{1e3 * med[k]:>10.1f}" for k in (*STEPS, "build")]
        cells += [f"{1e3 * first:>10.1f}", f"{1e3 * op:>10.1f}", f"{verts / op / 1e6:>10.2f}", f"{1e3 * undo:>10.1f}",
                  f"{verdict:>10}"]
        print(" ".join(cells), flush=True)
    n = max(args.resolutions)
    gain = face_offsets_gain(build, importlib.import_module(addon.__name__ + ".mesh.face_offsets"), n, args.repeat,
                             stat)
    print(f"face offsets at N = {n} ({stat.__name__} of {args.repeat}, interleaved): topology "
          f"{gain['in place'][0]:.1f} ms in place against {gain['api'][0]:.1f} ms through foreach_set, build "
          f"{gain['in place'][1]:.1f} against {gain['api'][1]:.1f} ms")
    print(f"load after: {_load()}")
    return 0


def face_offsets_gain(build, face_offsets, resolution, repeat, stat) -> dict:
    """(topology step, build) in ms, per way of writing the faces' starts: 'in place' (the
    module's fast path) and 'api' (every face through foreach_set: ``face_offsets.through_api``),
    builds interleaved (``harness.round_robin``)."""
    def measure(way, rep):
        if way == "api":
            with face_offsets.through_api():
                r = time_build(build, resolution)
        else:
            r = time_build(build, resolution)
        return r["topology"], r["build"]

    runs = harness.round_robin(("in place", "api"), repeat, measure, warm_up=False)[1]
    return {way: tuple(1e3 * stat(r[i] for r in rs) for i in (0, 1)) for way, rs in runs.items()}


def _huge_pages(np) -> str:
    """Whether numpy asks Linux for transparent huge pages on its large arrays (its default
    where the kernel offers them; NUMPY_MADVISE_HUGEPAGE=0 turns it off), and the kernel's mode."""
    try:
        with open("/sys/kernel/mm/transparent_hugepage/enabled") as f:
            mode = f.read().split("[")[1].split("]")[0]
    except (OSError, IndexError):
        return "n/a"
    try:
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:
        try:
            from numpy.core.multiarray import _set_madvise_hugepage
        except ImportError:
            return f"kernel {mode}"
    asked = _set_madvise_hugepage(True)  # returns the setting it replaces: put it back
    _set_madvise_hugepage(asked)
    return f"{'asked' if asked else 'not asked'} by numpy (kernel {mode})"


def _load() -> str:
    """The 1-minute load average (other processes skew timings on a small machine)."""
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except (AttributeError, OSError):
        return "n/a"


if __name__ == "__main__":
    _bootstrap.run(main)
