"""trajectory_generator: publishes the reference, one point per message, at the control rate.

Driven by /clock: at each tick it publishes what ``fmfc_ros.loops.reference.ReferenceLoop``
gives (the points of every control instant up to the lookahead, each once), header stamp =
the sim time the point is for, so that the position controller has the reference before
the odometry it goes with. A subscriber that matches later (a controller restarted
mid-run) gets the whole window ahead of the clock at once, as one multi-point trajectory.
"""
from __future__ import annotations

from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fmfc_ros.loops.reference import ReferenceLoop
from fmfc_ros.messages import cdr
from fmfc_ros.messages.wire import MessageError
from fmfc_ros.params.files import ParameterError
from fmfc_ros.runtime.node import FmfcNode
from fmfc_ros.runtime.process import run_node


class TrajectoryGeneratorNode(FmfcNode):
    executable = 'trajectory_generator'

    def __init__(self) -> None:
        super().__init__()
        self.loop = ReferenceLoop(self.parameter_values(), self.where)
        # Sample once now: the first sample compiles (or loads) numba kernels, which took
        # a second on a fresh cache, and would hold back the first reference.
        cdr.encode_trajectory([self.loop.trajectory.sample(0)])
        self.publisher = self.latched_publisher(MultiDOFJointTrajectory, 'trajectory',
                                                snapshot=self._window)
        self.create_subscription(Clock, '/clock', self._on_clock_cdr, self.clock_qos(), raw=True)
        self.own_the_clock()
        self.start_handshake(['/clock'])

    def _on_clock_cdr(self, data: bytes) -> None:
        """A /clock tick (raw: decoded by fmfc_ros.messages.cdr; the references go out as
        CDR bytes from its encoder, the bytes publish(msg) would send)."""
        try:
            now = cdr.decode_clock(data)
        except MessageError as exc:
            self.rejections('clock-shape', f'/clock tick refused: {exc}')
            return
        self.take_sim_time(now)
        for sample in self.loop.tick(now):
            self.publisher.publish(cdr.encode_trajectory([sample]))

    def _window(self):
        window = self.loop.window()
        return cdr.encode_trajectory(window) if window else None

    def validate_changes(self, changes):
        try:
            ReferenceLoop({**self.parameter_values(), **changes}, self.where)
        except (ParameterError, ValueError) as exc:
            return str(exc)
        return None

    def apply_changes(self, changes):
        if 'trajectory' in changes:
            self.loop.reconfigure(self.parameter_values())
            self.get_logger().info(f'now flying trajectory {self.loop.trajectory.name!r}')


def main(args=None) -> int:
    return run_node(TrajectoryGeneratorNode, args)
