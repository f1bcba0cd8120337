"""The headless scripts as users run them: a separate process each (python + the bpy module)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ..conftest import REPO

pytest.importorskip("bpy")


def run_script(name, *args, timeout=600, folder="scripts"):
    return subprocess.run([sys.executable, str(REPO / folder / name), *args], capture_output=True,
                          text=True, timeout=timeout, cwd=str(REPO))


def run_bench(name, *args, timeout=600):
    """A script of the measurement wing (bench/), as users run it."""
    return run_script(name, *args, timeout=timeout, folder="bench")


def one_line_error(r):
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert lines, r.stdout
    assert "Traceback" not in r.stderr, r.stderr
    return lines[-1]


def test_render_writes_a_png(tmp_path):
    out = tmp_path / "teapot.png"
    r = run_script("render.py", "--out", str(out), "--resolution", "4", "--samples", "1", "--width", "64", "--height", "48")
    assert r.returncode == 0, r.stdout + r.stderr
    assert out.stat().st_size > 500


@pytest.mark.parametrize("args", [["--out"], ["--out", "x.png", "--resolution", "0"],
                                  ["--out", "x.png", "--samples", "many"], ["--bogus"]])
def test_render_bad_arguments(args, tmp_path):
    r = run_script("render.py", *args)
    assert r.returncode == 2
    assert "error" in one_line_error(r)


@pytest.mark.slow
def test_compare_writes_the_three_files(tmp_path):
    r = run_script("compare.py", "--out", str(tmp_path), "--resolution", "4", "--twin-resolution", "8",
                   "--width", "160", "--height", "64", "--samples", "2", "--pattern", "waves")
    assert r.returncode == 0, r.stdout + r.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert set(metrics["methods"]) >= {"bump", "displacement", "bump_node"}  # (more by --methods)
    assert (tmp_path / "compare.png").stat().st_size > 500
    assert (tmp_path / "error.png").stat().st_size > 500
    assert "median" in r.stdout


@pytest.mark.slow
def test_compare_runs_on_the_teacup(tmp_path):
    r = run_script("compare.py", "--out", str(tmp_path), "--model", "teacup", "--methods", "bump,bump_node",
                   "--resolution", "4", "--width", "128", "--height", "64", "--samples", "1")
    assert r.returncode == 0, r.stdout + r.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["mesh"]["model"] == "TEACUP"
    assert set(metrics["methods"]) == {"bump", "bump_node"}


@pytest.mark.parametrize("args,status", [
    (["--out", "OUT", "--model", "TEACUP", "--object", "Suzanne", "--blend", "x.blend"], 2),
    (["--out", "OUT", "--model", "saucer"], 2),
    (["--out", "OUT", "--pattern", "nope"], 2),
    (["--out", "OUT", "--matrix", "1 2 3"], 2),
    (["--out", "OUT", "--amplitude", "nan"], 2),
    (["--out", "OUT", "--pattern", "EXPRESSION", "--expression", "__import__('os')"], 1),
    (["--out", "OUT", "--period-min", "1 1", "--period-max", "0 0"], 1),
])
def test_compare_bad_arguments(args, status, tmp_path):
    args = [str(tmp_path / "o") if a == "OUT" else a for a in args]
    r = run_script("compare.py", *args)
    assert r.returncode == status, r.stdout + r.stderr
    assert "error" in one_line_error(r)


@pytest.mark.slow
def test_gallery_renders_every_library_pattern(tmp_path):
    """bench/gallery.py (the README's pattern pictures), small: one picture per library
    pattern, each showing a lit teapot (not blank, not one flat colour)."""
    import bpy

    r = run_bench("gallery.py", "--out", str(tmp_path), "--size", "48x32", "--samples", "1", "--resolution", "4")
    assert r.returncode == 0, r.stdout + r.stderr
    names = sorted(p.name for p in tmp_path.glob("*.png"))
    assert names == sorted(f"pattern_{p}.png" for p in ("waves", "dimples", "scales", "tiles", "scratches", "rough"))
    assert r.stdout.count("wrote ") == 6
    for name in names:
        img = bpy.data.images.load(str(tmp_path / name))
        try:
            px = np.array(img.pixels[:]).reshape(-1, 4)
        finally:
            bpy.data.images.remove(img)
        assert px.shape[0] == 48 * 32
        assert np.isfinite(px).all()
        assert px[:, :3].std() > 0.02, name  # a teapot against the background, not a blank
    bad = run_bench("gallery.py", "--out", str(tmp_path), "--size", "8x8")
    assert bad.returncode == 2 and "error" in one_line_error(bad)


@pytest.mark.slow
def test_adaptive_plans_for_the_camera_it_is_given():
    """scripts/adaptive.py's plan-only mode (its measurements take minutes: not run here): the
    close-up camera plans another twin than the comparison's camera does, same pattern."""
    import re

    planned = {}
    for scene in ("comparison", "closeup"):
        r = run_script("adaptive.py", "--width", "192", "--height", "108", "--picture-only", "--scene", scene,
                       "--pattern", "DIMPLES", "--pixel-size", "4")
        assert r.returncode == 0, r.stdout + r.stderr
        assert "Dimples" in r.stdout, r.stdout
        planned[scene] = int(re.search(r"plan for 4 px: ([\d,]+) triangles", r.stdout).group(1).replace(",", ""))
    assert planned["closeup"] != planned["comparison"], planned


@pytest.mark.slow
def test_adaptive_memory_renders_the_twin_and_cycles_dicing():
    """scripts/adaptive.py --memory at a thumbnail (about 8 s): both rows rendered, each with a
    peak memory read from the render's stamp (it reaches the wing's render_stats and
    cycles_dicing, which live apart from the add-on)."""
    import re

    r = run_script("adaptive.py", "--memory", "--scene", "closeup", "--width", "160", "--height", "90")
    assert r.returncode == 0, r.stdout + r.stderr
    rows = dict(re.findall(r"^\| (twin_adaptive|cycles_adaptive) \| [^|]+\| ([\d.]+) \|", r.stdout, re.M))
    assert set(rows) == {"twin_adaptive", "cycles_adaptive"}, r.stdout
    assert all(float(v) > 0 for v in rows.values()), rows


@pytest.mark.parametrize("args", [["--pattern", "BOGUS"], ["--scene", "moon"], ["--pixel-size", "-1"]])
def test_adaptive_bad_arguments(args):
    r = run_script("adaptive.py", *args)
    assert r.returncode == 2
    assert "error" in one_line_error(r)


@pytest.mark.slow
def test_panel_picture_draws_what_the_panels_draw(addon, tmp_path):
    """bench/panel_picture.py (the README's panel.png), small: a PNG of the asked width, and an
    outline whose words come from RNA: the operators' own labels, the pattern's item name (not
    its identifier), the panels Blender keeps closed drawn closed (header only)."""
    import bpy

    out = tmp_path / "panel.png"
    r = run_bench("panel_picture.py", "--out", str(out), "--twin", "none", "--scale", "1", "--width", "200",
                   "--outline")
    assert r.returncode == 0, r.stdout + r.stderr
    img = bpy.data.images.load(str(out))
    try:
        assert img.size[0] == 200 and img.size[1] > 200
        px = np.array(img.pixels[:]).reshape(-1, 4)
    finally:
        bpy.data.images.remove(img)
    assert px[:, :3].std() > 0.02  # drawn, not one flat colour
    lines = r.stdout.splitlines()
    for idname in ("analytic_bump.add_bump_material", "analytic_bump.add_displaced_twin", "analytic_bump.compare"):
        module, name = idname.split(".")
        assert f"({getattr(getattr(bpy.ops, module), name).get_rna_type().name})" in [ln.strip() for ln in lines]
    pattern = bpy.types.Object.bl_rna.properties["analytic_bump"].fixed_type.properties["pattern"]
    assert f"{pattern.name}: {pattern.enum_items[pattern.default].name}" in [ln.strip() for ln in lines]
    closed = [c.bl_label for c in addon.ui.CLASSES
              if issubclass(c, bpy.types.Panel) and "DEFAULT_CLOSED" in getattr(c, "bl_options", set())]
    assert closed
    for label in closed:
        at = [i for i, ln in enumerate(lines) if ln.strip() in (f"> {label}", f"v {label}")]
        if not at:
            continue  # under a closed parent: not drawn at all
        i = at[0]
        assert lines[i].strip() == f"> {label}", lines[i]
        depth = len(lines[i]) - len(lines[i].lstrip())
        following = lines[i + 1] if i + 1 < len(lines) else ""
        assert not following.strip() or len(following) - len(following.lstrip()) <= depth, following


@pytest.mark.parametrize("args,status", [(["--scale", "0"], 2), (["--twin", "maybe"], 2), (["--out", "x.jpg"], 1)])
def test_panel_picture_bad_arguments(args, status):
    r = run_bench("panel_picture.py", *args)
    assert r.returncode == status, r.stdout + r.stderr
    assert "error" in one_line_error(r)


def test_panel_picture_records_a_layout_call_it_does_not_know(tmp_path):
    """The picture's recorder draws a UILayout call it has no drawing for as a named
    placeholder, in its place, and goes on (a panel may use a call added later)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("panel_picture", REPO / "bench" / "panel_picture.py")
    pp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(pp)
    layout = pp.Layout("column")
    layout.template_not_in_blender("UI_UL_list", rows=3).label(text="inside the unknown call")
    layout.label(text="after")
    assert [c.kind for c in layout.children] == ["unknown", "label"]
    assert layout.unknown == ["template_not_in_blender"]
    painter = pp.Painter()
    placer = pp.Placer(pp.Metrics(1, pp.make_measure(11)), painter)
    height = placer.layout(layout, 0, 0, 200)
    assert height == 2 * 20 + 2  # two rows of one unit and the column's gap, at scale 1
    assert [op["text"] for op in painter.ops if op["op"] == "text"] == ["[template_not_in_blender(UI_UL_list)]", "after"]
    pp.paint(painter.ops, 200, int(height), 1, str(tmp_path / "p.png"), 11)
    assert (tmp_path / "p.png").stat().st_size > 100
