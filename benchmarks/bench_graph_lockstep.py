"""Lockstep speed of the full node graph on the paper's 50 s square (FiPD, nominal): an
older commit's code (``--baseline``, default issue 15's commit, run from a ``git archive`` of it)
against this tree, alternately in one run, as separate processes (``--composed`` adds this
tree with every node in one process, ``fmfc launch --compose all``; bench_compose.py
compares the ways to compose); then the nodes' CPU in real time at 100 Hz, old against new.

Figures per variant (median over ``--rounds``): the command's wall time (what ``make
run`` waits for: interpreter start-up, five node processes, the flight, the stop), the
loop alone (10 ms over the simulator's mean step time), the DDS round trip (odometry out
to that step's motor command in), and each node's CPU per step during the flight
(sampled from /proc; approximate at the window's edges). Real time: each node's CPU as a
share of one core over a ``--realtime-s`` hover at 100 Hz.

    python benchmarks/bench_graph_lockstep.py [--rounds 2] [--realtime-s 10]

Timings on a shared 2-core machine are noisy: compare the columns of one run only.
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Sequence

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from graph_runs import baseline_tree, launch  # noqa: E402
from targets import ISSUE_15_BASELINE, TARGETS  # noqa: E402

SQUARE = ('--controller', 'fipd', '--trajectory', 'square', '--scenario', 'nominal')
NODES = ('sim_node', 'trajectory_generator', 'position_controller', 'attitude_controller',
         'metrics_recorder')


def _lockstep(source: Path, composed: bool) -> dict:
    report, stats = launch(*SQUARE, *(['--compose', 'all'] if composed else []), source=source,
                           cpu=True)
    t = stats['lockstep']
    steps = stats['steps']
    flight = report['cpu'].get('flight_s', {})
    per_step = {n: 1000.0 * flight.get(n, 0.0) / steps for n in NODES}
    if composed:   # one process: its CPU is the graph's
        per_step = {'all nodes (one process)': 1000.0 * sum(flight.values()) / steps}
    return {'wall_s': report['process_wall_s'], 'loop_x': 10.0 / t['step_ms_mean'],
            'step_ms': t['step_ms_mean'], 'rt_median_ms': t['round_trip_ms_median'],
            'rt_p99_ms': t['round_trip_ms_p99'], 'ise': report.get('ise'),
            'isci': report.get('isci'), 'cpu_ms_per_step': per_step,
            'cpu_ms_per_step_total': sum(per_step.values())}


def _realtime(source: Path, seconds: float, composed: bool = False) -> dict:
    report, stats = launch('--mode', 'realtime', '--trajectory', 'hover', '--duration',
                           f'{seconds:g}', *(['--compose', 'all'] if composed else []),
                           source=source, cpu=True)
    flight = report['cpu'].get('flight_s', {})
    wall = report['cpu']['flight_wall_s']
    share = {n: 100.0 * v / wall for n, v in flight.items() if n != 'fmfc'}
    return {'cpu_percent': share, 'total_percent': sum(share.values()),
            'command_delay_ms_median': stats['realtime'].get('command_delay_ms_median')}


def _median(runs: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def main(argv: Sequence[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--baseline', default=ISSUE_15_BASELINE, help='git revision to compare against')
    ap.add_argument('--rounds', type=int, default=2)
    ap.add_argument('--realtime-s', type=float, default=10.0, help='0: skip real time')
    ap.add_argument('--composed', action='store_true',
                    help='also fly this tree with fmfc launch --compose all')
    args = ap.parse_args(argv)
    old_tree = baseline_tree(args.baseline, REPO)
    variants = {'old': (old_tree, False), 'new': (REPO, False)}
    if args.composed:
        variants['new composed'] = (REPO, True)
    # One unmeasured flight of each tree first: numba caches and the page cache.
    for tree in {old_tree, REPO}:
        launch(*SQUARE, '--duration', '2', source=tree)
    runs: dict[str, list[dict]] = {k: [] for k in variants}
    for _ in range(args.rounds):
        for name, (tree, composed) in variants.items():
            runs[name].append(_lockstep(tree, composed))
    print(f'50 s square, FiPD, lockstep; median of {args.rounds} (old = {args.baseline})')
    print(f'{"":14s}' + ''.join(f'{k:>16s}' for k in runs))
    rows = [('wall s', 'wall_s', '.2f'), ('loop x real', 'loop_x', '.2f'),
            ('ms / step', 'step_ms', '.3f'), ('rt median ms', 'rt_median_ms', '.3f'),
            ('rt p99 ms', 'rt_p99_ms', '.3f'), ('CPU ms/step', 'cpu_ms_per_step_total', '.3f')]
    for label, key, fmt in rows:
        print(f'{label:14s}' + ''.join(f'{_median(r, key):>16{fmt}}' for r in runs.values()))
    for name in NODES:
        print(f'  {name[:12]:12s}' + ''.join(
            f'{statistics.median(x["cpu_ms_per_step"].get(name, float("nan")) for x in r):>16.3f}'
            for r in runs.values()))
    same = {k: {(x['ise'], x['isci']) for x in r} for k, r in runs.items()}
    print('ISE, ISCI per variant:', {k: sorted(v) for k, v in same.items()})
    figures = {'lockstep': runs, 'baseline': args.baseline,
               'loop_x': _median(runs['new'], 'loop_x'), 'make_run_s': _median(runs['new'], 'wall_s'),
               'speed_up': _median(runs['old'], 'step_ms') / _median(runs['new'], 'step_ms')}
    for key, value in (('graph_loop_x', figures['loop_x']), ('make_run_s', figures['make_run_s'])):
        print(f'{TARGETS[key].text}: {value:.2f} {TARGETS[key].unit}, {TARGETS[key].verdict(value)}')
    if args.realtime_s > 0:
        rt = {'old': _realtime(old_tree, args.realtime_s), 'new': _realtime(REPO, args.realtime_s)}
        if args.composed:
            rt['new composed'] = _realtime(REPO, args.realtime_s, composed=True)
        print(f'real time, hover at 100 Hz, {args.realtime_s:g} s: CPU % of one core')
        for name, r in rt.items():
            parts = ', '.join(f'{n} {v:.0f}' for n, v in sorted(r['cpu_percent'].items()))
            print(f'  {name:13s} total {r["total_percent"]:.0f} % ({parts}); command delay '
                  f'{r["command_delay_ms_median"]} ms median')
        figures['realtime'] = rt
        figures['realtime_cpu_ratio'] = rt['new']['total_percent'] / rt['old']['total_percent']
        target = TARGETS['realtime_cpu_ratio']
        print(f'{target.text}: new / old = {figures["realtime_cpu_ratio"]:.2f}, '
              f'{target.verdict(figures["realtime_cpu_ratio"])}')
    return figures


if __name__ == '__main__':
    main()
