"""Per-evaluation time of the fuzzy gain scheduler: the exact closed-form fast path against
skfuzzy.control and skfuzzy's lower-level functions, on the same seeded random inputs.

Claim measured: the fast path serves a 100 Hz loop on 3 axes in well under 10 us per call,
and is >= 1000x faster than skfuzzy.control. Also prints the largest |difference| of the
fast path to each reference over the same inputs.

    python benchmarks/bench_fuzzy.py [--evaluations N] [--seed S]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fmfc_ros.control.fuzzy import (  # noqa: E402  (path set above)
    FuzzyGainScheduler, FuzzyScaling, ReferenceFuzzyScheduler, mamdani_with_skfuzzy_functions)

from targets import TARGETS  # noqa: E402

SPEEDUP_TARGET = TARGETS['fuzzy_speed_up'].limit
FAST_PATH_BUDGET_US = 10.0


def _time_per_call(evaluate: Callable[[float, float], tuple[float, float]],
                   inputs: Sequence[tuple[float, float]], repeats: int = 1) -> tuple[float, list]:
    """Seconds per call (best of ``repeats`` passes over ``inputs``) and the last outputs."""
    best = float('inf')
    outputs: list = []
    for _ in range(repeats):
        start = time.perf_counter()
        outputs = [evaluate(e, de) for e, de in inputs]
        best = min(best, (time.perf_counter() - start) / len(inputs))
    return best, outputs


def _max_difference(a: list, b: list) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def main(argv: Sequence[str] | None = None) -> dict:
    """Run the benchmark, print a report, return its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--evaluations', type=int, default=300,
                        help='random input pairs, each evaluated by all three (default 300; '
                             'skfuzzy.control takes ~28 ms each)')
    parser.add_argument('--seed', type=int, default=0, help='input generator seed')
    args = parser.parse_args(argv)
    if args.evaluations < 1:
        parser.error('--evaluations must be >= 1')

    # Inputs in [-1.2, 1.2]^2 on unit scaling: some saturate, as in flight.
    rng = np.random.default_rng(args.seed)
    inputs = [(float(e), float(de)) for e, de in rng.uniform(-1.2, 1.2, (args.evaluations, 2))]

    fast = FuzzyGainScheduler(FuzzyScaling(1.0, 1.0, 1.0, 1.0))
    reference = ReferenceFuzzyScheduler()
    fast.gains(0.1, 0.2)                       # compile or load the cached kernel
    reference.gains(0.1, 0.2)
    mamdani_with_skfuzzy_functions(0.1, 0.2)   # build the sampled universes

    # The fast path is too quick for one pass to time well: repeat it over the inputs.
    fast_repeats = max(5, 200_000 // args.evaluations)
    t_fast, out_fast = _time_per_call(fast.gains, inputs, repeats=fast_repeats)
    t_control, out_control = _time_per_call(reference.gains, inputs)
    t_functions, out_functions = _time_per_call(mamdani_with_skfuzzy_functions, inputs)

    figures = {
        'evaluations': args.evaluations,
        'seed': args.seed,
        'fast_us': t_fast * 1e6,
        'skfuzzy_control_us': t_control * 1e6,
        'skfuzzy_functions_us': t_functions * 1e6,
        'speedup_vs_skfuzzy_control': t_control / t_fast,
        'speedup_vs_skfuzzy_functions': t_functions / t_fast,
        'max_diff_vs_skfuzzy_control': _max_difference(out_fast, out_control),
        'max_diff_vs_skfuzzy_functions': _max_difference(out_fast, out_functions),
    }
    print(f"fuzzy gain scheduler, {args.evaluations} random inputs (seed {args.seed}), "
          f"kp and kd per evaluation")
    print(f"  fast path (closed form, numba)      {figures['fast_us']:12.2f} us"
          f"   (budget {FAST_PATH_BUDGET_US:g} us)")
    print(f"  skfuzzy.control (step 0.001)        {figures['skfuzzy_control_us']:12.2f} us"
          f"   speed-up {figures['speedup_vs_skfuzzy_control']:9.0f}x"
          f"   (target >= {SPEEDUP_TARGET:g}x)")
    print(f"  skfuzzy functions (step 0.001)      {figures['skfuzzy_functions_us']:12.2f} us"
          f"   speed-up {figures['speedup_vs_skfuzzy_functions']:9.0f}x")
    print(f"  max |fast - skfuzzy.control|        {figures['max_diff_vs_skfuzzy_control']:.3g}")
    print(f"  max |fast - skfuzzy functions|      {figures['max_diff_vs_skfuzzy_functions']:.3g}")
    return figures


if __name__ == '__main__':
    main()
