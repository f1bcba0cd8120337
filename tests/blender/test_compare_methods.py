"""The comparison's methods: choosing them, and the exact models' place in the ordering."""

from __future__ import annotations

import pytest

bpy = pytest.importorskip("bpy")

from .conftest import addon_modules  # noqa: E402


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, height="core.height", run="compare.run", scene="compare.scene")


@pytest.fixture(scope="module")
def subset(addon, ab, tmp_path_factory):
    """Three of the five methods, small: Waves at amplitude 0.02 (smooth, curved everywhere)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    out = str(tmp_path_factory.mktemp("compare_methods"))
    hs = ab.height.HeightSettings(pattern="WAVES", amplitude=0.02)
    metrics = ab.run.run(ab.run.Options(out_dir=out, settings=hs, resolution=16, twin_resolution=16, width=480,
                                        height=160, samples=1, methods=("displacement_analytic", "bump", "bump_exact")),
                         progress=lambda f, m: None)
    return metrics


def test_only_the_chosen_methods_in_picture_order(subset):
    assert list(subset["methods"]) == ["bump", "bump_exact", "displacement_analytic"]
    for entry in subset["methods"].values():
        assert entry["pixels"] > 500 and entry["nan_pixels"] == 0
    assert set(subset["fold"]) >= {"folded", "grazing", "total"}


def test_exact_models_beat_their_first_order_counterparts(subset):
    """The exact bump keeps the dropped term; the analytic twin at 16 segments is still exact."""
    m = {k: v["angle_deg"] for k, v in subset["methods"].items()}
    # by far, not by a difference of viewpoint between two teapots: measured p95 0.46 against 2.16
    assert m["bump_exact"]["p95"] < 0.5 * m["bump"]["p95"], m
    # measured (Blender 5.2.4): analytic twin p95 0.0001 deg (its PATCH frame: exact at 16 segments)
    assert m["displacement_analytic"]["p95"] < 0.1, m


def test_unknown_or_no_method_is_refused_with_the_list(ab):
    with pytest.raises(ValueError, match="unknown comparison method.*bump_exact"):
        ab.scene.check_methods("bump,nope")
    with pytest.raises(ValueError, match="no comparison methods"):
        ab.scene.check_methods("")
    assert ab.scene.check_methods("bump_node, bump") == ("bump", "bump_node")
