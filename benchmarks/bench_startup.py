"""What a graph run costs to start: ``fmfc launch`` with its nodes exec'd (``--spawn exec``:
five interpreters, each importing rclpy, numpy, numba and setting numba's target up)
against forked from the launcher (``--spawn fork``, the default: that work done once,
fmfc_ros/runtime/fork.py), alternately in one run, on a short lockstep flight so that start-up
and stop dominate.

Figures per variant (median over ``--rounds``): the command's wall time and the CPU time of
the launch and every process it started (``RUSAGE_CHILDREN``: the launcher waits for each
node, so their time is in its own), and the ratio exec / fork of each.

    python benchmarks/bench_startup.py [--rounds 3] [--duration 0.5]

Timings on a shared 2-core machine are noisy: compare the columns of one run only.
"""
from __future__ import annotations

import argparse
import resource
import statistics
import sys
import time
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))

from graph_runs import launch  # noqa: E402

SPAWNS = ('exec', 'fork')


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _one(spawn: str, duration_s: float) -> dict:
    cpu_before, started = _children_cpu_s(), time.monotonic()
    report, _ = launch('--duration', f'{duration_s:g}', '--spawn', spawn)
    return {'wall_s': time.monotonic() - started, 'cpu_s': _children_cpu_s() - cpu_before,
            'ise': report['ise']}


def main(argv: Sequence[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--duration', type=float, default=0.5, help='sim seconds per flight')
    args = ap.parse_args(argv)
    runs: dict[str, list[dict]] = {s: [] for s in SPAWNS}
    for _ in range(args.rounds):
        for spawn in SPAWNS:
            runs[spawn].append(_one(spawn, args.duration))
    figures = {s: {k: statistics.median(r[k] for r in runs[s]) for k in ('wall_s', 'cpu_s')}
               for s in SPAWNS}
    same = len({r['ise'] for rs in runs.values() for r in rs}) == 1
    print(f'fmfc launch --duration {args.duration:g} (lockstep), median of {args.rounds} '
          f'rounds, alternating:')
    print('| spawn | wall | CPU (launch + nodes) |')
    print('|---|---|---|')
    for s in SPAWNS:
        print(f'| {s} | {figures[s]["wall_s"]:.2f} s | {figures[s]["cpu_s"]:.2f} CPU-s |')
    wall_ratio = figures['exec']['wall_s'] / figures['fork']['wall_s']
    cpu_ratio = figures['exec']['cpu_s'] / figures['fork']['cpu_s']
    print(f'exec / fork: wall {wall_ratio:.2f}x, CPU {cpu_ratio:.2f}x; the same ISE in every '
          f'run: {same}')
    return {'figures': figures, 'wall_ratio': wall_ratio, 'cpu_ratio': cpu_ratio,
            'same_ise': same}


if __name__ == '__main__':
    main()
