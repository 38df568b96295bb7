"""What the Foxglove bridge costs the lockstep loop: the paper's 50 s square (FiPD,
nominal) flown without the bridge, with the bridge and no viewer, and with the bridge and
a WebSocket viewer subscribed to every channel (the scene included), in one run.

Claim measured: the bridge never slows the loop much. The loop's speed is the
simulator's mean step time (``sim_stats.json``: 10 ms of sim time per step); the ratio
printed is each configuration's loop speed over the speed without the bridge. The
configurations take turns pass by pass (``--passes``), so a change in the machine's load
falls on all of them. No timing is asserted anywhere.

    python benchmarks/bench_foxglove.py [--passes 2]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Sequence

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))   # the protocol client the tests use

from foxglove_client import FoxgloveClient, free_port  # noqa: E402
from fmfc_ros.runtime.domains import process_domain_id  # noqa: E402

CONFIGS = ('no bridge', 'bridge, no viewer', 'bridge, viewer on every channel')


def _view_everything(url: str, proc: subprocess.Popen, counts: dict) -> None:
    """Subscribe to every channel as it is advertised and read until the run ends."""
    try:
        client = FoxgloveClient.connect(url, alive=lambda: proc.poll() is None)
    except OSError:
        return
    subscribed: set[int] = set()
    try:
        while proc.poll() is None:
            for cid, channel in list(client.channels.items()):
                if cid not in subscribed:
                    subscribed.add(cid)
                    sub = client._id()
                    client.send({'op': 'subscribe', 'subscriptions': [{'id': sub,
                                                                       'channelId': cid}]})
                    client.messages.setdefault(sub, [])
            client.pump(lambda: False, 0.5)
            for received in client.messages.values():
                counts['messages'] += len(received)
                counts['bytes'] += sum(len(r.payload) for r in received)
                received.clear()
            counts['channels'] = len(subscribed)
    except Exception:  # noqa: BLE001 - the server goes away when the run ends
        pass
    finally:
        try:
            client.close()
        except Exception:  # noqa: BLE001
            pass


def fly(config: str) -> dict:
    out = Path(tempfile.mkdtemp(prefix='fmfc-bench-foxglove-')) / 'run'
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(process_domain_id()))
    args = [sys.executable, '-m', 'fmfc_ros.cli', 'launch', '--out', str(out), '--json',
            '--quiet', '--no-bag', '--controller', 'fipd', '--trajectory', 'square']
    port = free_port()
    if config != 'no bridge':
        args += ['--foxglove', str(port)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    counts = {'messages': 0, 'bytes': 0, 'channels': 0}
    viewer = None
    if config == CONFIGS[2]:
        viewer = threading.Thread(target=_view_everything,
                                  args=(f'ws://127.0.0.1:{port}', proc, counts), daemon=True)
        viewer.start()
    stdout, stderr = proc.communicate(timeout=1800)
    if viewer is not None:
        viewer.join(30)
    if proc.returncode != 0:
        raise RuntimeError(f'fmfc launch ({config}) failed:\n{stderr[-2000:]}')
    report = json.loads(stdout.strip().splitlines()[-1])
    stats = json.loads((out / 'sim_stats.json').read_text())
    return {'loop_real_time_factor': 10.0 / stats['lockstep']['step_ms_mean'],
            'round_trip_ms_median': stats['lockstep']['round_trip_ms_median'],
            'ise': report['ise'], 'isci': report['isci'], **counts}


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--passes', type=int, default=2)
    args = parser.parse_args(argv)
    runs: dict[str, list[dict]] = {c: [] for c in CONFIGS}
    for _ in range(args.passes):
        for config in CONFIGS:
            runs[config].append(fly(config))
    base = statistics.median(r['loop_real_time_factor'] for r in runs[CONFIGS[0]])
    first = runs[CONFIGS[0]][0]
    same = all((r['ise'], r['isci']) == (first['ise'], first['isci'])
               for rs in runs.values() for r in rs)
    figures = {'identical_numbers': same}
    for config, results in runs.items():
        factor = statistics.median(r['loop_real_time_factor'] for r in results)
        rt = statistics.median(r['round_trip_ms_median'] for r in results)
        figures[config] = {'loop_real_time_factor': factor, 'ratio': factor / base,
                           'round_trip_ms_median': rt, 'runs': results}
        served = ''
        if config == CONFIGS[2]:
            last = results[-1]
            served = (f'; viewer got {last["messages"]:,} messages ({last["bytes"] / 1e6:.1f} MB) '
                      f'on {last["channels"]} channels')
        print(f'{config:32s}: loop {factor:.2f}x real time (median of {len(results)}), '
              f'{factor / base:.2f} of the loop without the bridge; round trip {rt:.2f} ms '
              f'median{served}')
    print(f'ISE and ISCI identical in every run: {same}')
    return figures


if __name__ == '__main__':
    main()
