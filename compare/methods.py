# SPDX-License-Identifier: GPL-3.0-or-later
"""Every method ("rung") the comparison and the benchmarks render, each written once: a stable
key, its label and description, its family, the engine that renders it, what builds it (the
operator options, read by every consumer) and the id each consumer shows for it.

Consumers and their ids, which are contracts of their outputs:

* ``compare``: the comparison (``compare.scene``, ``analytic_bump.compare``'s Methods enum,
  ``metrics.json``'s ``methods``), in this table's order: the pictures' left to right.
* ``trade``: the trade benchmark (``trade.json``'s ``method``).  Its ids may hold the rung's
  parameters: ``{resolution}`` (segments of a uniform twin) and ``{pixel_size:g}`` (a dicing
  rate), filled by ``Rung.id_for``.
* ``shading``: the shading-cost variants (no bump, analytic bump, Bump node).

A new rung -- an existing one rendered by EEVEE, say -- is one more ``Rung`` with its own key,
``engine='EEVEE'`` and its ids.  Plain data: no bpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

# Families: how a rung is built, what its consumers dispatch on.
PLAIN = "plain"  # the teapot with no bump (porcelain)
BUMP = "bump"  # a bump material on the teapot (``bump`` options: add_bump_material's)
TWIN = "twin"  # a displaced twin (``twin`` options: add_displaced_twin's)
CYCLES = "cycles"  # Cycles' own displacement of the same height, diced at render time
FAMILIES = (PLAIN, BUMP, TWIN, CYCLES)

# The material a bump rung uses (bump.material's kinds): the analytic bump or Blender's Bump node.
ANALYTIC = "ANALYTIC"
BUMP_NODE = "BUMP_NODE"

COMPARE, TRADE, SHADING = "compare", "trade", "shading"
CONSUMERS = (COMPARE, TRADE, SHADING)
ENGINES = ("CYCLES", "EEVEE")


def _frozen(mapping) -> MappingProxyType:
    return MappingProxyType(dict(mapping or {}))


@dataclass(frozen=True)
class Rung:
    """One method.  ``bump``: add_bump_material options beyond the height settings; ``material``:
    ANALYTIC or BUMP_NODE (bump rungs); ``twin``: add_displaced_twin options (twin rungs; a
    uniform twin's resolution is the consumer's); ``cycles``: the material's
    ``displacement_method`` and the dicing ``pixel_size`` (cycles rungs; None: the consumer's);
    ``ids``: {consumer: id}."""

    key: str
    label: str
    family: str
    description: str = ""
    engine: str = "CYCLES"
    material: str = ANALYTIC
    bump: MappingProxyType = field(default_factory=dict)
    twin: MappingProxyType = field(default_factory=dict)
    cycles: MappingProxyType = field(default_factory=dict)
    ids: MappingProxyType = field(default_factory=dict)

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise ValueError(f"{self.key}: unknown family {self.family!r}")
        if self.engine not in ENGINES:
            raise ValueError(f"{self.key}: unknown engine {self.engine!r}")
        unknown = set(self.ids) - set(CONSUMERS)
        if unknown:
            raise ValueError(f"{self.key}: unknown consumer(s) {', '.join(sorted(unknown))}")
        for name in ("bump", "twin", "cycles", "ids"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def id_for(self, consumer: str, **params) -> str | None:
        """This rung's id in ``consumer``'s output (its parameters filled in), None if it has none."""
        template = self.ids.get(consumer)
        return None if template is None else template.format(**params)

    @property
    def uniform(self) -> bool:
        """A twin of one resolution everywhere (the consumer gives the resolution)."""
        return self.family == TWIN and self.twin.get("resolution_mode", "UNIFORM") == "UNIFORM"


METHODS = (
    Rung("plain", "No bump", PLAIN, "The teapot with no bump (porcelain)", ids={SHADING: "none"}),
    Rung("analytic_first_order", "Analytic bump", BUMP,
         "The analytic bump, first order (the classic bump formula)",
         bump={"bump_model": "FIRST_ORDER"},
         ids={COMPARE: "bump", TRADE: "analytic_first_order", SHADING: "analytic"}),
    Rung("analytic_exact", "Exact bump", BUMP, "The analytic bump with the exact normal of p + d·n",
         bump={"bump_model": "EXACT"}, ids={COMPARE: "bump_exact", TRADE: "analytic_exact"}),
    Rung("analytic_first_order_patch", "Analytic bump, patch frame", BUMP,
         "The first-order analytic bump on the Bézier patch's own tangent frame",
         bump={"bump_model": "FIRST_ORDER", "frame": "PATCH"}, ids={TRADE: "analytic_first_order_patch"}),
    Rung("analytic_exact_patch", "Exact bump, patch frame", BUMP,
         "The exact analytic bump on the Bézier patch's own tangent frame",
         bump={"bump_model": "EXACT", "frame": "PATCH"}, ids={TRADE: "analytic_exact_patch"}),
    Rung("twin_uniform", "True displacement", TWIN, "True displacement (Geometry Nodes), shaded by its own mesh",
         twin={"shading": "MESH"}, ids={COMPARE: "displacement", TRADE: "twin_uniform_{resolution}"}),
    Rung("twin_uniform_analytic", "Analytic twin", TWIN,
         "True displacement shaded with the exact normal per shading point",
         twin={"shading": "ANALYTIC"},
         ids={COMPARE: "displacement_analytic", TRADE: "twin_uniform_{resolution}_analytic"}),
    Rung("bump_node", "Bump node", BUMP, "Blender's Bump node fed by the same height", material=BUMP_NODE,
         bump={"bump_model": "FIRST_ORDER"}, ids={COMPARE: "bump_node", TRADE: "bump_node", SHADING: "bump_node"}),
    # Planned for the camera; detail below the tolerance is left to the shading (the planner's
    # premise), so it is shaded analytically like the analytic uniform twin.
    Rung("twin_adaptive", "Adaptive twin", TWIN,
         "True displacement planned for the camera (1 px), shaded with the exact normal",
         twin={"resolution_mode": "ADAPTIVE", "pixel_size": 1.0, "shading": "ANALYTIC"},
         ids={COMPARE: "twin_adaptive", TRADE: "twin_adaptive"}),
    Rung("cycles_adaptive", "Cycles adaptive displacement", CYCLES,
         "Cycles' adaptive displacement of the same height, diced at render time",
         cycles={"displacement_method": "DISPLACEMENT", "pixel_size": None},
         ids={TRADE: "cycles_adaptive_{pixel_size:g}px"}),
    # Dicing at 1 px plus the bump of what the dicing leaves out.
    Rung("cycles_displacement_bump", "Cycles Displacement and Bump", CYCLES,
         "Cycles' adaptive displacement at 1 px with the bump of what the dicing leaves out",
         cycles={"displacement_method": "BOTH", "pixel_size": 1.0},
         ids={TRADE: "cycles_displacement_bump_1px"}),
)

BY_KEY = MappingProxyType({r.key: r for r in METHODS})


def of(consumer: str) -> tuple:
    """The rungs ``consumer`` shows, in this table's order."""
    if consumer not in CONSUMERS:
        raise ValueError(f"unknown consumer {consumer!r}; one of {', '.join(CONSUMERS)}")
    return tuple(r for r in METHODS if consumer in r.ids)


def ids(consumer: str) -> tuple:
    """The ids of ``consumer``'s rungs without parameters (the comparison's, the shading cost's)."""
    return tuple(r.ids[consumer] for r in of(consumer))


def by_id(consumer: str, rung_id: str) -> Rung:
    """The rung ``consumer`` calls ``rung_id`` (an id without parameters); KeyError if none."""
    for r in of(consumer):
        if r.ids[consumer] == rung_id:
            return r
    raise KeyError(f"{consumer} has no method {rung_id!r}")
