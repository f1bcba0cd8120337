"""Expression graphs for height patterns: one definition, differentiated mechanically, emitted to
numpy here and to Blender node trees by ``nodes``."""
