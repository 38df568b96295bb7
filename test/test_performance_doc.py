"""README's performance section is one `make bench` run's, rendered from what it measured.

No timing is asserted here: only that the README block is benchmarks/results.json rendered
by benchmarks/performance_table.py (so a hand edit, or a benchmark added without a run, is
caught), that every benchmark run_all.py runs has its figures and its rows, and that the
targets' verdicts say what the numbers mean.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'benchmarks'))

import performance_table  # noqa: E402
import run_all  # noqa: E402
from targets import TARGETS, Target  # noqa: E402


@pytest.fixture(scope='module')
def results() -> dict:
    return json.loads((REPO / 'benchmarks' / 'results.json').read_text())


def test_readmes_performance_block_is_the_recorded_runs_rendering(results):
    block = performance_table.current_block((REPO / 'README.md').read_text())
    assert block == performance_table.render(results), \
        'README.md performance section is stale: run `python benchmarks/run_all.py --render`'


def test_the_recorded_run_has_every_benchmark_and_each_has_a_row(results):
    ran = set(results['benchmarks'])
    assert set(run_all.BENCHMARKS) | {'soak'} <= ran, sorted(set(run_all.BENCHMARKS) - ran)
    assert set(performance_table.RENDERERS) == set(run_all.BENCHMARKS) | {'soak'}
    for name, render_one in performance_table.RENDERERS.items():
        rows = render_one(results['benchmarks'][name])
        assert rows and all(len(row) == 3 and row[1] for row in rows), name
    block = performance_table.render(results)
    assert 'not run in this run' not in block and 'shortened' not in block


def test_every_issue_15_target_is_in_the_summary_with_a_figure_or_says_not_measured(results):
    lines = performance_table._issue_15_rows(results)[2:]
    issue_15 = [t for t in TARGETS.values() if '(issue 15' in t.text]
    assert len(lines) == len(issue_15)
    for target, line in zip(issue_15, lines):
        assert line.startswith(f'| {target.text} |'), line
        assert line.endswith(('| met |', 'of it) |', '| not measured |')), line


def test_verdicts_say_met_or_how_far_along():
    higher = Target('x', 'x', 8.0, True)
    assert higher.verdict(8.0) == 'met' and higher.verdict(12.0) == 'met'
    assert higher.verdict(2.6) == 'not met (0.33 of it)'
    lower = Target('s', 's', 8.0, False)
    assert lower.verdict(8.0) == 'met' and lower.verdict(24.0) == 'not met (0.33 of it)'
    count = Target('n', 'n', 0, False)
    assert count.verdict(0) == 'met' and count.verdict(3) == 'not met (3)'


def test_a_changed_figure_changes_the_block(results):
    changed = json.loads(json.dumps(results))
    changed['benchmarks']['bench_graph_lockstep']['loop_x'] *= 4.0
    assert performance_table.render(changed) != performance_table.render(results)
