"""Run every benchmark once, in one go (`make bench`). Each prints the ratios it measures.

Timings vary with the load of these shared machines; compare ratios measured in the same
run, never absolute times across runs. No timing is ever a test assertion.
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

BENCHMARKS = ('bench_fuzzy', 'bench_control_step', 'bench_cdr', 'bench_engine',
              'bench_graph_lockstep', 'bench_startup', 'bench_realtime_jitter', 'bench_recorder', 'bench_foxglove',
              'delay_margin')


def main() -> int:
    for name in BENCHMARKS:
        print(f'== {name} ==', flush=True)
        importlib.import_module(name).main([])
        print(flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
