"""Camera, light and world for a clean, repeatable studio shot of some objects."""

import math

import bpy
from mathutils import Vector

from . import compat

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


def refresh(scene) -> None:
    """Bring matrix_world and bounds up to date after moving objects (no redraw needed)."""
    for layer in scene.view_layers:
        layer.update()


def _corners(objects):
    lo, hi = world_bounds(objects)
    return [Vector((x, y, z)) for x in (lo.x, hi.x) for y in (lo.y, hi.y) for z in (lo.z, hi.z)], (lo + hi) / 2


def add_camera(scene, objects, azimuth_deg: float = -35.0, elevation_deg: float = 22.0,
               lens: float = 50.0, margin: float = 1.05):
    """A perspective camera looking at the objects' bounds from the given direction, at the
    nearest distance where every corner of the bounds is inside the frame (with ``margin``)."""
    corners, centre = _corners(objects)
    data = _tagged(bpy.data.cameras.new("AB Camera"))
    data.lens = lens
    cam = _tagged(bpy.data.objects.new("AB Camera", data))
    scene.collection.objects.link(cam)
    aspect = scene.render.resolution_x / max(scene.render.resolution_y, 1)
    # Sensor fit AUTO: data.angle spans the longer side of the frame.
    tan_long = math.tan(data.angle / 2) / margin
    tan_h, tan_v = (tan_long, tan_long / aspect) if aspect >= 1 else (tan_long * aspect, tan_long)
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    direction = Vector((math.cos(el) * math.sin(az), -math.cos(el) * math.cos(az), math.sin(el)))
    rotation = (-direction).to_track_quat("-Z", "Y")
    right, up = rotation @ Vector((1, 0, 0)), rotation @ Vector((0, 1, 0))
    # corner o is in frame when |o . right| <= tan_h (D - o . direction), likewise for up
    distance = max(max(abs((c - centre).dot(right)) / tan_h, abs((c - centre).dot(up)) / tan_v)
                   + (c - centre).dot(direction) for c in corners)
    radius = max((c - centre).length for c in corners)
    distance = max(distance, 1e-6 * max(radius, 1e-30))
    cam.location = centre + direction * distance
    cam.rotation_euler = rotation.to_euler()
    data.clip_start = max(distance - 2 * radius, distance * 1e-3)
    data.clip_end = distance + 4 * radius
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
    compat.node_tree(world)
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
    compat.use_still_image(settings)
    settings.file_format = "PNG"
    settings.color_mode = "RGBA"
    settings.color_depth = "8"


def render_still(scene, path: str) -> None:
    """Render the scene's camera to ``path`` (PNG)."""
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True, scene=scene.name)
