"""scripts/trade.py as a user runs it (a subprocess), on a tiny frame and a crop of it: the
three files and the ꟻLIP picture, every method id, finite figures (ꟻLIP too), the frame and
crop recorded and rendered, Cycles' Displacement and Bump on 5.0+ only, and the uniform twins'
triangles equal to the mesh's formula."""

from __future__ import annotations

import json
import math

import pytest

from analytic_bump.core import mesh_topology, teapot

from .test_scripts import one_line_error, run_script

bpy = pytest.importorskip("bpy")

TWINS = (2, 3)
EXPECTED = {"bump_node", "analytic_first_order", "analytic_exact", "analytic_first_order_patch", "analytic_exact_patch",
            *(f"twin_uniform_{n}" for n in TWINS), *(f"twin_uniform_{n}_analytic" for n in TWINS),
            "twin_adaptive", "cycles_adaptive_1px", "cycles_displacement_bump_1px"}
ALWAYS = {"bump_node", "analytic_first_order", *(f"twin_uniform_{n}" for n in TWINS), "cycles_adaptive_1px"}
FRAME, CROP = (96, 54), (40, 9, 40, 30)  # a window of the frame: the pot's right side and some background


def _triangles(n: int) -> int:
    """A teapot at n segments: every face of c corners gives c - 2 triangles."""
    collapsed = [mesh_topology.single_edge(e) for e in teapot.collapsed_edges()]
    _v, _e, corners, faces = mesh_topology.counts(n, collapsed)
    return corners - 2 * faces


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


@pytest.mark.slow
def test_trade_quick_on_a_tiny_frame(tmp_path):
    r = run_script("trade.py", "--quick", "--out", str(tmp_path), "--width", str(FRAME[0]), "--height", str(FRAME[1]),
                   "--crop", *map(str, CROP), "--samples", "1", "--reference-samples", "4", "--repeat", "1", "--resolutions", *map(str, TWINS), "--scenes", "WAVES:0.02",
                   "--shading-patterns", "WAVES", "--bump-resolution", "4", "--cycles-base", "2")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    data = json.loads((tmp_path / "trade.json").read_text())
    assert (tmp_path / "trade.png").stat().st_size > 10_000
    md = (tmp_path / "trade.md").read_text()
    rows = data["rows"]
    measured = {row["method"] for row in rows}
    listed = {u["method"] for u in data["unavailable"]}
    assert measured | listed == EXPECTED and not measured & listed
    assert ALWAYS <= measured  # these need nothing beyond today's add-on
    assert all(u["reason"] for u in data["unavailable"])
    assert data["frame"] == list(FRAME) and data["crop"] == list(CROP)
    if bpy.app.version >= (5, 0, 0):
        assert "cycles_displacement_bump_1px" in measured
    else:  # before 5.0 it double-counts the displacement: said, not measured
        reason = next(u["reason"] for u in data["unavailable"] if u["method"] == "cycles_displacement_bump_1px")
        assert "5.0" in reason
    scene = data["scenes"][0]
    assert scene["flip_reference"] == f"twin_uniform_{max(TWINS)}_analytic"
    assert (tmp_path / scene["flip_image"]).stat().st_size > 10_000
    noise = scene["flip_reference_noise"]
    assert 0 < noise["flip"] <= noise["flip_p95"] <= 1  # two 4-sample references differ
    for mid in EXPECTED:
        assert f"| {mid}" in md
    for row in rows:
        assert row["engine"] == "CYCLES" and row["pattern"] == "WAVES" and row["amplitude"] == 0.02
        for key in ("render_s", "prep_s", "peak_mib", "triangles", "silhouette_px"):
            assert _finite(row[key]) and row[key] >= 0, (row["method"], key, row[key])
        assert row["render_s"] > 0 and row["triangles"] > 0
        assert _finite(row["flip"]) and _finite(row["flip_p95"]) and 0 < row["flip"] <= 1 and 0 <= row["flip_p95"] <= 1
        assert 0 < row["teapot_px"] < CROP[2] * CROP[3]  # the data views are the crop's, not the frame's
        a = row["angle_deg"]
        assert all(_finite(a[k]) for k in ("median", "p95", "max")), row
        assert 0 <= a["median"] <= a["p95"] <= a["max"] <= 180
    by_id = {row["method"]: row for row in rows}
    for n in TWINS:
        assert by_id[f"twin_uniform_{n}"]["triangles"] == _triangles(n)
    # Cycles' rule dices the 2-segment base (240 triangles) finer at 1 px, even in a 96 px frame
    assert by_id["cycles_adaptive_1px"]["triangles"] > _triangles(2)
    reference = data["scenes"][0]["reference"]
    assert reference == f"twin_uniform_{max(TWINS)}" and by_id[reference]["silhouette_px"] == 0
    # a bump has no silhouette of its own: it differs from the coarse-but-displaced reference
    assert by_id["analytic_first_order"]["silhouette_px"] > 0
    cost = data["shading_cost"]
    assert [c["pattern"] for c in cost] == ["WAVES"] and all(_finite(cost[0][k]) for k in ("none_s", "analytic_s", "bump_node_s"))
    assert "ETA" in r.stdout


