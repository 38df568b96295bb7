"""The compiled closed loop (fmfc_ros/engine/compiled.py) gives the Python loop's numbers bit
for bit: ISE, ISCI, every other metric, the final plant state, the refused inputs and the
end reason, on every run of the tables docs/results.json records (the runs test_documents
flies), on the other airframes, with odometry noise and wind, and at a safety limit. What
it cannot fly (a controller it does not know, odometry outages, swaps) takes the Python
loop and the summary says so; a batch gives the numbers of the runs one by one."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fmfc_ros.engine import compiled
from fmfc_ros.engine.batch import run_specs
from fmfc_ros.engine.flight import Engine, simulate_many
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.model.rotation import wrap_angle
from fmfc_ros.model.scalar import py_max, py_min

REPO = Path(__file__).resolve().parent.parent


def flown(spec: RunSpec, path: str) -> tuple:
    """Everything a run gives that the paths must agree on."""
    engine = Engine(spec, path=path)
    result = engine.run()
    quad = engine.plant.plant
    assert result.engine_path == path
    return (result.metrics, quad._x.tobytes(), quad._rotor_speed.tobytes(), quad.landed,
            quad.stamp_ns, result.rejected_inputs, result.end_reason, result.sim_s)


def assert_same(spec: RunSpec) -> None:
    on_python, on_compiled = flown(spec, 'python'), flown(spec, 'compiled')
    assert on_compiled == on_python, spec


def recorded_table_specs() -> list[RunSpec]:
    tables = json.loads((REPO / 'docs' / 'results.json').read_text())['tables']
    runs = {}
    for table in tables.values():
        for r in table:
            key = (r['controller'], r['scenario'], json.dumps(r['overrides'], sort_keys=True),
                   r.get('duration_s'))
            runs[key] = RunSpec(controller=r['controller'], trajectory='square',
                                scenario=r['scenario'], duration_s=r.get('duration_s'),
                                overrides=r['overrides'])
    return list(runs.values())


TABLE_SPECS = recorded_table_specs()


def test_the_recorded_tables_cover_the_compiled_laws():
    """The dump holds every compiled position law, both inner loops, noise and wind."""
    assert len(TABLE_SPECS) == 72
    engines = [Engine(spec, warm=False) for spec in TABLE_SPECS]
    assert {e.engine_path for e in engines} == {'compiled'}
    assert {e.names['controller'] for e in engines} == {'fipd', 'ipd', 'fuzzy_pid'}
    assert {e.names['attitude_controller'] for e in engines} == {'pid', 'mav_pid'}
    assert {e.plant.plant.wind.name for e in engines} == {'none', 'air_velocity'}
    assert any(e.plant.sensor._noise is not None for e in engines)


@pytest.mark.parametrize('index', range(len(TABLE_SPECS)))
def test_every_recorded_run_is_the_same_on_both_paths(index):
    assert_same(TABLE_SPECS[index])


@pytest.mark.parametrize('vehicle, controller', [('firefly', 'fipd'), ('pelican', 'fuzzy_pid'),
                                                 ('firefly', 'ipd')])
def test_other_airframes_are_the_same_on_both_paths(vehicle, controller):
    assert_same(RunSpec(controller=controller, vehicle=vehicle, scenario='wind', duration_s=20.0))


@pytest.mark.parametrize('estimator', ['algebraic', 'raw'])
def test_the_other_estimators_are_the_same_on_both_paths(estimator):
    """raw diverges (docs/control.md): it ends at a safety limit, at the same step."""
    assert_same(RunSpec(controller='ipd', duration_s=15.0, overrides={
        'position_controller': {'model_free.estimator': estimator}}))


def test_noise_with_uniform_parts_and_rotors_force_wind_are_the_same_on_both_paths():
    assert_same(RunSpec(controller='fipd', duration_s=20.0, overrides={'sim_node': {
        'odometry_noise.enabled': True, 'odometry_noise.seed': 3,
        'odometry_noise.position_uniform_m': [0.01, 0.01, 0.02],
        'odometry_noise.angular_velocity_stddev_rad_s': [0.01, 0.01, 0.01],
        'scenarios.payload.wind.model': 'rotors_force', 'scenarios.payload.wind.force_mean_n': 0.4,
        'scenarios.payload.wind.direction': [1.0, 1.0, 0.0],
        'scenarios.payload.wind.gust_force_mean_n': 0.6, 'scenarios.payload.wind.gust_start_s': 8.0,
        'scenarios.payload.wind.gust_duration_s': 3.0,
        'scenarios.payload.wind.wind_speed_m_s': [2.0, 0.5, 0.0]}}, scenario='payload'))


def test_a_safety_limit_ends_both_paths_at_the_same_step_with_the_same_reason():
    spec = RunSpec(controller='fipd', duration_s=20.0, overrides={
        'sim_node': {'safety.geofence_max_m': [0.5, 10.0, 10.0]}})
    assert_same(spec)
    result = Engine(spec).run()
    assert result.engine_path == 'compiled'
    assert result.end_reason.startswith('left the geofence: x = ') and result.sim_s < 20.0


@pytest.mark.parametrize('spec, reason', [
    (RunSpec(controller='lee', duration_s=5.0), "position controller 'lee' is not compiled"),
    (RunSpec(duration_s=5.0, odometry_outages=((2.0, 3.0),)), 'odometry outages'),
    (RunSpec(duration_s=5.0, switches=((2.0, 'ipd'),)), 'timed controller swaps'),
    (RunSpec(duration_s=5.0, record=True), 'recorded time series'),
    (RunSpec(duration_s=5.0, command_delay_s=0.005), 'command delay'),
])
def test_what_the_compiled_loop_does_not_know_takes_the_python_loop_and_says_so(spec, reason):
    result = Engine(spec).run()
    summary = result.summary().as_dict()
    assert summary['engine_path'] == 'python' and reason in summary['engine_path_reason']
    with pytest.raises(ValueError, match='the compiled loop cannot fly this run'):
        Engine(spec, path='compiled')


def test_a_compiled_run_says_so():
    summary = Engine(RunSpec(duration_s=2.0)).run().summary().as_dict()
    assert summary['engine_path'] == 'compiled' and summary['engine_path_reason'] is None


def test_a_batch_gives_the_numbers_of_the_runs_one_by_one():
    specs = [RunSpec(controller=c, scenario=s, duration_s=12.0)
             for c in ('fipd', 'fuzzy_pid') for s in ('nominal', 'wind')]
    specs.append(RunSpec(controller='lee', duration_s=12.0))          # the Python loop
    alone = [Engine(spec).run().metrics for spec in specs]
    assert [r.metrics for r in simulate_many(specs, threads=2)] == alone
    pooled = run_specs(specs, jobs=2)
    assert [(s['ise'], s['isci'], s['samples']) for s in pooled] == \
        [(m.ise, m.isci, m.samples) for m in alone]
    assert [s['engine_path'] for s in pooled] == ['compiled'] * 4 + ['python']


def test_pythons_float_semantics_are_kept():
    """wrap_angle's %, and min/max that keep the first of equal arguments (-0.0 vs 0.0)."""
    values = np.random.default_rng(0).standard_normal(20000) * 20.0
    for v in [*values.tolist(), 0.0, -0.0, math.pi, -math.pi, 3 * math.pi, 1e-300, 1e300]:
        a, b = (v + math.pi) % (2.0 * math.pi) - math.pi, wrap_angle(v)
        assert a == b and math.copysign(1.0, a) == math.copysign(1.0, b), v
    for a, b in ((0.0, -0.0), (-0.0, 0.0), (1.0, 1.0), (-1.0, 2.0)):
        assert math.copysign(1.0, py_max(a, b)) == math.copysign(1.0, max(a, b))
        assert math.copysign(1.0, py_min(a, b)) == math.copysign(1.0, min(a, b))
