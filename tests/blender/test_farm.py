"""The render-farm jobs (farm/openjd/*.yaml, Open Job Description) run the way a farm runs
them, by openjd-cli on this machine: every template passes `openjd check`; one Render task
writes its frame (render.py's own scene, and a saved .blend with no add-on installed); one
trade scene and the merge give the single-machine trade's figures; a bad frame range and a
missing Blender stop the job with one line and a non-zero exit."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from ..conftest import REPO
from .conftest import addon_modules
from .test_scripts import one_line_error, run_script

bpy = pytest.importorskip("bpy")
pytest.importorskip("openjd.cli", reason="tools/env.sh installs openjd-cli (pip) for the farm templates")

TEMPLATES = REPO / "farm" / "openjd"
# A tiny trade: the smallest frame and sizes test_trade.py uses, one twin, one dicing rate.
TINY_TRADE = ["--width", "48", "--height", "36", "--samples", "1", "--repeat", "1", "--resolutions", "2",
              "--shading-patterns", "WAVES", "--bump-resolution", "4", "--cycles-base", "2", "--no-eevee"]
# What a trade measures in seconds (and the Pareto flags, which follow from seconds and
# memory), and Cycles' peak memory (compared with a margin below): these differ between any
# two runs; every other figure must not.
TIMINGS = {"render_s", "prep_s", "build_s", "first_render_s", "sync_s", "duration_s", "groups_s", "none_s",
           "analytic_s", "bump_node_s", "analytic_overhead_pct", "bump_node_overhead_pct", "ratio_to_bump_node",
           "pareto_time", "pareto_memory", "peak_mib"}


def openjd(*args, timeout=600) -> subprocess.CompletedProcess:
    """The openjd command of this Python (openjd-cli, installed by tools/env.sh)."""
    return subprocess.run([sys.executable, "-m", "openjd", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=str(REPO))


def task_output(r) -> list[str]:
    """The lines the tasks printed (openjd frames each task's output with 'Output:' and the
    exit line, and puts a timestamp before every line)."""
    lines, inside = [], False
    for line in (r.stdout + r.stderr).splitlines():
        text = re.sub(r"^\d+:\d\d:\d\d\.\d+\t", "", line)
        if text == "Output:":
            inside = True
        elif text.startswith("Process pid "):
            inside = False
        elif inside and text.strip():
            lines.append(text)
    return lines


def error_line(r) -> str:
    """The one error line of a failed task (and nothing like a traceback)."""
    out = task_output(r)
    assert r.returncode != 0, r.stdout[-3000:]
    assert not any("Traceback" in ln for ln in out), out
    errors = [ln for ln in out if "error" in ln.lower()]
    assert len(errors) == 1 and errors[0] == out[-1], out
    return errors[0]


def template_scalars(path, key):
    """Every value of ``key`` in the template (a small YAML reader's job: openjd-cli brings PyYAML)."""
    import yaml

    found = []

    def walk(node):
        if isinstance(node, dict):
            for k, v in node.items():
                if k == key:
                    found.append(v)
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(yaml.safe_load(path.read_text()))
    return found


@pytest.mark.parametrize("name", ["render.yaml", "trade.yaml"])
def test_template_passes_openjd_check(name):
    assert sorted(p.name for p in TEMPLATES.glob("*.yaml")) == ["render.yaml", "trade.yaml"]
    r = openjd("check", TEMPLATES / name)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "passes validation" in r.stdout
    assert "jobtemplate-2023-09" in (TEMPLATES / name).read_text()


def test_trade_template_lists_the_full_runs_scenes():
    """The Scenes step's tasks are trade.py's full run (its FULL_SCENES) and the shading table."""
    from ...bench import trade  # its top level imports no bpy

    full = trade.FULL_SCENES
    ranges = template_scalars(TEMPLATES / "trade.yaml", "range")
    assert ranges == [[f"{p}:{a:g}" for p, a in full] + ["shading"]]


@pytest.mark.slow
def test_render_task_writes_its_frame(tmp_path):
    """The issue's command: one task, frame 2 of render.py's own scene (a tiny --config)."""
    config = tmp_path / "shot.json"
    config.write_text(json.dumps({"width": 64, "height": 48, "samples": 1, "resolution": 4, "pattern": "SCALES"}))
    out = tmp_path / "frames"
    r = openjd("run", TEMPLATES / "render.yaml", "--step", "Render", "-tp", "Frame=2",
               "-p", f"Blender={sys.executable}", "-p", f"OutDir={out}", "-p", f"Config={config}")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert sorted(p.name for p in out.iterdir()) == ["frame_0002.png"]
    img = bpy.data.images.load(str(out / "frame_0002.png"), check_existing=False)
    try:
        assert tuple(img.size) == (64, 48)
    finally:
        bpy.data.images.remove(img)
    assert any("frame 2 (1/1): wrote" in ln for ln in task_output(r))


def differences(a, b, where="") -> list[str]:
    """Where two JSON values differ, as 'path: a != b' lines."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b)) for d in differences(a.get(k), b.get(k), f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def _pixels(path):
    img = bpy.data.images.load(str(path), check_existing=False)
    try:
        return np.array(img.pixels[:], dtype=np.float32).reshape(img.size[1], img.size[0], 4)
    finally:
        bpy.data.images.remove(img)


@pytest.mark.slow
def test_render_task_of_a_saved_blend_needs_no_addon(addon, clean_scene, tmp_path):
    """A .blend saved with the add-on's bump renders on a worker without the add-on, as it
    does here with it: one task, a chunk of two frames (ChunkSize 2)."""
    m = addon_modules(addon, stage="studio.stage", engines="studio.engines")
    scene = clean_scene
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=4) == {"FINISHED"}
    teapot = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="SCALES", amplitude=0.03) == {"FINISHED"}
    m.stage.set_output(scene, 64, 48)
    m.engines.use_cycles_cpu(scene, samples=1)
    m.engines.use_standard_view(scene)
    m.stage.add_camera(scene, [teapot])
    m.stage.add_lights(scene)
    blend = tmp_path / "shot.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    here = tmp_path / "here.png"
    m.stage.render_still(scene, str(here))
    out = tmp_path / "frames"
    r = openjd("run", TEMPLATES / "render.yaml", "--step", "Render", "-tp", "Frame=1-2", "-p", "ChunkSize=2",
               "-p", "Frames=1-2", "-p", f"Blender={sys.executable}", "-p", f"OutDir={out}", "-p", f"BlendFile={blend}")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert sorted(p.name for p in out.iterdir()) == ["frame_0001.png", "frame_0002.png"]
    output = "\n".join(task_output(r))
    assert "analytic_bump" not in output  # nothing built, installed or enabled
    farm, ours = _pixels(out / "frame_0001.png"), _pixels(here)
    # the teapot is in the picture, not one flat colour (RGB standard deviation measured 0.147)
    assert ours[..., :3].std() > 0.05
    # Cycles on the CPU, one sample, fixed seed: measured identical (max difference 0).
    assert np.abs(farm - ours).max() <= 1e-6


@pytest.mark.slow
def test_trade_task_and_merge_equal_the_single_machine_run(tmp_path):
    """One scene's task and the shading table's, then Merge: the single machine's figures."""
    single = tmp_path / "single"
    r = run_script("trade.py", "--out", str(single), "--scenes", "WAVES:0.001", *TINY_TRADE)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    farm = tmp_path / "farm"
    common = ["-p", f"Blender={sys.executable}", "-p", f"OutDir={farm}", "-p", f"ProjectDir={REPO}"]
    for scene in ("WAVES:0.001", "shading"):
        r = openjd("run", TEMPLATES / "trade.yaml", "--step", "Scenes", "-tp", f"Scene={scene}", *common,
                   "-p", "Options=" + " ".join(TINY_TRADE))
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    r = openjd("run", TEMPLATES / "trade.yaml", "--step", "Merge", *common)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    for name in ("trade.md", "trade.png"):
        assert (farm / name).stat().st_size > 1000
    a, b = (json.loads((d / "trade.json").read_text()) for d in (single, farm))

    def figures(node):
        if isinstance(node, dict):
            return {k: figures(v) for k, v in node.items() if k not in TIMINGS}
        if isinstance(node, list):
            return [figures(v) for v in node]
        return node

    assert list(a) == list(b)
    assert len(a["rows"]) >= 8 and [r["method"] for r in a["rows"]] == [r["method"] for r in b["rows"]]
    assert [c["pattern"] for c in b["shading_cost"]] == ["WAVES"]
    assert figures(a) == figures(b), differences(figures(a), figures(b))
    # Cycles' reported peak memory varies a little between runs of the same render: measured
    # equal on bpy 5.2.4, 0.77 against 0.79 MiB (Cycles' adaptive dicing) on 4.2.23.
    for ra, rb in zip(a["rows"], b["rows"]):
        assert abs(ra["peak_mib"] - rb["peak_mib"]) <= max(0.1, 0.1 * ra["peak_mib"]), (ra["method"], ra, rb)


def test_bad_frame_range_is_refused_before_any_task(tmp_path):
    """openjd itself refuses a range that is not one (it makes no job, runs no task)."""
    r = openjd("run", TEMPLATES / "render.yaml", "--step", "Render", "-p", "Frames=24-1",
               "-p", f"Blender={sys.executable}", "-p", f"OutDir={tmp_path}")
    assert r.returncode != 0
    assert "descending range" in r.stdout + r.stderr and "Running Task" not in r.stdout
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_frames_beyond_blenders_fail_the_task_with_one_line(tmp_path):
    """A range openjd takes but Blender cannot set (it would clamp the frame, silently)."""
    r = openjd("run", TEMPLATES / "render.yaml", "--step", "Render", "-p", "Frames=2000000", "-tp", "Frame=2000000",
               "-p", f"Blender={sys.executable}", "-p", f"OutDir={tmp_path}")
    assert "render.py: error: --frames 2000000: Blender's frames run from" in error_line(r)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("template,step", [("render.yaml", "Render"), ("trade.yaml", "Scenes"), ("trade.yaml", "Merge")])
def test_missing_blender_fails_the_task_with_one_line(template, step, tmp_path):
    task = {"Render": ["-tp", "Frame=1"], "Scenes": ["-tp", "Scene=WAVES:0.01"], "Merge": []}[step]
    r = openjd("run", TEMPLATES / template, "--step", step, *task, "-p", "Blender=/nonexistent/blender -b -P",
               "-p", f"OutDir={tmp_path}")
    line = error_line(r)
    assert line.startswith(f"{template}: error: the job parameter Blender names '/nonexistent/blender'"), line


@pytest.mark.parametrize("args", [["--pattern", "SCALES"], ["--config", "CONFIG"], ["--samples", "4"]])
def test_render_blend_takes_the_files_own_settings(args, tmp_path):
    """--blend with a flag of render.py's own scene: one line, exit 2 (before Blender starts)."""
    config = tmp_path / "shot.json"
    config.write_text(json.dumps({"samples": 1}))
    args = [str(config) if a == "CONFIG" else a for a in args]
    r = run_script("render.py", "--blend", str(tmp_path / "x.blend"), "--out", str(tmp_path / "x.png"), *args)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "cannot be combined with it" in one_line_error(r)


def test_render_blend_missing_file(tmp_path):
    r = run_script("render.py", "--blend", str(tmp_path / "nope.blend"), "--out", str(tmp_path / "x.png"))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "no such file" in one_line_error(r)


@pytest.mark.parametrize("args,message", [
    (["--scene", "WAVES:0.02"], "is not one of this run's scenes"),
    (["--scene", "WAVES:0.01", "--merge", "DIR"], "give one of them"),
])
def test_trade_part_bad_arguments(args, message, tmp_path):
    r = run_script("trade.py", "--out", str(tmp_path / "o"), *[str(tmp_path) if a == "DIR" else a for a in args])
    assert r.returncode == 2, r.stdout + r.stderr
    assert message in one_line_error(r)


def test_trade_merge_of_no_part(tmp_path):
    r = run_script("trade.py", "--merge", str(tmp_path), "--out", str(tmp_path / "o"))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "cannot read" in one_line_error(r)


_FLAMENCO_STAND_IN = r"""
// The Manager's globals, as far as the job compiler uses them (a stand-in: no Flamenco here).
const tasks = [];
const author = {
    Task: (name, type) => { const t = {name, type, commands: []}; t.addCommand = (c) => t.commands.push(c); return t; },
    Command: (type, params) => ({type, ...params}),
};
const path = {join: (...parts) => parts.join("/")};
function frameChunker(frames, size) {  // "1-5", 2 -> ["1-2", "3-4", "5"]
    const [a, b] = frames.split("-").map(Number), out = [];
    for (let f = a; f <= b; f += size) { const e = Math.min(f + size - 1, b); out.push(e > f ? `${f}-${e}` : `${f}`); }
    return out;
}
const job = {settings: JSON.parse(process.argv[2]), addTask: (t) => tasks.push(t)};
for (const s of JOB_TYPE.settings) { if (!(s.key in job.settings) && "default" in s) job.settings[s.key] = s.default; }
compileJob(job);
console.log(JSON.stringify(tasks));
"""


@pytest.mark.skipif(shutil.which("node") is None, reason="needs node to check the Flamenco job compiler")
def test_flamenco_job_compiles_to_the_templates_command(tmp_path):
    """farm/flamenco's job compiler (JavaScript, run by node with a stand-in for the Manager's
    globals): one task per chunk, each the command render.yaml's tasks run."""
    script = tmp_path / "compile.js"
    script.write_text((REPO / "farm" / "flamenco" / "analytic_bump_render.js").read_text() + _FLAMENCO_STAND_IN)
    settings = {"blender": "/opt/blender/blender", "project_dir": "/farm/ab", "blendfile": "/shots/a.blend",
                "frames": "1-5", "chunk_size": 2, "out_dir": "/renders/a"}
    r = subprocess.run(["node", str(script), json.dumps(settings)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    tasks = json.loads(r.stdout)
    assert [t["name"] for t in tasks] == ["render-1-2", "render-3-4", "render-5"]
    head = ["-b", "--python-exit-code", "1", "-P", "/farm/ab/scripts/render.py", "--",
            "--out", "/renders/a/frame_####.png", "--frames"]
    assert [c for t in tasks for c in t["commands"]] == [
        {"type": "exec", "exe": "/opt/blender/blender", "args": head + [chunk, "--blend", "/shots/a.blend"]}
        for chunk in ("1-2", "3-4", "5")]


def _fake_part(folder, part, **changes):
    """A trade_part.json with the keys --merge compares (no figures: it refuses before reading them)."""
    data = {"part": part, "blender": "5.2.4", "machine": "here", "duration_s": 1.0,
            "image": {"width": 48, "height": 36, "samples": 1, "engine": "CYCLES (CPU)", "threads": 2},
            "repeat": 1, "quick": False, "bump_resolution": 4, "cycles_base_resolution": 2,
            "scenes": [], "eevee_note": "", "rows": [], "unavailable": [], "shading_cost": [], **changes}
    folder.mkdir()
    (folder / "trade_part.json").write_text(json.dumps(data))
    return str(folder)


@pytest.mark.parametrize("second,message", [
    ({"part": 1, "blender": "4.2.23"}, "measured with different blender"),
    ({"part": 1, "image": {"width": 64}}, "measured with different image"),
    ({"part": 0}, "the same part more than once (0)"),
])
def test_trade_merge_refuses_unlike_parts(second, message, tmp_path):
    first = _fake_part(tmp_path / "a", 0)
    other = _fake_part(tmp_path / "b", **second)
    r = run_script("trade.py", "--merge", first, other, "--out", str(tmp_path / "o"))
    assert r.returncode == 1, r.stdout + r.stderr
    assert message in one_line_error(r)
