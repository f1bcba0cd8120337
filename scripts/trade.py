"""The trade benchmark, bench/trade.py (every method side by side: time, memory, error), run from
the path the docs and farm/openjd/trade.yaml name:

    python scripts/trade.py --out DIR [--quick] [options]
    blender -b --python-exit-code 1 -P scripts/trade.py -- --out DIR [--quick] [options]
"""

import os
import runpy

runpy.run_path(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "bench", "trade.py"),
               run_name="__main__")
