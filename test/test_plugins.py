"""Bring your own controller: a distribution of someone else's (examples/plugin, installed
with pip into a directory on the path) registers a position and an attitude controller
through entry points; they fly in the engine, over the node graph and as a run-time swap."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from fmfc_ros.control import registry
from fmfc_ros.graph.run_spec import RunSpec
from fmfc_ros.engine.flight import simulate
from fmfc_ros.graph import node_types
from graph_helpers import ParameterClient, Probe, launch_command

REPO = Path(__file__).resolve().parent.parent
PD_NAMES = ('a_x', 'a_y', 'a_z', 'u_x', 'u_y', 'u1', 'u_x_applied', 'u_y_applied', 'u1_applied',
            'idle')


@pytest.fixture(scope='module')
def plugin_path(tmp_path_factory):
    """examples/plugin installed as a user would (pip), into a directory of its own."""
    target = tmp_path_factory.mktemp('plugin_site')
    done = subprocess.run([sys.executable, '-m', 'pip', 'install', '--quiet', '--no-deps',
                           '--no-build-isolation', '--target', str(target),
                           str(REPO / 'examples' / 'plugin')],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert list(target.glob('fmfc_pd_plugin-*.dist-info/entry_points.txt'))
    return target


@pytest.fixture
def with_plugin(plugin_path, monkeypatch):
    """The plugin on this process's path (and its children's), the registry refreshed."""
    monkeypatch.syspath_prepend(str(plugin_path))
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join(
        [str(plugin_path)] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    registry.clear_cache()
    node_types.clear_cache()
    yield plugin_path
    monkeypatch.undo()
    registry.clear_cache()
    node_types.clear_cache()


def test_the_plugins_controllers_are_registered_with_their_parameters(with_plugin):
    assert 'pd' in registry.position_controller_names()
    assert 'pd_attitude' in registry.attitude_controller_names()
    entry = registry.entries(registry.POSITION_GROUP)['pd']
    assert entry.distribution == 'fmfc-pd-plugin' and not entry.builtin
    specs = node_types.node_type('position_controller').specs()
    assert specs['pd.kp'].accepted() == 'a list of 3 floats, each in [0, 100] [1/s^2]'
    defaults = node_types.node_type('position_controller').defaults('hummingbird')
    assert defaults['pd.kp'] == [2.0, 2.0, 6.0]   # from the plugin's own spec


def test_a_plugin_controller_flies_the_square_in_the_engine(with_plugin):
    result = simulate(RunSpec(controller='pd'))
    assert result.names['controller'] == 'pd' and result.end_reason is None
    assert result.metrics.ise < 1.0
    # A plugin's law is Python: the run takes the loop cores, and its summary says so.
    summary = result.summary().as_dict()
    assert summary['engine_path'] == 'python'
    assert summary['engine_path_reason'] == "position controller 'pd' is not compiled"
    inner = simulate(RunSpec(duration_s=20.0, overrides={
        'attitude_controller': {'controller_type': 'pd_attitude'}}))
    assert inner.names['attitude_controller'] == 'pd_attitude' and inner.end_reason is None
    assert inner.metrics.ise < 1.0
    assert inner.engine_path == 'python'
    assert inner.engine_path_reason == "attitude controller 'pd_attitude' is not compiled"


def test_an_unknown_controller_lists_the_built_ins_and_the_plugins(with_plugin):
    from fmfc_ros.params.files import ParameterError
    with pytest.raises(ParameterError, match=r"'controller_type' = 'lqr' is not one of the valid "
                                             r'values; accepted: a string in \{fipd, ipd, fuzzy_pid, lee, pd\}'):
        simulate(RunSpec(controller='lqr', duration_s=1.0))


@pytest.mark.dds
def test_a_plugin_controller_flies_the_graph_as_in_the_engine(with_plugin, ros_domain, tmp_path):
    args = ('--controller', 'pd', '--duration', '12', '--set',
            'attitude_controller.controller_type=pd_attitude')
    proc = subprocess.run(launch_command(tmp_path / 'run', *args), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    engine = simulate(RunSpec(controller='pd', duration_s=12.0, overrides={
        'attitude_controller': {'controller_type': 'pd_attitude'}})).summary()
    assert (report['ise'], report['isci']) == (engine.ise, engine.isci)
    assert report['controller'] == 'pd' and report['attitude_controller'] == 'pd_attitude'


@pytest.mark.dds
def test_a_running_controller_swaps_to_a_plugin(with_plugin, ros_domain, tmp_path):
    probe = Probe()
    try:
        clock = probe.subscribe(Clock, '/clock')
        states = []
        # 40 s: the swap, asked for once the probe sees t = 8 s (its view lags on a loaded
        # machine), must land in the flight, which runs as fast as DDS allows.
        launch = subprocess.Popen(launch_command(tmp_path / 'run', '--duration', '40', '--set',
                                                 'position_controller.qos.depth=5000'),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            parameters = ParameterClient(probe)        # found now, not at t = 8 s
            assert probe.spin_until(lambda: clock and clock[-1].clock.sec >= 8, 120.0)
            accepted = parameters.set('controller_type', 'pd')
            # Subscribed only now, so that the probe saw /clock without lag until the swap;
            # the latched subscription receives the controller's whole history.
            states = probe.subscribe(JointState, '/hummingbird/position_controller/state',
                                     latched=True)
            assert probe.spin_until(lambda: launch.poll() is not None, 300.0)
            out, err = launch.communicate(timeout=30)
        finally:
            if launch.poll() is None:
                launch.kill()
        assert launch.returncode == 0, err
    finally:
        probe.drain([states])
        probe.close()
    assert accepted.successful, accepted.reason
    report = json.loads(out.strip().splitlines()[-1])
    assert max(report['max_abs_error_m']) < 0.5
    names = [tuple(m.name) for m in states]
    assert names[0][:3] == ('kp_x', 'kp_y', 'kp_z')        # FiPD first ...
    assert names[-1] == PD_NAMES + ('failsafe', 'failsafe_landed', 'hover_thrust')   # ... then pd
