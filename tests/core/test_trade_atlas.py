"""bench/atlas.py's pure parts against cases worked by hand: a scene's winners within the
reference noise and its Pareto fronts, the crop window of each view, the merge of parts into the
atlas's table (missing scenes said) and picture."""

import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def atlas():
    spec = importlib.util.spec_from_file_location("bench_atlas", REPO / "bench" / "atlas.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _row(method, flip, render_s, peak_mib):
    return {"method": method, "engine": "CYCLES", "flip": flip, "flip_p95": None if flip is None else 2 * flip, "render_s": render_s,
            "peak_mib": peak_mib, "triangles": 1000, "angle_deg": {"median": 0.1, "p95": 1.0, "max": 2.0},
            "silhouette_px": 3}


ROWS = [_row("slow_best", 0.030, 10.0, 100.0), _row("tied_cheaper", 0.031, 5.0, 50.0),
        _row("cheap_worse", 0.050, 1.0, 10.0), _row("cheapest_worst", 0.060, 0.5, 60.0)]


def test_the_winner_is_the_cheapest_row_within_the_noise_of_the_best(atlas):
    v = atlas.scene_verdict(ROWS, noise=0.002)
    assert v["best"] == "slow_best"
    assert sorted(v["tied"]) == ["slow_best", "tied_cheaper"]  # 0.031 <= 0.030 + 0.002; 0.050 is not
    assert v["time_winner"] == "tied_cheaper" and v["memory_winner"] == "tied_cheaper"
    # with no noise the best alone is tied
    exact = atlas.scene_verdict(ROWS, noise=0.0)
    assert exact["time_winner"] == exact["memory_winner"] == "slow_best"


def test_the_fronts_are_the_rows_no_other_beats_by_increasing_cost(atlas):
    v = atlas.scene_verdict(ROWS, noise=0.0)
    # time: 0.5 s (0.060), 1 s (0.050), 5 s (0.031), 10 s (0.030): each cheaper one is worse
    assert v["time_front"] == ["cheapest_worst", "cheap_worse", "tied_cheaper", "slow_best"]
    # memory: 10 MiB beats the 60 MiB row on both counts (0.050 < 0.060)
    assert v["memory_front"] == ["cheap_worse", "tied_cheaper", "slow_best"]


def test_the_reference_methods_row_is_the_floor_not_a_contender(atlas):
    v = atlas.scene_verdict(ROWS, noise=0.002, reference="slow_best")
    assert v["best"] == "tied_cheaper" and "slow_best" not in v["time_front"] + v["memory_front"]
    assert v["time_winner"] == v["memory_winner"] == "tied_cheaper"


def test_rows_without_a_flip_or_a_cost_are_left_out(atlas):
    rows = ROWS + [_row("no_flip", None, 0.1, 1.0), _row("no_memory", 0.0305, 2.0, None)]
    v = atlas.scene_verdict(rows, noise=0.002)
    assert v["time_winner"] == "no_memory"  # 2 s, within the noise
    assert v["memory_winner"] == "tied_cheaper"  # no_memory has no memory figure
    assert "no_flip" not in v["time_front"] and "no_memory" not in v["memory_front"]
    assert atlas.scene_verdict([], noise=0.01)["best"] is None


def test_each_view_has_its_window_and_follows_the_pot(atlas):
    fw, fh = atlas.FRAME
    x, y, nw, nh = atlas.NEAR_CROP
    assert atlas.view_crop("far")[2:] == (256, 144)
    for view, k in atlas.VIEWS.items():
        cx, cy, w, h = atlas.view_crop(view)
        assert (w, h) == atlas.WINDOW[view] and 0 <= cx <= fw - w and 0 <= cy <= fh - h
        # the window's centre, 1/k as far from the frame's centre as the near window's
        assert abs((cx + w / 2 - fw / 2) - (x + nw / 2 - fw / 2) / k) <= 0.5
        assert abs((cy + h / 2 - fh / 2) - (y + nh / 2 - fh / 2) / k) <= 0.5


def test_the_far_views_come_first(atlas):
    scenes = atlas.atlas_scenes()
    assert len(scenes) == 27 and len(set(scenes)) == 27
    assert [v for _p, _a, v in scenes[:9]] == ["far"] * 9 and scenes[-1][2] == "near"


def _part(tmp_path, atlas, pattern, amplitude, view, rows):
    folder = tmp_path / "parts" / atlas.part_name(pattern, amplitude, view)
    folder.mkdir(parents=True)
    part = {"blender": "5.2.4", "machine": "test", "image": {"width": 1920, "height": 1080, "samples": 16},
            "repeat": 1, "flip": {}, "duration_s": 60.0, "crop": list(atlas.view_crop(view)), "camera_margin": 1.12,
            "scenes": [{"pattern": pattern, "amplitude": amplitude, "flip_reference": "cheapest_worst",
                        "flip_reference_noise": {"flip": 0.002, "flip_p95": 0.01}}],
            "rows": rows + [dict(_row("eevee_row", 0.001, 0.1, None), engine="EEVEE")]}
    (folder / atlas.PART_FILE).write_text(json.dumps(part))


def test_the_merge_writes_the_table_and_the_matrix_and_names_the_missing_scenes(atlas, tmp_path):
    _part(tmp_path, atlas, "SCALES", 0.01, "near", ROWS)
    _part(tmp_path, atlas, "ROUGH", 0.05, "far", ROWS[1:])
    out = tmp_path / "docs"
    result = atlas.merge(str(tmp_path), str(out))
    assert [s["name"] for s in result["scenes"]] == ["rough_0.05_far", "scales_0.01_near"]  # atlas order
    assert len(result["missing"]) == 25 and "waves_0.001_mid" in result["missing"]
    near = result["scenes"][1]
    assert near["time_winner"] == "tied_cheaper" and "eevee_row" not in near["tied"]  # Cycles rows only
    md = (out / "atlas.md").read_text()
    assert "Not measured** (25 of 27 scenes)" in md
    # the floor is the reference method's row; the spread over every row, the floor's too
    assert "| Scales 0.01 | near | slow_best 0.0300 | 0.0020 | 0.0600 | 0.0300 |" in md
    assert (out / "atlas.png").stat().st_size > 20_000
    assert json.loads((out / "atlas.json").read_text())["scenes"][0]["view"] == "far"
