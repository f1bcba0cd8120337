"""The generated height node groups, evaluated inside Blender and compared with numpy.

* Shader groups are evaluated by baking (``bake.py``: Cycles CPU, EMIT) at texel shading points.
* Geometry groups are evaluated by a Geometry Nodes modifier that stores the result as a point
  attribute, read back from the evaluated mesh.
* The reference is ``core.expr.numpy_eval`` (float64) on the very graph that was emitted,
  evaluated at the float32 UVs Blender actually used (read back from the bake / the mesh).

Graphs: a hand-built "Toy" HeightGraph with every stage (q, f, pattern, fade, gradient), an
edge-case graph exercising every operator where Blender's conventions matter, and -- once
``core.height`` exists -- every pattern of ``core.patterns.LIBRARY``.
"""

from __future__ import annotations

import hashlib
import importlib
import math
import types
from dataclasses import dataclass

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from . import bake  # noqa: E402


# -- modules of the installed extension ------------------------------------------------------

@pytest.fixture(scope="module")
def ab(addon):
    def mod(name):
        return importlib.import_module(f"{addon.__name__}.{name}")

    ns = types.SimpleNamespace(
        emit=mod("nodes.emit"),
        layout=mod("nodes.layout"),
        groups=mod("nodes.groups"),
        hgroup=mod("nodes.height_group"),
        graph=mod("core.expr.graph"),
        npe=mod("core.expr.numpy_eval"),
    )
    try:
        ns.height = mod("core.height")
        ns.patterns = mod("core.patterns")
    except ImportError:
        ns.height = ns.patterns = None
    return ns


# -- a hand-built HeightGraph with the same shape as core.height's ----------------------------

@dataclass(frozen=True)
class ToySocket:
    name: str
    type: str
    default: object
    min: float
    max: float
    description: str
    components: tuple


@dataclass(frozen=True)
class ToyPattern:
    id: str
    label: str


@dataclass(frozen=True)
class ToyHeightGraph:
    pattern: ToyPattern
    height: object
    gradient: tuple
    sockets: tuple
    key: str


TOY_VALUES = {
    "Pattern Matrix Row 1": (3.0, 1.0, 0.0),
    "Pattern Matrix Row 2": (-1.0, 2.5, 0.0),
    "Pattern Offset": (0.3, -0.2, 0.0),
    "Period Min": (-0.5, 0.0, 0.0),
    "Period Max": (1.5, 2.0, 0.0),
    "Amplitude": 0.05,
    "Pole Fade": 0.8,
}


def toy_height_graph(g, label="Toy"):
    """h = A · w(v) · d̃(f(q(u, v))) with d̃ = sin X cos Y + |fract(X/π) − ½|/4 and
    w = 1 − k (v − ½)², its gradient written out by hand (f is a translation: Df = I)."""
    u, v = g.var("u"), g.var("v")
    L11, L12, L21, L22 = (g.var(n) for n in ("L11", "L12", "L21", "L22"))
    t1, t2 = g.var("t1"), g.var("t2")
    a, c, b, d = g.var("a"), g.var("c"), g.var("b"), g.var("d")
    amp, pf = g.var("amplitude"), g.var("pole_fade")
    with g.stage("q"):
        s1 = L11 * u + L12 * v + t1
        s2 = L21 * u + L22 * v + t2
    with g.stage("f"):
        x = g.wrap(s1, a, b)
        y = g.wrap(s2, c, d)
    with g.stage("pattern"):
        kx, ky = 2 * math.pi / (b - a), 2 * math.pi / (d - c)
        X, Y = (x - a) * kx, (y - c) * ky
        saw = g.fract(2.0 * (x - a) / (b - a)) - 0.5
        P = g.sin(X) * g.cos(Y) + 0.25 * g.abs_(saw)
    with g.stage("fade"):
        w = 1.0 - pf * (v - 0.5) ** 2.0
        h = amp * P * w
    with g.stage("gradient"):
        Px = g.cos(X) * g.cos(Y) * kx + 0.25 * g.sign(saw) * (2.0 / (b - a))
        Py = -(g.sin(X) * g.sin(Y)) * ky
        Pu = Px * L11 + Py * L21
        Pv = Px * L12 + Py * L22
        gu = amp * Pu * w
        gv = amp * (Pv * w + P * (-2.0 * pf * (v - 0.5)))
    S = ToySocket
    sockets = (
        S("UV", "VECTOR", (0.0, 0.0, 0.0), -1e4, 1e4, "Patch parameters (u, v)",
          ("u", "v", "")),
        S("Pattern Matrix Row 1", "VECTOR", (1.0, 0.0, 0.0), -1e3, 1e3, "First row of L",
          ("L11", "L12", "")),
        S("Pattern Matrix Row 2", "VECTOR", (0.0, 1.0, 0.0), -1e3, 1e3, "Second row of L",
          ("L21", "L22", "")),
        S("Pattern Offset", "VECTOR", (0.0, 0.0, 0.0), -1e3, 1e3, "t", ("t1", "t2", "")),
        S("Period Min", "VECTOR", (0.0, 0.0, 0.0), -1e3, 1e3, "(a, c)", ("a", "c", "")),
        S("Period Max", "VECTOR", (1.0, 1.0, 0.0), -1e3, 1e3, "(b, d)", ("b", "d", "")),
        S("Amplitude", "FLOAT", 0.01, -10.0, 10.0, "Height scale", ("amplitude",)),
        S("Pole Fade", "FLOAT", 0.0, 0.0, 1.0, "Fade strength", ("pole_fade",)),
        S("Pole Axis", "VECTOR", (0.0, 0.0, 1.0), -1.0, 1.0, "unused by the toy", ("", "", "")),
        S("Toy Unused", "FLOAT", 0.5, 0.0, 1.0, "unused by the toy", ("toy_unused",)),
    )
    key = hashlib.sha256(g.structural_key([h, gu, gv]).encode()).hexdigest()
    return ToyHeightGraph(ToyPattern("toy", label), h, (gu, gv), sockets, key)


