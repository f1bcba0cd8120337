"""What one slider step costs: setting a value on the sidebar (the cheap edit path, which only
pushes socket values) against a full re-sync (group lookup with its fingerprint, relinking), on
a teapot with a bump material and a displaced twin.  Interleaved, median of --repeat each; then
a full re-sync of the teapot with two more twins (one shaded ANALYTIC), measured after them.

    python bench/edit_bench.py [--pattern ROUGH] [--repeat 30]
"""

import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [HERE, os.path.join(os.path.dirname(HERE), "scripts")]  # bench/, and scripts/ for _bootstrap

import _bootstrap  # noqa: E402
import harness  # noqa: E402

TARGET_MS = 10.0  # a slider step on Rough costs at most 10 ms: dragging stays at the viewport's frame rate


def parser():
    p = _bootstrap.ArgumentParser(prog="edit_bench.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--pattern", type=str.upper, default="ROUGH", help="height pattern (default ROUGH)")
    p.add_argument("--repeat", type=_bootstrap.int_in(3, 1000), default=30, help="steps per variant (default 30)")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(_bootstrap.script_args() if argv is None else argv)
    addon = _bootstrap.enable_addon()
    import bpy

    sync = addon.bump.sync
    bpy.ops.wm.read_homefile(use_empty=True)
    t0 = time.perf_counter()
    bpy.ops.mesh.primitive_bezier_teapot_add(resolution=16)
    ob = bpy.context.active_object
    try:
        bpy.ops.analytic_bump.add_bump_material(pattern=args.pattern)
    except (RuntimeError, TypeError) as exc:
        raise _bootstrap.ScriptError(str(exc)) from None
    bpy.ops.analytic_bump.add_displaced_twin(resolution=16)
    bpy.context.view_layer.objects.active = ob
    print(f"set-up (first group builds included): {time.perf_counter() - t0:.2f} s")
    s = ob.analytic_bump
    def edit(kind, rep):
        t = time.perf_counter()
        if kind == "slider step (value path)":
            s.amplitude = 0.005 + 0.0001 * (rep - 1)  # the RNA update runs the edit path, as a slider does
        else:
            sync.sync(ob)
        return time.perf_counter() - t

    cost = harness.round_robin(("slider step (value path)", "full re-sync (old path)"), args.repeat, edit,
                               warm_up=False)[1]
    # A full re-sync with three twins (one shaded ANALYTIC), as the comparison's teapot has them:
    # each node group is checked once a sync however many materials and twins ask for it.
    addon.bump.twin.make_twin(ob, 16, new=True, shading="ANALYTIC")
    addon.bump.twin.make_twin(ob, 16, new=True)
    cost["full re-sync, three twins"] = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        sync.sync(ob)
        cost["full re-sync, three twins"].append(time.perf_counter() - t)
    nodes = len(addon.bump.material.height_node(s.material).node_tree.nodes)
    print(f"Blender {bpy.app.version_string}, pattern {args.pattern} ({nodes} nodes in its shader group), "
          f"median of {args.repeat}, interleaved")
    print("| edit | median ms | p90 ms |")
    print("|---|---|---|")
    for name, times in cost.items():
        ms = sorted(1000 * t for t in times)
        print(f"| {name} | {statistics.median(ms):.2f} | {ms[int(0.9 * (len(ms) - 1))]:.2f} |")
    save_ms = _save_cost(bpy, ob, repeat=3)
    print(f"save, unanimated: {save_ms['still']:.0f} ms; with Amplitude and Rotation keyframed over 250 frames "
          f"(the bake for files opened without the add-on): {save_ms['animated']:.0f} ms")
    step = statistics.median(cost["slider step (value path)"]) * 1000
    print(f"slider step {step:.2f} ms: {'meets' if step <= TARGET_MS else 'misses'} the target of {TARGET_MS:g} ms")
    return 0


def _save_cost(bpy, ob, repeat):
    """Median ms of saving the file without and with animated settings, interleaved."""
    import tempfile

    path = os.path.join(tempfile.mkdtemp(prefix="ab_edit_bench_"), "bench.blend")
    s = ob.analytic_bump
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 250

    def save(kind, rep):
        if kind == "animated":
            for frame, amp, rot in ((1, 0.002, 0.0), (250, 0.01, 1.0)):
                s.amplitude, s.rotation = amp, rot
                s.keyframe_insert("amplitude", frame=frame)
                s.keyframe_insert("rotation", frame=frame)
        else:
            ob.animation_data_clear()
        t = time.perf_counter()
        bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
        return time.perf_counter() - t

    times = harness.round_robin(("still", "animated"), repeat, save, warm_up=False)[1]
    return {k: 1000 * statistics.median(v) for k, v in times.items()}


if __name__ == "__main__":
    _bootstrap.run(main)
