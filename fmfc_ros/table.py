"""The paper's protocol (Table 5): 4 scenarios x 3 controllers on the square, plus the
aggressive trajectory, tabulated beside the paper's values.

Runs are independent, so they go to a process pool (one run per process at a time).
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from fmfc_ros.engine import RunSpec, simulate
from fmfc_ros.paper import CONTROLLER_TITLES, CONTROLLERS, SCENARIO_TITLES, SCENARIOS, TABLE_5


@dataclass(frozen=True)
class TableRun:
    trajectory: str
    scenario: str
    controller: str

    def spec(self) -> RunSpec:
        return RunSpec(controller=self.controller, trajectory=self.trajectory,
                       scenario=self.scenario)


def protocol_runs(square_scenarios: Sequence[str] = SCENARIOS,
                  aggressive_scenarios: Sequence[str] = ('nominal', 'wind'),
                  controllers: Sequence[str] = CONTROLLERS) -> list[TableRun]:
    runs = [TableRun('square', s, c) for s in square_scenarios for c in controllers]
    runs += [TableRun('aggressive', s, c) for s in aggressive_scenarios for c in controllers]
    return runs


def _engine_summary(run: TableRun) -> dict[str, Any]:
    return simulate(run.spec()).summary()


def run_engine(runs: Iterable[TableRun], workers: int = 1) -> list[dict[str, Any]]:
    runs = list(runs)
    if workers <= 1:
        return [_engine_summary(r) for r in runs]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_engine_summary, runs))


def markdown_table(results: Sequence[dict[str, Any]], trajectory: str = 'square',
                   with_paper: bool = True) -> str:
    """Rows scenarios, columns controllers, cells ``ours ISE / ISCI`` (paper's beside)."""
    by_key = {(r['scenario'], r['controller']): r for r in results if r['trajectory'] == trajectory}
    scenarios = [s for s in SCENARIOS if any((s, c) in by_key for c in CONTROLLERS)]
    scenarios += sorted({s for s, _ in by_key} - set(scenarios))
    controllers = [c for c in CONTROLLERS if any((s, c) in by_key for s in scenarios)]
    header = ['scenario'] + [CONTROLLER_TITLES.get(c, c) + ' ISE / ISCI' for c in controllers]
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for s in scenarios:
        cells = [SCENARIO_TITLES.get(s, s)]
        for c in controllers:
            r = by_key.get((s, c))
            cell = '' if r is None else f"{r['ise']:.4f} / {r['isci']:.0f}"
            paper = TABLE_5.get((s, c)) if trajectory == 'square' and with_paper else None
            if paper is not None:
                cell += f' (paper {paper[0]:.4f} / {paper[1]:.0f})'
            cells.append(cell)
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)