@pytest.mark.parametrize("args", [["--quick"], ["--out", "OUT", "--scenes", "NOPE:0.01"],
                                  ["--out", "OUT", "--scenes", "WAVES"], ["--out", "OUT", "--width", "3"],
                                  ["--out", "OUT", "--pixel-sizes", "0"], ["--out", "OUT", "--bogus"],
                                  ["--out", "OUT", "--width", "96", "--height", "54", "--crop", "90", "0", "10", "10"],
                                  ["--out", "OUT", "--crop", "0", "0", "0", "10"]])
def test_trade_bad_arguments(args, tmp_path):
    args = [str(tmp_path / "o") if a == "OUT" else a for a in args]
    r = run_script("trade.py", *args)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "error" in one_line_error(r)


def _tiny(crop=CROP) -> tuple:
    """The tiny trade's flags but its methods: one scene, one timed render, the twins of TWINS."""
    return ("--quick", "--width", str(FRAME[0]), "--height", str(FRAME[1]), "--crop", *map(str, crop), "--samples",
            "1", "--reference-samples", "4", "--repeat", "1", "--resolutions", *map(str, TWINS), "--scenes",
            "WAVES:0.02", "--shading-patterns", "--bump-resolution", "4", "--cycles-base", "2")


@pytest.mark.slow
def test_trade_methods_and_camera_margin_pick_the_rows_and_the_view(tmp_path):
    """--methods measures those rows alone (the silhouette then taken from the finest analytic
    twin), --camera-margin moves the camera back and is recorded (the atlas's views)."""
    picked = ("bump_node", "analytic_exact", f"twin_uniform_{max(TWINS)}_analytic")
    # margin 2: the pot half its size about the frame's centre; the window moved with it
    crop = (44, 15, 24, 16)
    r = run_script("trade.py", *_tiny(crop), "--methods", *picked,
                   "--camera-margin", "2", "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    data = json.loads((tmp_path / "trade.json").read_text())
    assert [row["method"] for row in data["rows"]] == list(picked)  # the Bump node first, as always
    assert data["camera_margin"] == 2.0 and data["crop"] == list(crop)
    by_id = {row["method"]: row for row in data["rows"]}
    assert data["scenes"][0]["reference"] == picked[-1] and by_id[picked[-1]]["silhouette_px"] == 0
    for row in data["rows"]:
        assert 0 < row["teapot_px"] < crop[2] * crop[3] and _finite(row["flip"])


def test_trade_refuses_an_unknown_method(tmp_path):
    r = run_script("trade.py", *_tiny(), "--methods", "bump_node", "no_such_method", "--out", str(tmp_path))
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    assert "no_such_method" in one_line_error(r)


@pytest.mark.slow
def test_trade_eevee_rows_compile_times_and_flip(tmp_path):
    """--eevee: the bumps and twins again on EEVEE, each with its shader compile time beside the
    Bump node's and ꟻLIP against EEVEE's own reference; a material EEVEE could not compile (it
    draws it magenta) is said, never scored.  EEVEE renders through the CPU here: four materials
    on a 40x30 window took about 2.5 min on the 2 shared cores."""
    n = max(TWINS)
    picked = ("bump_node", "analytic_exact", f"twin_uniform_{n}", f"twin_uniform_{n}_analytic")
    r = run_script("trade.py", *_tiny(), "--eevee", "--methods", *picked, "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    data = json.loads((tmp_path / "trade.json").read_text())
    cycles = {row["method"]: row for row in data["rows"] if row["engine"] == "CYCLES"}
    eevee = {row["method"]: row for row in data["rows"] if row["engine"] == "EEVEE"}
    assert set(cycles) == set(eevee) == set(picked)
    for mid, row in eevee.items():
        assert _finite(row["render_s"]) and row["render_s"] > 0
        assert _finite(row["compile_s"]) and row["compile_s"] >= 0
        assert _finite(row["first_over_empty_s"]) and row["first_over_empty_s"] >= 0
        assert row["angle_deg"] == cycles[mid]["angle_deg"]  # the same node graph on the same mesh
        if row["magenta_px"]:
            assert row["failed"] and row["flip"] is None
        else:
            assert not row["failed"] and _finite(row["flip"]) and 0 <= row["flip"] <= 1
    # the Bump node's own ratio is 1 (None where its figure is 0: EEVEE recompiles on every render
    # of the bpy module's, so a second render may save nothing)
    assert eevee["bump_node"]["first_over_empty_vs_bump_node"] in (1.0, None)
    assert eevee["bump_node"]["compile_vs_bump_node"] in (1.0, None)
    for mid in ("bump_node", "analytic_exact"):  # the bump materials compile on EEVEE
        assert eevee[mid]["magenta_px"] == 0
    scene = data["scenes"][0]
    assert scene["eevee_flip_reference"] not in {m for m, row in eevee.items() if row["failed"]}
    assert (tmp_path / scene["eevee_flip_image"]).stat().st_size > 10_000
    md = (tmp_path / "trade.md").read_text()
    assert "| method (EEVEE) | first over empty s |" in md and "EEVEE (" in md
