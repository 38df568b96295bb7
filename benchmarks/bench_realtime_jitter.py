"""Real-time mode: control-loop period jitter at 100 Hz and 250 Hz, in one run.

For each rate the graph hovers for 10 s of wall time. Two periods are measured in wall
time by the simulator: its own steps (how evenly it paces the plant) and the arrivals of
the motor commands (the control loop as the vehicle sees it). Jitter is |interval -
nominal period|; the report gives median and p99, and the command delay (sim time from
an odometry to its rotor command taking effect, ``command_delay_ms_*``).

    python benchmarks/bench_realtime_jitter.py
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from graph_runs import launch  # noqa: E402
from targets import TARGETS  # noqa: E402

NODES = ('sim_node', 'trajectory_generator', 'position_controller', 'attitude_controller',
         'metrics_recorder')


def main(argv: Sequence[str] | None = None) -> dict:
    figures = {}
    for rate in (100, 250):
        sets = [arg for node in NODES for arg in ('--set', f'{node}.loop.control_rate_hz={rate}')]
        report, stats = launch('--mode', 'realtime', '--trajectory', 'hover', '--duration', '10',
                               *sets)
        r = stats['realtime']
        figures[str(rate)] = {**r, 'overruns': stats['overruns'], 'steps': stats['steps'],
                              'slips': stats['slips']}
        print(f'{rate} Hz (period {1000 / rate:.1f} ms): sim steps jitter {r["step_jitter_ms_median"]:.3f} '
              f'ms median / {r["step_jitter_ms_p99"]:.3f} ms p99; motor command arrivals jitter '
              f'{r["command_jitter_ms_median"]:.3f} ms median / {r["command_jitter_ms_p99"]:.3f} ms '
              f'p99; command delay (odometry to rotor command in effect) '
              f'{r["command_delay_ms_median"]:g} ms median / {r["command_delay_ms_p99"]:g} ms p99; '
              f'{stats["overruns"]} late steps of {stats["steps"]}, {stats["slips"]} slips')
    target = TARGETS['delay_250hz_p99_ms']
    p99 = figures['250']['command_delay_ms_p99']
    print(f'{target.text}: {p99:g} ms, {target.verdict(p99)}')
    return figures


if __name__ == '__main__':
    main()
