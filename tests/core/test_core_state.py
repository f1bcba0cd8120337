"""The core's module state: its caches are bounded, graph nodes nobody holds are freed, and
importing it builds no graph (the height graph's inputs are made in their stage at the first
graph, not at import)."""

from __future__ import annotations

import gc
import subprocess
import sys

from analytic_bump.core import height, patterns
from analytic_bump.core.expr import graph as g
from analytic_bump.core.byte_cache import EntryCache

from ..conftest import REPO

# A fresh interpreter: the repository imported as the package, every core module imported.
_FRESH = f"""
import importlib, pkgutil, sys
sys.path.insert(0, {str(REPO.parent)!r})
spec = importlib.util.spec_from_file_location("analytic_bump", {str(REPO / "__init__.py")!r},
                                              submodule_search_locations=[{str(REPO)!r}])
module = importlib.util.module_from_spec(spec)
sys.modules["analytic_bump"] = module
spec.loader.exec_module(module)
import analytic_bump.core as core
for info in pkgutil.walk_packages(core.__path__, "analytic_bump.core."):
    importlib.import_module(info.name)
from analytic_bump.core import height, patterns
from analytic_bump.core.expr import graph as g
"""


def _fresh(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", _FRESH + code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_importing_the_core_builds_no_graph_node():
    out = _fresh("print(sorted(k[1] for k in g.Node._table if k[0] == 'var'))")
    assert out == "[]", f"variables made at import: {out}"


def test_the_inputs_are_in_their_stage_whichever_graph_comes_first():
    # d̃ alone first: it reads a0 .. b1, which must still be emitted in the Input frame
    out = _fresh("height.pattern_node(patterns.LIBRARY['SCALES']); height.height_graph('WAVES')\n"
                 "print(sorted({g.var(n).stage for n in height.INPUT_NAMES}))")
    assert out == "['input']"


def test_entry_cache_keeps_the_most_recently_used():
    cache = EntryCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1  # now the newest
    cache.put("c", 3)
    assert len(cache) == 2 and cache.get("b") is None and cache.get("a") == 1 and cache.get("c") == 3


def test_graph_caches_are_bounded():
    bound = height.GRAPH_CACHE_ENTRIES
    assert height.PATTERN_CACHE_ENTRIES <= bound
    made = [patterns.expression_pattern(f"x + {i + 1}*y*y") for i in range(bound + 1)]
    first = height.height_graph(made[0])
    for pattern in made[1:]:
        height.height_graph(pattern)
        height.pattern_node(pattern)
    assert len(height._CACHE) == bound
    assert height.pattern_node.cache_info().currsize == height.PATTERN_CACHE_ENTRIES
    again = height.height_graph(made[0])  # dropped, built again: the same graph
    assert again is not first and again.key == first.key and again.height is first.height


def _live_nodes() -> int:
    return sum(ref() is not None for ref in list(g.Node._table.values()))


def test_graph_nodes_nobody_holds_are_freed():
    gc.collect()
    start = _live_nodes()
    x, y = g.var("x"), g.var("y")
    kept = g.sin(x * 3.25) + y
    for i in range(3000):  # distinct graphs of about ten nodes each, dropped at once
        g.sqrt(g.sin(x * (i + 0.5)) * g.cos(y - i) + (x + i * y) / (y + 2.0 * i + 1.0))
    gc.collect()
    # what is left: x, y, kept's five nodes, of about 30,000 made; the entries of freed nodes
    # are swept as the table doubles, so it stays within about twice the live nodes
    assert _live_nodes() <= start + 10
    assert len(g.Node._table) <= 2 * (max(g.TABLE_SWEEP_FLOOR, start) + 10)
    again = g.sin(x * 3.25) + y  # a node still held is found, not made twice
    assert again is kept and again.args[0] is kept.args[0]


def test_a_graph_has_one_key_whichever_graphs_were_made_before_it():
    # the content hash of a pattern's graph names its generated node groups: it must not change
    # when the graph is made again after its nodes were freed, nor with what was built before
    show = "print(height.height_graph('DIMPLES').key)"
    alone = _fresh(show)
    after_others = _fresh("for p in reversed(list(patterns.LIBRARY)): height.height_graph(p)\n" + show)
    rebuilt = _fresh("import gc\n" + show + "\nheight._CACHE.clear(); height.pattern_node.cache_clear()\n"
                     "height._pattern_gradient.cache_clear(); gc.collect()\n" + show)
    assert after_others == alone
    assert rebuilt.split() == [alone, alone]
