"""The trade benchmark (bench/trade.py: every method side by side, time, memory, error), run from
the path the docs and farm/openjd/trade.yaml name:

    python scripts/trade.py --out DIR [--quick] [options]
    blender -b --python-exit-code 1 -P scripts/trade.py -- --out DIR [--quick] [options]
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import _bootstrap  # noqa: E402

if __name__ == "__main__":
    _bootstrap.run(_bootstrap.bench_module("trade").main)
