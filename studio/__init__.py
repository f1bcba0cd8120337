"""Scene set-up shared by the scripts and the comparison operator: render engines across
Blender versions, camera framing, lights, writing images."""
