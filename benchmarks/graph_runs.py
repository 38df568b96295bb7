"""Shared by the graph benchmarks: one `fmfc launch` run in a subprocess on its own
localhost-only DDS domain, returning launch's JSON report and the simulator's timing
statistics (sim_stats.json)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from fmfc_ros.domains import process_domain_id  # noqa: E402


def launch(*args: str, env: dict[str, str] | None = None, timeout: float = 900.0) -> tuple[dict, dict]:
    out = Path(tempfile.mkdtemp(prefix='fmfc-bench-')) / 'run'
    environment = dict(os.environ, **(env or {}))
    environment['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    environment.setdefault('ROS_DOMAIN_ID', str(process_domain_id()))
    proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--out', str(out),
                           '--json', '--quiet', *args], capture_output=True, text=True,
                          timeout=timeout, env=environment)
    if proc.returncode != 0:
        raise RuntimeError(f'fmfc launch {" ".join(args)} failed:\n{proc.stderr[-2000:]}')
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    stats = json.loads((out / 'sim_stats.json').read_text())
    return report, stats
