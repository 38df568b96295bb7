"""Speed of the in-process engine on the paper's 50 s square (FiPD, nominal), as a ratio to
real time, and, when a rotorpy venv is given, to rotorpy's sequential simulator flying the
same square in the same run; with ``--grid`` and ``--report`` also the tuning grid of one
controller and ``fmfc report``.

Targets (benchmarks/targets.py): issue 15's, the engine at >= 200x real time on one core
and >= 60x rotorpy's simulator; issue 29's, the engine (now the compiled loop,
``fmfc_ros/engine/compiled.py``) at >= 1000x and >= 300x rotorpy, the tuning grid of one
controller (360 runs of 50 s, ``fmfc tune --controllers fipd --jobs 2``) in <= 20 s and
``fmfc report --jobs 2`` in <= 3 min. The physics run at 1 kHz with RK4 and the control at
100 Hz. The Python loop (``Engine(path='python')``, what ``Engine.step`` flies) is timed in
the same run too.

    python benchmarks/bench_engine.py [--repeats N] [--baseline COMMIT] [--rounds N]
                                      [--rotorpy-python /tmp/rotorpy-venv/bin/python]
                                      [--grid] [--report]

With ``--baseline`` (default 79bc754, issue 29's "today": the engine before the compiled
loop; ``none`` to skip) the same run also times that commit's engine: ``git archive`` of
the commit into a temporary directory, run in a subprocess with PYTHONPATH set to it,
alternating with the current tree's engine (also in a subprocess, so both pay the same
process costs) for ``--rounds`` rounds; it prints both medians and their ratio, and every
issue 29 target beside that commit's figure. ``--grid`` and ``--report`` run the commands
once in each tree (each tree's kernels compiled first, untimed). The machine's load
changes from second to second, so only figures from one such run compare.

``benchmarks/rotorpy_square.py`` documents how to make the rotorpy venv (rotorpy is not a
dependency of this package).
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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from fmfc_ros.graph.run_spec import RunSpec  # noqa: E402

from fmfc_ros.engine.flight import Engine  # noqa: E402
from targets import ISSUE_29_BASELINE, TARGETS  # noqa: E402


def engine_real_time_factor(repeats: int, path: str = 'auto') -> tuple[float, float]:
    """Best (wall seconds, real-time factor) of ``repeats`` full runs, set-up excluded."""
    best = float('inf')
    sim_s = 0.0
    for _ in range(repeats):
        engine = Engine(RunSpec(controller='fipd', trajectory='square', scenario='nominal'),
                        path=path)
        start = time.perf_counter()
        result = engine.run()
        best = min(best, time.perf_counter() - start)
        sim_s = result.sim_s
    return best, sim_s / best


ROOT = Path(__file__).resolve().parents[1]
BASELINE_COMMIT = ISSUE_29_BASELINE
#: One engine run of the square in a fresh process, kernels loaded first: prints wall s.
_CHILD = (
    'import json, sys, time\n'
    'from fmfc_ros.engine.flight import Engine\nfrom fmfc_ros.graph.run_spec import RunSpec\n'
    'Engine(RunSpec(duration_s=6.0)).run()\n'       # past take-off: every kernel called once
    'walls = []\n'
    'for _ in range(int(sys.argv[1])):\n'
    '    engine = Engine(RunSpec(controller="fipd", trajectory="square", scenario="nominal"))\n'
    '    start = time.perf_counter()\n'
    '    result = engine.run()\n'
    '    walls.append(time.perf_counter() - start)\n'
    'print(json.dumps({"walls": walls, "sim_s": result.sim_s}))\n')


def _timed_runs(tree: Path, runs: int) -> dict:
    env = {**os.environ, 'PYTHONPATH': str(tree)}
    proc = subprocess.run([sys.executable, '-c', _CHILD, str(runs)], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(f'engine run in {tree} failed: {proc.stderr.strip()[-800:]}')
    return json.loads(proc.stdout.strip().splitlines()[-1])


def old_vs_new(commit: str, rounds: int, runs_per_round: int = 2) -> dict:
    """Median wall s of the square for ``commit``'s engine and this tree's, alternating."""
    with tempfile.TemporaryDirectory(prefix='fmfc-baseline-') as tmp:
        archive = subprocess.run(['git', '-C', str(ROOT), 'archive', commit],
                                 capture_output=True, check=True).stdout
        subprocess.run(['tar', '-x', '-C', tmp], input=archive, check=True)
        trees = {'old': Path(tmp), 'new': ROOT}
        walls: dict[str, list[float]] = {'old': [], 'new': []}
        sim_s = 0.0
        for _ in range(rounds):
            for label, tree in trees.items():
                out = _timed_runs(tree, runs_per_round)
                walls[label] += out['walls']
                sim_s = out['sim_s']
    median = {label: statistics.median(w) for label, w in walls.items()}
    return {'commit': commit, 'sim_s': sim_s, 'walls_s': walls, 'median_wall_s': median,
            'real_time_factor': {label: sim_s / m for label, m in median.items()},
            'speed_up': median['old'] / median['new']}


def _extracted(commit: str, tmp: str) -> Path:
    archive = subprocess.run(['git', '-C', str(ROOT), 'archive', commit],
                             capture_output=True, check=True).stdout
    subprocess.run(['tar', '-x', '-C', tmp], input=archive, check=True)
    return Path(tmp)


def _command_wall_s(tree: Path, args: list[str], timeout: float) -> float:
    """Wall seconds of ``python -m fmfc_ros.cli ARGS`` run from ``tree`` (its own sources),
    after its kernels were compiled into its cache (untimed)."""
    env = {**os.environ, 'PYTHONPATH': str(tree)}
    subprocess.run([sys.executable, '-m', 'fmfc_ros.engine.precompile'], cwd=tree, env=env,
                   capture_output=True, check=True, timeout=1800)
    started = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', *args], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=timeout)
    wall_s = time.monotonic() - started
    if proc.returncode != 0:
        raise RuntimeError(f'fmfc {" ".join(args)} in {tree} failed: {proc.stderr[-800:]}')
    return wall_s


def commands_old_vs_new(commit: str, which: Sequence[str]) -> dict:
    """The tuning grid of one controller ('grid') and ``fmfc report`` ('report'), once in
    ``commit``'s tree and once in this one, with 2 workers."""
    out: dict = {'commit': commit}
    with tempfile.TemporaryDirectory(prefix='fmfc-baseline-') as tmp, \
            tempfile.TemporaryDirectory(prefix='fmfc-bench-out-') as dump:
        trees = {'old': _extracted(commit, tmp), 'new': ROOT}
        for name in which:
            out[name] = {}
            for label, tree in trees.items():
                where = Path(dump) / f'{name}-{label}'
                where.mkdir()
                if name == 'grid':
                    args = ['tune', '--controllers', 'fipd', '--jobs', '2', '--out', str(where),
                            '--force']
                else:
                    # The report rewrites README's headline: a copy of the tree's takes it.
                    (where / 'README.md').write_text((tree / 'README.md').read_text())
                    args = ['report', '--jobs', '2', '--out', str(where / 'results.md'),
                            '--runs', str(where / 'runs'), '--readme', str(where / 'README.md')]
                out[name][label] = _command_wall_s(tree, args, timeout=7200)
    return out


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
    parser.add_argument('--baseline', default=BASELINE_COMMIT,
                        help="commit whose engine to time against this tree's ('none': skip)")
    parser.add_argument('--rounds', type=int, default=3,
                        help='alternating old/new rounds (2 runs each) for --baseline')
    parser.add_argument('--grid', action='store_true',
                        help="time one controller's tuning grid here and in --baseline's tree")
    parser.add_argument('--report', action='store_true',
                        help='time `fmfc report --jobs 2` here and in --baseline\'s tree (long)')
    args = parser.parse_args(argv)
    Engine(RunSpec(duration_s=0.1)).run()  # load the compiled kernels once
    Engine(RunSpec(duration_s=0.1), path='python').run()
    wall, factor = engine_real_time_factor(args.repeats)
    python_wall, python_factor = engine_real_time_factor(args.repeats, path='python')
    target = TARGETS['engine_x']
    figures = {'engine_wall_s': wall, 'engine_real_time_factor': factor,
               'target_ratio': target.ratio(factor),
               'python_loop': {'wall_s': python_wall, 'real_time_factor': python_factor}}
    print(f'engine: 50 s square (FiPD, nominal, 1 kHz RK4, 100 Hz control) in {wall:.3f} s '
          f'= {factor:.1f}x real time (compiled loop); {target.text}: {target.verdict(factor)}')
    print(f'the Python loop (Engine.step), same run: {python_wall:.3f} s = {python_factor:.1f}x '
          f'real time; the compiled loop is {python_wall / wall:.2f}x faster')
    if args.baseline != 'none':
        both = old_vs_new(args.baseline, args.rounds)
        figures['old_vs_new'] = both
        old, new = both['median_wall_s']['old'], both['median_wall_s']['new']
        rtf = both['real_time_factor']
        print(f'old ({args.baseline}) vs new, {args.rounds} alternating rounds of 2 runs, medians: '
              f'old {old:.3f} s = {rtf["old"]:.1f}x real time, new {new:.3f} s = '
              f'{rtf["new"]:.1f}x real time; new is {both["speed_up"]:.2f}x faster')
    if args.rotorpy_python:
        rotorpy = rotorpy_figures(args.rotorpy_python)
        if rotorpy is not None:
            figures['rotorpy'] = rotorpy
            figures['engine_over_rotorpy'] = factor / rotorpy['real_time_factor']
            target = TARGETS['engine_over_rotorpy']
            print(f'rotorpy {rotorpy.get("version")}: same square in {rotorpy["wall_s"]:.3f} s = '
                  f'{rotorpy["real_time_factor"]:.1f}x real time at {rotorpy.get("sim_rate_hz")} Hz; '
                  f'engine / rotorpy = {figures["engine_over_rotorpy"]:.2f}; {target.text}: '
                  f'{target.verdict(figures["engine_over_rotorpy"])}')
    else:
        print('rotorpy: not run (give --rotorpy-python or ROTORPY_PYTHON)')
    if args.baseline != 'none' and (args.grid or args.report):
        commands = commands_old_vs_new(args.baseline, [n for n in ('grid', 'report')
                                                       if getattr(args, n)])
        figures['commands_old_vs_new'] = commands
    print_issue_29(figures)
    return figures


