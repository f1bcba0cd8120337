"""Blender-independent mathematics (numpy only, never bpy): Bezier patches, the teapot, height
patterns and their gradients, bump and displacement normals.  Safe to import without Blender."""
