"""The graph across two hosts against one host (docs/distributed.md), in one run: the
lockstep speed (steps per second of the simulator's loop) on the square, and the real-time
command delay (``command_delay_ms_*`` in sim_stats.json: odometry out to the command it
brought taking effect) in a hover, each flown alternately on one host (every node in this
machine's namespace, localhost-only discovery, as ``make run``) and split over two network
namespaces joined by a veth pair (test/two_hosts.py: the simulator and recorder on host
a, the trajectory generator and controllers on host b, static peers).

Needs root (``ip netns``); without it, it says why and measures nothing. Not part of
``make bench`` (run_all.py's table is one full run's).

    sudo python benchmarks/bench_distributed.py [--rounds 2] [--lockstep-s 20] [--realtime-s 15]

Timings on a shared 2-core machine are noisy: compare the columns of one run only.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Sequence

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(REPO / 'test'))    # the two stand-in hosts the test flies

from graph_runs import launch  # noqa: E402
from fmfc_ros.runtime.domains import process_domain_id  # noqa: E402
from two_hosts import TwoHosts, cannot_run, stop, wait_for_simulator  # noqa: E402


def _figures(stats: dict) -> dict:
    lockstep, realtime = stats.get('lockstep') or {}, stats.get('realtime') or {}
    figures = {k: v for k, v in realtime.items() if k.startswith('command_delay_ms_')}
    if lockstep.get('step_ms_mean'):
        figures.update(steps_per_s=1000.0 / lockstep['step_ms_mean'],
                       round_trip_ms_median=lockstep.get('round_trip_ms_median'))
    return figures


def _one_host(args: Sequence[str]) -> dict:
    report, stats = launch(*args, '--rt-priority', '0')
    return {**_figures(stats), 'ise': report['ise'], 'isci': report['isci']}


def _two_hosts(hosts: TwoHosts, args: Sequence[str]) -> dict:
    env = hosts.environment(process_domain_id())
    out = Path(tempfile.mkdtemp(prefix='fmfc-bench-distributed-'))
    # Host a first, host b once its simulator is up (docs/distributed.md, "Discovery").
    a = subprocess.Popen(hosts.launch('a', out / 'a', '--json', *args, '--rt-priority', '0'),
                         env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    wait_for_simulator(out / 'a', a)
    b = subprocess.Popen(hosts.launch('b', out / 'b', *args, '--rt-priority', '0'), env=env,
                         cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        stdout, stderr = a.communicate(timeout=900)
    finally:
        stop(b)
        stop(a)
    if a.returncode != 0:
        raise RuntimeError(f'host a: fmfc launch failed:\n{stderr[-2000:]}')
    report = json.loads(stdout.strip().splitlines()[-1])
    stats = json.loads((out / 'a' / 'sim_stats.json').read_text())
    return {**_figures(stats), 'ise': report['ise'], 'isci': report['isci']}


def main(argv: Sequence[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rounds', type=int, default=2)
    ap.add_argument('--lockstep-s', type=float, default=20.0, help='square, sim seconds')
    ap.add_argument('--realtime-s', type=float, default=15.0, help='hover, sim seconds')
    args = ap.parse_args(argv)
    why_not = cannot_run()
    if why_not:
        print(f'bench_distributed: not measured: {why_not}')
        return {'not_measured': why_not}
    lockstep = ('--duration', f'{args.lockstep_s:g}')
    realtime = ('--mode', 'realtime', '--trajectory', 'hover', '--duration', f'{args.realtime_s:g}')
    runs: dict[str, dict[str, list[dict]]] = {m: {'one host': [], 'two hosts': []}
                                              for m in ('lockstep', 'realtime')}
    with TwoHosts(f'bench{os.getpid()}') as hosts:
        launch('--duration', '2')          # unmeasured: numba caches and the page cache
        for _ in range(args.rounds):
            for mode, flags in (('lockstep', lockstep), ('realtime', realtime)):
                runs[mode]['one host'].append(_one_host(flags))
                runs[mode]['two hosts'].append(_two_hosts(hosts, flags))

    def median(mode: str, where: str, key: str) -> float:
        return statistics.median(r[key] for r in runs[mode][where])

    stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    print(f'bench_distributed, {stamp}, median of {args.rounds} alternating rounds, load '
          f'{os.getloadavg()[0]:.1f}')
    print(f'{"":34s}{"one host":>12s}{"two hosts":>12s}{"two / one":>12s}')
    rows = [('lockstep', 'steps_per_s', f'lockstep {args.lockstep_s:g} s square, steps/s'),
            ('lockstep', 'round_trip_ms_median', 'lockstep round trip median, ms'),
            ('realtime', 'command_delay_ms_median', f'real time {args.realtime_s:g} s hover, delay median ms'),
            ('realtime', 'command_delay_ms_p99', 'real time delay p99, ms'),
            ('realtime', 'command_delay_ms_max', 'real time delay max, ms')]
    figures: dict = {'when': stamp, 'rounds': args.rounds, 'runs': runs}
    for mode, key, label in rows:
        one, two = median(mode, 'one host', key), median(mode, 'two hosts', key)
        figures[f'{mode}_{key}'] = {'one host': one, 'two hosts': two, 'ratio': two / one}
        print(f'{label:34s}{one:>12.2f}{two:>12.2f}{two / one:>12.2f}')
    same = {(r['ise'], r['isci']) for r in runs['lockstep']['one host'] + runs['lockstep']['two hosts']}
    print(f'lockstep ISE, ISCI of every run, one host and two: {sorted(same)}')
    return figures


if __name__ == '__main__':
    main()
