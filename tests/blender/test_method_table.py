"""compare.methods, the one method table: the ids its consumers show (contracts of metrics.json
and trade.json), the comparison's order and the operator's enum read from it, and the trade's
rows planned from it."""

from __future__ import annotations

import pytest

bpy = pytest.importorskip("bpy")

from ...bench import trade  # noqa: E402
from .conftest import addon_modules  # noqa: E402

COMPARE_IDS = ("bump", "bump_exact", "displacement", "displacement_analytic", "bump_node", "twin_adaptive")
TRADE_ROWS = ("bump_node", "analytic_first_order", "analytic_exact", "analytic_first_order_patch",
              "analytic_exact_patch", "twin_uniform_2", "twin_uniform_2_analytic", "twin_uniform_3",
              "twin_uniform_3_analytic", "twin_adaptive", "cycles_adaptive_1px", "cycles_adaptive_0.5px",
              "cycles_displacement_bump_1px")


@pytest.fixture(scope="module")
def ab(addon):
    return addon_modules(addon, methods="compare.methods", scene="compare.scene")


def test_each_consumer_names_each_rung_once(ab):
    t = ab.methods
    assert len({r.key for r in t.METHODS}) == len(t.METHODS)
    for consumer in t.CONSUMERS:
        ids = [r.ids[consumer] for r in t.of(consumer)]
        assert len(set(ids)) == len(ids), consumer


def test_the_comparison_reads_its_methods_in_picture_order(ab):
    assert ab.methods.ids(ab.methods.COMPARE) == COMPARE_IDS
    assert ab.scene.METHODS == COMPARE_IDS
    assert ab.scene.OBJECT_METHODS == COMPARE_IDS[:-1]  # the adaptive twin plans Bézier patches
    assert ab.scene.LABELS["bump_exact"] == ab.methods.by_id("compare", "bump_exact").label
    prop = bpy.ops.analytic_bump.compare.get_rna_type().properties["methods"]
    items = [(i.identifier, i.name, i.description) for i in prop.enum_items]
    assert items == [(r.ids["compare"], r.label, r.description) for r in ab.methods.of("compare")]
    assert all(description for _i, _n, description in items)


def test_the_shading_cost_variants(ab):
    assert ab.methods.ids(ab.methods.SHADING) == ("none", "analytic", "bump_node")


def test_the_trade_plans_its_rows_from_the_table(addon):
    methods = trade.plan_methods({"twins": (2, 3), "pixel_sizes": (1.0, 0.5)}, addon)
    assert tuple(m.id for m in methods) == TRADE_ROWS
    by_id = {m.id: m for m in methods}
    assert by_id["twin_uniform_3_analytic"].extra == {"resolution": 3, "shading": "ANALYTIC"}
    assert by_id["twin_adaptive"].extra == {"resolution_mode": "ADAPTIVE", "pixel_size": 1.0, "shading": "ANALYTIC"}
    assert by_id["analytic_exact_patch"].extra == {"bump_model": "EXACT", "frame": "PATCH"}
    assert by_id["cycles_adaptive_0.5px"].pixel_size == 0.5
    assert by_id["cycles_displacement_bump_1px"].displacement_method == "BOTH"
    assert all(m.available for m in methods if m.id != "cycles_displacement_bump_1px")
