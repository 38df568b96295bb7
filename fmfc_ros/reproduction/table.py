"""The paper's protocol (Table 5 and Sec. 5.3) over the node graph, or in-process.

Four scenarios x three controllers on the square, and the aggressive trajectory in the
nominal and wind scenarios. Over the graph each run is a lockstep ``GraphRun`` with its
own output directory and bag, on its own reserved DDS domain id, several at a time, each
in a fresh worker process (so that its launcher has no other thread and forks the nodes
from its warmed interpreter, fmfc_ros/runtime/fork.py; from a pool thread they would be exec'd,
each paying its imports and numba set-up again); a run
whose bag and report are already there is read back instead of flown again (resume).
``--engine`` flies them in-process on a process pool; both give the same numbers.
"""
from __future__ import annotations

import csv
import json
import os
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

from fmfc_ros.runtime import stop
from fmfc_ros.runtime.process import pool_initializer
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.reproduction.paper import CONTROLLER_TITLES, CONTROLLERS, SCENARIO_TITLES, SCENARIOS, TABLE_5
from fmfc_ros.reproduction.progress import Progress
from fmfc_ros.model.summary import SUMMARY_KEYS


@dataclass(frozen=True)
class TableRun:
    trajectory: str
    scenario: str
    controller: str
    duration_s: float | None = None
    #: Node overrides shared by every run of a table (e.g. the inner loop's type).
    overrides: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()
    vehicle: str | None = None               # the airframe (default: config/vehicle.yaml's)

    @property
    def key(self) -> str:
        key = f'{self.trajectory}-{self.scenario}-{self.controller}'
        return key if self.vehicle is None else f'{self.vehicle}-{key}'

    def spec(self) -> RunSpec:
        return RunSpec(controller=self.controller, trajectory=self.trajectory,
                       scenario=self.scenario, duration_s=self.duration_s,
                       overrides={node: dict(values) for node, values in self.overrides},
                       vehicle=self.vehicle)


def protocol_runs(square_scenarios: Sequence[str] = SCENARIOS,
                  aggressive_scenarios: Sequence[str] = ('nominal', 'wind'),
                  controllers: Sequence[str] = CONTROLLERS,
                  duration_s: float | None = None,
                  extra_trajectories: Sequence[str] = (),
                  vehicle: str | None = None) -> list[TableRun]:
    runs = [TableRun('square', s, c, duration_s, vehicle=vehicle) for s in square_scenarios
            for c in controllers]
    runs += [TableRun('aggressive', s, c, duration_s, vehicle=vehicle)
             for s in aggressive_scenarios for c in controllers]
    runs += [TableRun(t, s, c, duration_s, vehicle=vehicle) for t in extra_trajectories
             for s in ('nominal', 'wind') for c in controllers]
    return runs


# -- in-process ------------------------------------------------------------------------
def run_engine(runs: Iterable[TableRun], jobs: int | None = None, scheduler: str | None = None,
               progress: Progress | None = None) -> list[dict[str, Any]]:
    from fmfc_ros.engine.batch import run_specs
    runs = list(runs)

    def done(i, summary):
        if progress:
            progress.finished(runs[i].key, f'ISE {summary["ise"]:.4f}')
    return run_specs([r.spec() for r in runs], scheduler=scheduler, jobs=jobs, on_done=done)


# -- over the node graph -----------------------------------------------------------------
def _completed(run_dir: Path) -> dict[str, Any] | None:
    """The report of a finished run in ``run_dir``, if its bag is complete."""
    report_path = run_dir / 'report.json'
    if not report_path.is_file():
        return None
    from fmfc_ros.offline.analysis import offline_metrics
    from fmfc_ros.bag.reader import BagReader
    from fmfc_ros.bag.writer import BagError
    try:
        report = json.loads(report_path.read_text())
        with BagReader(run_dir / 'bag') as reader:
            metrics, _ = offline_metrics(reader)
    except (BagError, ValueError, OSError):
        return None
    if (metrics.ise, metrics.isci) != (report.get('ise'), report.get('isci')):
        return None
    return report


