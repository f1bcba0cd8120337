"""The add-on's import graph: no circle, and no arrow running back up its floors.

Read from the source with ``ast`` (nothing is imported), every ``import`` counted, a function's
own included: an import moved into a function to dodge a circle is still a circle."""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]

# The floors, lowest first: a module imports from its own package or from a floor below only.
FLOORS = (
    ("core",),  # bpy-free mathematics
    ("nodes", "mesh", "studio", "selection", "icons"),  # node emitters, mesh builders, scene tools
    ("bump",),  # the materials, the twin, their settings kept in step
    ("compare", "ui"),  # the comparison scene; panels and modal jobs
    ("operators",),
    ("registration",),
    ("",),  # the add-on's __init__
)
FLOOR_OF = {package: i for i, floor in enumerate(FLOORS) for package in floor}
OUTSIDE = {"tests", "scripts", "tools", "bench", "farm", "docs", "presets"}


def modules(root: pathlib.Path = ROOT) -> dict[str, pathlib.Path]:
    """{dotted name relative to the add-on ('' for its __init__): file} of the shipped modules."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[0] in OUTSIDE or parts[0].startswith("."):
            continue
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph(mods: dict[str, pathlib.Path]) -> dict[str, set[str]]:
    """{module: the add-on modules it imports (relative imports, at any depth of its code)}."""
    graph = {name: set() for name in mods}
    for name, path in mods.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        package = [p for p in package if p]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom) or not node.level:
                continue
            base = package[:len(package) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{target}.{alias.name}".strip(".")
                found = sub if sub in mods else target  # a submodule, else a name from the package
                if found in mods and found != name:
                    graph[name].add(found)
    return graph


def cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` as [a, b, ..., a], or None."""
    state = {}  # 1: on the path being walked, 2: done
    path = []

    def walk(v):
        state[v] = 1
        path.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                return path[path.index(w):] + [w]
            if w not in state:
                found = walk(w)
                if found:
                    return found
        state[v] = 2
        path.pop()
        return None

    for v in sorted(graph):
        if v not in state:
            found = walk(v)
            if found:
                return found
    return None


def _floor(module: str) -> int:
    return FLOOR_OF[module.split(".")[0]]


def test_every_package_has_a_floor():
    assert {name.split(".")[0] for name in modules()} <= set(FLOOR_OF)


def test_no_import_circle():
    found = cycle(import_graph(modules()))
    assert found is None, "import circle: " + " -> ".join(found)


def test_no_arrow_runs_back_up():
    upward = sorted(f"{a} -> {b}" for a, targets in import_graph(modules()).items() for b in targets
                    if a.split(".")[0] != b.split(".")[0] and _floor(b) >= _floor(a))
    assert not upward, "imports from the same floor or above: " + ", ".join(upward)


def test_the_checks_see_a_circle_and_an_upward_arrow(tmp_path):
    """The walk itself: a function's import closing a circle, and core importing bump."""
    (tmp_path / "core").mkdir()
    (tmp_path / "bump").mkdir()
    (tmp_path / "core" / "__init__.py").write_text("")
    (tmp_path / "bump" / "__init__.py").write_text("")
    (tmp_path / "bump" / "a.py").write_text("from . import b\n")
    (tmp_path / "bump" / "b.py").write_text("def f():\n    from . import a\n")
    (tmp_path / "core" / "c.py").write_text("from ..bump import a\n")
    graph = import_graph(modules(tmp_path))
    assert cycle(graph) in (["bump.a", "bump.b", "bump.a"], ["bump.b", "bump.a", "bump.b"])
    assert graph["core.c"] == {"bump.a"} and _floor("bump.a") > _floor("core.c")
