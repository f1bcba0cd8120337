"""The 3D View sidebar panel and the add-on's property groups."""

CLASSES = ()


def register_properties():
    pass


def unregister_properties():
    pass
