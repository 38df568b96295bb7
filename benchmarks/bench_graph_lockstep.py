"""Lockstep speed of the full node graph on the paper's 50 s square (FiPD, nominal), and
the DDS round-trip cost per control step, with each executor, in one run.

Claim measured: the graph runs at least 5x faster than real time on this 2-core machine.
Two figures per executor: end to end (start-up of five Python processes included) and
the loop alone (the simulator's mean step time). The round trip is the wall time from the
simulator publishing a step's odometry to the motor command of that step arriving:
odometry -> position_controller -> attitude_controller -> sim_node.

    python benchmarks/bench_graph_lockstep.py
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from graph_runs import launch  # noqa: E402

TARGET = 5.0


def main(argv: Sequence[str] | None = None) -> dict:
    figures = {}
    for executor in ('events', 'single'):
        report, stats = launch('--controller', 'fipd', '--trajectory', 'square',
                               env={'FMFC_EXECUTOR': executor})
        t = stats['lockstep']
        loop_factor = 10.0 / t['step_ms_mean']  # a step is 10 ms of sim time
        figures[executor] = {'end_to_end_real_time_factor': report['real_time_factor'],
                             'wall_s': report['wall_s'], 'loop_real_time_factor': loop_factor,
                             **t}
        print(f'{executor:6s} executor: 50 s square in {report["wall_s"]:.1f} s wall = '
              f'{report["real_time_factor"]:.2f}x real time end to end; the loop alone '
              f'{loop_factor:.2f}x ({t["step_ms_mean"]:.2f} ms per 10 ms step); round trip '
              f'{t["round_trip_ms_median"]:.2f} ms median, {t["round_trip_ms_p99"]:.2f} ms p99')
    ratio = figures['events']['loop_real_time_factor'] / figures['single']['loop_real_time_factor']
    figures['events_over_single'] = ratio
    print(f'events / single (loop speed): {ratio:.2f}; events loop / {TARGET:g}x target: '
          f'{figures["events"]["loop_real_time_factor"] / TARGET:.2f}')
    return figures


if __name__ == '__main__':
    main()