def print_issue_29(figures: dict) -> None:
    """Issue 29's targets beside its "today" (the baseline commit, rerun in this run)."""
    both = figures.get('old_vs_new')
    if both is None:
        print('issue 29: no baseline run (--baseline none): targets without "today"')
    commit = both['commit'] if both else '-'
    rows = []
    new = both['real_time_factor']['new'] if both else figures['engine_real_time_factor']
    old = both['real_time_factor']['old'] if both else None
    rows.append((TARGETS['engine_x_29'], new, old, 'x real time'))
    rotorpy = figures.get('rotorpy')
    if rotorpy:
        r = rotorpy['real_time_factor']
        rows.append((TARGETS['engine_over_rotorpy_29'], new / r,
                     None if old is None else old / r, 'x rotorpy'))
    commands = figures.get('commands_old_vs_new', {})
    for key, name in (('tuning_grid_s', 'grid'), ('report_s', 'report')):
        if name in commands:
            rows.append((TARGETS[key], commands[name]['new'], commands[name]['old'], 's'))
    figures['issue_29'] = {t.key: {'new': n, 'today': o, 'met': t.met(n)} for t, n, o, _ in rows}
    print(f'issue 29, new beside today ({commit}, rerun in this run):')
    for target, new_value, old_value, unit in rows:
        today = f'{old_value:.1f} {unit}' if old_value is not None else 'not run'
        print(f'  {target.text}: new {new_value:.1f} {unit}, today {today}: '
              f'{target.verdict(new_value)}')


if __name__ == '__main__':
    main()
