"""The shading cost of the bump, per height pattern (shared by scripts/trade.py; usable by any
script): render time with no bump, with the analytic bump and with Blender's Bump node on the
same height, the same teapot, camera and light, interleaved (round-robin, medians).

API: ``shading_cost(addon, patterns, repeat, resolution, progress, render, clear) -> list[dict]``
(the caller owns the scene, camera, light and render settings), one dict per pattern: ``pattern``, ``none_s``, ``analytic_s``,
``bump_node_s`` (median seconds), ``analytic_overhead_pct``, ``bump_node_overhead_pct`` (over no
bump) and ``ratio_to_bump_node`` (analytic overhead / Bump-node overhead).
"""

from __future__ import annotations

import statistics


def _teapot(bpy, resolution):
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=resolution, location=(0.0, 0.0, 0.0)) == {"FINISHED"}
    return bpy.context.active_object


def build_variants(addon, pattern: str, resolution: int) -> dict:
    """A teapot at the origin per rung of the shading cost (compare.methods: 'none' plain
    porcelain, 'analytic' the bump material, 'bump_node' the Bump node on the same height
    group), by its id."""
    import bpy

    table = addon.compare.methods
    objects = {}
    for rung in table.of(table.SHADING):
        ob = _teapot(bpy, resolution)
        if rung.family == table.PLAIN:
            ob.data.materials.append(addon.bump.twin.plain_material())
        else:
            if bpy.ops.analytic_bump.add_bump_material(pattern=pattern, **rung.bump) != {"FINISHED"}:
                raise RuntimeError(f"add_bump_material failed for {pattern}")
            if rung.material == table.BUMP_NODE:
                use_bump_node(addon, ob)
        objects[rung.ids[table.SHADING]] = ob
    for ob in objects.values():
        addon.compare.scene.no_terminator_tricks(ob, ob.data.materials[0])
    return objects


def use_bump_node(addon, ob):
    """Give ``ob`` (with bump settings) the Bump-node material on its own height, as the
    comparison does."""
    material, sync = addon.bump.material, addon.bump.sync
    mat = material.new_material(f"AB Trade · {ob.name} (Bump node)", material.BUMP_NODE)
    ob.analytic_bump.bump_node_material = mat
    ob.data.materials[0] = mat
    error = sync.sync(ob)
    if error:
        raise RuntimeError(error)
    return mat


def shading_cost(addon, patterns, repeat: int, resolution: int, progress, render, clear) -> list[dict]:
    """Per pattern, the three variants rendered round-robin ``repeat`` times after one warm-up
    pass; ``render(objects, key) -> seconds`` renders ``objects[key]`` alone, ``clear()``
    removes what a pattern added, ``progress(message)`` reports."""
    rows = []
    for pattern in patterns:
        progress(f"shading cost · {pattern.title()}: building")
        objects = build_variants(addon, pattern, resolution)
        times = {k: [] for k in objects}
        for rep in range(repeat + 1):
            for key in objects:
                progress(f"shading cost · {pattern.title()} · {key} · {'warm-up' if rep == 0 else f'render {rep}/{repeat}'}")
                seconds = render(objects, key)
                if rep:
                    times[key].append(seconds)
        med = {k: statistics.median(v) for k, v in times.items()}
        over = {k: 100.0 * (med[k] - med["none"]) / med["none"] for k in ("analytic", "bump_node")}
        rows.append({
            "pattern": pattern, "none_s": med["none"], "analytic_s": med["analytic"], "bump_node_s": med["bump_node"],
            "analytic_overhead_pct": over["analytic"], "bump_node_overhead_pct": over["bump_node"],
            "ratio_to_bump_node": over["analytic"] / over["bump_node"] if over["bump_node"] > 0 else None,
        })
        clear()
    return rows
