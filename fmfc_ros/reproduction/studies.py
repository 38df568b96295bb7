"""Beyond the paper: robustness to noise and wind seeds, and sweeps over payload and wind.

Both are batches of independent in-process runs (``fmfc_ros.engine.batch``): a local
process pool by default, a Dask cluster with a scheduler address.

- Robustness: each controller on the square in the wind scenario with RotorS-like
  odometry noise (config/sim.yaml's levels), over N seeds; seed s seeds both the noise
  and the wind gusts. Reported: mean and standard deviation of ISE and ISCI.
- Sweeps: payload mass (scenario ``payload`` with ``payload_kg`` set) and the wind's mean
  speed (scenario ``wind`` with its mean air velocity scaled to the speed, direction
  kept; the oscillation and gusts stay as configured).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from fmfc_ros.engine.batch import mean_and_std, run_specs
from fmfc_ros.params.spec import Spec
from fmfc_ros.reproduction.paper import CONTROLLER_TITLES, CONTROLLERS

#: ``run_robustness(seeds)``: a spread needs two runs.
SEEDS_SPEC = Spec('seeds', 'int', 'seeds per controller', low=2, high=10000)

SWEEPS = {
    'payload': {'values': (0.0, 0.1, 0.2, 0.3, 0.4, 0.5), 'unit': 'kg',
                'label': 'payload mass (kg)'},
    'wind': {'values': (0.0, 1.0, 2.0, 3.0, 4.0, 5.0), 'unit': 'm/s',
             'label': 'mean wind speed (m/s)'},
}


def robustness_specs(seeds: int, controllers: Sequence[str] = CONTROLLERS,
                     trajectory: str = 'square', scenario: str = 'wind',
                     duration_s: float | None = None, vehicle: str | None = None) -> list[RunSpec]:
    specs = []
    for controller in controllers:
        for seed in range(seeds):
            sim = {'odometry_noise.enabled': True, 'odometry_noise.seed': seed}
            if scenario == 'wind':
                sim[f'scenarios.{scenario}.wind.seed'] = seed
            specs.append(RunSpec(controller=controller, trajectory=trajectory, scenario=scenario,
                                 duration_s=duration_s, overrides={'sim_node': sim},
                                 vehicle=vehicle))
    return specs


def robustness_rows(specs: Sequence[RunSpec], results: Sequence[dict[str, Any]]) -> list[dict]:
    rows = []
    for controller in dict.fromkeys(s.controller for s in specs):
        runs = [r for s, r in zip(specs, results) if s.controller == controller]
        ise = mean_and_std(r['ise'] for r in runs)
        isci = mean_and_std(r['isci'] for r in runs)
        rows.append({'controller': controller, 'runs': len(runs), 'ise_mean': ise[0],
                     'ise_std': ise[1], 'isci_mean': isci[0], 'isci_std': isci[1],
                     'ise_max': max(r['ise'] for r in runs)})
    return rows


def robustness_markdown(rows: Sequence[dict]) -> str:
    lines = ['| controller | runs | ISE mean +- std (m^2 s) | worst ISE | ISCI mean +- std (N^2 s) |',
             '|---|---|---|---|---|']
    for r in rows:
        lines.append(f"| {CONTROLLER_TITLES.get(r['controller'], r['controller'])} | {r['runs']} | "
                     f"{r['ise_mean']:.4f} +- {r['ise_std']:.4f} | {r['ise_max']:.4f} | "
                     f"{r['isci_mean']:.0f} +- {r['isci_std']:.0f} |")
    return '\n'.join(lines)


def _wind_mean_direction() -> tuple[float, float, float]:
    params = node_parameters(RunSpec(scenario='wind'))['sim_node']
    mean = params['scenarios.wind.wind.mean_m_s']
    norm = math.sqrt(sum(v * v for v in mean))
    return tuple(v / norm for v in mean) if norm else (1.0, 0.0, 0.0)


def sweep_specs(kind: str, values: Sequence[float], controllers: Sequence[str] = CONTROLLERS,
                trajectory: str = 'square', duration_s: float | None = None,
                vehicle: str | None = None) -> list[RunSpec]:
    if kind not in SWEEPS:
        raise ValueError(f'unknown sweep {kind!r}; valid: {", ".join(SWEEPS)}')
    direction = _wind_mean_direction() if kind == 'wind' else None
    specs = []
    for controller in controllers:
        for value in values:
            if kind == 'payload':
                scenario, sim = 'payload', {'scenarios.payload.payload_kg': float(value)}
            else:
                scenario = 'wind'
                sim = {'scenarios.wind.wind.mean_m_s': [float(value) * d for d in direction]}
            specs.append(RunSpec(controller=controller, trajectory=trajectory, scenario=scenario,
                                 duration_s=duration_s, overrides={'sim_node': sim},
                                 vehicle=vehicle))
    return specs


def sweep_rows(kind: str, values: Sequence[float], specs, results) -> list[dict]:
    rows = []
    per_controller = len(values)
    for i, (spec, result) in enumerate(zip(specs, results)):
        rows.append({'controller': spec.controller, kind: values[i % per_controller],
                     'ise': result['ise'], 'isci': result['isci']})
    return rows


def sweep_markdown(kind: str, rows: Sequence[dict]) -> str:
    values = list(dict.fromkeys(r[kind] for r in rows))
    controllers = list(dict.fromkeys(r['controller'] for r in rows))
    unit = SWEEPS[kind]['unit']
    header = [f'{kind} ({unit})'] + [f'{CONTROLLER_TITLES.get(c, c)} ISE / ISCI' for c in controllers]
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    for v in values:
        cells = [f'{v:g}']
        for c in controllers:
            r = next(r for r in rows if r['controller'] == c and r[kind] == v)
            cells.append(f"{r['ise']:.4f} / {r['isci']:.0f}")
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def sweep_plot(kind: str, rows: Sequence[dict], path: str | Path) -> Path:
    from fmfc_ros.reproduction.plots import _pyplot, _save
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for controller in dict.fromkeys(r['controller'] for r in rows):
        points = [(r[kind], r['ise']) for r in rows if r['controller'] == controller]
        ax.plot(*zip(*points), marker='o', label=CONTROLLER_TITLES.get(controller, controller))
    ax.set_xlabel(SWEEPS[kind]['label'])
    ax.set_ylabel('ISE (m^2 s)')
    ax.set_yscale('log')
    ax.grid(True, alpha=0.3, which='both')
    ax.legend()
    ax.set_title(f'ISE on the square vs {SWEEPS[kind]["label"]}')
    fig.tight_layout()
    return _save(fig, path)


def run_robustness(seeds: int, scheduler: str | None = None, jobs: int | None = None,
                   duration_s: float | None = None, controllers: Sequence[str] = CONTROLLERS,
                   progress=None, vehicle: str | None = None
                   ) -> tuple[list[RunSpec], list[dict], list[dict]]:
    SEEDS_SPEC.check(seeds, 'run_robustness')
    specs = robustness_specs(seeds, controllers, duration_s=duration_s, vehicle=vehicle)
    results = run_specs(specs, scheduler=scheduler, jobs=jobs,
                        on_done=(lambda i, r: progress.finished(
                            f'{specs[i].controller} seed {i % seeds}')) if progress else None)
    return specs, results, robustness_rows(specs, results)


def run_sweep(kind: str, values: Sequence[float] | None = None, scheduler: str | None = None,
              jobs: int | None = None, duration_s: float | None = None,
              controllers: Sequence[str] = CONTROLLERS, progress=None,
              vehicle: str | None = None) -> list[dict]:
    values = tuple(values) if values else SWEEPS[kind]['values']
    specs = sweep_specs(kind, values, controllers, duration_s=duration_s, vehicle=vehicle)
    results = run_specs(specs, scheduler=scheduler, jobs=jobs,
                        on_done=(lambda i, r: progress.finished(
                            f'{specs[i].controller} {kind} {values[i % len(values)]:g}'))
                        if progress else None)
    return sweep_rows(kind, values, specs, results)
