"""Time per call of each fmfc_ros.messages.cdr codec against the path it replaces, in one run.

For each encoder: the old path (wire.<x>_message + rclpy serialize_message), rclpy's
serialize_message of a message built beforehand (what rclpy alone costs), and cdr (the
per-publisher encoder object, and the module function where they differ). For each
decoder: deserialize_message + the wire conversion, against cdr, on rclpy's bytes.
Ratios are old / cdr: how many times faster cdr is. Times are the best of --repeats
passes of about --seconds each, the paths of a codec taking turns (these are shared
machines: compare the ratios of one run, never absolute times across runs).

    python benchmarks/bench_cdr.py [--repeats N] [--seconds S]
"""
from __future__ import annotations

import argparse
import sys
import timeit
from dataclasses import replace
from pathlib import Path
from typing import Callable, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from fmfc_ros.messages import cdr

from fmfc_ros.messages import wire  # noqa: E402
from fmfc_ros.control.failsafe import FAILSAFE_INTERNALS  # noqa: E402
from fmfc_ros.model.samples import (AttitudeThrustCommand, MotorSpeedCommand,  # noqa: E402
                              OdometrySample, ReferenceSample)

CHILD = 'hummingbird/base_link'
# As many names as a FiPD position controller publishes (19 internals, 3 failsafe's).
STATE_NAMES = tuple(f'{g}_{a}' for g in ('kp', 'kd', 'f_hat', 'e', 'de', 'u') for a in 'xyz') + (
    'yaw_error',) + FAILSAFE_INTERNALS


def per_call(paths: dict[str, Callable[[], object]], repeats: int,
             seconds: float) -> dict[str, float]:
    """Best seconds per call of each path; the paths take turns, pass by pass, so that a
    change in the machine's load falls on all of them."""
    timers = {}
    for label, fn in paths.items():
        timer = timeit.Timer(fn)
        number, elapsed = timer.autorange()
        timers[label] = (timer, max(1, int(number * seconds / max(elapsed, 1e-9))))
    best = dict.fromkeys(paths, float('inf'))
    for _ in range(repeats):
        for label, (timer, number) in timers.items():
            best[label] = min(best[label], timer.timeit(number) / number)
    return best


