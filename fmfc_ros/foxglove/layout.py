"""The Foxglove layout of a live flight (``config/foxglove_layout.json``): the paper's
figures as live panels, the 3D view, the parameters and the metrics.

Built with foxglove-sdk's ``foxglove.layouts`` (the app's layout schema) from the
package's own facts: topic names (``config/topics.yaml``, under the default namespace),
the scene channel (``config/foxglove.yaml``), the field order of
``command/attitude_thrust`` (``fmfc_ros.messages.wire``) and of ``position_controller/state``
(the controllers' internal names). ``fmfc foxglove-layout --output FILE`` writes it;
``test_foxglove_layout.py`` checks that the file in the package is what this builds.

The nodes' facts come in as arguments (this module reads no node's parameters): the
foxglove bridge's parameters (its ``topics.*`` and ``scene_topic``) and the fields of
``position_controller/state`` and ``attitude_controller/state``; ``fmfc foxglove-layout``
(``fmfc_ros.cli.params``) reads them from the node types' defaults.

Panels (tabs): "Tracking": x, y and z of the ground truth against the reference
(``command/trajectory``, or ``command/pose`` set points), as the paper's Figures 9-10;
"Commands": desired roll and pitch, thrust (Figure 11); "Fuzzy gains": kp_* and kd_*
(FiPD schedules them; iPD holds Table 4's); "Flight": the 3D view (publish tool set to
``command/pose``), the failsafe flags as state transitions, the metrics as raw messages
and the parameters panel.
"""
from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any


DEFAULT_NAMESPACE = 'hummingbird'
#: The controllers whose position_controller/state fields the failsafe track indexes.
MODEL_FREE = ('fipd', 'ipd')


def state_index(name: str, controllers: dict[str, tuple[str, ...]]) -> int:
    """The index of ``name`` in position_controller/state; the same for every controller
    (the layout refers to fields by index: a message path cannot select by name)."""
    indices = {c: names.index(name) for c, names in controllers.items() if name in names}
    if len(set(indices.values())) != 1 or len(indices) != len(controllers):
        raise ValueError(f'position_controller/state field {name!r} is at {indices}: not at one '
                         'index for every controller')
    return next(iter(indices.values()))


def layout(bridge: Mapping[str, Any], position_states: Mapping[str, Sequence[str]],
           attitude_states: Sequence[str], command_names: Sequence[str],
           namespace: str = DEFAULT_NAMESPACE) -> dict:
    """The layout as the JSON object the app imports. ``bridge``: the foxglove bridge's
    parameters under ``namespace`` (``topics.*``, ``scene_topic``); ``position_states``: the
    fields of position_controller/state under each position controller; ``attitude_states``:
    those of attitude_controller/state; ``command_names``: the joint names of
    command/attitude_thrust, in order."""
    import foxglove.layouts as fl

    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''   # '': the root

    def topic(key: str) -> str:
        return f'{ns}/{bridge[f"topics.{key}"]}'

    truth, trajectory, pose = topic('ground_truth'), topic('trajectory'), topic('pose')
    command, state = topic('attitude_thrust'), topic('controller_state')
    attitude_state, metrics = topic('attitude_state'), topic('metrics')
    controllers = dict(position_states)
    attitude_failsafe = list(attitude_states).index('failsafe')

    def plot(title: str, series: list[tuple[str, str]], unit: str) -> 'fl.PlotPanel':
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=v, label=label, timestamp_method='headerStamp')
                   for v, label in series], y_axis_label=unit or None))

    tracking = fl.SplitContainer(direction='column', items=[fl.SplitItem(content=plot(
        f'{axis}: ground truth and reference (m)',
        [(f'{truth}.pose.pose.position.{axis}', f'{axis} (ground truth)'),
         (f'{trajectory}.points[0].transforms[0].translation.{axis}', f'{axis} reference'),
         (f'{pose}.pose.position.{axis}', f'{axis} set point')], 'm')) for axis in 'xyz'])
    roll, pitch, thrust = (list(command_names).index(n) for n in ('roll', 'pitch', 'thrust'))
    commands = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=plot('desired roll and pitch (rad)', [
            (f'{command}.position[{roll}]', 'roll'), (f'{command}.position[{pitch}]', 'pitch')],
            'rad')),
        fl.SplitItem(content=plot('thrust (N)', [(f'{command}.position[{thrust}]', 'thrust')],
                                  'N'))])
    gains = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=plot(f'fuzzy gains {kind}_* ({state})', [
            (f'{state}.position[{state_index(f"{kind}_{a}", controllers)}]', f'{kind}_{a}')
            for a in 'xyz'], '')) for kind in ('kp', 'kd')])
    three_d_config = fl.ThreeDeeConfig(
        fixed_frame='world', follow_tf='world',
        topics={bridge['scene_topic']: fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
        publish=fl.ThreeDeePublishSettings(type='pose', pose_topic=pose))
    three_d = fl.ThreeDeePanel(title='3D: vehicle, reference, paths, wind', config=three_d_config)
    # Fuzzy PID's state has other fields before the failsafe's: the model-free pair's index.
    model_free = {c: n for c, n in controllers.items() if c in MODEL_FREE}
    failsafe = fl.StateTransitionsPanel(title='failsafes', config=fl.StateTransitionsConfig(paths=[
        fl.StateTransitionsSeries(value=f'{state}.position[{state_index("failsafe", model_free)}]',
                                  label=f'position controller failsafe ({", ".join(MODEL_FREE)})',
                                  timestamp_method='headerStamp'),
        fl.StateTransitionsSeries(value=f'{attitude_state}.position[{attitude_failsafe}]',
                                  label='attitude controller failsafe',
                                  timestamp_method='headerStamp')]))
    flight = fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=2, content=three_d),
        fl.SplitItem(content=fl.SplitContainer(direction='column', items=[
            fl.SplitItem(content=failsafe),
            fl.SplitItem(content=fl.RawMessagesPanel(
                title='metrics (ISE, ISCI)', config=fl.RawMessagesConfig(topic_path=metrics))),
            fl.SplitItem(content=fl.ParametersPanel(title='parameters'))]))])
    content = fl.TabContainer(tabs=[
        fl.TabItem(title='Flight', content=flight), fl.TabItem(title='Tracking', content=tracking),
        fl.TabItem(title='Commands', content=commands),
        fl.TabItem(title='Fuzzy gains', content=gains)])
    return json.loads(fl.Layout(content=content).to_json())


def layout_text(bridge: Mapping[str, Any], position_states: Mapping[str, Sequence[str]],
                attitude_states: Sequence[str], command_names: Sequence[str],
                namespace: str = DEFAULT_NAMESPACE) -> str:
    """``layout(...)`` as the file ``config/foxglove_layout.json``."""
    return json.dumps(layout(bridge, position_states, attitude_states, command_names, namespace),
                      indent=2) + '\n'
