"""Speed of the in-process engine on the paper's 50 s square (FiPD, nominal), as a ratio to
real time, and, when a rotorpy venv is given, to rotorpy's sequential simulator flying the
same square in the same run.

Claim measured: the engine runs at least 50x faster than real time on one core (it is
single-threaded). The physics run at 1 kHz with RK4 and the control at 100 Hz.

    python benchmarks/bench_engine.py [--repeats N] [--rotorpy-python /tmp/rotorpy-venv/bin/python]

``benchmarks/rotorpy_square.py`` documents how to make the rotorpy venv (rotorpy is not a
dependency of this package).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fmfc_ros.engine import Engine, RunSpec  # noqa: E402

REAL_TIME_TARGET = 50.0


def engine_real_time_factor(repeats: int) -> tuple[float, float]:
    """Best (wall seconds, real-time factor) of ``repeats`` full runs, set-up excluded."""
    best = float('inf')
    sim_s = 0.0
    for _ in range(repeats):
        engine = Engine(RunSpec(controller='fipd', trajectory='square', scenario='nominal'))
        start = time.perf_counter()
        result = engine.run()
        best = min(best, time.perf_counter() - start)
        sim_s = result.sim_s
    return best, sim_s / best


def rotorpy_figures(python: str) -> dict | None:
    script = Path(__file__).with_name('rotorpy_square.py')
    proc = subprocess.run([python, str(script)], capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        print(f'rotorpy run failed ({proc.returncode}): {proc.stderr.strip()[-500:]}')
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--rotorpy-python', default=os.environ.get('ROTORPY_PYTHON'),
                        help='python of a venv with rotorpy installed (optional)')
    args = parser.parse_args(argv)
    Engine(RunSpec(duration_s=0.1)).run()  # load the compiled kernels once
    wall, factor = engine_real_time_factor(args.repeats)
    figures = {'engine_wall_s': wall, 'engine_real_time_factor': factor,
               'target_ratio': factor / REAL_TIME_TARGET}
    print(f'engine: 50 s square (FiPD, nominal, 1 kHz RK4, 100 Hz control) in {wall:.3f} s '
          f'= {factor:.1f}x real time (target {REAL_TIME_TARGET:.0f}x: ratio '
          f'{figures["target_ratio"]:.2f})')
    if args.rotorpy_python:
        rotorpy = rotorpy_figures(args.rotorpy_python)
        if rotorpy is not None:
            figures['rotorpy'] = rotorpy
            figures['engine_over_rotorpy'] = factor / rotorpy['real_time_factor']
            print(f'rotorpy {rotorpy.get("version")}: same square in {rotorpy["wall_s"]:.3f} s = '
                  f'{rotorpy["real_time_factor"]:.1f}x real time at {rotorpy.get("sim_rate_hz")} Hz; '
                  f'engine / rotorpy = {figures["engine_over_rotorpy"]:.2f}')
    else:
        print('rotorpy: not run (give --rotorpy-python or ROTORPY_PYTHON)')
    return figures


if __name__ == '__main__':
    main()
