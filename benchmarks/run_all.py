"""Run every benchmark once, in one go (`make bench`), and write what they measured.

Each benchmark prints its figures and its targets (``targets.py``); this script keeps them
all in ``benchmarks/results.json`` (with the commit, the time and the machine's load) and
renders README's performance section from that file (``performance_table.py``), so the
section is always one run's. ``--render`` re-renders README from the file without running;
``--only NAME`` runs one benchmark and puts its figures into the file beside the last
run's, marked as run on its own (with its commit, time and load: README's row says so).

Timings vary with the load of these shared machines; compare ratios measured in the same
run, never absolute times across runs. No timing is ever a test assertion.

    python benchmarks/run_all.py [--rotorpy-python PATH] [--no-soak] [--render]
    python benchmarks/run_all.py --only bench_fleet [...]   # those again, the rest kept

``--only`` runs the named benchmarks and replaces their figures in ``results.json``,
keeping every other benchmark's from its own run; each benchmark's commit, time and load
are kept beside its figures (``meta.run_alone``), and README's rows say they were run on
their own. A ratio is always one run's: a benchmark compares within itself.
"""
from __future__ import annotations

import argparse
import datetime
import importlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

import performance_table  # noqa: E402

RESULTS = HERE / 'results.json'
README = REPO / 'README.md'
BENCHMARKS = ('bench_fuzzy', 'bench_control_step', 'bench_cdr', 'bench_engine',
              'bench_graph_lockstep', 'bench_startup', 'bench_realtime_jitter', 'bench_recorder',
              'bench_foxglove', 'delay_margin', 'bench_table', 'bench_studies', 'bench_first_run',
              'bench_compose', 'bench_fleet')


def _commit() -> str:
    head = subprocess.run(['git', '-C', str(REPO), 'rev-parse', '--short', 'HEAD'],
                          capture_output=True, text=True).stdout.strip() or 'unknown'
    dirty = subprocess.run(['git', '-C', str(REPO), 'status', '--porcelain', '--', 'fmfc_ros',
                            'sim_node', 'config', 'benchmarks'],
                           capture_output=True, text=True).stdout.strip()
    return head + (' (with uncommitted changes)' if dirty else '')


def _soak(seconds: float) -> dict:
    import soak
    with tempfile.TemporaryDirectory(prefix='fmfc-bench-soak-') as tmp:
        soak.main(['--duration', repr(seconds), '--out', str(Path(tmp) / 'soak')])
        result = json.loads((Path(tmp) / 'soak' / 'soak.json').read_text())
    result.pop('timeline', None)   # the samples: hundreds of lines, not a figure
    return result


def write_readme(results: dict) -> None:
    text = README.read_text()
    README.write_text(performance_table.replace_block(text, performance_table.render(results)))


def _run_one(name: str, rotorpy_python: str | None) -> dict:
    print(f'== {name} ==', flush=True)
    if name == 'soak':
        return _soak(600.0)
    argv_one = ['--rotorpy-python', rotorpy_python] if (
        name == 'bench_engine' and rotorpy_python) else []
    figures = importlib.import_module(name).main(argv_one)
    print(flush=True)
    return figures


def _run_only(args) -> int:
    """``--only``: the named benchmarks again, each with its own provenance."""
    results = json.loads(RESULTS.read_text())
    runs = results['meta'].setdefault('run_alone', {})
    for name in args.only:
        started = datetime.datetime.now(datetime.timezone.utc)
        load_start, t0 = os.getloadavg()[0], time.monotonic()
        results['benchmarks'][name] = _run_one(name, args.rotorpy_python)
        runs[name] = {'commit': _commit(), 'started': started.strftime('%Y-%m-%d %H:%M'),
                      'load_start': load_start, 'load_end': os.getloadavg()[0],
                      'minutes': (time.monotonic() - t0) / 60.0}
    RESULTS.write_text(json.dumps(results, indent=1, default=str) + '\n')
    write_readme(results)
    print(f'written: {RESULTS.relative_to(REPO)} ({", ".join(args.only)}) and README.md\'s '
          'performance section')
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rotorpy-python', default=os.environ.get('ROTORPY_PYTHON'),
                        help='python of a venv with rotorpy (benchmarks/rotorpy_square.py)')
    parser.add_argument('--no-soak', action='store_true', help='skip the 10-minute soak')
    parser.add_argument('--render', action='store_true',
                        help='only re-render README from benchmarks/results.json')
    parser.add_argument('--only', nargs='+', metavar='NAME', choices=BENCHMARKS + ('soak',),
                        help='run only these benchmarks; keep the others\' recorded figures')
    args = parser.parse_args(argv)
    if args.render:
        write_readme(json.loads(RESULTS.read_text()))
        return 0
    if args.only:
        return _run_only(args)
    started = datetime.datetime.now(datetime.timezone.utc)
    clock = time.monotonic()
    meta = {'commit': _commit(), 'started': started.strftime('%Y-%m-%d %H:%M'),
            'load_start': os.getloadavg()[0], 'seconds': {}}
    figures: dict[str, dict] = {}
    for name in BENCHMARKS:
        t0 = time.monotonic()
        figures[name] = _run_one(name, args.rotorpy_python)
        meta['seconds'][name] = time.monotonic() - t0
    if not args.no_soak:
        print('== soak ==', flush=True)
        t0 = time.monotonic()
        figures['soak'] = _soak(600.0)
        meta['seconds']['soak'] = time.monotonic() - t0
    meta.update(load_end=os.getloadavg()[0], minutes=(time.monotonic() - clock) / 60.0)
    results = {'meta': meta, 'benchmarks': figures}
    RESULTS.write_text(json.dumps(results, indent=1, default=str) + '\n')
    write_readme(results)
    print(f'written: {RESULTS.relative_to(REPO)} and README.md\'s performance section')
    return 0


if __name__ == '__main__':
    sys.exit(main())
