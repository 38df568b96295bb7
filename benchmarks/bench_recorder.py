"""Recorder and replay throughput, in one run.

1. The bag writer alone: messages/s for the graph's messages (an Odometry's CDR bytes).
2. The recorder in the graph: the 50 s lockstep square with and without the bag, the
   loop speed of both (their ratio is what recording costs), the recorder's share of
   the graph's CPU time, and whether every message was recorded.
3. Replay: ``fmfc bag play --rate 1000`` of that bag with no subscriber, messages/s.
4. Real time at 1 kHz odometry (``sim_node.odometry_rate_multiplier=10``, 5 s hover, every
   node at normal priority): published, received, recorded and dropped per odometry
   topic. This was a test once; whether it keeps up depends on the machine's speed and
   load, so it is measured here (the tests check that drops are counted, not that there
   are none).

    python benchmarks/bench_recorder.py
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from graph_runs import launch  # noqa: E402



def writer_throughput(messages: int = 100_000) -> float:
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from fmfc_ros.bag.writer import BagWriter, TopicInfo
    data = serialize_message(Odometry())
    with tempfile.TemporaryDirectory() as tmp:
        writer = BagWriter(Path(tmp) / 'bag')
        channel = writer.add_topic(TopicInfo('/odometry', 'nav_msgs/msg/Odometry'))
        start = time.perf_counter()
        for i in range(messages):
            writer.write(channel, i * 10_000_000, data)
        writer.close()
        return messages / (time.perf_counter() - start)


def graph_cpu_share(*args: str) -> tuple[dict, dict, dict[str, float]]:
    """One `fmfc launch` (graph_runs.launch): the recorder's summary, the simulator's
    statistics and each node's CPU seconds during the flight (sampled from /proc)."""
    report, stats = launch(*args, cpu=True)
    summary = json.loads((Path(report['out']) / 'summary.json').read_text())
    summary['bag'] = report.get('bag')
    cpu = {n: v for n, v in report['cpu'].get('flight_s', {}).items() if n != 'fmfc'}
    return summary, stats, cpu


def main(argv: Sequence[str] | None = None) -> dict:
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    from fmfc_ros.runtime.domains import process_domain_id
    os.environ.setdefault('ROS_DOMAIN_ID', str(process_domain_id()))
    figures = {'writer_messages_per_s': writer_throughput()}
    print(f'bag writer alone: {figures["writer_messages_per_s"]:,.0f} Odometry messages/s (zstd chunks)')

    with_bag, stats_bag, cpu = graph_cpu_share('--trajectory', 'square')
    without, stats_plain, _ = graph_cpu_share('--trajectory', 'square', '--no-bag')
    recorded = sum(v['recorded'] for v in with_bag['topics'].values())
    received = sum(v['received'] for v in with_bag['topics'].values())
    loop_bag = 10.0 / stats_bag['lockstep']['step_ms_mean']
    loop_plain = 10.0 / stats_plain['lockstep']['step_ms_mean']
    share = cpu.get('metrics_recorder', 0.0) / sum(cpu.values())
    rate = recorded / (50.0 / loop_bag)
    figures.update(recorded=recorded, received=received, loop_with_bag=loop_bag,
                   loop_without_bag=loop_plain, recorder_cpu_share=share,
                   recorder_messages_per_s=rate, cpu_s=cpu)
    print(f'recorder in the graph: {recorded} of {received} messages recorded '
          f'({received - recorded} dropped), {rate:,.0f} messages/s while the loop ran at '
          f'{loop_bag:.2f}x real time ({loop_plain:.2f}x without the bag: ratio '
          f'{loop_bag / loop_plain:.2f}); the recorder used {share:.0%} of the graph\'s CPU time')

    bag = Path(with_bag['bag'])
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, '-m', 'fmfc_ros.cli', 'bag', 'play', str(bag),
                           '--rate', '1000'], capture_output=True, text=True, timeout=600)
    replay_s = time.perf_counter() - start
    figures['replay_messages_per_s'] = recorded / replay_s
    print(f'replay (--rate 1000, no subscriber): {recorded} messages in {replay_s:.2f} s = '
          f'{figures["replay_messages_per_s"]:,.0f} messages/s ({proc.stdout.strip()})')

    fast, fast_stats, _ = graph_cpu_share('--mode', 'realtime', '--rt-priority', '0',
                                          '--trajectory', 'hover', '--duration', '5',
                                          '--set', 'sim_node.odometry_rate_multiplier=10')
    for topic in ('/hummingbird/odometry_sensor1/odometry', '/hummingbird/ground_truth/odometry'):
        counts = fast['topics'][topic]
        figures[f'realtime_1khz {topic}'] = {'published': fast_stats['published'][topic], **counts}
        print(f'real time, 1 kHz odometry, normal priority: {topic} published '
              f'{fast_stats["published"][topic]}, received {counts["received"]}, recorded '
              f'{counts["recorded"]}')
    from fmfc_ros.runtime.graph_run import dropped_messages
    figures['realtime_1khz_dropped'] = dropped_messages(fast, fast_stats)
    print(f'  drops reported by the recorder: {figures["realtime_1khz_dropped"] or "none"}')
    return figures


if __name__ == '__main__':
    main()
