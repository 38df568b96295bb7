"""Bring your own simulator (docs/simulator_contract.md): a plant written without this
package (test/foreign_plant.py: its own dynamics, ROS's default QoS) flies the package's
trajectory generator, controllers and recorder, each started alone with `fmfc run` and its
default parameters, with no project handshake on the plant's side. The plant drops one
motor command as if lost: the attitude controller must send it again when the plant
resends that instant's odometry, or the loop would wait for ever."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.dds
HERE = Path(__file__).resolve().parent
NS = '/hummingbird'
HOVER_HEIGHT_M = 1.0   # the hover trajectory of config/trajectories.yaml
LOSE_AT_S = 5.0        # the plant drops the first motor command of this instant


def fmfc_run(name: str, *ros_args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'fmfc_ros.cli', 'run', name, '--ros-args',
                             '-r', f'__ns:={NS}', '-p', 'use_sim_time:=true', *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def fly_the_plant(nodes: dict[str, subprocess.Popen], *plant_args: str) -> dict:
    """Run test/foreign_plant.py against ``nodes``, stop them with SIGINT and check that each
    ended cleanly; returns the plant's JSON line."""
    try:
        plant = subprocess.run([sys.executable, str(HERE / 'foreign_plant.py'), NS, *plant_args],
                               capture_output=True, text=True, timeout=300)
        assert plant.returncode == 0, plant.stderr[-3000:]
        flown = json.loads(plant.stdout.strip().splitlines()[-1])
    finally:
        for process in nodes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        outputs = {name: p.communicate(timeout=60) for name, p in nodes.items()}
    for name, process in nodes.items():
        assert process.returncode == 0, (name, outputs[name][1][-2000:])
        assert 'Traceback' not in outputs[name][1], (name, outputs[name][1][-2000:])
    return flown


def test_an_independent_plant_flies_the_nodes_with_their_defaults(ros_domain, tmp_path):
    summary = tmp_path / 'summary.json'
    nodes = {'trajectory_generator': fmfc_run('trajectory_generator', '-p', 'trajectory:=hover'),
             'position_controller': fmfc_run('position_controller'),
             'attitude_controller': fmfc_run('attitude_controller'),
             'metrics_recorder': fmfc_run('metrics_recorder', '-p', f'summary_path:={summary}')}
    flown = fly_the_plant(nodes, '12', str(LOSE_AT_S))
    heights = flown['heights']            # (t_s, z_m, horizontal distance m), every 0.1 s
    assert flown['samples'] == 1201
    assert flown['lost'] == [round(LOSE_AT_S * 1e9)] and flown['resent'] >= 1
    assert heights[0][1] == pytest.approx(0.06)                      # resting on the floor
    assert max(z for _, z, _ in heights) > 0.5 * HOVER_HEIGHT_M       # it took off
    last_second = [(z, r) for t, z, r in heights if t >= 11.0]
    assert all(abs(z - HOVER_HEIGHT_M) < 0.1 and r < 0.1 for z, r in last_second), last_second
    recorded = json.loads(summary.read_text())
    assert recorded['samples'] > 1000 and recorded['final_reference_m'] == [0.0, 0.0, 1.0]


def test_an_independent_hexacopter_flies_the_nodes_told_its_airframe(ros_domain, tmp_path):
    """Six rotors: the plant's own Firefly model; the controllers are told the airframe
    (vehicle_name) and nothing else, and send one named entry per rotor."""
    vehicle = ('-p', 'vehicle_name:=firefly')
    nodes = {'trajectory_generator': fmfc_run('trajectory_generator', '-p', 'trajectory:=hover'),
             'position_controller': fmfc_run('position_controller', *vehicle),
             'attitude_controller': fmfc_run('attitude_controller', *vehicle),
             'metrics_recorder': fmfc_run('metrics_recorder', '-p',
                                          f'summary_path:={tmp_path / "summary.json"}')}
    flown = fly_the_plant(nodes, '12', '-1', 'hexa')
    heights = flown['heights']
    assert flown['samples'] == 1201 and flown['wrong_names'] == []
    assert heights[0][1] == pytest.approx(0.08)                      # resting on the floor
    last_second = [(z, r) for t, z, r in heights if t >= 11.0]
    assert all(abs(z - HOVER_HEIGHT_M) < 0.1 and r < 0.1 for z, r in last_second), last_second
