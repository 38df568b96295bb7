"""trajectory_generator: publishes the reference, one point per message, at the control rate.

Driven by /clock: at each tick t it publishes the points of every control instant up to
t + lookahead (each once), header stamp = the sim time the point is for, so that the
position controller has the reference before the odometry it goes with.
"""
from __future__ import annotations

from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.loop import CONTROL_RATE_SPEC, control_period_ns
from fmfc_ros.nodes.base import FmfcNode, run_node, spec_table
from fmfc_ros.spec import Spec
from fmfc_ros.trajectories import trajectory_from_params
from fmfc_ros.wire import from_time, trajectory_message

SPECS = spec_table((
    Spec('trajectory', 'str', 'trajectory to fly, from trajectories.names'),
    Spec('lookahead_periods', 'int', 'control periods published ahead of /clock', '',
         low=0, high=1000),
    CONTROL_RATE_SPEC,
))


class TrajectoryGeneratorNode(FmfcNode):
    executable = 'trajectory_generator'
    dynamic_parameters = frozenset({'trajectory'})

    def __init__(self) -> None:
        super().__init__('trajectory_generator', SPECS)
        params = self.parameter_values()
        self._where = f'node {self.get_fully_qualified_name()}'
        self.trajectory = trajectory_from_params(params['trajectory'], params, self._where)
        self.period_ns = control_period_ns(params, self._where)
        self.lookahead = params['lookahead_periods']
        self._next_tick = 0          # first control instant not yet published
        self.publisher = self.create_publisher(MultiDOFJointTrajectory, self.topic('trajectory'),
                                               self.output_qos())
        self.create_subscription(Clock, '/clock', self._on_clock, self.input_qos())
        self.announce_ready_when_inputs_seen(['/clock'])

    def _on_clock(self, msg: Clock) -> None:
        now = from_time(msg.clock)
        tick = now // self.period_ns
        if tick < self._next_tick - self.lookahead - 1:
            self._next_tick = tick   # time went back (a replay restarted): start over
        last = tick + self.lookahead
        while self._next_tick <= last:
            stamp = self._next_tick * self.period_ns
            self.publisher.publish(trajectory_message([self.trajectory.sample(stamp)]))
            self._next_tick += 1

    def validate_changes(self, changes):
        if 'trajectory' in changes:
            merged = {**self.parameter_values(), **changes}
            try:
                trajectory_from_params(changes['trajectory'], merged, self._where)
            except ValueError as exc:
                return str(exc)
        return None

    def apply_changes(self, changes):
        if 'trajectory' in changes:
            params = self.parameter_values()
            self.trajectory = trajectory_from_params(params['trajectory'], params, self._where)
            self.get_logger().info(f'now flying trajectory {params["trajectory"]!r}')


def main(args=None) -> int:
    return run_node(TrajectoryGeneratorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
