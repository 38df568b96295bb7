"""Offline analysis of a run's bag: metrics recomputed with the recorder's own code, and
the time series the figures need.

The topic names, the control period and the reference-stream setting come from the
recorder's parameters stored in the bag (MCAP metadata), so a bag made with another
namespace or other topic names is read the same way; a bag without them falls back to
RotorS's topic names under any namespace.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fmfc_ros.bag.reader import BagReader
from fmfc_ros.bag.writer import BagError
from fmfc_ros.model.metrics import MetricsResult, StampedMetrics
from fmfc_ros.model.reference_queue import ReferenceQueue
from fmfc_ros.model.rotation import euler_zyx
from fmfc_ros.model.samples import NS_PER_S, seconds
from fmfc_ros.messages.types import decoded

DEFAULT_TOPICS = {'ground_truth': 'ground_truth/odometry', 'trajectory': 'command/trajectory',
                  'pose': 'command/pose', 'attitude_thrust': 'command/attitude_thrust',
                  'controller_state': 'position_controller/state',
                  'motor_speed': 'command/motor_speed', 'wind_speed': 'wind_speed'}
REQUIRED = ('ground_truth', 'trajectory', 'attitude_thrust')


@dataclass(frozen=True)
class BagLayout:
    topics: dict[str, str]          # key -> full topic name present in the bag
    period_s: float
    reference_stream: bool
    run: dict[str, Any]


def recorder_parameters(reader: BagReader) -> dict[str, Any]:
    config = reader.run_configuration()
    for name, values in config.items():
        if name.startswith('parameters') and name.endswith('/metrics_recorder'):
            return values
    return {}


def fleet_vehicles(reader: BagReader) -> tuple[str, ...]:
    """A fleet's bag: its vehicles' names (the recorder's ``fleet.vehicles``); () for one
    vehicle."""
    return tuple(recorder_parameters(reader).get('fleet.vehicles', ()) or ())


def layout(reader: BagReader, vehicle: str = '') -> BagLayout:
    """Where the metrics' inputs are in the bag: the one vehicle's, or a fleet's
    ``vehicle``'s (its topics under ``/<vehicle>/``)."""
    present = reader.topics()
    params = recorder_parameters(reader)
    run = reader.run_configuration().get('run', {})
    vehicles = fleet_vehicles(reader)
    if vehicles and vehicle not in vehicles:
        raise BagError(f'{reader.path} holds a fleet: name one of its vehicles '
                       f'({", ".join(vehicles)})' + (f', not {vehicle!r}' if vehicle else ''))
    if not vehicles and vehicle:
        raise BagError(f'{reader.path} holds one vehicle, not a fleet: no vehicle {vehicle!r}')
    namespace = ''
    for name in reader.run_configuration():
        if name.startswith('parameters') and name.endswith('/metrics_recorder'):
            namespace = name.removeprefix('parameters').rsplit('/', 1)[0]
    if vehicle:
        namespace = f'/{vehicle}'
        run = {**{k: v for k, v in run.items() if k != 'fleet'},
               **run.get('fleet', {}).get(vehicle, {}), 'vehicle_namespace': vehicle}
    topics = {}
    for key, default in DEFAULT_TOPICS.items():
        relative = params.get(f'topics.{key}', default)
        candidates = [f'{namespace}/{relative}'] if namespace else []
        if not vehicle:
            candidates += [t for t in present if t.endswith('/' + relative) or t == relative]
        found = next((c for c in candidates if c in present), None)
        if found is not None:
            topics[key] = found
    missing = [k for k in REQUIRED if k not in topics]
    if missing:
        raise BagError(f'{reader.path} lacks the topics the metrics need: '
                       f'{", ".join(DEFAULT_TOPICS[k] for k in missing)} '
                       f'(it has: {", ".join(sorted(present)) or "no topics"})')
    rate = params.get('loop.control_rate_hz', 100.0)
    return BagLayout(topics, 1.0 / rate, bool(params.get('reference_stream', True)), run)


def offline_metrics(reader: BagReader, vehicle: str = '') -> tuple[MetricsResult, dict[str, Any]]:
    """ISE, ISCI, RMS and max errors from the bag, exactly as the online recorder made them
    (a fleet's: of ``vehicle``)."""
    from fmfc_ros.messages.wire import attitude_thrust_command, from_time, pose_reference, reference_samples
    lay = layout(reader, vehicle)
    stamped = StampedMetrics(lay.period_s, lay.reference_stream)
    by_topic = {v: k for k, v in lay.topics.items()}
    wanted = {lay.topics[k] for k in ('ground_truth', 'trajectory', 'pose', 'attitude_thrust')
              if k in lay.topics}
    for topic, log_time, msg in decoded(reader, wanted):
        key = by_topic[topic]
        if key == 'ground_truth':
            p = msg.pose.pose.position
            stamped.ground_truth(from_time(msg.header.stamp), (p.x, p.y, p.z))
        elif key == 'trajectory':
            try:
                stamped.references(reference_samples(msg, log_time))
            except ValueError:
                continue
        elif key == 'pose':
            stamped.references([pose_reference(msg, log_time)])
        else:
            try:
                command = attitude_thrust_command(msg)
            except ValueError:
                continue
            stamped.thrust(command.stamp_ns, command.thrust_n)
    return stamped.metrics.result(), {**lay.run, 'summary': stamped.summary()}


def time_series(reader: BagReader) -> dict[str, np.ndarray]:
    """The engine's column names, one row per ground-truth stamp that has a command."""
    from fmfc_ros.messages.wire import attitude_thrust_command, from_time, pose_reference, reference_samples
    lay = layout(reader)
    queue = ReferenceQueue()
    truth: dict[int, list[float]] = {}
    rows: dict[int, dict[str, float]] = {}
    state_names: list[str] = []
    by_topic = {v: k for k, v in lay.topics.items()}
    for topic, log_time, msg in decoded(reader, set(lay.topics.values())):
        key = by_topic[topic]
        if key == 'ground_truth':
            stamp = from_time(msg.header.stamp)
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            roll, pitch, yaw = euler_zyx(q.w, q.x, q.y, q.z)
            ref = queue.at(stamp)
            row = rows.setdefault(stamp, {})
            row.update({'x_m': p.x, 'y_m': p.y, 'z_m': p.z, 'roll_rad': roll,
                        'pitch_rad': pitch, 'yaw_rad': yaw})
            truth[stamp] = [p.x, p.y, p.z]
            if ref is not None:
                row.update(dict(zip(('x_ref_m', 'y_ref_m', 'z_ref_m'), ref.position_m)))
        elif key in ('trajectory', 'pose'):
            try:
                samples = (reference_samples(msg, log_time) if key == 'trajectory'
                           else [pose_reference(msg, log_time)])
            except ValueError:
                continue
            queue.push(samples)
        elif key == 'attitude_thrust':
            try:
                c = attitude_thrust_command(msg)
            except ValueError:
                continue
            rows.setdefault(c.stamp_ns, {}).update({
                'roll_des_rad': c.roll_rad, 'pitch_des_rad': c.pitch_rad,
                'yaw_des_rad': c.yaw_rad, 'thrust_n': c.thrust_n})
        elif key == 'controller_state':
            stamp = from_time(msg.header.stamp)
            if not state_names:
                state_names = list(msg.name)
            rows.setdefault(stamp, {}).update(dict(zip(msg.name, msg.position)))
        elif key == 'motor_speed':
            rows.setdefault(from_time(msg.header.stamp), {}).update(
                {f'{n}_rad_s': v for n, v in zip(msg.name, msg.velocity)})
        elif key == 'wind_speed':
            rows.setdefault(from_time(msg.header.stamp), {}).update(
                {'wind_x_m_s': msg.vector.x, 'wind_y_m_s': msg.vector.y,
                 'wind_z_m_s': msg.vector.z})
    stamps = sorted(s for s, r in rows.items() if 'x_m' in r and 'thrust_n' in r and 'x_ref_m' in r)
    if not stamps:
        raise BagError(f'{reader.path} has no stamp with ground truth, reference and command')
    columns = sorted({k for s in stamps for k in rows[s]})
    series = {'t_s': np.array([seconds(s) for s in stamps])}
    for name in columns:
        series[name] = np.array([rows[s].get(name, np.nan) for s in stamps])
    return series


def duration_s(reader: BagReader) -> float:
    return (reader.end_ns - reader.start_ns) / NS_PER_S if reader.message_count else 0.0
