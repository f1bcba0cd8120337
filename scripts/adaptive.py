"""The adaptive twin's measurements, bench/adaptive.py (the plan against uniform twins: triangles,
screen error, build time; docs/adaptive.md's tables), run from the path the docs name:

    python scripts/adaptive.py [options]
    blender -b --factory-startup --python-exit-code 1 -P scripts/adaptive.py -- [options]
"""

import os
import runpy

runpy.run_path(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "bench", "adaptive.py"),
               run_name="__main__")
