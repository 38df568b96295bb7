"""Fly your own reference: `fmfc launch --trajectory external` runs the graph without the
trajectory generator; the client of docs/external_reference.md (examples/send_reference.py,
a separate process with ROS's default QoS) sends a set point, then waypoints."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from fmfc_ros.graph.run_spec import RunSpec, node_parameters
from graph_helpers import launch_command

pytestmark = pytest.mark.dds
REPO = Path(__file__).resolve().parent.parent
CLIENT = REPO / 'examples' / 'send_reference.py'


def truth_at(bag: Path, t_s: float) -> tuple[float, float, float]:
    """The recorded ground truth at sim time ``t_s`` (read with an independent reader)."""
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == '/hummingbird/ground_truth/odometry']
        for connection, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            if msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 >= t_s - 1e-9:
                p = msg.pose.pose.position
                return (p.x, p.y, p.z)
    raise AssertionError(f'no ground truth at {t_s} s')


def first_taken_s(bag: Path, topic: str) -> float:
    """The sim time the recorder took the first message of ``topic`` at (its log time)."""
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        for _, log_time_ns, _ in reader.messages(connections=connections):
            return log_time_ns * 1e-9
    raise AssertionError(f'nothing on {topic} in the bag')


#: The client's waypoints run from when they are taken (zero stamp: "now"), 4 s apart; the
#: vehicle is within 5 cm of the last one this long after it is due (measured, taken at
#: 8.0 s: 1.8 cm off 7.5 s after, still ringing 8.3 cm off 5.2 s after; a fresh-clone run
#: took them at 10.4 s and was 6.5 cm off at 27.9 s, then the fixed time of the check).
LAST_WAYPOINT_S, SETTLE_S = 12.0, 7.5


# Real time flies the set point only (10 s): real-time flight on this shared 2-core machine
# can be upset by load (docs/graph.md, "Time"); lockstep flies the whole client.
@pytest.mark.parametrize('mode, duration_s', [('lockstep', 36.0), ('realtime', 10.0)])
def test_the_documented_client_flies_the_vehicle_to_its_point_and_waypoints(ros_domain, tmp_path,
                                                                            mode, duration_s):
    out = tmp_path / 'run'
    # The flight starts once the recorder sees the client's set-point publisher and the
    # controller has received a set point (docs/external_reference.md): otherwise how much
    # sim time passed before the first set point depended on how fast the client started
    # (a -n 3 run had the vehicle still climbing at 7.9 s of lockstep) and, with the
    # recorder's wait alone, on how fast the client's writer matched the controller (beside
    # CPU hogs the first set point reached the controller at 4.7 s: z = 0.88 m at 7.9 s).
    wait_for = [*node_parameters(RunSpec())['metrics_recorder']['record_wait_for'], 'pose']
    launch = subprocess.Popen(launch_command(out, '--trajectory', 'external', '--mode', mode,
                                             '--duration', str(duration_s), '--set',
                                             f'metrics_recorder.record_wait_for={wait_for}',
                                             '--set', 'position_controller.wait_for_reference=true'),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        client = subprocess.run([sys.executable, str(CLIENT)], capture_output=True, text=True,
                                timeout=240)
        out_text, err = launch.communicate(timeout=300)
    finally:
        if launch.poll() is None:
            launch.kill()
    assert client.returncode == 0, client.stderr
    assert launch.returncode == 0, err[-3000:]
    report = json.loads(out_text.strip().splitlines()[-1])
    assert report['trajectory'] == 'external' and report['end_reason'] is None
    bag = Path(report['bag'])
    # Resting until the set point came, then holding it, then at the last waypoint.
    x, y, z = truth_at(bag, 7.9)
    assert abs(x) < 0.05 and abs(y) < 0.05 and abs(z - 1.0) < 0.05, (x, y, z)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['samples'] > 0
    if duration_s > 20.0:
        # When the waypoints are taken depends on how fast the client ran beside the
        # lockstep simulator (its clock read 8 s: a fresh-clone run's came at 10.4 s of sim
        # time), so the check is that long after they were taken, not at a fixed time.
        taken_s = first_taken_s(bag, '/hummingbird/command/trajectory')
        at_s = taken_s + LAST_WAYPOINT_S + SETTLE_S
        assert at_s < duration_s, f'the waypoints came too late to be flown: {taken_s:.2f} s'
        x, y, z = truth_at(bag, at_s)
        assert abs(x) < 0.05 and abs(y - 1.0) < 0.05 and abs(z - 1.0) < 0.05, (x, y, z)
        assert summary['final_reference_m'] == [0.0, 1.0, 1.0]   # ISE against what was in force


def test_the_documented_client_is_the_tested_one():
    """docs/external_reference.md shows examples/send_reference.py as it is."""
    text = (REPO / 'docs' / 'external_reference.md').read_text()
    block = re.search(r'```python\n(.*?)```', text, re.S).group(1)
    assert block == CLIENT.read_text()
    assert len(CLIENT.read_text().splitlines()) <= 32