def reference_env(hg, values, u, v):
    """numpy_eval environment: socket values spread over their component variables."""
    env = {}
    for s in hg.sockets:
        if s.name == "UV":
            for comp, arr in zip(s.components, (u, v)):
                if comp:
                    env[comp] = arr
            continue
        value = values.get(s.name, s.default)
        if s.type == "FLOAT":
            if s.components and s.components[0]:
                env[s.components[0]] = float(value)
        else:
            vec = tuple(value) + (0.0,) * (3 - len(tuple(value)))
            for comp, x in zip(s.components, vec):
                if comp:
                    env[comp] = float(x)
    return env


# Library test settings (plus a pole fade towards v = 1, so that the fade stage is exercised):
# * "exact": integer L, dyadic offset, unit B -- q and f are exact in float32 at the grid's
#   vertices;
# * "general": a sheared, anisotropic L, an offset and a B other than the unit square -- every
#   stage rounds.
# Both put the samples on all phases of each pattern (the defaults, L = 8 I, put one texel per
# dimple cell at 64 x 64).  Blender evaluates in float32: the roundings move the evaluation point
# by a few ulps (measured: at most 3.6e-7 in uv, SCRATCHES; 1.3e-7 for the others), so at a steep
# flank the height differs from float64 by |∇h| times that, whatever the emitter does.  The
# geometry comparison allows 1e-5 plus |∇h| · FLOAT32_POSITION.
LIBRARY_SETTINGS = {
    "exact": dict(matrix=(3.0, 1.0, -1.0, 2.0), offset=(0.25, 0.5), pole_fade=0.25),
    "general": dict(matrix=(2.3, 0.4, -0.3, 1.9), offset=(0.37, 0.81),
                    period_min=(-0.5, 0.25), period_max=(1.0, 1.5), pole_fade=0.3),
}
POLE_AXIS = (0.0, -1.0, 1.0)  # e = 1 - v: the parameter distance to the edge v = 1
FLOAT32_POSITION = 5e-7  # uv; see above


def height_cases(ab, which):
    """[(id, HeightGraph, {settings name: socket values}, amplitude)]: the toy, or every
    library pattern (skips until core.height exists)."""
    if which == "toy":
        hg = toy_height_graph(ab.graph)
        return [("toy", hg, {"toy": dict(TOY_VALUES)}, TOY_VALUES["Amplitude"])]
    if ab.height is None:
        pytest.skip("core.height / core.patterns not there yet")
    cases = []
    for pid, pattern in ab.patterns.LIBRARY.items():
        values = {}
        for name, kw in LIBRARY_SETTINGS.items():
            values[name] = ab.height.HeightSettings(pattern=pid, **kw).socket_values()
            values[name]["Pole Axis"] = POLE_AXIS
        amplitude = abs(values["exact"]["Amplitude"])
        cases.append((pid, ab.height.height_graph(pattern), values, amplitude))
    return cases


def smooth_mask(fn, u, v, tols, delta=1e-6):
    """Points where every channel of fn(u, v) is smooth at scale ``delta`` (second differences
    within tolerance).  float32 and float64 may take different sides of a jump that passes
    within a rounding error (~1e-7 in uv) of a point, so such points are no comparison."""
    base = fn(u, v)
    ok = np.ones(np.shape(u), bool)
    for du, dv in ((delta, 0.0), (0.0, delta)):
        plus, minus = fn(u + du, v + dv), fn(u - du, v - dv)
        for b0, p, m, tol in zip(base, plus, minus, tols):
            ok &= np.abs(p - 2.0 * b0 + m) <= tol
    return ok


def height_mask(fn, u, v, tols, delta=1e-6):
    """``smooth_mask`` for fn(u, v) = (h, dh/du, dh/dv): the gradient channels by second
    differences; h by a jump test -- |h(u+δ) - h(u-δ)| beyond what the slopes at both ends
    explain -- so that a crease of a continuous h (a kink, where float32 and float64 agree to
    slope × rounding) is still compared."""
    ok = smooth_mask(lambda uu, vv: fn(uu, vv)[1:], u, v, tols[1:], delta)
    for axis, (du, dv) in enumerate(((delta, 0.0), (0.0, delta))):
        plus, minus = fn(u + du, v + dv), fn(u - du, v - dv)
        slope = np.abs(plus[1 + axis]) + np.abs(minus[1 + axis])
        ok &= np.abs(plus[0] - minus[0]) <= 1.01 * delta * slope + tols[0]
    return ok


def _enabled(sockets, name):
    for s in sockets:
        if s.name == name and getattr(s, "enabled", True):
            return s
    raise KeyError(name)


# -- evaluation inside Blender ---------------------------------------------------------------

def uv_source(tree):
    uvn = tree.nodes.new("ShaderNodeUVMap")
    uvn.uv_map = "UVMap"
    return uvn.outputs["UV"]


