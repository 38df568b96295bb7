"""Delay margin: how much latency between odometry and rotor command the closed loop
tolerates, per position controller and scenario, on the paper's square.

Each run is the in-process engine with ``RunSpec.command_delay_s``: every rotor-speed
command takes effect that much sim time after the odometry it was computed from, as over
the real-time node graph, whose delay sim_node reports (``command_delay_ms_*`` in
sim_stats.json). Delays are scanned upwards in ``--step-ms`` until a run leaves the safety
limits (sim_node/safety.py); the margin is the largest delay below the first failure.
Sim time only: the figures do not depend on the machine's load.

    python benchmarks/delay_margin.py [--max-ms 40] [--step-ms 1] [--noise]
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmfc_ros.graph.run_spec import RunSpec  # noqa: E402

from fmfc_ros.engine.flight import simulate  # noqa: E402

CONTROLLERS = ('fipd', 'ipd', 'fuzzy_pid')
SCENARIOS = ('nominal', 'wind')


def scan(controller: str, scenario: str, trajectory: str, max_ms: int, step_ms: int,
         noise: bool) -> dict:
    """ISE per delay, from 0 up to the first delay whose run ends early."""
    overrides = {'sim_node': {'odometry_noise.enabled': True}} if noise else {}
    runs = []
    for delay_ms in range(0, max_ms + 1, step_ms):
        result = simulate(RunSpec(controller=controller, trajectory=trajectory, scenario=scenario,
                                  overrides=overrides, command_delay_s=delay_ms / 1e3))
        runs.append({'delay_ms': delay_ms, 'ise': result.metrics.ise,
                     'end_reason': result.end_reason})
        if result.end_reason:
            break
    flown = [r['delay_ms'] for r in runs if not r['end_reason']]
    failed = [r for r in runs if r['end_reason']]
    return {'controller': controller, 'scenario': scenario, 'runs': runs,
            'margin_ms': max(flown) if flown else None,
            'first_failure_ms': failed[0]['delay_ms'] if failed else None,
            'first_failure': failed[0]['end_reason'] if failed else None}


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trajectory', default='square')
    parser.add_argument('--max-ms', type=int, default=40)
    parser.add_argument('--step-ms', type=int, default=1)
    parser.add_argument('--noise', action='store_true', help='odometry noise on')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--json', metavar='FILE', help='write every run to FILE')
    args = parser.parse_args(argv)
    if args.max_ms < 0 or args.step_ms <= 0:
        parser.error('--max-ms must be >= 0 and --step-ms > 0')
    combos = [(c, s) for c in CONTROLLERS for s in SCENARIOS]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(scan, c, s, args.trajectory, args.max_ms, args.step_ms, args.noise)
                   for c, s in combos]
        results = [f.result() for f in futures]
    print(f'delay margin on the {args.trajectory} (odometry noise {"on" if args.noise else "off"}), '
          f'delays scanned in {args.step_ms} ms steps up to {args.max_ms} ms:')
    print('| controller | scenario | ISE at 0 ms | ISE at the margin | margin (ms) | first failure |')
    print('|---|---|---|---|---|---|')
    for r in results:
        at_margin = next((x['ise'] for x in r['runs'] if x['delay_ms'] == r['margin_ms']), None)
        failure = (f"{r['first_failure_ms']} ms: {r['first_failure']}" if r['first_failure']
                   else f'none up to {args.max_ms} ms')
        margin = '-' if r['margin_ms'] is None else r['margin_ms']
        ise_margin = '-' if at_margin is None else f'{at_margin:.4f}'
        print(f"| {r['controller']} | {r['scenario']} | {r['runs'][0]['ise']:.4f} | "
              f"{ise_margin} | {margin} | {failure} |")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + '\n')
    return {'trajectory': args.trajectory, 'noise': args.noise, 'max_ms': args.max_ms,
            'step_ms': args.step_ms, 'scans': results}


if __name__ == '__main__':
    main()
