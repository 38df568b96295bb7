"""The documents print what the code gives today.

Every figure of the marked headline tables of README.md and docs/results.md (a
`<!-- fmfc-table: KEY -->` line before the table, written by `fmfc report`) is recomputed
with the in-process engine (bit-identical to the node graph, test_graph.py) from the run
docs/results.json names for it, and compared at the printed precision; a mismatch names
the document, the table and the cell. The ranking the tables show and the headline values
are pinned too, so that a regression that moves the code and regenerated documents alike
still fails here.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.engine.batch import run_specs
from fmfc_ros.reproduction.paper import CONTROLLER_TITLES, SCENARIO_TITLES

REPO = Path(__file__).resolve().parent.parent
DOCUMENTS = ('README.md', 'docs/results.md')
MARKER = re.compile(r'<!-- fmfc-table: (\w+) -->')
CONTROLLER_BY_TITLE = {v: k for k, v in CONTROLLER_TITLES.items()}
SCENARIO_BY_TITLE = {v: k for k, v in SCENARIO_TITLES.items()}
FORMATS = {'ISE': '{:.4f}', 'ISCI': '{:.0f}'}

# Table 5 on the square, nominal inner loop and gains: ISE (m^2 s) as this session's code
# gave it. Refactors that keep the arithmetic leave these bit for bit; a change of a few
# percent in one parameter moves them by 0.4-6 % (measured: the x/y estimator's time
# constant 0.1 -> 0.12 s +1.1 %, the attitude kp -10 % +0.4 %, lambda_z 5 -> 4.5 -5.6 %).
# A deliberate change of the controllers or the plant updates them here, with the reason.
# 2026-12-22, Fuzzy PID's four: its anti-windup no longer freezes the integral on the
# rounding of the yaw rotation (fmfc_ros/control/position.py, docs/control.md); before,
# they also depended on libm's build of sin/cos (nominal 0.18255 here, 0.18340 on the
# machine that pinned them).
PINNED_ISE = {
    ('nominal', 'fipd'): 0.06716, ('nominal', 'ipd'): 0.07421, ('nominal', 'fuzzy_pid'): 0.18668,
    ('parameter_uncertainty', 'fipd'): 0.05300, ('parameter_uncertainty', 'ipd'): 0.05528,
    ('parameter_uncertainty', 'fuzzy_pid'): 0.34831,
    ('payload', 'fipd'): 0.09131, ('payload', 'ipd'): 0.10061, ('payload', 'fuzzy_pid'): 0.34111,
    ('wind', 'fipd'): 0.07519, ('wind', 'ipd'): 0.08419, ('wind', 'fuzzy_pid'): 1.47506,
}
PIN_TOLERANCE = 2e-3    # relative: 0.2 %, below what any of the changes above moves


def marked_tables(text: str) -> dict[str, list[str]]:
    """KEY -> the lines of the markdown table after its marker."""
    tables, lines = {}, text.splitlines()
    for i, line in enumerate(lines):
        match = MARKER.search(line)
        if match:
            body = []
            for row in lines[i + 1:]:
                if not row.startswith('|'):
                    if body:
                        break
                    continue
                body.append(row)
            tables[match.group(1)] = body
    return tables


def table5_cells(rows: list[str]) -> dict[tuple[str, str, str], str]:
    """(scenario, controller, metric) -> the printed value (the number before any '(')."""
    header = [c.strip() for c in rows[0].strip('|').split('|')]
    controllers = [CONTROLLER_BY_TITLE[t] for t in header[2:]]
    cells, scenario = {}, None
    for row in rows[2:]:
        parts = [c.strip() for c in row.strip('|').split('|')]
        scenario = SCENARIO_BY_TITLE.get(parts[0], scenario) if parts[0] else scenario
        metric = parts[1]
        for controller, cell in zip(controllers, parts[2:]):
            cells[(scenario, controller, metric)] = cell.split('(')[0].strip()
    return cells


def _key(run: dict) -> tuple:
    return (run['controller'], run['scenario'], json.dumps(run['overrides'], sort_keys=True),
            run.get('duration_s'))


@pytest.fixture(scope='module')
def recorded() -> dict:
    return json.loads((REPO / 'docs' / 'results.json').read_text())['tables']


@pytest.fixture(scope='module')
def computed(recorded) -> dict[tuple, dict]:
    """Every run the marked tables name, flown now with the engine."""
    runs = {_key(r): r for table in recorded.values() for r in table}
    specs = [RunSpec(controller=r['controller'], trajectory='square', scenario=r['scenario'],
                     duration_s=r.get('duration_s'), overrides=r['overrides'])
             for r in runs.values()]
    results = run_specs(specs, jobs=2)
    return {key: result for key, result in zip(runs, results)}


def documents_tables():
    for document in DOCUMENTS:
        for key in marked_tables((REPO / document).read_text()):
            yield document, key


@pytest.mark.parametrize('document, key', list(documents_tables()))
def test_every_cell_of_a_marked_table_is_what_the_code_gives(document, key, recorded, computed):
    cells = table5_cells(marked_tables((REPO / document).read_text())[key])
    runs = {(r['scenario'], r['controller']): r for r in recorded[key]}
    wrong = []
    for (scenario, controller, metric), printed in cells.items():
        run = runs.get((scenario, controller))
        assert run is not None, f'{document}, table {key}: no run in docs/results.json for ' \
                                f'{scenario} / {controller}'
        value = computed[_key(run)][metric.lower()]
        if printed != FORMATS[metric].format(value):
            wrong.append(f'{document}, table {key}, {SCENARIO_TITLES[scenario]} / '
                         f'{CONTROLLER_TITLES[controller]} {metric}: printed {printed}, the code '
                         f'gives {FORMATS[metric].format(value)}')
    assert wrong == [], 'stale figures (run fmfc report):\n' + '\n'.join(wrong)


def test_the_documents_mark_their_headline_tables():
    readme = marked_tables((REPO / 'README.md').read_text())
    results = marked_tables((REPO / 'docs' / 'results.md').read_text())
    assert 'table5' in readme
    assert {'table5', 'table5_mav_pid', 'table5_tuned'} <= set(results)
    from fmfc_ros.reproduction.calibration import CANDIDATES
    calibrated = {f'table5_calibrated_{c.key}' for c in CANDIDATES}
    assert calibrated & set(results), 'docs/results.md has no calibrated Table 5 (run fmfc report)'
    assert "Does one unknown explain Table 5?" in (REPO / 'README.md').read_text()
    for tables in (readme, results):
        for key, rows in tables.items():
            assert len(table5_cells(rows)) == 4 * 3 * 2, key   # scenarios x controllers x metrics


def test_the_ranking_the_headline_shows_is_the_codes(computed, recorded):
    """Where the README's table ranks FiPD < iPD < Fuzzy PID, so does the code now."""
    cells = table5_cells(marked_tables((REPO / 'README.md').read_text())['table5'])
    runs = {(r['scenario'], r['controller']): r for r in recorded['table5']}
    for scenario in {s for s, _, _ in cells}:
        printed = sorted(('fipd', 'ipd', 'fuzzy_pid'),
                         key=lambda c: float(cells[(scenario, c, 'ISE')]))
        now = sorted(('fipd', 'ipd', 'fuzzy_pid'),
                     key=lambda c: computed[_key(runs[(scenario, c)])]['ise'])
        assert now == printed, scenario
        # The headline claims FiPD < iPD < Fuzzy PID in every scenario of Table 5 (the
        # paper's ranking, reproduced here): a change that breaks it must change the claim.
        assert now == ['fipd', 'ipd', 'fuzzy_pid'], scenario
    assert 'FiPD < iPD < Fuzzy PID in ISE on the square (Table 5, all four scenarios): 4 of 4' \
        in (REPO / 'README.md').read_text()


