"""Run every benchmark module ``benchmarks/bench_*.py``.

Each module has ``main()`` printing lines ``name: ours X, reference Y, ratio Y/X`` measured in one run.
"""

from __future__ import annotations

import importlib
import pathlib
import sys

here = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(here.parent))
only = sys.argv[1:]
for path in sorted(here.glob("bench_*.py")):
    if only and not any(name in path.stem for name in only):
        continue
    print(f"== {path.stem}", flush=True)
    importlib.import_module(f"benchmarks.{path.stem}").main()
