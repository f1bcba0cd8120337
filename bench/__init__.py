"""The measurement wing: the benchmarks and the docs' picture scripts, apart from the product
(not shipped: blender_manifest.toml leaves /bench/ out of the extension zip).  Its modules stand
on scripts/_bootstrap.py (the add-on built from this checkout, installed and enabled), put on the
path here.  See bench/README.md."""

import os
import sys

SCRIPTS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts")
if SCRIPTS not in sys.path:
    sys.path.append(SCRIPTS)
