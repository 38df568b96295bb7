"""How a fleet's cost grows with its size (docs/fleet.md): the lockstep square with N
vehicles over the node graph (``fmfc launch --vehicles N``, each vehicle's nodes as
separate processes, and composed where ``--compose`` exists) and in the engine
(``fmfc_ros.engine.fleet``), printing the wall time per vehicle-step against N = 1, all
measured in one run.

Over the graph the figure is the simulator's mean step (``sim_stats.json``: from one
instant's odometry to the next, every vehicle's command in) over N; in the engine, the
loop's wall time over N x steps. 1.0 means a vehicle costs what one vehicle alone does;
N vehicles on 2 cores cannot do better than N / 2 in wall time over the graph, where each
vehicle adds three processes.

    python benchmarks/bench_fleet.py [--graph-sizes 1 2 4 8 16] [--engine-sizes 1 ... 100]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from graph_runs import launch  # noqa: E402

GRAPH_SIZES = (1, 2, 4, 8, 16)
ENGINE_SIZES = (1, 2, 4, 8, 16, 32, 64, 100)


def compose_modes() -> tuple[str, ...]:
    """How the graph's nodes may be grouped into processes (``fmfc launch --compose``):
    ('none',) where this tree has no composition."""
    text = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--help'],
                          capture_output=True, text=True).stdout
    return ('none', 'vehicle', 'all') if '--compose' in text else ('none',)


def graph_step_ms(vehicles: int, duration_s: float, compose: str) -> tuple[float, float, dict]:
    """The simulator's mean lockstep step (ms) and the command's wall time (s)."""
    extra = ('--compose', compose) if compose != 'none' else ()
    report, stats = launch('--vehicles', str(vehicles), '--duration', repr(duration_s), *extra)
    figures = {n: (v['ise'], v['isci']) for n, v in report['vehicles'].items()}
    return stats['lockstep']['step_ms_mean'], report['process_wall_s'], figures


def engine_step_ms(vehicles: int, duration_s: float) -> tuple[float, dict]:
    from fmfc_ros.engine.fleet import FleetEngine
    from fmfc_ros.graph.fleet import shorthand_fleet
    from fmfc_ros.graph.run_spec import RunSpec
    engine = FleetEngine(shorthand_fleet(vehicles, None), RunSpec(duration_s=duration_s))
    result = engine.run()
    steps = max(e.steps_flown for e in engine.engines)
    figures = {n: (r.metrics.ise, r.metrics.isci) for n, r in zip(result.names, result.results)}
    return 1e3 * result.wall_s / steps, figures


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--graph-sizes', type=int, nargs='+', default=list(GRAPH_SIZES))
    parser.add_argument('--engine-sizes', type=int, nargs='+', default=list(ENGINE_SIZES))
    parser.add_argument('--graph-duration', type=float, default=5.0,
                        help='sim seconds of the square over the graph (default 5)')
    parser.add_argument('--engine-duration', type=float, default=10.0,
                        help='sim seconds of the square in the engine (default 10)')
    args = parser.parse_args(argv)
    started = time.monotonic()
    graph: dict[str, dict[str, dict]] = {}
    agree = True
    engine_figures: dict[int, dict] = {}
    for compose in compose_modes():
        rows = graph.setdefault(compose, {})
        for n in args.graph_sizes:
            try:
                step_ms, wall_s, figures = graph_step_ms(n, args.graph_duration, compose)
            except RuntimeError as exc:
                # A size this machine cannot start (the lockstep start timeout, with 3N + 2
                # processes on 2 cores): recorded as such, the other sizes still flown.
                reason = next((line.split('error: ', 1)[1][:160] for line in str(exc).splitlines()
                               if 'error: ' in line), str(exc).splitlines()[0])
                rows[str(n)] = {'failed': reason}
                print(f'graph, compose {compose}, {n:3d} vehicles: failed: {reason}', flush=True)
                continue
            rows[str(n)] = {'step_ms': step_ms, 'command_wall_s': wall_s,
                            'per_vehicle_step_ms': step_ms / n}
            if n not in engine_figures:
                engine_figures[n] = engine_step_ms(n, args.graph_duration)[1]
            agree = agree and figures == engine_figures[n]
            print(f'graph, compose {compose}, {n:3d} vehicles: {step_ms:8.2f} ms per step, '
                  f'{step_ms / n:6.2f} ms per vehicle-step, command {wall_s:.1f} s', flush=True)
    engine: dict[str, dict] = {}
    for n in args.engine_sizes:
        step_ms, _ = engine_step_ms(n, args.engine_duration)
        engine[str(n)] = {'step_ms': step_ms, 'per_vehicle_step_ms': step_ms / n}
        print(f'engine, {n:3d} vehicles: {step_ms:8.3f} ms per step, {step_ms / n:7.4f} ms per '
              'vehicle-step', flush=True)
    for rows in list(graph.values()) + [engine]:
        flown = {n: r for n, r in rows.items() if 'failed' not in r}
        if not flown:
            continue
        one = flown[min(flown, key=int)]['per_vehicle_step_ms']
        for row in flown.values():
            row['against_one'] = row['per_vehicle_step_ms'] / one
    print('cost per vehicle-step against N = 1:')
    for compose, rows in graph.items():
        print(f'  graph ({compose}): ' + ', '.join(
            f'N={n} {r["against_one"]:.2f}' if 'against_one' in r else f'N={n} failed'
            for n, r in rows.items()))
    print('  engine: ' + ', '.join(f'N={n} {r["against_one"]:.2f}' for n, r in engine.items()))
    print(f'every vehicle over the graph flew the engine\'s ISE and ISCI: {agree}')
    return {'graph': graph, 'engine': engine, 'graph_duration_s': args.graph_duration,
            'engine_duration_s': args.engine_duration, 'graph_equals_engine': agree,
            'wall_s': time.monotonic() - started}


if __name__ == '__main__':
    main()
