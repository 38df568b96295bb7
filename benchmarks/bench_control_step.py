"""Time of one full outer-loop step (three axes, estimator and fuzzy gains included) and of
one attitude step, on the inputs of a real run.

Claim measured: one FiPD position step takes 50 us or less. The inputs are the odometry
and references of an engine run of the square (recorded first, then replayed through
fresh controllers), so the fuzzy inputs and branches are those of flight.

    python benchmarks/bench_control_step.py [--repeats N]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fmfc_ros.control.factory import (  # noqa: E402
    make_attitude_controller, make_position_controller)
from fmfc_ros.graph.run_spec import RunSpec, node_parameters  # noqa: E402
from fmfc_ros.engine.flight import Engine  # noqa: E402

from targets import TARGETS  # noqa: E402

STEP_BUDGET_US = TARGETS['fipd_step_us'].limit


def recorded_inputs(spec: RunSpec):
    """(odometry, reference, attitude command) of every step of an engine run."""
    engine = Engine(spec)
    inputs = []
    update = engine.position.controller.update

    def spy(odom, ref):
        command = update(odom, ref)
        inputs.append((odom, ref, command))
        return command
    engine.position.controller.update = spy
    engine.run()
    return inputs


def time_steps(make, inputs, step, repeats: int) -> float:
    """Best seconds per step over ``repeats`` passes, each with a fresh controller."""
    best = float('inf')
    for _ in range(repeats):
        controller = make()
        start = time.perf_counter()
        for item in inputs:
            step(controller, item)
        best = min(best, (time.perf_counter() - start) / len(inputs))
    return best


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args(argv)
    spec = RunSpec(controller='fipd')
    params = node_parameters(spec)
    inputs = recorded_inputs(spec)
    figures = {'steps': len(inputs)}
    for name in ('fipd', 'ipd', 'fuzzy_pid'):
        seconds = time_steps(lambda n=name: make_position_controller(
            params['position_controller'], 'bench', controller_type=n), inputs,
            lambda c, item: c.update(item[0], item[1]), args.repeats)
        figures[f'{name}_step_us'] = seconds * 1e6
    seconds = time_steps(lambda: make_attitude_controller(params['attitude_controller'], 'bench'),
                         inputs, lambda c, item: c.update(item[0], item[2]), args.repeats)
    figures['attitude_step_us'] = seconds * 1e6
    figures['fipd_budget_ratio'] = figures['fipd_step_us'] / STEP_BUDGET_US
    print(f'control steps over {len(inputs)} recorded samples of the square (best of '
          f'{args.repeats}):')
    for name in ('fipd', 'ipd', 'fuzzy_pid'):
        print(f'  {name:10s} position step  {figures[f"{name}_step_us"]:7.1f} us')
    print(f'  attitude PID + mixer     {figures["attitude_step_us"]:7.1f} us')
    print(f'  FiPD step / {STEP_BUDGET_US:.0f} us budget = {figures["fipd_budget_ratio"]:.2f}')
    return figures


if __name__ == '__main__':
    main()
