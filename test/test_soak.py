"""The soak benchmark's short variant (the 10-minute run is `python benchmarks/soak.py`)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.dds
@pytest.mark.timeout(900)     # 45 s of real time plus start-up and checks
def test_short_soak_records_everything_in_a_valid_bag_within_the_memory_bound(ros_domain, tmp_path):
    out = tmp_path / 'soak'
    # 45 s: take-off, hover and the first 2 m lap (from 20 s), with the full soak's wind
    # and noise; the 10-minute run is the benchmark.
    proc = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'soak.py'), '--duration', '45',
                           '--warm-up-s', '12', '--sample-s', '1', '--out', str(out)],
                          capture_output=True, text=True, timeout=900)
    result = json.loads((out / 'soak.json').read_text())
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    assert all(result['checks'].values()), result['checks']
    assert set(result['rss_growth_mb']) == {'sim_node', 'trajectory_generator', 'position_controller',
                                            'attitude_controller', 'metrics_recorder'}
    assert result['report']['dropped'] == {} and result['report']['sim_s'] == pytest.approx(45.0)
    assert result['bag_counts']['/hummingbird/odometry_sensor1/odometry'] == 4500