def test_the_headline_values_are_pinned(computed, recorded):
    runs = {(r['scenario'], r['controller']): r for r in recorded['table5']}
    for cell, pinned in PINNED_ISE.items():
        assert computed[_key(runs[cell])]['ise'] == pytest.approx(pinned, rel=PIN_TOLERANCE), cell


# -- the inner loops' roll steps ("Why they differ") --------------------------------------
# As this session's code gave them (2026-12-24, config/step_response.yaml: 10 degrees, 40 s
# window, its last 10 s): loop -> setting -> (rise s, settling s, overshoot %, steady-state
# error %). A deliberate change of the controllers or the plant updates them here, with the
# reason.
PINNED_STEPS = {
    'pid': {'as_flown': (0.07838, 0.26369, 4.5419, -0.0072),
            'attitude_alone': (0.07837, 0.26220, 4.5638, 0.0026)},
    'mav_pid': {'as_flown': (0.68624, math.inf, 1.4200, -4.9066),
                'attitude_alone': (0.67133, 2.27514, 3.6339, 0.0)},
}
STEP_FIGURES = ('rise_time_s', 'settling_time_s', 'overshoot_percent', 'steady_error_percent')


@pytest.fixture(scope='module')
def steps():
    from fmfc_ros.reproduction.report import step_experiments
    return step_experiments()