def height_material_source(ab, group, values):
    """build(tree) -> socket: colour = (Height, dh/du, dh/dv) of a group node."""
    def build(tree):
        node = tree.nodes.new("ShaderNodeGroup")
        node.node_tree = group
        ab.hgroup.set_inputs(node, {k: x for k, x in values.items() if k != "UV"})
        tree.links.new(uv_source(tree), node.inputs["UV"])
        sep = tree.nodes.new("ShaderNodeSeparateXYZ")
        tree.links.new(node.outputs["Gradient"], sep.inputs["Vector"])
        comb = tree.nodes.new("ShaderNodeCombineXYZ")
        tree.links.new(node.outputs["Height"], comb.inputs["X"])
        tree.links.new(sep.outputs["X"], comb.inputs["Y"])
        tree.links.new(sep.outputs["Y"], comb.inputs["Z"])
        return comb.outputs["Vector"]
    return build


def run_geometry_nodes(obj, build, inputs=(), values=None, set_modifier_inputs=None):
    """Evaluate fields on ``obj``'s points with a temporary Geometry Nodes modifier.

    ``build(tree, group_inputs)`` returns {attribute: (field socket, 'FLOAT'|'FLOAT_VECTOR')};
    ``inputs`` are extra modifier inputs (name, socket type), filled from ``values`` through
    ``set_modifier_inputs``.  Returns {attribute: float64 array (points,) or (points, 3)}.
    """
    tree = bpy.data.node_groups.new("AB Test Evaluate", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    for name, socket_type in inputs:
        tree.interface.new_socket(name, in_out="INPUT", socket_type=socket_type)
    gin = tree.nodes.new("NodeGroupInput")
    gout = tree.nodes.new("NodeGroupOutput")
    group_inputs = {s.name: s for s in gin.outputs if s.name}
    fields = build(tree, group_inputs)
    geometry = group_inputs["Geometry"]
    for attr, (sock, data_type) in fields.items():
        store = tree.nodes.new("GeometryNodeStoreNamedAttribute")
        store.data_type = data_type
        store.domain = "POINT"
        _enabled(store.inputs, "Name").default_value = attr
        tree.links.new(geometry, _enabled(store.inputs, "Geometry"))
        tree.links.new(sock, _enabled(store.inputs, "Value"))
        geometry = _enabled(store.outputs, "Geometry")
    tree.links.new(geometry, _enabled(gout.inputs, "Geometry"))
    mod = obj.modifiers.new("AB Test Evaluate", "NODES")
    mod.node_group = tree
    if values:
        set_modifier_inputs(mod, values)
    try:
        depsgraph = bpy.context.evaluated_depsgraph_get()
        depsgraph.update()
        mesh = obj.evaluated_get(depsgraph).data
        out = {}
        for attr, (_, data_type) in fields.items():
            data = mesh.attributes[attr].data
            width = 3 if data_type == "FLOAT_VECTOR" else 1
            arr = np.empty(len(data) * width, np.float32)
            data.foreach_get("vector" if width == 3 else "value", arr)
            arr = arr.astype(np.float64)
            out[attr] = arr.reshape(-1, 3) if width == 3 else arr
        return out
    finally:
        obj.modifiers.remove(mod)
        bpy.data.node_groups.remove(tree)


def named_uv(tree):
    na = tree.nodes.new("GeometryNodeInputNamedAttribute")
    na.data_type = "FLOAT_VECTOR"
    _enabled(na.inputs, "Name").default_value = "UVMap"
    return _enabled(na.outputs, "Attribute")


def graph_fields(ab, outputs, prefix):
    """A ``run_geometry_nodes`` builder: the graph ``outputs`` at the points' UVMap (u, v), as
    float attributes ``prefix + name``, and the UV itself as 'uv'."""
    def build(tree, _):
        sep = tree.nodes.new("ShaderNodeSeparateXYZ")
        uv = named_uv(tree)
        tree.links.new(uv, sep.inputs["Vector"])
        sockets = ab.emit.emit_graph(tree, outputs, {"u": sep.outputs["X"], "v": sep.outputs["Y"]})
        fields = {f"{prefix}{k}": (s, "FLOAT") for k, s in sockets.items()}
        fields["uv"] = (uv, "FLOAT_VECTOR")
        return fields

    return build


def graph_colour(ab, outputs, names):
    """A ``bake.bake_emission`` source: up to three graph ``outputs`` (``names``, in X Y Z order)
    at the shading point's UV (``uv_source``), as one colour."""
    def source(tree):
        sep = tree.nodes.new("ShaderNodeSeparateXYZ")
        tree.links.new(uv_source(tree), sep.inputs["Vector"])
        sockets = ab.emit.emit_graph(tree, {n: outputs[n] for n in names},
                                     {"u": sep.outputs["X"], "v": sep.outputs["Y"]})
        comb = tree.nodes.new("ShaderNodeCombineXYZ")
        for axis, n in zip("XYZ", names):
            tree.links.new(sockets[n], comb.inputs[axis])
        return comb.outputs["Vector"]

    return source


# -- bake conventions ------------------------------------------------------------------------

def test_bake_conventions(clean_scene):
    """Texel shading points, negative values, coverage and the clear colour of an EMIT bake."""
    res = 32
    obj = bake.grid_object(quads=8, v_max=0.5)  # covers the lower half of the UV square only

    def source(tree):
        sep = tree.nodes.new("ShaderNodeSeparateXYZ")
        tree.links.new(uv_source(tree), sep.inputs["Vector"])
        minus = tree.nodes.new("ShaderNodeMath")
        minus.operation = "SUBTRACT"
        tree.links.new(sep.outputs["X"], minus.inputs[0])
        minus.inputs[1].default_value = 0.75
        comb = tree.nodes.new("ShaderNodeCombineXYZ")
        tree.links.new(sep.outputs["X"], comb.inputs["X"])
        tree.links.new(sep.outputs["Y"], comb.inputs["Y"])
        tree.links.new(minus.outputs["Value"], comb.inputs["Z"])
        return comb.outputs["Vector"]

    rgb, covered = bake.bake_emission(obj, source, res)
    u, v = bake.texel_uv(res)
    assert covered[: res // 2].all() and not covered[res // 2:].any()
    m = covered
    # shading points are the texel centres plus Blender's (0.001, 0.002) texel offset ...
    assert np.abs(rgb[..., 0][m] - u[m]).max() < 1e-6
    assert np.abs(rgb[..., 1][m] - v[m]).max() < 1e-6
    # ... not the plain centres (i + 0.5) / W
    assert np.abs(rgb[..., 0][m] - (u[m] - 0.001 / res)).min() > 0.5e-3 / res
    # negative values are not clamped
    assert rgb[..., 2][m].min() < -0.7
    assert np.abs(rgb[..., 2][m] - (u[m] - 0.75)).max() < 1e-6
    # texels no face covers are left alone (zero, alpha 0 in our pre-filled image)
    assert (rgb[~covered] == 0.0).all()


# -- emit ------------------------------------------------------------------------------------

def test_emit_constants_are_defaults_and_labels_read(ab, clean_scene):
    g = ab.graph
    u, v = g.var("u"), g.var("v")
    out = g.sin(2 * math.pi * u) * 0.5 + v
    tree = bpy.data.node_groups.new("AB Test Emit", "ShaderNodeTree")
    gin = tree.nodes.new("NodeGroupInput")
    tree.interface.new_socket("u", in_out="INPUT", socket_type="NodeSocketFloat")
    tree.interface.new_socket("v", in_out="INPUT", socket_type="NodeSocketFloat")
    sockets = ab.emit.emit_graph(tree, {"out": out}, {"u": gin.outputs["u"], "v": gin.outputs["v"]})
    maths = [n for n in tree.nodes if n.bl_idname == "ShaderNodeMath"]
    assert len(maths) == 4 and len(tree.nodes) == 5  # no Value nodes for constants
    assert sorted(n.label for n in maths) == sorted(["2π × u", "sin …", "… × 0.5", "… + v"])
    # constants live in the inputs' default values
    assert all(not n.use_clamp for n in maths)
    first = next(n for n in maths if n.label == "2π × u")
    assert first.operation == "MULTIPLY"
    assert math.isclose(first.inputs[0].default_value, 2 * math.pi, rel_tol=1e-7)
    assert sockets["out"].node.label == "… + v"
    with pytest.raises(KeyError, match="'w'"):
        ab.emit.emit_graph(tree, {"x": g.var("w") + 1.0}, {})


def ops_graph(g):
    """Every operator, on x, y = 4u − 2, 4v − 2, including the edge cases that matter."""
    u, v = g.var("u"), g.var("v")
    x, y = 4.0 * u - 2.0, 4.0 * v - 2.0
    return {
        "add": x + y, "sub": x - y, "mul": x * y,
        "div": x / y,  # y = 0 exactly on the middle row of vertices: Blender gives 0
        "pow_half": g.power(x, 0.5),  # negative base, non-integer exponent: 0
        "pow_cube": g.power(x, 3.0),  # negative base, integer exponent: x³
        "pow_neg": g.power(x + 2.5, -1.5),
        "min": g.minimum(x, y), "max": g.maximum(x, y),
        "lt": g.less_than(x, y),  # equal on the diagonal: 0
        "neg": -x, "sin": g.sin(3.0 * x), "cos": g.cos(3.0 * x), "exp": g.exp(x),
        "sqrt": g.sqrt(x),  # negative: 0
        "abs": g.abs_(x),
        "floor": g.floor(1.5 * x),
        "fract": g.fract(1.5 * x),  # x − floor(x), for x < 0 too
        "sign": g.sign(x),  # sign(0) = 0
    }


def test_every_operation_has_a_math_operation_or_an_emitter(ab):
    """Each record's Math operation is one Blender has (the others have an emitter of their
    own), and ``ops_graph`` -- the conventions checked in geometry nodes and Cycles below --
    uses every operation that becomes a Math node."""
    ops = importlib.import_module(ab.graph.__name__.rsplit(".", 1)[0] + ".ops").OPS
    items = {i.identifier for i in bpy.types.ShaderNodeMath.bl_rna.properties["operation"].enum_items}
    for name, op in ops.items():
        assert op.math in items if op.math is not None else name in ab.emit.NODE_EMITTERS, name
    used = {n.op for n in ab.graph.topological(list(ops_graph(ab.graph).values()))}
    assert {name for name, op in ops.items() if op.math is not None} <= used


def test_math_conventions_geometry_nodes(ab, clean_scene):
    """Blender's Math node (geometry nodes) agrees with numpy_eval on every op, exactly at the
    edge cases (the grid's vertices hit x = 0, y = 0, x = y and integers exactly)."""
    outputs = ops_graph(ab.graph)
    obj = bake.grid_object(quads=64)
    got = run_geometry_nodes(obj, graph_fields(ab, outputs, "op_"))
    u, v = got["uv"][:, 0], got["uv"][:, 1]
    ref = dict(zip(outputs, ab.npe.evaluate(list(outputs.values()), {"u": u, "v": v})))
    x, y = 4 * u - 2, 4 * v - 2
    assert (x == 0).any() and (y == 0).any() and (x == y).any() and (x < 0).any()
    for name, r in ref.items():
        b = got[f"op_{name}"]
        err = np.abs(b - r) / np.maximum(1.0, np.abs(r))
        k = err.argmax()
        assert err.max() <= 2e-6, (name, err.max(), u[k], v[k], b[k], r[k])
    assert (got["op_div"][y == 0] == 0).all()
    assert (got["op_sqrt"][x < 0] == 0).all() and (got["op_pow_half"][x < 0] == 0).all()
    assert (got["op_sign"][x == 0] == 0).all()


def test_math_conventions_cycles(ab, clean_scene):
    """The same on Cycles (SVM), evaluated by baking at texel points."""
    outputs = ops_graph(ab.graph)
    names = list(outputs)
    obj = bake.grid_object(quads=4)
    res = 32
    uvb, covered = bake.bake_emission(obj, uv_source, res)
    assert covered.all()
    u, v = uvb[..., 0], uvb[..., 1]
    for k in range(0, len(names), 3):
        chunk = names[k:k + 3]
        rgb, _ = bake.bake_emission(obj, graph_colour(ab, outputs, chunk), res)

        def fn(uu, vv, chunk=chunk):
            return ab.npe.evaluate([outputs[n] for n in chunk], {"u": uu, "v": vv})

        ref = fn(u, v)
        tols = [1e-5 * max(1.0, np.abs(r).max()) for r in ref]
        ok = smooth_mask(fn, u, v, tols)
        assert ok.mean() > 0.95
        for ch, (n, r) in enumerate(zip(chunk, ref)):
            err = np.abs(rgb[..., ch] - r) / np.maximum(1.0, np.abs(r))
            assert err[ok].max() <= 1e-5, (n, err[ok].max())
    x = 4 * u - 2
    assert (x < 0).any()


# -- height groups vs numpy ------------------------------------------------------------------

@pytest.mark.parametrize("which", ["toy", "library"])
def test_shader_group_matches_numpy(ab, clean_scene, which):
    """Bake (Height, dh/du, dh/dv) of the shader group; compare at the baked UVs with numpy:
    Height within 1e-4 of the amplitude, each gradient component within 1e-4 of max |∇h|."""
    res = 64
    obj = bake.grid_object(quads=8)
    uvb, covered = bake.bake_emission(obj, uv_source, res)
    u, v = uvb[..., 0][covered], uvb[..., 1][covered]
    for case_id, hg, settings, amplitude in height_cases(ab, which):
        group = ab.hgroup.height_group(hg, "SHADER")
        for setting, values in settings.items():
            rgb, cov = bake.bake_emission(obj, height_material_source(ab, group, values), res)
            assert (cov == covered).all()
            got = rgb[covered]

            def fn(uu, vv, hg=hg, values=values):
                return ab.npe.evaluate([hg.height, *hg.gradient], reference_env(hg, values, uu, vv))

            ref = fn(u, v)
            assert np.ptp(ref[0]) > 0.1 * amplitude, (case_id, setting, "samples miss the pattern")
            gmax = np.hypot(ref[1], ref[2]).max()
            tols = [1e-4 * amplitude, 1e-4 * gmax, 1e-4 * gmax]
            ok = height_mask(fn, u, v, tols)
            assert ok.mean() > 0.95, (case_id, setting, ok.mean())
            for ch, (label, tol) in enumerate(zip(("Height", "dh/du", "dh/dv"), tols)):
                err = np.abs(got[:, ch] - ref[ch])[ok]
                assert err.max() <= tol, (case_id, setting, label, err.max(), tol)
        # evaluating it did not make the group look edited
        assert ab.hgroup.height_group(hg, "SHADER") == group


@pytest.mark.parametrize("which", ["toy", "library"])
def test_geometry_group_matches_numpy(ab, clean_scene, which):
    """A GN modifier evaluates the geometry group at the vertices (UV from a Named Attribute,
    parameters pushed with set_modifier_inputs) and stores Height; amplitude 1, within 1e-5
    plus the float32 position allowance |∇h| · FLOAT32_POSITION (see LIBRARY_SETTINGS)."""
    obj = bake.grid_object(quads=64)
    socket_types = {"VECTOR": "NodeSocketVector", "FLOAT": "NodeSocketFloat"}
    for case_id, hg, settings, _ in height_cases(ab, which):
        group = ab.hgroup.height_group(hg, "GEOMETRY")
        assert group.name == ab.hgroup.group_name(hg, "GEOMETRY")
        assert group.name.endswith(" (Geometry)")
        assert [i.name for i in group.interface.items_tree if i.in_out == "OUTPUT"] == ["Height"]
        params = [s for s in hg.sockets if s.name != "UV"]

        def build(tree, group_inputs, group=group, params=params):
            node = tree.nodes.new("GeometryNodeGroup")
            node.node_tree = group
            uv = named_uv(tree)
            tree.links.new(uv, node.inputs["UV"])
            for s in params:
                tree.links.new(group_inputs[s.name], node.inputs[s.name])
            return {"height": (node.outputs["Height"], "FLOAT"), "uv": (uv, "FLOAT_VECTOR")}

        for setting, values in settings.items():
            values = dict(values, Amplitude=1.0)
            got = run_geometry_nodes(
                obj, build, inputs=[(s.name, socket_types[s.type]) for s in params],
                values={k: x for k, x in values.items() if k != "UV"},
                set_modifier_inputs=ab.hgroup.set_modifier_inputs,
            )
            u, v = got["uv"][:, 0], got["uv"][:, 1]
            assert np.allclose(u, np.tile(np.linspace(0, 1, 65), 65), atol=1e-7)

            def fn(uu, vv, hg=hg, values=values):
                return ab.npe.evaluate([hg.height, *hg.gradient], reference_env(hg, values, uu, vv))

            ref, gu, gv = fn(u, v)
            assert np.ptp(ref) > 0.1, (case_id, setting, "the samples miss the pattern")
            ok = height_mask(fn, u, v, [1e-5, np.inf, np.inf])
            assert ok.mean() > 0.95, (case_id, setting, ok.mean())
            allowance = FLOAT32_POSITION * np.hypot(gu, gv)
            excess = (np.abs(got["height"] - ref) - 1e-5 - allowance)[ok]
            assert excess.max() <= 0.0, (case_id, setting, excess.max())
        assert ab.hgroup.height_group(hg, "GEOMETRY") == group


# -- reuse -----------------------------------------------------------------------------------

def _group_names():
    return sorted(g.name for g in bpy.data.node_groups)


def test_reuse_and_edits(ab, clean_scene, monkeypatch):
    hg = toy_height_graph(ab.graph)
    make = ab.hgroup.height_group
    first = make(hg, "SHADER")
    assert first.name == "AB Height · Toy"
    assert make(hg, "SHADER") == first
    geo = make(hg, "GEOMETRY")
    assert geo.name == "AB Height · Toy (Geometry)" and make(hg, "GEOMETRY") == geo
    assert _group_names() == ["AB Height · Toy", "AB Height · Toy (Geometry)"]

    # cosmetic changes are not edits
    node = next(n for n in first.nodes if n.bl_idname == "ShaderNodeMath")
    node.location = (node.location[0] + 500.0, node.location[1])
    node.label = "moved"
    node.select = True
    assert make(hg, "SHADER") == first

    # changing a constant is an edit: a new group, the edited one untouched
    const_node = next(n for n in first.nodes
                      if n.bl_idname == "ShaderNodeMath" and "0.25" in n.label)
    const_input = next(s for s in const_node.inputs if s.enabled and not s.is_linked)
    const_input.default_value = 0.75
    n_first = len(first.nodes)
    second = make(hg, "SHADER")
    assert second != first and second.name == "AB Height · Toy.001"
    assert make(hg, "SHADER") == second  # and asking again does not make a third
    assert const_input.default_value == 0.75 and len(first.nodes) == n_first

    # deleting a node is an edit too
    second.nodes.remove(next(n for n in second.nodes if n.bl_idname == "ShaderNodeMath"))
    third = make(hg, "SHADER")
    assert third not in (first, second) and len(second.nodes) == n_first - 1
    assert make(hg, "SHADER") == third

    # an interface default is part of the content
    item = next(i for i in third.interface.items_tree
                if i.item_type == "SOCKET" and i.name == "Amplitude")
    item.default_value = 0.5
    fourth = make(hg, "SHADER")
    assert fourth != third and item.default_value == 0.5

    # a new emitter version never reuses groups of the old one
    monkeypatch.setattr(ab.groups, "EMITTER_VERSION", ab.groups.EMITTER_VERSION + 1)
    fifth = make(hg, "SHADER")
    assert fifth not in (first, second, third, fourth)
    assert make(hg, "SHADER") == fifth


def test_reuse_survives_save_and_reload(ab, clean_scene, tmp_path):
    hg = toy_height_graph(ab.graph)
    group = ab.hgroup.height_group(hg, "SHADER")
    mat = bake.new_material("AB Test Holder")  # a user, so the group is saved
    mat.node_tree.nodes.new("ShaderNodeGroup").node_tree = group
    path = str(tmp_path / "reuse.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    before = _group_names()
    assert before == ["AB Height · Toy"]
    assert ab.hgroup.height_group(hg, "SHADER").name == "AB Height · Toy"
    assert _group_names() == before


# -- layout ----------------------------------------------------------------------------------

def _absolute(node):
    if hasattr(node, "location_absolute"):
        return tuple(node.location_absolute)
    x, y = node.location
    p = node.parent
    while p is not None:
        x, y = x + p.location[0], y + p.location[1]
        p = p.parent
    return x, y


def _rect(ab, node):
    x, y = _absolute(node)
    w, h = ab.layout.estimated_size(node)
    return x, y - h, x + w, y  # left, bottom, right, top (node location is its top-left)


def _overlap(r, s):
    return r[0] < s[2] and s[0] < r[2] and r[1] < s[3] and s[1] < r[3]


def test_layout_frames_and_no_overlap(ab, clean_scene):
    hg = toy_height_graph(ab.graph)
    group = ab.hgroup.height_group(hg, "SHADER")
    frames = {n.label: n for n in group.nodes if n.bl_idname == "NodeFrame"}
    assert set(frames) == {"q: L·uv + t", "f: wrap into B", "d̃: pattern", "fade",
                           "gradient ∇(d∘f∘q)"}
    nodes = [n for n in group.nodes if n.bl_idname != "NodeFrame"]
    maths = [n for n in nodes if n.bl_idname == "ShaderNodeMath"]
    assert maths and all(n.parent is not None and n.parent.bl_idname == "NodeFrame" for n in maths)

    # one Math node per operation of the graph, nothing else but the I/O scaffolding
    ops = [n for n in ab.graph.topological([hg.height, *hg.gradient])
           if n.op not in ("const", "var")]
    assert len(maths) == len(ops)
    assert {n.bl_idname for n in nodes} == {"ShaderNodeMath", "NodeGroupInput", "NodeGroupOutput",
                                            "ShaderNodeSeparateXYZ", "ShaderNodeCombineXYZ"}

    rects = {n.name: _rect(ab, n) for n in nodes}
    names = sorted(rects, key=lambda k: rects[k][0])
    for i, a in enumerate(names):  # sweep over x: O(n · column) instead of all pairs
        for b in names[i + 1:]:
            if rects[b][0] >= rects[a][2]:
                break
            assert not _overlap(rects[a], rects[b]), (a, b)
    for link in group.links:  # data flows left to right
        a, b = link.from_node.name, link.to_node.name
        assert rects[a][2] <= rects[b][0], (a, b)

    pad = ab.layout.FRAME_PAD
    boxes = {}
    for label, frame in frames.items():
        kids = [rects[n.name] for n in nodes if n.parent == frame]
        boxes[label] = (min(r[0] for r in kids) - pad, min(r[1] for r in kids) - pad,
                        max(r[2] for r in kids) + pad, max(r[3] for r in kids) + pad)
    for label, box in boxes.items():
        for other, box2 in boxes.items():
            assert other == label or not _overlap(box, box2), (label, other)
        for n in nodes:
            if n.parent is None or n.parent.label != label:
                assert not _overlap(box, rects[n.name]), (label, n.name)


def test_set_inputs_by_name(ab, clean_scene):
    hg = toy_height_graph(ab.graph)
    group = ab.hgroup.height_group(hg, "SHADER")
    mat = bake.new_material("AB Test Inputs")
    node = mat.node_tree.nodes.new("ShaderNodeGroup")
    node.node_tree = group
    ab.hgroup.set_inputs(node, {"Amplitude": 2, "Period Max": (3.0, 4.0)})
    assert node.inputs["Amplitude"].default_value == 2.0
    assert tuple(node.inputs["Period Max"].default_value) == (3.0, 4.0, 0.0)
    with pytest.raises(KeyError, match="Nope"):
        ab.hgroup.set_inputs(node, {"Nope": 1.0})
    ab.hgroup.set_inputs(node, {"Nope": 1.0}, strict=False)
    # interface: defaults, limits, descriptions from the sockets
    items = {i.name: i for i in group.interface.items_tree
             if i.item_type == "SOCKET" and i.in_out == "INPUT"}
    assert list(items) == [s.name for s in hg.sockets]
    row1 = items["Pattern Matrix Row 1"]
    assert tuple(row1.default_value) == (1.0, 0.0, 0.0) and row1.description == "First row of L"
    assert items["Pole Fade"].max_value == 1.0


# -- Blender's hash, function groups, sizes, the no-fade variant ---------------------------------

def _hash_outputs(g):
    """hash3 of exact float32 inputs: the raw UV (any bits), and integer lattice corners."""
    u, v = g.var("u"), g.var("v")
    return {"raw": g.hash3(u, v, 7.0),
            "lattice": g.hash3(g.floor(u * 64.0), g.floor(v * 64.0), 289.0 * 5.0),
            "negative": g.hash3(g.floor(u * 8.0) - 4.0, v, -3.0)}


def test_white_noise_hash_matches_numpy_exactly(ab, clean_scene):
    """The White Noise node (hash3) gives bit for bit the float32 value numpy's lookup3 gives,
    in Cycles (bake) and in Geometry Nodes, for raw float bits and for lattice integers."""
    outputs = _hash_outputs(ab.graph)
    names = list(outputs)
    res = 64
    obj = bake.grid_object(quads=4)
    uvb, covered = bake.bake_emission(obj, uv_source, res)
    rgb, _ = bake.bake_emission(obj, graph_colour(ab, outputs, names), res)
    u, v = uvb[..., 0][covered], uvb[..., 1][covered]
    ref = ab.npe.evaluate([outputs[n] for n in names], {"u": u, "v": v})
    for ch, (name, r) in enumerate(zip(names, ref)):
        got = rgb[..., ch][covered]
        # the lattice cases: floor(64 u) may round differently only within an ulp of a cell edge
        far = np.abs(u * 64.0 - np.round(u * 64.0)) > 1e-4
        mask = far if name != "raw" else np.ones_like(far)
        assert (got[mask] == r[mask]).all(), (name, np.abs(got - r)[mask].max())
        assert len(np.unique(got)) > 0.5 * (len(np.unique(np.floor(u * 64))) if name == "lattice" else 16)

    grid = bake.grid_object("AB Hash Grid", quads=48)
    got = run_geometry_nodes(grid, graph_fields(ab, outputs, "h_"))
    gu, gv = got["uv"][:, 0], got["uv"][:, 1]
    ref = dict(zip(names, ab.npe.evaluate([outputs[n] for n in names], {"u": gu, "v": gv})))
    for name in names:
        assert (got[f"h_{name}"] == ref[name]).all(), name


def _built_nodes(tree, seen=None):
    """Nodes of ``tree`` and of every group it uses, each tree counted once (frames left out)."""
    seen = set() if seen is None else seen
    if tree.name in seen:
        return 0
    seen.add(tree.name)
    count = 0
    for node in tree.nodes:
        if node.bl_idname == "NodeFrame":
            continue
        count += 1
        if getattr(node, "node_tree", None) is not None:
            count += _built_nodes(node.node_tree, seen)
    return count


ROUGH_NODE_LIMIT = 300  # Rough's shader group with its octave group: six octaves fit only as one shared group


def test_rough_groups_are_small_and_share_one_octave_group(ab, clean_scene):
    """Rough's shader group, counted with the octave group it uses (built once, instanced per
    octave): within ROUGH_NODE_LIMIT nodes (node counts are deterministic; measured: 257 without
    the fade stage, 296 with it); its geometry group uses its own, value-only octave group."""
    faded = ab.hgroup.height_group(ab.height.height_graph("ROUGH", fade=True), "SHADER")
    assert _built_nodes(faded) <= ROUGH_NODE_LIMIT, _built_nodes(faded)
    hg = ab.height.height_graph("ROUGH", fade=False)
    shader = ab.hgroup.height_group(hg, "SHADER")
    assert _built_nodes(shader) <= ROUGH_NODE_LIMIT - 40, _built_nodes(shader)
    calls = [n for n in shader.nodes if n.bl_idname == "ShaderNodeGroup"]
    assert len(calls) == ab.patterns.MAX_OCTAVES and len({n.node_tree.name for n in calls}) == 1
    octave = calls[0].node_tree
    assert octave.name == "AB Function · Rough Octave"
    assert sum(n.bl_idname == "ShaderNodeTexWhiteNoise" for n in octave.nodes) == 4
    assert [i.name for i in octave.interface.items_tree if i.in_out == "OUTPUT"] == \
        ["Noise", "dNoise/dX", "dNoise/dY"]
    geo = ab.hgroup.height_group(hg, "GEOMETRY")
    inner = {n.node_tree.name for n in geo.nodes if n.bl_idname == "GeometryNodeGroup"}
    assert inner == {"AB Function · Rough Octave (Geometry)"}
    geo_octave = bpy.data.node_groups["AB Function · Rough Octave (Geometry)"]
    assert [i.name for i in geo_octave.interface.items_tree if i.in_out == "OUTPUT"] == ["Noise"]
    # asked again: the same groups, nothing new
    before = _group_names()
    assert ab.hgroup.height_group(hg, "SHADER") == shader and _group_names() == before


def test_an_edited_function_group_is_not_reused(ab, clean_scene):
    hg = ab.height.height_graph("ROUGH", fade=False)
    first = ab.hgroup.height_group(hg, "SHADER")
    octave = next(n for n in first.nodes if n.bl_idname == "ShaderNodeGroup").node_tree
    node = next(n for n in octave.nodes if n.bl_idname == "ShaderNodeMath"
                and any(not s.is_linked and s.enabled for s in n.inputs))
    sock = next(s for s in node.inputs if not s.is_linked and s.enabled)
    sock.default_value += 1.0
    second = ab.hgroup.height_group(hg, "SHADER")
    assert second != first
    octave2 = next(n for n in second.nodes if n.bl_idname == "ShaderNodeGroup").node_tree
    assert octave2 != octave  # a fresh octave group; the edited one keeps the user's edit
    assert ab.hgroup.height_group(hg, "SHADER") == second


def test_the_pole_fade_picks_the_group_variant(ab, clean_scene):
    """A fade of 0 gets the group without fade nodes; turning the fade on switches to the
    variant with them (same sockets, values kept), and back."""
    assert bpy.ops.mesh.primitive_bezier_teapot_add(resolution=2) == {"FINISHED"}
    ob = bpy.context.active_object
    assert bpy.ops.analytic_bump.add_bump_material(pattern="WAVES", amplitude=0.02, pole_fade=0.0) == {"FINISHED"}
    mat = ob.data.materials[0]

    def group():
        return mat.node_tree.nodes["AB Height"].node_tree

    def frames(tree):
        return {n.name for n in tree.nodes if n.bl_idname == "NodeFrame"}

    lean = group()
    assert lean.name == "AB Height · Waves" and "AB Frame fade" not in frames(lean)
    ob.analytic_bump.pole_fade = 0.1
    faded = group()
    assert faded.name == "AB Height · Waves · Pole Fade" and "AB Frame fade" in frames(faded)
    node = mat.node_tree.nodes["AB Height"]
    assert node.inputs["Pole Fade"].default_value == pytest.approx(0.1)
    assert node.inputs["Amplitude"].default_value == pytest.approx(0.02)
    assert node.inputs["Pole Axis"].is_linked and node.inputs["UV"].is_linked
    ob.analytic_bump.pole_fade = 0.0
    assert group() == lean
    n_lean = sum(1 for n in lean.nodes if n.bl_idname == "ShaderNodeMath")
    n_faded = sum(1 for n in faded.nodes if n.bl_idname == "ShaderNodeMath")
    assert n_lean <= n_faded - 15  # measured: 16 fade nodes and 6 of its gradient dropped
