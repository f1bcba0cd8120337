"""scripts/render.py as a pipeline tool: --config equals the same flags, --frames writes one
file per frame with one progress line each, bad configs exit 2 with one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .test_scripts import one_line_error, run_script  # noqa: E402

_TINY = ["--resolution", "3", "--samples", "1", "--width", "48", "--height", "36"]
_SETTINGS = {"pattern": "SCALES", "amplitude": 0.03, "scale": [2, 1], "rotation": 30, "param": {"rows": 6},
             "pole-fade": 0.05}
_FLAGS = ["--pattern", "SCALES", "--amplitude", "0.03", "--scale", "2 1", "--rotation", "30", "--param", "rows=6",
          "--pole-fade", "0.05"]


def _pixels(path):
    img = bpy.data.images.load(str(path), check_existing=False)
    px = np.array(img.pixels[:], dtype=np.float32)
    bpy.data.images.remove(img)
    return px


@pytest.mark.slow
def test_config_and_flags_give_the_same_image(tmp_path):
    config = tmp_path / "shot.json"
    config.write_text(json.dumps(_SETTINGS))
    a, b, plain = tmp_path / "config.png", tmp_path / "flags.png", tmp_path / "plain.png"
    r = run_script("render.py", "--config", str(config), "--out", str(a), *_TINY)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    r = run_script("render.py", *_FLAGS, "--out", str(b), *_TINY)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    r = run_script("render.py", "--pattern", "SCALES", "--out", str(plain), *_TINY)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    pa, pb, pp = _pixels(a), _pixels(b), _pixels(plain)
    assert np.array_equal(pa, pb)
    assert np.abs(pa - pp).max() > 0.05  # the settings did something (measured 0.87)


def test_frames_write_one_file_per_frame(tmp_path):
    out = tmp_path / "frames" / "teapot_###.png"
    r = run_script("render.py", "--out", str(out), "--frames", "1-3", "--pattern", "WAVES",
                   "--key", "amplitude=1:0,3:0.06", *_TINY)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    files = sorted(p.name for p in (tmp_path / "frames").iterdir())
    assert files == ["teapot_001.png", "teapot_002.png", "teapot_003.png"]
    progress = [ln for ln in r.stdout.splitlines() if ln.startswith("frame ")]
    assert len(progress) == 3 and progress[-1].startswith("frame 3 (3/3): wrote ")
    first, last = (_pixels(tmp_path / "frames" / f) for f in (files[0], files[-1]))
    assert np.abs(first - last).max() > 0.05  # the animated amplitude reached the render (measured 0.79)


def test_displacement_mode_renders_the_twin(tmp_path):
    out = tmp_path / "twin.png"
    r = run_script("render.py", "--mode", "displacement_analytic", "--twin-resolution", "3", "--out", str(out), *_TINY)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert out.stat().st_size > 500


@pytest.mark.slow
def test_an_adaptive_twin_is_planned_for_each_frame_unless_asked_for_the_union(tmp_path):
    """An animated amplitude (30 times larger at frame 2) with an adaptive twin: by default each
    frame gets its own plan, finer at frame 2; --replan union gives both frames the one plan, as
    fine as frame 2's (not the plan made at set-up, before the keys, which is too coarse for it)."""
    shot = ["--mode", "displacement", "--twin-mode", "ADAPTIVE", "--pixel-size", "1", "--frames", "1-2",
            "--pattern", "WAVES", "--scale", "6 6", "--key", "amplitude=1:0.002,2:0.06", *_TINY,
            "--width", "320", "--height", "240"]  # at 48 x 36 every cell is at the minimum rate

    def triangles(*flags):
        r = run_script("render.py", "--out", str(tmp_path / "f_##.png"), *flags, *shot)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        lines = [ln for ln in r.stdout.splitlines() if ln.startswith("frame ")]
        assert len(lines) == 2, r.stdout[-2000:]
        return [int(ln.rsplit("adaptive twin ", 1)[1].split()[0].replace(",", "")) for ln in lines]

    each, union = triangles(), triangles("--replan", "union")
    assert each[1] > 3 * each[0], each
    assert union[0] == union[1] >= each[1], (each, union)


@pytest.mark.parametrize("content,message", [
    ("{not json", "is not JSON"),
    ('["pattern"]', "must hold a JSON object"),
    ('{"colour": 3}', "unknown key 'colour'"),
    ('{"amplitude": "loud"}', "--amplitude"),
    ('{"frames": "3-1"}', "--frames"),
])
def test_bad_configs_exit_2_with_one_line(tmp_path, content, message):
    config = tmp_path / "bad.json"
    config.write_text(content)
    r = run_script("render.py", "--config", str(config), "--out", str(tmp_path / "x.png"))
    assert r.returncode == 2, r.stdout + r.stderr
    line = one_line_error(r)
    assert message in line and "error" in line


@pytest.mark.parametrize("args", [["--mode", "sideways"], ["--engine", "povray"], ["--frames", "a-b"],
                                  ["--key", "amplitude=1"], ["--key", "amplitude=1:0"]])
def test_bad_flags_exit_2(tmp_path, args):
    r = run_script("render.py", "--out", str(tmp_path / "x.png"), *args)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "error" in one_line_error(r)
