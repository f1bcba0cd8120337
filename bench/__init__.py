"""The measurement wing: the benchmarks, their harness and the docs' picture scripts, apart from
the product (not shipped: blender_manifest.toml leaves /bench/ out of the extension zip).  Its
modules import each other by name and stand on scripts/_bootstrap.py (the add-on built from this
checkout, installed and enabled): each script puts bench/ and scripts/ on the path, and so does
importing the package (the tests).  See bench/README.md."""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
for _folder in (HERE, os.path.join(os.path.dirname(HERE), "scripts")):
    if _folder not in sys.path:
        sys.path.append(_folder)
