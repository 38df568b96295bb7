"""Nodes in one process against one process each (``fmfc launch --compose``): the
paper's 50 s square (FiPD, nominal, lockstep) flown as separate processes (``none``), with
the vehicle's three nodes in one container (``vehicle``) and with every node in one
(``all``), alternately in one run; then, optionally, the CPU a 100 Hz real-time hover
takes each way.

Figures per variant (median over ``--rounds``): the command's wall time (start-up, the
flight, the stop), the simulator's steps per second during the flight (1000 over its mean
step time), the DDS round trip (odometry out to that step's motor command in), the CPU of
the whole command (every process it started: ``getrusage`` of the children) and of the
flight alone (sampled from /proc, every process summed), each also per step; ISE and ISCI
of every run (they must be the same bit for bit). Ratios are to ``none`` of the same run.

    python benchmarks/bench_compose.py [--rounds 2] [--realtime-s 10]

Timings on a shared 2-core machine are noisy: compare the columns of one run only.
"""
from __future__ import annotations

import argparse
import resource
import statistics
import sys
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from graph_runs import launch  # noqa: E402

SQUARE = ('--controller', 'fipd', '--trajectory', 'square', '--scenario', 'nominal')
VARIANTS = ('none', 'vehicle', 'all')


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _lockstep(compose: str) -> dict:
    before = _children_cpu_s()
    report, stats = launch(*SQUARE, '--compose', compose, cpu=True)
    cpu_s = _children_cpu_s() - before
    t = stats['lockstep']
    steps = stats['steps']
    flight_cpu_s = sum(report['cpu'].get('flight_s', {}).values())
    return {'wall_s': report['process_wall_s'], 'steps_per_s': 1000.0 / t['step_ms_mean'],
            'rt_median_ms': t['round_trip_ms_median'], 'cpu_s': cpu_s,
            'flight_cpu_s': flight_cpu_s, 'flight_cpu_ms_per_step': 1000.0 * flight_cpu_s / steps,
            'steps': steps, 'ise': report['ise'], 'isci': report['isci']}


def _realtime(compose: str, seconds: float) -> dict:
    report, stats = launch('--mode', 'realtime', '--trajectory', 'hover', '--duration',
                           f'{seconds:g}', '--compose', compose, cpu=True)
    flight = report['cpu'].get('flight_s', {})
    wall = report['cpu']['flight_wall_s']
    return {'cpu_percent': 100.0 * sum(v for n, v in flight.items() if n != 'fmfc') / wall,
            'command_delay_ms_median': stats['realtime'].get('command_delay_ms_median')}


def _median(runs: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def main(argv: Sequence[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rounds', type=int, default=2)
    ap.add_argument('--realtime-s', type=float, default=10.0, help='0: skip real time')
    args = ap.parse_args(argv)
    for compose in VARIANTS:   # unmeasured: numba caches and the page cache
        launch(*SQUARE, '--duration', '2', '--compose', compose)
    runs: dict[str, list[dict]] = {k: [] for k in VARIANTS}
    for _ in range(args.rounds):
        for compose in VARIANTS:
            runs[compose].append(_lockstep(compose))
    print(f'50 s square, FiPD, lockstep; median of {args.rounds}; --compose:')
    print(f'{"":22s}' + ''.join(f'{k:>12s}' for k in runs))
    rows = [('wall s', 'wall_s', '.2f'), ('steps / s (flight)', 'steps_per_s', '.0f'),
            ('rt median ms', 'rt_median_ms', '.3f'), ('CPU s (whole command)', 'cpu_s', '.2f'),
            ('CPU s (flight)', 'flight_cpu_s', '.2f'),
            ('CPU ms / step (flight)', 'flight_cpu_ms_per_step', '.3f')]
    for label, key, fmt in rows:
        print(f'{label:22s}' + ''.join(f'{_median(r, key):>12{fmt}}' for r in runs.values()))
    ratios = {k: {key: _median(r, key) / _median(runs['none'], key)
                  for key in ('wall_s', 'steps_per_s', 'cpu_s', 'flight_cpu_s')}
              for k, r in runs.items() if k != 'none'}
    for k, r in ratios.items():
        print(f'{k} / none: wall {r["wall_s"]:.2f}, steps/s {r["steps_per_s"]:.2f}, '
              f'CPU {r["cpu_s"]:.2f} (flight {r["flight_cpu_s"]:.2f})')
    results = {(x['ise'], x['isci']) for r in runs.values() for x in r}
    print(f'ISE, ISCI of all {sum(map(len, runs.values()))} runs: '
          f'{"identical" if len(results) == 1 else "DIFFERENT"} {sorted(results)}')
    figures = {'lockstep': runs, 'ratios': ratios, 'identical': len(results) == 1}
    if args.realtime_s > 0:
        rt = {k: _realtime(k, args.realtime_s) for k in VARIANTS}
        print(f'real time, hover at 100 Hz, {args.realtime_s:g} s: CPU % of one core '
              '(every node process)')
        for k, r in rt.items():
            print(f'  {k:8s} {r["cpu_percent"]:5.0f} %; command delay '
                  f'{r["command_delay_ms_median"]} ms median')
        figures['realtime'] = rt
    return figures


if __name__ == '__main__':
    main()
