"""The soak benchmark's suite variant (the 10-minute real-time run is `python benchmarks/soak.py`).

The suite soaks in lockstep: the simulator waits for every node, so whether the run
completes, records every message and keeps its memory does not depend on how fast this
(shared) machine is. Real time is the benchmark's: there a loop starved past its delay
margin flips, as it should (a CI run flipped at t = 10.07 s of a 45 s real-time soak).
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from fmfc_ros.graph.run_spec import RunSpec, node_parameters

ROOT = Path(__file__).resolve().parents[1]
#: Long enough that the memory window (wall time after the 4 s warm-up) is 5 s or more on
#: an idle machine: the lockstep graph flies 60 s in 8-9 s there (2026-12-24), which left
#: 4-5 s and failed; 120 s took 13 s of the test's wall time here, beside another test.
DURATION_S = 120.0


@pytest.mark.dds
@pytest.mark.timeout(900)     # 120 s of sim time (~13 s of wall time idle) plus start-up and checks
def test_short_soak_records_everything_in_a_valid_bag_within_the_memory_bound(ros_domain, tmp_path):
    out = tmp_path / 'soak'
    # 120 s: take-off, hover and five 2 m laps (from 20 s), with the full soak's wind and noise.
    proc = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'soak.py'), '--mode', 'lockstep',
                           '--duration', repr(DURATION_S), '--warm-up-s', '4', '--sample-s', '1',
                           '--min-memory-window-s', '5', '--out', str(out)],
                          capture_output=True, text=True, timeout=900)
    result = json.loads((out / 'soak.json').read_text())
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    assert all(result['checks'].values()), result['checks']
    nodes = {'sim_node', 'trajectory_generator', 'position_controller', 'attitude_controller',
             'metrics_recorder'}
    assert set(result['rss_growth_mb']) == nodes
    assert set(result['memory_window_s']) == nodes and min(result['memory_window_s'].values()) >= 5.0
    assert result['report']['dropped'] == {} and result['report']['sim_s'] == pytest.approx(DURATION_S)
    assert result['sim_stats']['end_reason'] is None
    sim = node_parameters(RunSpec())['sim_node']
    odometry_hz = sim['loop.control_rate_hz'] * sim['odometry_rate_multiplier']
    # Every instant's odometry, plus each one the simulator sent again while its command was
    # late (lockstep.resend_after_s: a loaded machine, here once 1.2 s late, 2 resends).
    resent = json.loads((out / 'sim_stats.json').read_text())['odometry_resent']
    assert result['bag_counts']['/hummingbird/odometry_sensor1/odometry'] == \
        round(DURATION_S * odometry_hz) + resent