def test_the_roll_step_block_of_the_results_is_what_the_code_gives(steps):
    """The paragraph (window, steady part, settings), the table (both settings side by side)
    and its sentences, rendered now from flights now, stand in docs/results.md as printed."""
    from fmfc_ros.reproduction.render import STEP_MARKER, step_block
    text = (REPO / 'docs' / 'results.md').read_text()
    assert STEP_MARKER in text
    block = '\n'.join(step_block(*steps))
    assert block in text, 'stale roll-step block in docs/results.md (run fmfc report); the code ' \
                          'gives:\n' + block


def test_the_roll_steps_are_pinned(steps):
    responses, context = steps
    for loop, by_setting in PINNED_STEPS.items():
        for setting, pinned in by_setting.items():
            r = responses[loop][setting]
            for name, value in zip(STEP_FIGURES, pinned):
                if math.isinf(value):
                    assert r[name] == value, (loop, setting, name)
                else:
                    assert r[name] == pytest.approx(value, rel=PIN_TOLERANCE, abs=1e-3), \
                        (loop, setting, name)
            assert r['steady'], (loop, setting)
    assert context['longer_window_same'] is True


def test_the_plant_document_prints_the_held_tilt_drag_of_the_code():
    """docs/plant.md's "Where the rotor drag acts": the drift velocity and the moments of a
    held 10 degree roll, as fmfc_ros.engine.step_response.held_tilt_drag gives them."""
    from fmfc_ros.engine.step_response import held_tilt_drag
    from fmfc_ros.graph.run_spec import node_parameters
    params = node_parameters(RunSpec())['attitude_controller']
    held = held_tilt_drag(params, math.radians(10.0))
    v = held['velocity_body_m_s']
    text = ' '.join((REPO / 'docs' / 'plant.md').read_text().split())
    for printed in ('with the roll held at 10 degrees', f'at {-v[1]:.2f} m/s along body -y',
                    f'{v[2]:.2f} m/s along body +z',
                    f'towards level with {held["roll_moment_hub_n_m"]:.4f} N m',
                    f'gives {held["pitch_moment_n_m"]:.4f} N m about body y',
                    f'`rotor_height_m` ({params["vehicle.rotor_height_m"]:g} m)'):
        assert printed in text, printed


def test_every_cell_of_the_airframe_study_on_the_square_is_what_the_code_gives():
    """docs/results.md's "Other airframes" on the square: each printed cell (ISE / ISCI, or
    the limit a run left) recomputed from the run docs/results.json names for it."""
    from fmfc_ros.reproduction.airframes import cell, variants
    text = (REPO / 'docs' / 'results.md').read_text()
    marker = '<!-- fmfc-airframes: square -->'
    assert marker in text, 'docs/results.md has no airframe study (run fmfc report)'
    rows = []
    for line in text.split(marker, 1)[1].lstrip('\n').splitlines():
        if not line.startswith('|'):
            break
        rows.append(line)
    header = [c.strip() for c in rows[0].strip('|').split('|')]
    scenarios = [SCENARIO_BY_TITLE[h.split(':')[0]] for h in header[2:]]
    variant_by_title = {v.title: v.key for v in variants()}
    recorded_runs = {(r['vehicle'], r['variant'], r['scenario']): r
                     for r in json.loads((REPO / 'docs' / 'results.json').read_text())['airframes']
                     if r['trajectory'] == 'square'}
    printed = {}
    for row in rows[2:]:
        parts = [c.strip() for c in row.strip('|').split('|')]
        for scenario, value in zip(scenarios, parts[2:]):
            printed[(parts[0], variant_by_title[parts[1]], scenario)] = value
    assert set(printed) == set(recorded_runs) and len(printed) >= 3 * 5 * 4
    keys = sorted(printed)
    runs = [recorded_runs[k] for k in keys]
    results = run_specs([RunSpec(controller=r['controller'], trajectory='square',
                                 scenario=r['scenario'], duration_s=r['duration_s'],
                                 overrides=r['overrides'], vehicle=r['vehicle']) for r in runs],
                        jobs=2)
    wrong = [f'{k}: printed {printed[k]}, the code gives {cell(result)}'
             for k, result in zip(keys, results) if printed[k] != cell(result)]
    assert wrong == [], 'stale airframe figures (run fmfc report):\n' + '\n'.join(wrong)