def cases():
    """(name, {label: callable}); the first label is the path replaced, 'cdr' the new."""
    odom = OdometrySample(1_234_567_890_123, (1.5, -2.25, 3.0), (0.9, 0.1, -0.2, 0.3),
                          (0.5, 0.25, -0.125), (0.01, -0.02, 0.03))
    attitude = AttitudeThrustCommand(1_234_567_890_123, 0.05, -0.04, 0.3, 14.7)
    motor = MotorSpeedCommand(1_234_567_890_123, (612.5, 640.0, 611.0, 639.5))
    state_values = {n: 0.1 * i for i, n in enumerate(STATE_NAMES)}
    ref = ReferenceSample(1_234_567_890_123, (1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0),
                          (0.5, 0.0, 0.0), (0.0, 0.0, 0.1), (0.0, 0.2, 0.0), (0.0, 0.0, 0.0))
    refs = [replace(ref, stamp_ns=ref.stamp_ns + k * 10_000_000) for k in range(20)]
    air = (3.0, -1.5, 0.25)
    stamp = 1_234_567_890_123

    odometry_encoder = cdr.OdometryEncoder(CHILD)
    state_encoder = cdr.StateEncoder(STATE_NAMES)
    trajectory_encoder = cdr.TrajectoryEncoder()
    messages = {
        'odometry': wire.odometry_message(odom, CHILD),
        'attitude': wire.attitude_thrust_message(attitude),
        'motor': wire.motor_speed_message(motor),
        'state': wire.state_message(stamp, STATE_NAMES, state_values),
        'trajectory_1': wire.trajectory_message([ref]),
        'trajectory_20': wire.trajectory_message(refs),
        'wind': wire.wind_message(stamp, air),
        'clock': wire.clock_message(stamp),
    }
    data = {k: serialize_message(m) for k, m in messages.items()}

    def ser(key):
        msg = messages[key]
        return lambda: serialize_message(msg)

    yield 'encode odometry', {
        'wire+rclpy': lambda: serialize_message(wire.odometry_message(odom, CHILD)),
        'rclpy (ready msg)': ser('odometry'),
        'cdr': lambda: odometry_encoder.encode(odom),
        'cdr function': lambda: cdr.encode_odometry(odom, CHILD)}
    yield 'encode attitude_thrust', {
        'wire+rclpy': lambda: serialize_message(wire.attitude_thrust_message(attitude)),
        'rclpy (ready msg)': ser('attitude'),
        'cdr': lambda: cdr.encode_attitude_thrust(attitude)}
    yield 'encode motor_speed', {
        'wire+rclpy': lambda: serialize_message(wire.motor_speed_message(motor)),
        'rclpy (ready msg)': ser('motor'),
        'cdr': lambda: cdr.encode_motor_speed(motor)}
    yield f'encode state ({len(STATE_NAMES)} names)', {
        'wire+rclpy': lambda: serialize_message(wire.state_message(stamp, STATE_NAMES,
                                                                   state_values)),
        'rclpy (ready msg)': ser('state'),
        'cdr': lambda: state_encoder.encode(stamp, state_values),
        'cdr function': lambda: cdr.encode_state(stamp, STATE_NAMES, state_values)}
    yield 'encode trajectory (1 point)', {
        'wire+rclpy': lambda: serialize_message(wire.trajectory_message([ref])),
        'rclpy (ready msg)': ser('trajectory_1'),
        'cdr': lambda: trajectory_encoder.encode([ref]),
        'cdr function': lambda: cdr.encode_trajectory([ref])}
    yield 'encode trajectory (20 points)', {
        'wire+rclpy': lambda: serialize_message(wire.trajectory_message(refs)),
        'rclpy (ready msg)': ser('trajectory_20'),
        'cdr': lambda: trajectory_encoder.encode(refs)}
    yield 'encode wind', {
        'wire+rclpy': lambda: serialize_message(wire.wind_message(stamp, air)),
        'rclpy (ready msg)': ser('wind'),
        'cdr': lambda: cdr.encode_wind(stamp, air)}
    yield 'encode clock', {
        'wire+rclpy': lambda: serialize_message(wire.clock_message(stamp)),
        'rclpy (ready msg)': ser('clock'),
        'cdr': lambda: cdr.encode_clock(stamp)}

    odom_bytes, att_bytes, motor_bytes = data['odometry'], data['attitude'], data['motor']
    clock_bytes = data['clock']
    yield 'decode odometry', {
        'rclpy+wire': lambda: wire.odometry_sample(deserialize_message(odom_bytes, Odometry)),
        'cdr': lambda: cdr.decode_odometry(odom_bytes)}
    yield 'decode attitude_thrust', {
        'rclpy+wire': lambda: wire.attitude_thrust_command(deserialize_message(att_bytes,
                                                                               JointState)),
        'cdr': lambda: cdr.decode_attitude_thrust(att_bytes)}
    yield 'decode motor_speed', {
        'rclpy+wire': lambda: wire.motor_speed_command(deserialize_message(motor_bytes,
                                                                           JointState)),
        'cdr': lambda: cdr.decode_motor_speed(motor_bytes)}
    yield 'decode clock', {
        'rclpy+wire': lambda: wire.from_time(deserialize_message(clock_bytes, Clock).clock),
        'cdr': lambda: cdr.decode_clock(clock_bytes)}


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--seconds', type=float, default=0.05,
                        help='approximate length of one pass (default 0.05 s)')
    args = parser.parse_args(argv)
    figures = {}
    print(f'time per call, best of {args.repeats}; ratio = that path / cdr')
    print(f'  {"":30s} {"path":18s} {"us/call":>8s} {"ratio":>7s}')
    for name, paths in cases():
        times = per_call(paths, args.repeats, args.seconds)
        new = times['cdr']
        for i, (label, seconds) in enumerate(times.items()):
            figures[f'{name}: {label} us'] = seconds * 1e6
            ratio = '' if label == 'cdr' else f'{seconds / new:6.1f}x'
            print(f'  {name if i == 0 else "":30s} {label:18s} {seconds * 1e6:8.2f} {ratio:>7s}')
    return figures


if __name__ == '__main__':
    main()
