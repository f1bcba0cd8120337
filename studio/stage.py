"""Camera, light and world for a clean, repeatable studio shot of some objects."""

import math

import bpy
from mathutils import Vector

STUDIO_TAG = "analytic_bump_studio"  # custom property on what this module adds


def world_bounds(objects) -> tuple[Vector, Vector]:
    """Axis-aligned bounds of the objects' evaluated bounding boxes, in world space."""
    lo = Vector((math.inf,) * 3)
    hi = Vector((-math.inf,) * 3)
    for ob in objects:
        for corner in ob.bound_box:
            w = ob.matrix_world @ Vector(corner)
            lo = Vector(map(min, lo, w))
            hi = Vector(map(max, hi, w))
    if not all(math.isfinite(c) for c in (*lo, *hi)):
        raise ValueError("nothing to frame: the objects have no finite bounds")
    return lo, hi


def _tagged(datablock):
    datablock[STUDIO_TAG] = True
    return datablock


def add_camera(scene, objects, azimuth_deg: float = -35.0, elevation_deg: float = 22.0,
               lens: float = 50.0, margin: float = 1.08):
    """A perspective camera looking at the objects' bounds from the given direction, at the
    distance where their bounding sphere fills the narrower field of view (times margin)."""
    lo, hi = world_bounds(objects)
    centre = (lo + hi) / 2
    radius = max((hi - lo).length / 2, 1e-12)
    data = _tagged(bpy.data.cameras.new("AB Camera"))
    data.lens = lens
    cam = _tagged(bpy.data.objects.new("AB Camera", data))
    scene.collection.objects.link(cam)
    aspect = scene.render.resolution_x / max(scene.render.resolution_y, 1)
    # Sensor fit AUTO: data.angle spans the longer side; the narrower half-angle bounds the fit.
    half_fov = math.atan(math.tan(data.angle / 2) * min(aspect, 1 / aspect))
    distance = margin * radius / math.sin(half_fov)
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    direction = Vector((math.cos(el) * math.sin(az), -math.cos(el) * math.cos(az), math.sin(el)))
    cam.location = centre + direction * distance
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    data.clip_start = distance * 1e-3
    data.clip_end = distance * 10 + radius * 4
    scene.camera = cam
    return cam


def add_lights(scene, strength: float = 3.0):
    """A warm key sun from the upper left and a dim grey world (the fill)."""
    data = _tagged(bpy.data.lights.new("AB Key", type="SUN"))
    data.energy = strength
    data.angle = math.radians(2.0)
    key = _tagged(bpy.data.objects.new("AB Key", data))
    key.rotation_euler = (math.radians(50), math.radians(10), math.radians(-40))
    scene.collection.objects.link(key)
    world = scene.world or bpy.data.worlds.new("AB World")
    scene.world = world
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    background = next((n for n in world.node_tree.nodes if n.type == "BACKGROUND"), None)
    if background is None:
        background = world.node_tree.nodes.new("ShaderNodeBackground")
        output = next((n for n in world.node_tree.nodes if n.type == "OUTPUT_WORLD"), None) \
            or world.node_tree.nodes.new("ShaderNodeOutputWorld")
        world.node_tree.links.new(background.outputs["Background"], output.inputs["Surface"])
    background.inputs["Color"].default_value = (0.18, 0.19, 0.21, 1.0)
    background.inputs["Strength"].default_value = 0.6
    return key


def set_output(scene, width: int, height: int) -> None:
    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    settings = scene.render.image_settings
    if bpy.app.version >= (5, 0, 0):
        settings.media_type = "IMAGE"
    settings.file_format = "PNG"
    settings.color_mode = "RGBA"
    settings.color_depth = "8"


def render_still(scene, path: str) -> None:
    """Render the scene's camera to ``path`` (PNG)."""
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True, scene=scene.name)
