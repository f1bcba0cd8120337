"""Operators: the Blender-side actions users run (Add menu, material, twin, comparison).

Each operator module lists its classes in ``CLASSES`` and its menu entries in ``MENUS``
((menu class, draw function) pairs); this package collects them for ``registration``.
"""

from . import add_bump_material, add_displaced_twin, add_patches, add_teapot, bake, compare, menus, prepare_mesh

_MODULES = (add_teapot, add_patches, add_bump_material, add_displaced_twin, compare, menus, bake, prepare_mesh)

CLASSES = tuple(cls for module in _MODULES for cls in module.CLASSES)


def register_menus():
    for module in _MODULES:
        for menu, func in module.MENUS:
            menu.append(func)


def unregister_menus():
    for module in reversed(_MODULES):
        for menu, func in module.MENUS:
            menu.remove(func)