def _fly(spec: RunSpec, run_dir: Path) -> dict[str, Any]:
    """One graph run, in a pool worker: its report (also written to report.json)."""
    from fmfc_ros.nodes.programs import NODE_EXECUTABLES
    from fmfc_ros.runtime.domains import reserve_domain
    from fmfc_ros.runtime.graph_run import GraphOptions, GraphRun
    from fmfc_ros.runtime.programs import Programs
    with reserve_domain() as domain:
        summary = GraphRun(spec, run_dir, GraphOptions(
            domain_id=domain.domain_id, force=True, spawn='fork',
            programs=Programs(NODE_EXECUTABLES))).fly(timeout_s=3600.0)
    report = summary.as_dict()
    (run_dir / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    return report


def run_graph(runs: Iterable[TableRun], out: Path, jobs: int | None = None,
              progress: Progress | None = None) -> list[dict]:
    """Fly each run over the graph (lockstep), each on its own reserved domain id; reuse
    runs already complete in ``out``."""
    runs = list(runs)
    out.mkdir(parents=True, exist_ok=True)
    results: list[dict | None] = [None] * len(runs)
    jobs = jobs or os.cpu_count() or 1
    # A fresh interpreter per run (spawn: nothing of this process's threads or DDS state).
    # Each worker takes SIGINT/SIGTERM as the flag its launcher polls (fmfc_ros.runtime.stop), so
    # Ctrl-C stops the graphs in flight cleanly, as in `fmfc launch`.
    workers = ProcessPoolExecutor(max_workers=jobs, max_tasks_per_child=1,
                                  mp_context=multiprocessing.get_context('spawn'),
                                  initializer=pool_initializer)

    def one(i: int) -> None:
        run = runs[i]
        run_dir = out / run.key
        existing = _completed(run_dir)
        if existing is not None:
            results[i] = {**existing, 'resumed': True}
            if progress:
                progress.finished(run.key, '(already done)')
            return
        if stop.requested():                  # Ctrl-C: no new run starts
            raise stop.StopRequested(stop.signal_name() or 'stop')
        if progress:
            progress.started(run.key)
        report = workers.submit(_fly, run.spec(), run_dir).result()
        results[i] = report
        if progress:
            progress.finished(run.key, f'ISE {report["ise"]:.4f}')

    # The threads keep the progress lines; the processes fly.
    with workers, ThreadPoolExecutor(max_workers=jobs) as pool:
        for future in [pool.submit(one, i) for i in range(len(runs))]:
            future.result()
    return results  # type: ignore[return-value]


# -- output ------------------------------------------------------------------------------
def table5_markdown(results: Sequence[dict[str, Any]], trajectory: str = 'square',
                    with_paper: bool = True) -> str:
    """The paper's Table 5 shape: scenario rows split into ISE and ISCI, ours (paper)."""
    by_key = {(r['scenario'], r['controller']): r for r in results if r['trajectory'] == trajectory}
    scenarios = [s for s in SCENARIOS if any((s, c) in by_key for c in CONTROLLERS)]
    scenarios += sorted({s for s, _ in by_key} - set(scenarios))
    controllers = [c for c in CONTROLLERS if any((s, c) in by_key for s in scenarios)]
    # Any other controller asked for (lee, a plugin) after the paper's, in the runs' order:
    # before, `fmfc table --controllers lee` printed a table without its column.
    controllers += [c for c in dict.fromkeys(c for _, c in by_key) if c not in controllers]
    show_paper = with_paper and trajectory == 'square'
    header = ['scenario', 'metric'] + [CONTROLLER_TITLES.get(c, c) for c in controllers]
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for s in scenarios:
        for metric, fmt, index in (('ISE', '{:.4f}', 0), ('ISCI', '{:.0f}', 1)):
            cells = [SCENARIO_TITLES.get(s, s) if metric == 'ISE' else '', metric]
            for c in controllers:
                r = by_key.get((s, c))
                cell = '' if r is None else fmt.format(r[metric.lower()])
                paper = TABLE_5.get((s, c)) if show_paper else None
                if paper is not None and r is not None:
                    cell += f' ({fmt.format(paper[index])})'
                cells.append(cell)
            lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


# Kept for the README's first table and older callers.
markdown_table = table5_markdown


def write_outputs(results: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    md = out / 'table.md'
    trajectories = sorted({r['trajectory'] for r in results}, key=lambda t: (t != 'square', t))
    parts = []
    for t in trajectories:
        title = ('Square (Table 5)' if t == 'square' else f'{t.capitalize()} trajectory')
        parts.append(f'### {title}: ISE (m^2 s) / ISCI (N^2 s)'
                     + (', the paper\'s in brackets' if t == 'square' else '') + '\n\n'
                     + table5_markdown(results, t))
    md.write_text('\n\n'.join(parts) + '\n')
    csv_path = out / 'table.csv'
    with csv_path.open('w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['trajectory', 'scenario', 'controller', 'ise', 'isci', 'paper_ise',
                         'paper_isci', 'rms_x_m', 'rms_y_m', 'rms_z_m', 'max_x_m', 'max_y_m',
                         'max_z_m', 'samples', 'sim_s', 'wall_s'])
        for r in results:
            paper = TABLE_5.get((r['scenario'], r['controller'])) if r['trajectory'] == 'square' \
                else None
            writer.writerow([r['trajectory'], r['scenario'], r['controller'], repr(r['ise']),
                             repr(r['isci']), paper[0] if paper else '', paper[1] if paper else '',
                             *r['rms_error_m'], *r['max_abs_error_m'], r['samples'], r['sim_s'],
                             r.get('wall_s', '')])
    runs_json = out / 'runs.json'
    runs_json.write_text(json.dumps([{k: r.get(k) for k in SUMMARY_KEYS} for r in results],
                                    indent=1) + '\n')
    return [md, csv_path, runs_json]


__all__ = ['TableRun', 'protocol_runs', 'run_engine', 'run_graph', 'table5_markdown',
           'markdown_table', 'write_outputs']
