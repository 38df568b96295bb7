"""How a robustness study scales with its worker processes: `fmfc study` (the three
controllers, ``--seeds`` noise and wind seeds each, in-process engine runs) with one worker
and with two, alternating for ``--rounds`` rounds, each a fresh command timed from start
to exit. Both must give the same rows (the runs are deterministic).

Target (benchmarks/targets.py): 2 workers >= 1.8x one on these 2 cores (issue 15 asks
studies to scale with the core count; the figure is this project's).

    python benchmarks/bench_studies.py [--seeds 4] [--rounds 2]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from targets import TARGETS  # noqa: E402

WORKERS = (1, 2)


def _study(jobs: int, seeds: int) -> tuple[float, list]:
    with tempfile.TemporaryDirectory(prefix='fmfc-bench-study-') as tmp:
        started = time.monotonic()
        proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'study', '--seeds', str(seeds),
                               '--jobs', str(jobs), '--out', tmp, '--json'],
                              capture_output=True, text=True, cwd=REPO, timeout=3600)
        wall_s = time.monotonic() - started
    if proc.returncode != 0:
        raise RuntimeError(f'fmfc study --jobs {jobs} failed:\n{proc.stderr[-2000:]}')
    return wall_s, json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=4, help='seeds per controller (default 4)')
    parser.add_argument('--rounds', type=int, default=2)
    args = parser.parse_args(argv)
    walls: dict[int, list[float]] = {j: [] for j in WORKERS}
    outputs = []
    for _ in range(args.rounds):
        for jobs in WORKERS:
            wall_s, output = _study(jobs, args.seeds)
            walls[jobs].append(wall_s)
            outputs.append(output)
    median = {j: statistics.median(w) for j, w in walls.items()}
    speed_up = median[1] / median[2]
    same = all(o == outputs[0] for o in outputs)
    target = TARGETS['study_speed_up_2']
    figures = {'seeds': args.seeds, 'runs': 3 * args.seeds, 'rounds': args.rounds,
               'wall_s': {str(j): w for j, w in walls.items()},
               'median_wall_s': {str(j): m for j, m in median.items()},
               'speed_up_2': speed_up, 'identical_results': same}
    print(f'fmfc study, {3 * args.seeds} engine runs, median of {args.rounds}: 1 worker '
          f'{median[1]:.1f} s, 2 workers {median[2]:.1f} s: {speed_up:.2f}x; identical results: '
          f'{same}; {target.text}: {target.verdict(speed_up)}')
    return figures


if __name__ == '__main__':
    main()
