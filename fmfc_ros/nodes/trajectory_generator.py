"""trajectory_generator: publishes the reference, one point per message, at the control rate.

Driven by /clock: at each tick t it publishes the points of every control instant up to
t + lookahead (each once), header stamp = the sim time the point is for, so that the
position controller has the reference before the odometry it goes with. A subscriber that
matches later (a controller restarted mid-run) gets the whole window ahead of the clock
at once, as one multi-point trajectory.
"""
from __future__ import annotations

from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.model.control_period import control_period_ns
from fmfc_ros.runtime.node import FmfcNode, run_node
from fmfc_ros.model.trajectories import trajectory_from_params
from fmfc_ros.messages import cdr
from fmfc_ros.messages.wire import MessageError


class TrajectoryGeneratorNode(FmfcNode):
    executable = 'trajectory_generator'

    def __init__(self) -> None:
        super().__init__()
        params = self.parameter_values()
        self.trajectory = trajectory_from_params(params['trajectory'], params, self.where)
        # Sample once now: the first sample compiles (or loads) numba kernels, which took
        # a second on a fresh cache, and would hold back the first reference.
        cdr.encode_trajectory([self.trajectory.sample(0)])
        self.period_ns = control_period_ns(params, self.where)
        self.lookahead = params['lookahead_periods']
        self._next_tick = 0          # first control instant not yet published
        self._tick = 0               # the control instant of the last clock tick
        self.publisher = self.latched_publisher(MultiDOFJointTrajectory, 'trajectory',
                                                snapshot=self._window)
        self.create_subscription(Clock, '/clock', self._on_clock_cdr, self.clock_qos(), raw=True)
        self.start_handshake(['/clock'])

    def _on_clock_cdr(self, data: bytes) -> None:
        """A /clock tick (raw: decoded by fmfc_ros.messages.cdr; the references go out as CDR
        bytes from its encoder, the bytes publish(msg) would send)."""
        try:
            now = cdr.decode_clock(data)
        except MessageError as exc:
            self.rejections('clock-shape', f'/clock tick refused: {exc}')
            return
        tick = now // self.period_ns
        if tick < self._next_tick - self.lookahead - 1:
            self._next_tick = tick   # time went back (a replay restarted): start over
        self._tick = tick
        last = tick + self.lookahead
        while self._next_tick <= last:
            stamp = self._next_tick * self.period_ns
            self.publisher.publish(cdr.encode_trajectory([self.trajectory.sample(stamp)]))
            self._next_tick += 1

    def _window(self):
        """The points already published that are not past: the tick's and those ahead."""
        if self._next_tick <= self._tick:
            return None
        return cdr.encode_trajectory([self.trajectory.sample(k * self.period_ns)
                                   for k in range(self._tick, self._next_tick)])

    def validate_changes(self, changes):
        if 'trajectory' in changes:
            merged = {**self.parameter_values(), **changes}
            try:
                trajectory_from_params(changes['trajectory'], merged, self.where)
            except ValueError as exc:
                return str(exc)
        return None

    def apply_changes(self, changes):
        if 'trajectory' in changes:
            params = self.parameter_values()
            self.trajectory = trajectory_from_params(params['trajectory'], params, self.where)
            self.get_logger().info(f'now flying trajectory {params["trajectory"]!r}')


def main(args=None) -> int:
    return run_node(TrajectoryGeneratorNode, args)
