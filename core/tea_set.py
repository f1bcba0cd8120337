"""Newell's tea set (Utah, 1975) -- teapot, teacup, teaspoon -- and imported patch sets, each a
``patch_set.PatchSet`` by model name.

The teacup (26 patches) and the teaspoon (16) come from ``data/newell_teacup.txt`` and
``data/newell_teaspoon.txt`` (the teapot file's format, z up; their headers say where from),
in the data's coordinates.  Their orientation is decided from the data (``orientation.swaps``:
in the data's order all of them already face out of the solid, the cup's inner wall towards
the cavity; tests/core/test_tea_set.py checks it against the geometry).  Patches from a file
(``bpt``) get the same decision and are kept by their geometry's key (``imported``).
"""

from __future__ import annotations

import functools
import weakref
from pathlib import Path

import numpy as np

from . import orientation, teapot
from .byte_cache import EntryCache
from .patch_set import PatchSet

MODELS = ("TEAPOT", "TEACUP", "TEASPOON")
IMPORTED = "IMPORTED"  # the model name of a set read from a file
DATA_DIR = Path(__file__).with_name("data")
DATA_FILES = {"TEAPOT": teapot.DATA_FILE, "TEACUP": DATA_DIR / "newell_teacup.txt",
              "TEASPOON": DATA_DIR / "newell_teaspoon.txt"}
LABELS = {"TEAPOT": "Teapot", "TEACUP": "Teacup", "TEASPOON": "Teaspoon"}


def raw_patches(model: str) -> np.ndarray:
    """A model's control nets in the data's own order and orientation, (K, 4, 4, 3)."""
    check_model(model)
    return teapot.raw_patches() if model == "TEAPOT" else _raw(model)


@functools.lru_cache(maxsize=None)
def _raw(model: str) -> np.ndarray:
    return teapot.parse(DATA_FILES[model].read_text())


def check_model(model) -> str:
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose from {', '.join(MODELS)}")
    return model


@functools.lru_cache(maxsize=None)
def patch_set(model: str) -> PatchSet:
    """The model's oriented patches (the teapot's: ``teapot.patch_set``)."""
    check_model(model)
    if model == "TEAPOT":
        return teapot.patch_set()
    return oriented(model, _raw(model))


def oriented(model: str, raw: np.ndarray) -> PatchSet:
    """A ``PatchSet`` of nets given in any orientation: u and v swapped where
    ``orientation.swaps`` finds the data's normal pointing into the solid."""
    raw = np.asarray(raw, dtype=np.float64)
    swaps = orientation.swaps(raw)
    return PatchSet(model, np.array([p.transpose(1, 0, 2) if s else p for p, s in zip(raw, swaps)]))


# Imported sets by geometry key: one object per geometry while anything holds it (weak), and
# the most recently used kept besides, so that a set's lazily found shared edges (quadratic in
# its patches) are not found again at each operator on the same object.  A set no longer
# kept is made again from the nets its mesh records (``mesh.build.patch_set_of``).
IMPORTED_SETS_KEPT = 8
_imported: weakref.WeakValueDictionary = weakref.WeakValueDictionary()
_recent_imports = EntryCache(IMPORTED_SETS_KEPT)


def imported(patches: np.ndarray, orient: bool = True) -> PatchSet:
    """The ``PatchSet`` (model IMPORTED) of control nets from a file, oriented first unless
    ``orient`` is False (nets stored already oriented); kept by geometry, so a mesh that records
    its nets finds the same set again."""
    ps = oriented(IMPORTED, patches) if orient else PatchSet(IMPORTED, patches)
    ps = _imported.setdefault(ps.key, ps)
    _recent_imports.put(ps.key, ps)
    return ps
