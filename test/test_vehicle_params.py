"""Vehicle, world and scenario parameter files: valid ones load, invalid ones fail clearly."""
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from fmfc_ros.params.files import ParameterError, config_path, load_param_file, params_for_node
from fmfc_ros.model.vehicle import load_vehicle, load_world, vehicle_file, vehicle_names
from sim_node.scenario import load_scenario
from sim_node.wind import AirVelocityWind


def _write_vehicle(tmp_path: Path, name: str = 'hummingbird', **changes) -> Path:
    """The packaged vehicle file with ``changes`` (dotted keys below ``vehicle``)."""
    doc = yaml.safe_load(config_path(f'vehicles/{name}.yaml').read_text())
    vehicle = doc['/**']['ros__parameters']['vehicle']
    for key, value in changes.items():
        *parents, leaf = key.split('.')
        block = vehicle
        for parent in parents:
            block = block[parent]
        if value is _DELETE:
            del block[leaf]
        else:
            block[leaf] = value
    path = tmp_path / 'vehicle.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


_DELETE = object()


def test_packaged_vehicle_is_the_papers_hummingbird():
    v = load_vehicle()
    assert v.mass_kg == 0.716
    assert v.inertia_kg_m2 == (0.007, 0.007, 0.012)
    assert v.rotor_count == 4
    assert v.rotor_arm_lengths_m == (0.17,) * 4
    assert v.rotor_thrust_coefficients_n_s2 == (8.54858e-6,) * 4
    assert v.rotor_moment_constants_m == (0.016,) * 4
    assert (v.motor_time_constant_up_s, v.motor_time_constant_down_s) == (0.0125, 0.025)
    assert v.max_rotor_speed_rad_s == 838.0
    assert load_world().gravity_m_s2 == 9.81
    # RotorS's angles are decimals of pi/2; the arms lie exactly on the body axes.
    np.testing.assert_array_equal(v.rotor_positions_m(), [[0.17, 0.0, 0.01], [0.0, 0.17, 0.01],
                                                          [-0.17, 0.0, 0.01], [0.0, -0.17, 0.01]])


def test_packaged_airframes_are_rotors_layouts():
    assert vehicle_names() == ('firefly', 'hummingbird', 'pelican')
    firefly = load_vehicle(vehicle_name='firefly')
    assert firefly.rotor_count == 6 and firefly.rotor_directions == (1, -1, 1, -1, 1, -1)
    hubs = firefly.rotor_positions_m()
    np.testing.assert_allclose(np.hypot(hubs[:, 0], hubs[:, 1]), 0.215, rtol=0, atol=1e-15)
    np.testing.assert_allclose(hubs[0, :2], [0.215 * math.cos(math.pi / 6), 0.215 * 0.5],
                               rtol=1e-10)
    pelican = load_vehicle(vehicle_name='pelican')
    assert pelican.rotor_count == 4 and pelican.mass_kg == 1.04
    # The allocation of every airframe reaches each thrust and torque (rank 4), and when
    # all rotors spin alike the torques cancel (to the 11 decimals of RotorS's angles).
    for v in (firefly, pelican, load_vehicle()):
        a = v.allocation_matrix()
        assert np.linalg.matrix_rank(a) == 4
        assert abs(a[3].sum()) < 1e-15 and abs(a[1].sum()) < 1e-10 and abs(a[2].sum()) < 1e-10


