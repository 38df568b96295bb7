"""The first `fmfc simulate` after set-up against the next one, each a fresh process.

Set-up is emulated as `make` does it, into an empty numba cache (``NUMBA_CACHE_DIR``, a
temporary directory, so the machine's own cache is neither used nor touched): ``python -m
fmfc_ros.engine.precompile``, then the 50 s square twice; ``--rounds`` times (a fresh cache each), and
the medians compared (one ~1 s flight moves by tens of percent with the load here). Reported: each run's ``wall_s`` (the flight
as `fmfc simulate` reports it; kernels are loaded before its clock starts) and the
command's wall time from start to exit (imports and cache loads included). Then the same
without the set-up step: the first run compiles, and its command time shows what the set-
up saves (its ``wall_s`` must not show it).

Target (benchmarks/targets.py, issue 15: the first run no slower than the next): the
first run after set-up compiles no numba kernel (counted from numba's cache log,
``NUMBA_DEBUG_CACHE``: a kernel compiled mid-run would be saved to the cache then). That
count does not depend on the load; the wall_s ratio, reported beside it, does.

    python benchmarks/bench_first_run.py
"""
from __future__ import annotations

import argparse
import json
import os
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


def _timed(args: list[str], env: dict) -> tuple[float, str]:
    started = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', *args], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(f'{" ".join(args)} failed:\n{proc.stderr[-2000:]}')
    return time.monotonic() - started, proc.stdout


def _simulate(env: dict) -> dict:
    command_s, out = _timed(['fmfc_ros.cli', 'simulate', '--json'], dict(env, NUMBA_DEBUG_CACHE='1'))
    lines = out.strip().splitlines()
    return {'wall_s': json.loads(lines[-1])['wall_s'], 'command_s': command_s,
            'kernels_compiled': sum(1 for line in lines if 'data saved' in line)}


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args(argv)
    figures: dict = {}
    for variant, set_up in (('after set-up', True), ('no set-up', False)):
        rounds = []
        for _ in range(args.rounds):
            with tempfile.TemporaryDirectory(prefix='fmfc-bench-numba-') as cache:
                env = dict(os.environ, NUMBA_CACHE_DIR=cache)
                warm_s = _timed(['fmfc_ros.engine.precompile'], env)[0] if set_up else None
                rounds.append({'warm_s': warm_s, 'first': _simulate(env), 'second': _simulate(env)})
        med = {k: {m: statistics.median(r[k][m] for r in rounds) for m in ('wall_s', 'command_s')}
               for k in ('first', 'second')}
        figures[variant] = {'rounds': rounds, **med,
                            'warm_s': statistics.median(r['warm_s'] for r in rounds) if set_up else None,
                            'wall_s_ratio': med['first']['wall_s'] / med['second']['wall_s'],
                            'command_s_ratio': med['first']['command_s'] / med['second']['command_s']}
    target = TARGETS['first_run_compiled']
    compiled = max(r['first']['kernels_compiled'] for r in figures['after set-up']['rounds'])
    for variant in ('after set-up', 'no set-up'):
        f = figures[variant]
        warm = f'set-up (python -m fmfc_ros.engine.precompile) {f["warm_s"]:.1f} s; ' if f['warm_s'] else ''
        print(f'{variant}, medians of {args.rounds}: {warm}first run wall_s {f["first"]["wall_s"]:.3f} s, '
              f'command {f["first"]["command_s"]:.1f} s; next run wall_s {f["second"]["wall_s"]:.3f} s, '
              f'command {f["second"]["command_s"]:.1f} s; first / next: wall_s '
              f'{f["wall_s_ratio"]:.2f}, command {f["command_s_ratio"]:.2f}; kernels compiled by '
              f'the first run: {max(r["first"]["kernels_compiled"] for r in f["rounds"])}')
    figures['first_run_compiled'] = compiled
    print(f'{target.text}: {compiled}, {target.verdict(compiled)}')
    return figures


if __name__ == '__main__':
    main()
