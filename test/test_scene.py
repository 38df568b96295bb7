"""The 3D view's core (fmfc_ros.foxglove.scene): entities from samples, no ROS, no Foxglove."""
import math

import pytest

from fmfc_ros.graph.node_types import node_type
from fmfc_ros.params.files import ParameterError
from fmfc_ros.model.samples import NS_PER_S, ReferenceSample
from fmfc_ros.foxglove.scene import (Arrow, Cube, Cylinder, FlightScene, Line, SceneSettings, Sphere,
                            quat_from_x_axis, rotate)

ZERO = (0.0, 0.0, 0.0)
LEVEL = (1.0, 0.0, 0.0, 0.0)


def settings(**changes) -> SceneSettings:
    params = node_type('foxglove_bridge').defaults('hummingbird')
    params.update({f'scene.{k}': v for k, v in changes.items()})
    return SceneSettings.from_params(params, 'test')


def point(t_s: float, position) -> ReferenceSample:
    return ReferenceSample(int(round(t_s * NS_PER_S)), tuple(position), LEVEL, ZERO, ZERO, ZERO,
                           ZERO)


def by_id(update):
    return {e.id: e for e in update.entities}


def test_settings_come_from_the_package_files_and_bad_values_name_the_parameter():
    s = settings()
    assert s.arm_length_m == 0.17 and s.period_s == 0.05   # vehicles/hummingbird.yaml, foxglove.yaml
    assert s.rotor_hubs_m == ((0.17, 0.0), (0.0, 0.17), (-0.17, 0.0), (0.0, -0.17))
    params = node_type('foxglove_bridge').defaults('hummingbird')
    params['scene.path_spacing_m'] = -1.0
    with pytest.raises(ParameterError, match='scene.path_spacing_m'):
        SceneSettings.from_params(params, 'test')


def test_vehicle_is_drawn_at_its_true_pose_with_rotors_at_the_arm_ends():
    scene = FlightScene(settings())
    yaw90 = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    scene.truth(0, (1.0, 2.0, 3.0), yaw90)
    vehicle = by_id(scene.update(0))['vehicle']
    assert vehicle.frame_id == 'world'
    body = [p for p in vehicle.primitives if isinstance(p, Cube)][0]
    assert body.position_m == (1.0, 2.0, 3.0) and body.orientation_wxyz == pytest.approx(yaw90)
    rotors = [p.position_m for p in vehicle.primitives if isinstance(p, Cylinder)]
    # Yawed 90 degrees, the front rotor (body +x) is at world +y.
    assert rotors[0] == pytest.approx((1.0, 2.17, 3.03), abs=1e-12)
    assert all(math.dist(r[:2], (1.0, 2.0)) == pytest.approx(0.17) for r in rotors)
    heading = [p for p in vehicle.primitives if isinstance(p, Arrow)][0]
    assert rotate(heading.orientation_wxyz, (1.0, 0.0, 0.0)) == pytest.approx((0.0, 1.0, 0.0))


def test_a_hexacopter_is_drawn_with_an_arm_and_a_rotor_per_rotor_of_its_file():
    params = node_type('foxglove_bridge').defaults('firefly', 'firefly')
    scene = FlightScene(SceneSettings.from_params(params, 'test'))
    scene.truth(0, (0.0, 0.0, 1.0), LEVEL)
    vehicle = by_id(scene.update(0))['vehicle']
    rotors = [p.position_m for p in vehicle.primitives if isinstance(p, Cylinder)]
    arms = [p for p in vehicle.primitives if isinstance(p, Cube)][1:]
    assert len(rotors) == len(arms) == 6
    # Rotor 0 of RotorS's Firefly is front left, 30 degrees from body x, 0.215 m out.
    assert rotors[0][:2] == pytest.approx((0.215 * math.cos(math.pi / 6), 0.1075), abs=1e-9)
    assert all(math.dist(r[:2], (0.0, 0.0)) == pytest.approx(0.215) for r in rotors)


def test_a_non_unit_quaternion_is_normalised_and_a_zero_one_ignored():
    scene = FlightScene(settings())
    scene.truth(0, (0.0, 0.0, 1.0), (2.0, 0.0, 0.0, 0.0))
    scene.truth(1, (5.0, 5.0, 5.0), (0.0, 0.0, 0.0, 0.0))
    scene.truth(2, (float('nan'), 0.0, 0.0), LEVEL)
    body = by_id(scene.update(2))['vehicle'].primitives[0]
    assert body.position_m == (0.0, 0.0, 1.0) and body.orientation_wxyz == (1.0, 0.0, 0.0, 0.0)


