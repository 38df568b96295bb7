"""config/foxglove_layout.json: what fmfc_ros.foxglove.layout builds (from what
``fmfc foxglove-layout`` reads of the node types), pointing at the graph's real topics and
fields."""
import json
import re

from fmfc_ros.cli.params import foxglove_layout_inputs
from fmfc_ros.control.registry import position_controller_names
from fmfc_ros.foxglove.layout import layout_text
from fmfc_ros.loops.attitude import AttitudeLoop
from fmfc_ros.messages.wire import ATTITUDE_THRUST_NAMES
from fmfc_ros.loops.position import PositionLoop
from fmfc_ros.graph.node_types import node_type
from fmfc_ros.params.files import config_path


def _position_state_names():
    """The fields of position_controller/state under each position controller."""
    out = {}
    for name in position_controller_names():
        params = node_type('position_controller').defaults('hummingbird')
        params['controller_type'] = name
        out[name] = PositionLoop(params, 'test').state_names
    return out


def _values(node):
    if isinstance(node, dict):
        for key, value in node.items():
            if key in ('value', 'topicPath') and isinstance(value, str):
                yield value
            yield from _values(value)
    elif isinstance(node, list):
        for item in node:
            yield from _values(item)


def _panels(node):
    if isinstance(node, dict):
        if node.get('type') == 'panel':
            yield node
        for value in node.values():
            yield from _panels(value)
    elif isinstance(node, list):
        for item in node:
            yield from _panels(item)


LAYOUT = json.loads(config_path('foxglove_layout.json').read_text())


def test_the_packaged_layout_is_what_the_builder_makes():
    inputs = foxglove_layout_inputs('hummingbird')
    assert config_path('foxglove_layout.json').read_text() == layout_text(**inputs)
    assert config_path('foxglove_layout.json').read_text() == layout_text(
        node_type('foxglove_bridge').defaults('hummingbird'), _position_state_names(),
        AttitudeLoop(node_type('attitude_controller').defaults('hummingbird'), 'test').state_names,
        ATTITUDE_THRUST_NAMES)


def test_every_series_reads_a_topic_of_the_graph():
    ns = '/hummingbird'
    params = node_type('foxglove_bridge').defaults(ns)
    topics = {f'{ns}/{v}' for k, v in params.items() if k.startswith('topics.')}
    for path in _values(LAYOUT):
        topic = re.match(r'(/[^.]+)', path).group(1)
        assert topic in topics, path


def test_indexed_fields_are_the_ones_the_labels_name():
    names = _position_state_names()
    attitude = AttitudeLoop(node_type('attitude_controller').defaults('hummingbird'),
                            'test').state_names
    for panel in _panels(LAYOUT):
        for series in (panel.get('config') or {}).get('paths', []):
            match = re.match(r'/hummingbird/(.+)\.position\[(\d+)\]$', series['value'])
            if not match:
                continue
            topic, index = match.group(1), int(match.group(2))
            label = series['label']
            if topic == 'command/attitude_thrust':
                assert ATTITUDE_THRUST_NAMES[index] == label
            elif topic == 'position_controller/state' and label.startswith(('kp_', 'kd_')):
                assert all(n[index] == label for n in names.values())   # every controller
            elif topic == 'position_controller/state':
                assert names['fipd'][index] == names['ipd'][index] == 'failsafe'
            else:
                assert topic == 'attitude_controller/state' and attitude[index] == 'failsafe'


def test_the_layout_has_the_papers_figures_and_the_live_panels():
    kinds = [p['panelType'] for p in _panels(LAYOUT)]
    assert kinds.count('Plot') == 7            # x, y, z; roll/pitch, thrust; kp, kd
    assert {'ThreeDee', 'StateTransitions', 'RawMessages', 'Parameters'} <= set(kinds)
    three_d = next(p for p in _panels(LAYOUT) if p['panelType'] == 'ThreeDee')['config']
    assert node_type('foxglove_bridge').defaults()['scene_topic'] in three_d['topics']
    assert three_d['publish'] == {'type': 'pose', 'poseTopic': '/hummingbird/command/pose'}