@pytest.mark.parametrize('key, value, fragment', [
    ('mass_kg', -1.0, "'vehicle.mass_kg' = -1.0 is out of range; accepted: a float in (0, 100] [kg]"),
    ('mass_kg', 0.0, "'vehicle.mass_kg' = 0.0 is out of range"),
    ('inertia_kg_m2', [0.007, 0.0, 0.012], "'vehicle.inertia_kg_m2' = [0.007, 0.0, 0.012] is out of range"),
    ('inertia_kg_m2', [0.007, 0.007], "'vehicle.inertia_kg_m2' = [0.007, 0.007] has 2 entries; accepted: a list of 3 floats"),
    ('mass_kg', float('nan'), "'vehicle.mass_kg' = nan is not finite"),
    ('rotors.arm_length_m', 'long', "'vehicle.rotors.arm_length_m' = 'long' is not a list"),
    ('rotors.arm_length_m', [0.17, 0.17, 'long', 0.17], "is not a number"),
    ('max_rotor_speed_rad_s', True, 'is not a number'),
    ('rotors.direction', [1, 1, -1, 1], 'must turn as many rotors each way'),
    ('rotors.direction', [1, 0, -1, -1], 'must hold only -1 and +1'),
    ('rotors.direction', [1, -1, 1], 'lists differ in length (angle_rad: 4, arm_length_m: 4, '
     'thrust_coefficient_n_s2: 4, moment_constant_m: 4, direction: 3)'),
    ('rotors.angle_rad', [], 'parameter vehicle.rotors.angle_rad is empty: a vehicle needs 4 to 16 rotors'),
    # All four arms on one line: no torque about the other axis.
    ('rotors.angle_rad', [0.0, 0.0, 3.14159265359, 3.14159265359],
     'the rotor configuration vehicle.rotors.* is singular'),
    ('mass_kg', _DELETE, "missing parameter 'vehicle.mass_kg'; expected a float in (0, 100] [kg]"),
    ('mas_kg', 0.7, 'unknown parameter(s) vehicle.mas_kg'),
])
def test_invalid_vehicle_value_fails_at_load_naming_key_value_and_range(tmp_path, key, value, fragment):
    path = _write_vehicle(tmp_path, **{key: value})
    with pytest.raises(ParameterError) as info:
        load_vehicle([path])
    message = str(info.value)
    assert fragment in message
    assert str(path) in message and '\n' not in message


def test_too_few_rotors_and_an_unknown_vehicle_are_refused_in_one_line(tmp_path):
    path = _write_vehicle(tmp_path, **{f'rotors.{f}': v for f, v in (
        ('angle_rad', [0.0, 2.0, 4.0]), ('arm_length_m', [0.2] * 3),
        ('thrust_coefficient_n_s2', [1e-5] * 3), ('moment_constant_m', [0.016] * 3),
        ('direction', [1, -1, 1]))})
    with pytest.raises(ParameterError, match=r'3 rotors in vehicle.rotors.\*: accepted 4 to 16'):
        load_vehicle([path])
    with pytest.raises(ParameterError, match="'vehicle_name' = 'blimp' is not a vehicle of .*"
                       "accepted: firefly, hummingbird, pelican or a path"):
        vehicle_file('blimp')
    with pytest.raises(ParameterError, match="no such vehicle file"):
        vehicle_file(str(tmp_path / 'nope.yaml'))
    assert vehicle_file(str(path)) == path


@pytest.mark.parametrize('text, fragment', [
    ('', 'the parameter file is empty'),
    ('vehicle: [1, 2', 'malformed YAML'),
    ('/**:\n  params: {}\n', 'has no ros__parameters mapping'),
    ('- 1\n- 2\n', 'expected a mapping of node names'),
])
def test_empty_or_malformed_parameter_file_is_refused(tmp_path, text, fragment):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError, match=fragment):
        load_vehicle([path])


def test_missing_parameter_file_is_refused(tmp_path):
    with pytest.raises(ParameterError, match='cannot read parameter file'):
        load_vehicle([tmp_path / 'nope.yaml'])


def test_node_specific_entries_override_wildcards_in_order(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters: {a: 1, b: 1}\n'
                    '/**/sim_node:\n  ros__parameters: {b: 2}\n'
                    '/other/sim_node:\n  ros__parameters: {b: 3}\n')
    assert params_for_node([path], '/hummingbird/sim_node') == {'a': 1, 'b': 2}
    assert params_for_node([path], '/hummingbird/position_controller') == {'a': 1, 'b': 1}
    assert load_param_file(path)['/**'] == {'a': 1, 'b': 1}


