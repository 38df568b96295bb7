"""`fmfc table` over the node graph: Table 5 and the aggressive trajectory (18 graph runs,
two at a time on these 2 cores), timed end to end, command start to exit.

Target (benchmarks/targets.py, issue 15): <= 2 minutes. The runs go to a fresh temporary
directory (a directory with finished runs would be reused, not flown).

    python benchmarks/bench_table.py [--jobs 2]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fmfc_ros.runtime.domains import process_domain_id  # noqa: E402
from targets import TARGETS  # noqa: E402


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--jobs', type=int, default=2, help='graph runs at a time (default 2)')
    parser.add_argument('--duration', type=float, default=None,
                        help='seconds per run (default: each trajectory\'s; a shorter one is '
                             'a smoke test, not the target\'s figure)')
    args = parser.parse_args(argv)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(process_domain_id()))
    with tempfile.TemporaryDirectory(prefix='fmfc-bench-table-') as tmp:
        out = Path(tmp) / 'table'
        started = time.monotonic()
        proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'table', '--jobs',
                               str(args.jobs), '--out', str(out),
                               *(['--duration', repr(args.duration)] if args.duration else [])],
                              capture_output=True, text=True, env=env, cwd=REPO, timeout=3600)
        wall_s = time.monotonic() - started
        if proc.returncode != 0:
            raise RuntimeError(f'fmfc table failed ({proc.returncode}):\n{proc.stderr[-2000:]}')
        runs = json.loads((out / 'runs.json').read_text())
    target = TARGETS['table_graph_s']
    if args.duration:
        print(f'(--duration {args.duration:g}: shortened runs, not the target\'s figure)')
    figures = {'wall_s': wall_s, 'runs': len(runs), 'jobs': args.jobs, 'duration_s': args.duration,
               'ended_early': sum(1 for r in runs if r.get('end_reason'))}
    print(f'fmfc table over the graph: {len(runs)} runs, {args.jobs} at a time, in {wall_s:.1f} s '
          f'({wall_s / 60:.2f} min); {target.text}: {target.verdict(wall_s)}')
    return figures


if __name__ == '__main__':
    main()
