"""Soak: the node graph in real time for 10 minutes (hover, then the 2 m square lap after
lap: trajectory ``soak``), wind scenario, odometry noise on, recording a bag; memory and
CPU of every node sampled over time.

Checks, each reported and turned into the exit code (0 = all hold):
- the run reaches its duration and ends for no other reason (in real time this depends
  on the machine: the loop flips once its delay passes the margin, README
  "Performance"; the simulator's delay figures are printed with the checks);
- the recorder received every message the simulator published (no drops);
- the bag is valid: an independent reader (rosbags) deserialises every message, and its
  counts equal the recorder's;
- no node's resident memory grows by more than ``--memory-bound-mb`` from the end of the
  warm-up (``--warm-up-s`` of wall time after the flight began, i.e. after the simulator
  logged "participants ready": the caches are full by then) to the end of the run, and
  that span is at least ``--min-memory-window-s`` long. Counted from the flight, not from
  the launch: on a loaded machine the nodes' start-up alone can outlast a fixed delay (a
  CI run sampled the simulator at 1.7 MB, still starting, 12 s after the launch).

    python benchmarks/soak.py                 # 600 s, writes runs/soak/soak.json
    python benchmarks/soak.py --mode lockstep --duration 120 --warm-up-s 4   # the suite's variant

``--mode lockstep`` soaks the same graph, wind and noise with the simulator waiting for
every node: memory and recording then do not depend on the machine's speed (the suite's
test runs it so); real time is the benchmark.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fmfc_ros.runtime.domains import process_domain_id  # noqa: E402

NODES = ('sim_node', 'trajectory_generator', 'position_controller', 'attitude_controller',
         'metrics_recorder')


def node_processes(launch_pid: int) -> dict:
    """The node processes under ``fmfc launch``, by node name."""
    import psutil
    found = {}
    try:
        children = psutil.Process(launch_pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return found
    for child in children:
        try:
            cmdline = ' '.join(child.cmdline())
        except psutil.Error:
            continue
        for name in NODES:
            if f'/{name} ' in cmdline + ' ' and name not in found:
                found[name] = child
    return found


def sample(processes: dict) -> dict:
    import psutil
    out = {}
    for name, proc in processes.items():
        try:
            with proc.oneshot():
                if proc.status() == psutil.STATUS_ZOMBIE:
                    continue
                rss = proc.memory_info().rss / 2**20
                cpu = proc.cpu_percent(None)
        except psutil.Error:
            continue
        if rss > 0.0:
            out[name] = {'rss_mb': rss, 'cpu_percent': cpu}
    return out


def validate_bag(bag: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=600.0, help='sim seconds (default 600)')
    parser.add_argument('--out', default='runs/soak', help='output directory (replaced)')
    parser.add_argument('--sample-s', type=float, default=5.0, help='wall seconds between samples')
    parser.add_argument('--warm-up-s', type=float, default=None,
                        help='memory baseline, wall seconds after the flight began '
                             '(default: 20 %% of the duration)')
    parser.add_argument('--scenario', default='wind', help='scenario (default wind)')
    parser.add_argument('--no-noise', action='store_true', help='odometry noise off')
    parser.add_argument('--memory-bound-mb', type=float, default=25.0,
                        help='largest allowed RSS growth per node after the warm-up')
    parser.add_argument('--min-memory-window-s', type=float, default=5.0,
                        help='fewest wall seconds the memory growth must be measured over')
    parser.add_argument('--mode', choices=('realtime', 'lockstep'), default='realtime',
                        help='graph mode (default realtime; lockstep takes the machine\'s '
                             'speed out of the checks)')
    args = parser.parse_args(argv)
    out = Path(args.out)
    if out.exists():
        import shutil
        shutil.rmtree(out)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(process_domain_id()))
    cmd = [sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--mode', args.mode, '--trajectory',
           'soak', '--scenario', args.scenario, *([] if args.no_noise else ['--noise']),
           '--duration', repr(args.duration), '--out', str(out), '--json']
    warm_up_s = args.warm_up_s if args.warm_up_s is not None else 0.2 * args.duration
    started = time.monotonic()
    launch = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=env)
    # The nodes' logs (stdout, with the report as its last line), read as they come: the
    # simulator's "participants ready" is when the flight begins.
    lines: list[str] = []
    flight_began: list[float] = []

    def read_stdout() -> None:
        for line in launch.stdout:
            if not flight_began and '[sim_node]' in line and 'participants ready' in line:
                flight_began.append(time.monotonic() - started)
            lines.append(line)
    reader = threading.Thread(target=read_stdout, daemon=True)
    reader.start()
    timeline: list[dict] = []
    processes: dict = {}   # node name -> psutil.Process
    while launch.poll() is None:
        time.sleep(args.sample_s)
        for name, proc in node_processes(launch.pid).items():
            if name not in processes or processes[name].pid != proc.pid:
                processes[name] = proc   # keep the object: cpu_percent counts from its last call
        now = sample(processes)
        if now:
            timeline.append({'wall_s': time.monotonic() - started, 'nodes': now})
    stderr = launch.stderr.read()
    launch.wait()
    reader.join()
    stdout = ''.join(lines)
    checks: dict[str, bool] = {}
    result: dict = {'command': cmd, 'mode': args.mode, 'duration_s': args.duration,
                    'exit_code': launch.returncode,
                    'flight_began_wall_s': flight_began[0] if flight_began else None,
                    'timeline': timeline}
    if launch.returncode != 0:
        print(stderr[-3000:], file=sys.stderr)
        checks['run completed'] = False
    else:
        report = json.loads(stdout.strip().splitlines()[-1])
        summary = json.loads((out / 'summary.json').read_text())
        result['report'] = report
        checks['run completed'] = (report['end_reason'] is None
                                   and abs(report['sim_s'] - args.duration) < 0.05)
        checks['no dropped messages'] = report['dropped'] == {}
        counts = validate_bag(Path(report['bag']))
        recorded = {t: v['recorded'] for t, v in summary['topics'].items() if v['recorded']}
        result['bag_counts'] = counts
        checks['bag valid, counts = recorder'] = counts == recorded
    # The simulator's own account of the run (written on every ending): in real time its
    # command delay says whether the machine kept the loop within its margin.
    stats_path = out / 'sim_stats.json'
    if stats_path.exists():
        stats = json.loads(stats_path.read_text())
        result['sim_stats'] = {key: stats.get(key) for key in ('sim_s', 'end_reason', 'slips',
                                                               'slipped_s', 'realtime')}
    # Memory: per node, its first sample after the warm-up against its last one.
    growth, first, last, window = {}, {}, {}, {}
    for name in NODES:
        mine = [s for s in timeline if name in s['nodes']]
        after = [s for s in mine if flight_began and s['wall_s'] >= flight_began[0] + warm_up_s]
        if after:
            first[name], last[name] = after[0]['nodes'][name], mine[-1]['nodes'][name]
            growth[name] = last[name]['rss_mb'] - first[name]['rss_mb']
            window[name] = mine[-1]['wall_s'] - after[0]['wall_s']
    result['rss_growth_mb'] = growth
    result['memory_window_s'] = window
    cpu_series = {name: [s['nodes'][name]['cpu_percent'] for s in timeline[1:] if name in s['nodes']]
                  for name in NODES}
    result['mean_cpu_percent'] = {name: sum(cpu) / len(cpu) for name, cpu in cpu_series.items() if cpu}
    checks[f'memory growth <= {args.memory_bound_mb:g} MB per node'] = (
        len(growth) == len(NODES) and all(g <= args.memory_bound_mb for g in growth.values()))
    checks[f'memory measured over >= {args.min_memory_window_s:g} s per node'] = (
        len(window) == len(NODES) and all(w >= args.min_memory_window_s for w in window.values()))
    result['checks'] = checks
    out.mkdir(parents=True, exist_ok=True)
    (out / 'soak.json').write_text(json.dumps(result, indent=2, default=str) + '\n')

    print(f'soak: {args.duration:g} s {args.mode}, {len(timeline)} samples, in '
          f'{time.monotonic() - started:.0f} s wall')
    print('| node | RSS at warm-up (MB) | RSS at end (MB) | growth (MB) | mean CPU (%) | peak CPU (%) |')
    print('|---|---|---|---|---|---|')
    for name in NODES:
        cpu = cpu_series[name]
        if name in growth:
            print(f"| {name} | {first[name]['rss_mb']:.1f} | "
                  f"{last[name]['rss_mb']:.1f} | {growth[name]:+.1f} | "
                  f"{result['mean_cpu_percent'].get(name, 0.0):.1f} | {max(cpu, default=0.0):.1f} |")
    realtime = result.get('sim_stats', {}).get('realtime') or {}
    if args.mode == 'realtime' and realtime:
        print('command delay (ms, sim_stats.json): median {command_delay_ms_median}, '
              'p99 {command_delay_ms_p99}, max {command_delay_ms_max}'.format(**realtime)
              + f"; slips {result['sim_stats']['slips']} ({result['sim_stats']['slipped_s']} s)")
    for check, ok in checks.items():
        print(f'{"ok  " if ok else "FAIL"} {check}')
    print(f'details: {out / "soak.json"}')
    return 0 if all(checks.values()) else 1


if __name__ == '__main__':
    raise SystemExit(main())