def test_scenarios_change_the_plant_only_as_docs_paper_states():
    nominal = load_vehicle()
    unc = load_scenario('parameter_uncertainty').plant_vehicle(nominal)
    assert unc.rotor_thrust_coefficients_n_s2 == tuple(
        2 * c for c in nominal.rotor_thrust_coefficients_n_s2)
    assert unc.rotor_moment_constants_m == tuple(2 * c for c in nominal.rotor_moment_constants_m)
    assert unc.inertia_kg_m2 == tuple(2 * j for j in nominal.inertia_kg_m2)
    assert unc.mass_kg == nominal.mass_kg
    payload = load_scenario('payload').plant_vehicle(nominal)
    assert payload.mass_kg == pytest.approx(1.016, abs=1e-12)
    assert load_scenario('nominal').plant_vehicle(nominal) == nominal
    wind = load_scenario('wind')
    air, force = wind.wind.sample([0.0, 5.0, 12.5])
    assert air[0, 1] == 1.0 and air[0, 2] == 0.0          # constant along y
    assert len(set(air[:, 0])) == 3                          # time-varying along x
    assert not force.any()


def test_unknown_scenario_lists_the_valid_ones():
    with pytest.raises(ParameterError, match='valid: nominal, parameter_uncertainty, payload, wind'):
        load_scenario('storm')


def test_wind_gusts_are_seeded_and_shaped_1_minus_cos():
    a, b = load_scenario('wind').wind, load_scenario('wind').wind
    assert a.gust_onsets_s == b.gust_onsets_s and len(a.gust_onsets_s) == 2
    # Drawn inside the configured window (sim time), each gust ending within it.
    start_s, end_s = params_for_node([config_path('scenarios.yaml')],
                                     '/sim_node')['scenarios.wind.wind.gust_window_s']
    assert all(start_s <= t <= end_s - a.gust_duration_s for t in a.gust_onsets_s)
    gust = AirVelocityWind((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 20.0, (2.0, 0.0, 0.0), 4.0, (10.0,))
    air, _ = gust.sample([9.9, 10.0, 11.0, 12.0, 14.0, 14.1])
    np.testing.assert_allclose(air[:, 0], [0.0, 0.0, 1.0, 2.0, 0.0, 0.0], atol=1e-12)


def test_parameter_reference_is_generated_from_the_current_specs():
    from pathlib import Path
    from fmfc_ros.graph.parameter_docs import markdown
    committed = (Path(__file__).resolve().parent.parent / 'docs' / 'parameters.md').read_text()
    assert committed == markdown(), 'docs/parameters.md is stale: run fmfc params --output docs/parameters.md --force'


def test_a_nominal_vehicle_changes_the_controllers_model_only_and_must_match_the_rotor_count():
    from fmfc_ros.engine.flight import simulate
    from fmfc_ros.graph.run_spec import RunSpec, node_parameters
    params = node_parameters(RunSpec(vehicle='pelican', nominal_vehicle='hummingbird'))
    assert params['sim_node']['vehicle.mass_kg'] == 1.04
    assert params['position_controller']['vehicle.mass_kg'] == 0.716
    assert params['attitude_controller']['attitude.kp'] == [2.8, 2.8, 0.43]   # the Hummingbird's
    mismatch = simulate(RunSpec(vehicle='pelican', nominal_vehicle='hummingbird', duration_s=12.0))
    matched = simulate(RunSpec(vehicle='pelican', duration_s=12.0))
    assert mismatch.end_reason is None and mismatch.metrics.ise != matched.metrics.ise
    with pytest.raises(ParameterError, match=r"attitude controller's vehicle \('hummingbird'\) has "
                                             r"4 rotors and the plant's \('firefly'\) 6"):
        simulate(RunSpec(vehicle='firefly', nominal_vehicle='hummingbird', duration_s=1.0))
