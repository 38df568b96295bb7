"""The simulator's safety limits (sim_node/safety.py), on their own."""
import math

import pytest

from fmfc_ros.params.files import ParameterError
from sim_node.safety import SafetyLimits

LEVEL = (1.0, 0.0, 0.0, 0.0)


def limits(**overrides):
    params = {'safety.geofence_min_m': [-1.0, -2.0, -0.5], 'safety.geofence_max_m': [1.0, 2.0, 3.0],
              'safety.max_tilt_rad': 1.0}
    params.update(overrides)
    return SafetyLimits.from_params(params, 'test')


def roll(angle):
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


def test_inside_the_box_and_upright_is_fine():
    assert limits().violation((0.0, 0.0, 1.0), LEVEL) is None
    assert limits().violation((1.0, 2.0, 3.0), roll(0.99)) is None   # bounds are inclusive


@pytest.mark.parametrize('position, fragment', [
    ((1.01, 0.0, 1.0), 'x = 1.010 m outside [-1, 1] m'),
    ((0.0, -2.5, 1.0), 'y = -2.500 m outside [-2, 2] m'),
    ((0.0, 0.0, 3.2), 'z = 3.200 m outside [-0.5, 3] m'),
    ((math.nan, 0.0, 1.0), 'x = nan m'),
])
def test_leaving_the_box_names_the_axis_the_value_and_the_parameters(position, fragment):
    reason = limits().violation(position, LEVEL)
    assert reason.startswith('left the geofence') and fragment in reason
    assert 'safety.geofence_min_m / safety.geofence_max_m' in reason


@pytest.mark.parametrize('q', [roll(1.2), roll(math.pi), (0.0, 0.0, 1.0, 0.0),
                               (math.nan, 0.0, 0.0, 0.0), (0.7, math.inf, 0.0, 0.0)])
def test_tilting_past_the_limit_or_a_broken_attitude_ends_the_run(q):
    reason = limits().violation((0.0, 0.0, 1.0), q)
    assert reason is not None and 'safety.max_tilt_rad' in reason


def test_a_box_with_min_not_below_max_is_refused_naming_both_parameters():
    with pytest.raises(ParameterError, match='geofence_min_m.*below.*geofence_max_m'):
        limits(**{'safety.geofence_min_m': [0.0, 0.0, 5.0]})
    with pytest.raises(ParameterError, match='safety.max_tilt_rad'):
        limits(**{'safety.max_tilt_rad': 0.0})