def test_reference_in_force_and_path_ahead_follow_the_trajectory():
    scene = FlightScene(settings(path_ahead_s=2.0, path_ahead_points=5))
    scene.references([point(0.0, (0.0, 0.0, 1.0)), point(1.0, (1.0, 0.0, 1.0))])
    scene.follow(lambda stamp: point(stamp / NS_PER_S, (stamp / NS_PER_S, 0.0, 1.0)))
    entities = by_id(scene.update(int(1.5 * NS_PER_S)))
    sphere = entities['reference'].primitives[0]
    assert isinstance(sphere, Sphere) and sphere.position_m == (1.0, 0.0, 1.0)
    line = entities['path_ahead'].primitives[0]
    assert [p[0] for p in line.points_m] == pytest.approx([1.5, 2.0, 2.5, 3.0, 3.5])


def test_without_a_trajectory_the_path_ahead_is_the_queued_points_within_the_horizon():
    scene = FlightScene(settings(path_ahead_s=2.0))
    scene.references([point(t, (t, 0.0, 1.0)) for t in (0.0, 1.0, 2.0, 3.0)])
    line = by_id(scene.update(int(0.5 * NS_PER_S)))['path_ahead'].primitives[0]
    assert [p[0] for p in line.points_m] == [0.0, 1.0, 2.0]   # 3.0 is beyond 0.5 + 2 s


def test_flown_path_takes_a_point_per_spacing_and_updates_carry_only_the_open_chunk():
    scene = FlightScene(settings(path_spacing_m=0.1, path_chunk_points=3, path_max_points=1000))
    for i in range(16):                        # 0.04 m steps: every third one is kept
        scene.truth(i, (0.04 * i, 0.0, 1.0), LEVEL)
    path = scene.flown_path_m()                # chunks share their end points
    assert [round(p[0], 2) for p in path] == [0.0, 0.12, 0.24, 0.24, 0.36, 0.48, 0.48, 0.6]
    full = [e.id for e in scene.all_entities(16).entities if e.id.startswith('flown')]
    assert full == ['flown_path/0', 'flown_path/1', 'flown_path/2']
    scene.truth(17, (0.72, 0.0, 1.0), LEVEL)
    ids = [e.id for e in scene.update(17).entities if e.id.startswith('flown')]
    assert ids == ['flown_path/2']             # the closed chunks are not sent again


def test_a_chunk_closed_between_updates_is_sent_once_complete():
    scene = FlightScene(settings(path_spacing_m=0.1, path_chunk_points=3))
    scene.truth(0, (0.0, 0.0, 1.0), LEVEL)
    scene.update(0)
    for i in range(1, 4):
        scene.truth(i, (0.1 * i + 0.001, 0.0, 1.0), LEVEL)
    lines = {e.id: e.primitives[0] for e in scene.update(4).entities if e.id.startswith('flown')}
    assert set(lines) == {'flown_path/0', 'flown_path/1'}
    assert len(lines['flown_path/0'].points_m) == 3


def test_oldest_chunks_are_deleted_past_the_point_limit():
    scene = FlightScene(settings(path_spacing_m=0.1, path_chunk_points=2, path_max_points=4))
    for i in range(6):
        scene.truth(i, (0.1 * i + 0.001 * i, 0.0, 1.0), LEVEL)
    update = scene.update(6)
    assert update.deletions == ('flown_path/0', 'flown_path/1', 'flown_path/2')
    assert len(scene.flown_path_m()) <= 4
    assert scene.update(7).deletions == ()


def test_wind_arrow_points_along_the_air_velocity_and_scales_with_speed():
    scene = FlightScene(settings(wind_arrow_s=0.5))
    scene.truth(0, (0.0, 0.0, 1.0), LEVEL)
    assert 'wind' not in by_id(scene.update(0))
    scene.wind((0.0, -2.0, 0.0))
    arrow = by_id(scene.update(1))['wind'].primitives[0]
    assert rotate(arrow.orientation_wxyz, (1.0, 0.0, 0.0)) == pytest.approx((0.0, -1.0, 0.0))
    assert arrow.shaft_length_m + arrow.head_length_m == pytest.approx(1.0)
    assert arrow.position_m == (0.0, 0.0, 1.0)


@pytest.mark.parametrize('direction', [(1, 0, 0), (-1, 0, 0), (0, 0, 1), (0, 0, -3), (1, 2, -2)])
def test_quat_from_x_axis_turns_x_onto_the_direction(direction):
    q = quat_from_x_axis(direction)
    n = math.sqrt(sum(c * c for c in direction))
    assert rotate(q, (1.0, 0.0, 0.0)) == pytest.approx(tuple(c / n for c in direction), abs=1e-12)


def test_updates_are_due_once_per_period_of_sim_time():
    scene = FlightScene(settings(period_s=0.05))
    stamps = [k * 10_000_000 for k in range(21)]          # 10 ms ticks over 0.2 s
    due = [s for s in stamps if scene.due(s)]
    assert due == [0, 50_000_000, 100_000_000, 150_000_000, 200_000_000]


def test_lines_are_never_a_single_point():
    scene = FlightScene(settings())
    scene.truth(0, (0.0, 0.0, 1.0), LEVEL)
    line = by_id(scene.update(0))['flown_path/0'].primitives[0]
    assert isinstance(line, Line) and len(line.points_m) == 2
