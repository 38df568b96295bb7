"""The performance targets, in one place: each benchmark prints its figure against the
target here, and README's performance table (rendered by ``performance_table.py`` from
one ``run_all.py`` run) says met or not met with the ratio.

Issue 15's targets carry its number; the thresholds it leaves open (how evenly studies
must scale, how much slower a first run may be) are this project's and say so.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Target:
    key: str
    text: str              # the target as README prints it
    limit: float
    higher_is_better: bool
    unit: str = ''

    def ratio(self, value: float) -> float:
        """How far along the target is (>= 1: met): value / limit, or limit / value."""
        if self.higher_is_better:
            return value / self.limit
        return self.limit / value if value > 0 else float('inf')

    def verdict(self, value: float) -> str:
        """'met' or 'not met (0.32 of it)', as the benchmarks and README print it."""
        if self.met(value):
            return 'met'
        if self.limit == 0:   # a count that must be zero: no ratio
            return f'not met ({value:g})'
        return f'not met ({self.ratio(value):.2f} of it)'

    def said(self, value: float) -> str:
        """The target and its verdict, as a table cell: '<text>: met'."""
        return f'{self.text}: {self.verdict(value)}'

    def met(self, value: float) -> bool:
        return value >= self.limit if self.higher_is_better else value <= self.limit


TARGETS = {t.key: t for t in (
    # Issue 15.
    Target('graph_loop_x', 'lockstep loop >= 8x real time (issue 15; stretch 10x)', 8.0, True, 'x'),
    Target('make_run_s', '`make run` <= 8 s wall (issue 15)', 8.0, False, 's'),
    Target('table_graph_s', '`fmfc table` over the graph (18 runs) <= 2 min (issue 15)', 120.0,
           False, 's'),
    Target('realtime_cpu_ratio', 'real time 100 Hz: the five nodes\' CPU halved against the '
           'issue\'s commit (issue 15)', 0.5, False),
    Target('delay_250hz_p99_ms', 'real time 250 Hz: command delay p99 <= 4 ms (issue 15)', 4.0,
           False, 'ms'),
    Target('engine_x', 'engine >= 200x real time (issue 15)', 200.0, True, 'x'),
    Target('engine_over_rotorpy', 'engine >= 60x rotorpy on the same square (issue 15)', 60.0,
           True, 'x'),
    # Issue 15 asks studies to scale with the core count; 1.8x on 2 cores is ours.
    Target('study_speed_up_2', 'studies: 2 workers >= 1.8x one worker (issue 15: scale with '
           'the cores; 1.8x is ours)', 1.8, True, 'x'),
    # Issue 15: the first run no slower than later ones, i.e. no compilation inside it.
    Target('first_run_compiled', 'first `fmfc simulate` after set-up compiles no kernel '
           '(issue 15: no slower than the next)', 0, False, 'kernels'),
    # Issue 29 (a compiled closed loop and batches); "today" is ISSUE_29_BASELINE rerun.
    Target('engine_x_29', 'engine >= 1000x real time (issue 29)', 1000.0, True, 'x'),
    Target('engine_over_rotorpy_29', 'engine >= 300x rotorpy on the same square (issue 29)',
           300.0, True, 'x'),
    Target('tuning_grid_s', 'tuning grid of one controller (360 runs of 50 s) <= 20 s '
           '(issue 29)', 20.0, False, 's'),
    Target('report_s', '`fmfc report` (full, --jobs 2) <= 3 min (issue 29)', 180.0, False, 's'),
    # Earlier issues.
    Target('fuzzy_speed_up', 'fuzzy fast path >= 1000x skfuzzy.control', 1000.0, True, 'x'),
    Target('fipd_step_us', 'FiPD step <= 50 us', 50.0, False, 'us'),
)}

#: The commit issue 15 measured its "today" figures on; old-against-new ratios use it.
ISSUE_15_BASELINE = '3687679'
#: Issue 29's "today": the engine before the compiled loop (the Python loop cores, step by
#: step); bench_engine.py reruns it beside this tree for each of issue 29's figures.
ISSUE_29_BASELINE = '79bc754'
