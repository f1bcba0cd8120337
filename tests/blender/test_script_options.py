"""scripts/render.py and scripts/compare.py check their settings against core.options, the
ranges the operators keep: one line and exit 2 outside them; a warning for each flag a mode
ignores; pattern flags without --pattern set the default pattern (docs/settings.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from .test_scripts import one_line_error, run_script  # noqa: E402

_TINY = ["--resolution", "3", "--samples", "1", "--width", "48", "--height", "36"]


@pytest.mark.parametrize("script, args, message", [
    ("render.py", ["--amplitude", "50"], "--amplitude: Amplitude = 50 is outside [-10, 10]"),
    ("render.py", ["--pattern", "WAVES", "--shear", "5000"], "--shear: Shear = 5000 is outside"),
    ("render.py", ["--pattern", "WAVES", "--pole-fade", "2"], "--pole-fade: Pole Fade = 2 is outside [0, 1]"),
    ("render.py", ["--pattern", "WAVES", "--matrix", "1 0 0 20000"], "--matrix: Matrix L[3] = 20000 is outside"),
    ("render.py", ["--pattern", "WAVES", "--scale", "9000 9000", "--shear", "2"], "would make L[1] = 18000"),
    ("render.py", ["--pattern", "SCALES", "--param", "rows=0"], "--param rows: Scales Rows = 0 is outside [2, 256]"),
    ("render.py", ["--size", "2e6"], "--size: Size = 2e+06 is outside"),
    ("render.py", ["--mode", "bump_exact", "--bump-model", "FIRST_ORDER"], "contradicts --mode bump_exact"),
    ("compare.py", ["--amplitude", "50"], "--amplitude: Amplitude = 50 is outside [-10, 10]"),
    ("compare.py", ["--pattern", "WAVES", "--param", "sharpness=3"], "--param sharpness: Waves Sharpness = 3"),
])
def test_out_of_range_flags_exit_2_with_one_line(tmp_path, script, args, message):
    out = str(tmp_path / ("x.png" if script == "render.py" else "o"))
    r = run_script(script, "--out", out, *args)
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    line = one_line_error(r)
    assert message in line and "error" in line, line


def test_a_config_file_is_checked_the_same_way(tmp_path):
    config = tmp_path / "shot.json"
    config.write_text(json.dumps({"pattern": "WAVES", "amplitude": 50, "tangent-frame": "PATCH"}))
    r = run_script("render.py", "--config", str(config), "--out", str(tmp_path / "x.png"))
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert "--amplitude: Amplitude = 50 is outside" in one_line_error(r)


def test_each_flag_a_mode_ignores_gets_a_warning(tmp_path):
    # the amplitude error stops the run right after the warnings (no comparison is rendered)
    r = run_script("render.py", "--out", str(tmp_path / "o"), "--mode", "compare", "--engine", "eevee",
                   "--frame", "PATCH", "--frames", "1-2", "--key", "amplitude=1:0,2:0.01", "--amplitude", "50")
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    warnings = [ln for ln in r.stderr.splitlines() if "warning" in ln]
    for flag in ("--engine", "--frame", "--frames", "--key"):
        assert f"render.py: warning: {flag} is ignored by --mode compare" in warnings, warnings
    assert len(warnings) == 4, warnings
    r = run_script("render.py", "--out", str(tmp_path / "x.png"), "--twin-resolution", "8", "--tangent-frame",
                   "MESH", "--amplitude", "50")
    warnings = [ln for ln in r.stderr.splitlines() if "warning" in ln and "ignored" in ln]
    assert warnings == ["render.py: warning: --twin-resolution is ignored by --mode bump"], warnings


def _pixels(path):
    img = bpy.data.images.load(str(path), check_existing=False)
    px = np.array(img.pixels[:], dtype=np.float32)
    bpy.data.images.remove(img)
    return px


def test_amplitude_without_a_pattern_bumps_the_default_pattern(tmp_path):
    a, plain, scales = tmp_path / "a.png", tmp_path / "plain.png", tmp_path / "scales.png"
    r = run_script("render.py", "--amplitude", "0.03", "--out", str(a), *_TINY)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "warning: no --pattern: amplitude set on the default pattern, SCALES" in r.stderr
    assert run_script("render.py", "--out", str(plain), *_TINY).returncode == 0
    r = run_script("render.py", "--pattern", "SCALES", "--amplitude", "0.03", "--out", str(scales), *_TINY)
    assert r.returncode == 0
    pa, pp, ps = _pixels(a), _pixels(plain), _pixels(scales)
    assert np.array_equal(pa, ps)
    assert np.abs(pa - pp).max() > 0.05  # not plain porcelain
