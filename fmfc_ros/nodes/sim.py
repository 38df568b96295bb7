"""sim_node: the plant as a ROS 2 node, and the owner of the clock.

Publishes /clock, ``odometry_sensor1/odometry`` (with the sensor's noise),
``ground_truth/odometry`` (both nav_msgs/Odometry, pose in ``world``, twist in the body
frame, as RotorS) and ``wind_speed`` (the air velocity, world frame); subscribes
``command/motor_speed`` (JointState rotor_0..rotor_{N-1}, one per rotor of the vehicle, ``velocity`` in rad/s). The plant,
its sensor, when commands take effect and the safety limits are
``fmfc_ros.loops.plant.PlantLoop`` (the engine flies the same); this node adds time: its
mode and duration are ``sim_node.stepping``'s settings, the lockstep protocol is
``fmfc_ros.runtime.lockstep``'s coordinator.

Modes (``mode``):

- ``lockstep``: before t = 0 it waits until every node in ``lockstep.participants`` has
  announced itself on ``lockstep/ready``; then, each control period, it publishes the
  state at t_k and advances only when the motor command stamped t_k has arrived, so a run
  is deterministic and as fast as DDS allows. While that command is late it sends the
  instant's odometry again every ``lockstep.resend_after_s`` (a best-effort odometry link
  may have lost it; a controller that answered it already sends its command again, as
  that may be what was lost). A command missing
  for ``lockstep.command_timeout_s`` of wall time stops the run with an error naming the
  nodes that have left the graph (or, with ``lockstep.on_timeout: hold``, keeps the last
  command and warns). It also keeps the recorder within ``lockstep.recorder_window_s``.
- ``realtime``: after the same start handshake, paced by the wall clock (times
  ``real_time_factor``); each motor command takes effect when it arrives (at the physics
  rate's resolution) and is held until the next, as a motor controller does; a simulator
  more than one odometry period late gives up the lost time (sim_node/pacing.py).

Motor commands of the wrong shape, non-finite or outside 0..max_rotor_speed are refused.
After every control period the true state is checked against ``safety.*``: outside the
geofence or past the tilt limit the run ends at once, with the reason in the log and in
``end_reason`` of the statistics (``stats_path``), which ``fmfc launch`` reports.
SIGINT or SIGTERM end the run where it stands; the statistics say so (``stopped_by``).
"""
from __future__ import annotations

import json
import math
import time

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from fmfc_ros.loops.plant import PlantLoop
from fmfc_ros.messages import cdr
from fmfc_ros.messages.wire import MessageError
from fmfc_ros.model.samples import MotorSpeedCommand, seconds
from fmfc_ros.runtime import stop
from fmfc_ros.runtime.executor import Spinner, running
from fmfc_ros.runtime.lockstep import LockstepCoordinator
from fmfc_ros.runtime.node import FmfcNode
from fmfc_ros.runtime.process import run_node
from sim_node.config import SimConfig
from sim_node.pacing import WallClockPacer
from sim_node.stepping import LockstepSettings, RunSettings
from sim_node.timing import PeriodJitter, StepTimes


class SimNode(FmfcNode):
    executable = 'sim_node'

    def __init__(self) -> None:
        super().__init__()
        params = self.parameter_values()
        self.config = SimConfig.from_params(params, self.where)
        self.config.warm_up()
        self.settings = RunSettings.from_params(params, self.where)
        self.lockstep_settings = LockstepSettings.from_params(params, self.where)
        self.loop = PlantLoop(self.config)
        self.period_ns = self.config.control_period_ns
        self.steps = self.settings.steps(self.period_ns)
        self._max_speed = self.config.plant_vehicle().max_rotor_speed_rad_s
        self._rotor_count = self.config.plant_vehicle().rotor_count
        name = self.get_name()
        # The odometry topics carry odometry_rate_multiplier messages per control period:
        # their histories scale with it, so they cover the same time as the others (the
        # recorder's lockstep window is in time).
        fast = self.period_ns // self.config.odometry_period_ns
        self.clock_publisher = self.latched_publisher(Clock, '/clock')
        self.odometry_publisher = self.latched_publisher(Odometry, 'odometry', fast)
        self.truth_publisher = self.latched_publisher(Odometry, 'ground_truth', fast)
        self.wind_publisher = self.latched_publisher(Vector3Stamped, 'wind_speed')
        self._outputs = (self.clock_publisher, self.odometry_publisher, self.truth_publisher,
                         self.wind_publisher)
        # Outputs as CDR bytes (fmfc_ros.messages.cdr: the bytes publish(msg) sends, without
        # building the message), inputs decoded from raw bytes.
        self._odometry_encoder = cdr.OdometryEncoder(
            f'{self.get_namespace().strip("/") or name}/odometry_sensor1')
        self._truth_encoder = cdr.OdometryEncoder(
            f'{self.get_namespace().strip("/") or name}/base_link')
        self.command: MotorSpeedCommand | None = None
        self.create_subscription(JointState, self.topic('motor_speed'), self._on_motor_speed_cdr,
                                 self.input_qos(), raw=True)
        self.stats = {'steps': 0, 'commands_refused': 0, 'command_timeouts': 0, 'overruns': 0,
                      'odometry_resent': 0, 'end_reason': None, 'stopped_by': None}
        self.spinner = Spinner(self)
        self.lockstep = LockstepCoordinator(self, self.lockstep_settings, self.spinner, self.stats)
        self.round_trips = StepTimes()
        self.realtime = PeriodJitter(round(self.period_ns / self.settings.real_time_factor))
        self._pacer: WallClockPacer | None = None   # real-time mode only
        self._hold_until_ns = 0
        duration = self.settings.duration_s
        self.get_logger().info(
            f'scenario {self.config.scenario.name!r}, mode {self.settings.mode}, '
            f'{"until stopped" if self.steps is None else f"{duration:g} s"}')

    @property
    def published(self) -> dict[str, int]:
        return {p.topic_name: p.count for p in self._outputs}

    # -- inputs --------------------------------------------------------------------------
    def _on_motor_speed_cdr(self, data: bytes) -> None:
        try:
            command = cdr.decode_motor_speed(data, self._rotor_count)
        except MessageError as exc:
            return self._refuse(f'motor command on {self.topic("motor_speed")} refused: {exc} '
                                f'(vehicle {self.config.vehicle_name!r} has {self._rotor_count} '
                                'rotors: one entry per rotor)')
        if command == self.command:
            return   # a latched repeat of the command in force
        speeds = command.rotor_speed_rad_s
        if not all(math.isfinite(s) and 0.0 <= s <= self._max_speed for s in speeds):
            return self._refuse(f'motor command refused: speeds {list(speeds)} are not all in '
                                f'[0, {self._max_speed:g}] rad/s')
        if self.command is not None and command.stamp_ns <= self.command.stamp_ns:
            return self._refuse(f'motor command refused: stamp {command.stamp_ns} ns is not after '
                                f'{self.command.stamp_ns} ns')
        if command.stamp_ns > self.loop.stamp_ns:
            return self._refuse(f'motor command refused: stamp {command.stamp_ns} ns is in the '
                                f'future (sim time {self.loop.stamp_ns} ns)')
        if self._pacer is not None:
            # Real time: the plant flies the held command up to now; this one applies
            # from here (never past the next instant still to be published).
            self.loop.advance_to(min(self._pacer.sim_now_ns(time.monotonic()), self._hold_until_ns))
            self.realtime.command_applied(self.loop.stamp_ns - command.stamp_ns)
        self.command = command
        self.loop.command(speeds)
        self.realtime.command_arrived(time.perf_counter_ns())

    def _refuse(self, message: str) -> None:
        self.stats['commands_refused'] += 1
        self.rejections('motor', message)

    # -- outputs -------------------------------------------------------------------------
    # The controllers' step is the loop's critical path: each instant's odometry goes out
    # alone, the ground truth and wind follow once the motor command is in. In lockstep
    # the clock ticks as soon as the plant reaches the next instant (the trajectory
    # generator then has a whole step to publish the reference ahead); in real time it
    # follows the motor command too, so that the nodes woken by /clock do not compete with
    # the controllers for the CPU (the trajectory generator publishes
    # ``lookahead_periods`` ahead).
    def _publish_clock(self, stamp_ns: int | None = None) -> None:
        self.clock_publisher.publish(cdr.encode_clock(self.loop.stamp_ns if stamp_ns is None
                                                      else stamp_ns))

    def _publish_odometry(self) -> None:
        self._odometry = self._odometry_encoder.encode(self.loop.measure())
        self.odometry_publisher.publish(self._odometry)

    def _publish_truth(self) -> None:
        """Ground truth of the instant of the last odometry."""
        self.truth_publisher.publish(self._truth_encoder.encode(self.loop.measured_truth))

    def _publish_truth_and_wind(self) -> None:
        """Ground truth and wind of the instant of the last odometry."""
        self._publish_truth()
        stamp = self.loop.measured_truth.stamp_ns
        self.wind_publisher.publish(cdr.encode_wind(stamp, self.loop.air_velocity_m_s(stamp)))

    def _at_sub_instant(self) -> None:
        """Lockstep, odometry faster than the control rate: an instant in between."""
        self._publish_odometry()
        self._publish_truth()

    # -- the loops -----------------------------------------------------------------------
    def run(self) -> None:
        try:
            if self.settings.mode == 'lockstep':
                self._run_lockstep()
            else:
                self._run_realtime()
        finally:
            if stop.requested():
                self.stats['stopped_by'] = stop.signal_name() or 'stop'
            self._write_stats()
        if not running():
            return
        self._flush()
        self.get_logger().info(f'run complete at t = {seconds(self.loop.stamp_ns):.3f} s: '
                               f'{self.stats}; {self.round_trips.describe()}')

    def _write_stats(self) -> None:
        path = self.settings.stats_path
        if path:
            stats = {**self.stats, 'sim_s': seconds(self.loop.stamp_ns), 'mode': self.settings.mode,
                     'published': self.published,
                     'lockstep': self.round_trips.summary(), 'realtime': self.realtime.summary()}
            with open(path, 'w') as f:
                json.dump(stats, f, indent=2)

    def _run_lockstep(self) -> None:
        """Each period: the instant's odometry, then wait for its motor command
        (``runtime.lockstep``), then truth and wind, the recorder's window, the plant."""
        self.lockstep.wait_for_participants()
        if not running():
            return
        self._publish_clock()
        while self.steps is None or self.stats['steps'] < self.steps:
            stamp = self.loop.stamp_ns
            started = time.perf_counter_ns()
            self._publish_odometry()
            published = time.perf_counter_ns()
            got = self.lockstep.wait_for_command(stamp, lambda: self._command_of(stamp),
                                                 self._resend_odometry)
            self.round_trips.record(started, published - started,
                                    time.perf_counter_ns() - published)
            if not running():
                return  # stopped (SIGINT / SIGTERM) while waiting
            if not got:
                self.lockstep.command_missing(stamp, self.rejections)
            self._publish_truth_and_wind()
            self.lockstep.keep_recorder_within_window(stamp)
            if not running():
                return
            self.loop.advance_period(self._at_sub_instant)
            self.stats['steps'] += 1
            if self._outside_limits():
                break
            self._publish_clock()
        self.lockstep.wait_for_recorder_to_catch_up(self.loop.stamp_ns - self.period_ns)

    def _command_of(self, stamp_ns: int) -> bool:
        """The motor command of ``stamp_ns`` has arrived."""
        return self.command is not None and self.command.stamp_ns == stamp_ns

    def _resend_odometry(self) -> None:
        """The instant's odometry again (its command is late: a message may be lost)."""
        self.odometry_publisher.publish(self._odometry)

    def _outside_limits(self) -> bool:
        """End the run if the true state left the safety limits (one error line)."""
        reason = self.loop.violation()
        if reason is None:
            return False
        self.stats['end_reason'] = reason
        self.get_logger().error(f'run ended: {reason}')
        return True

    def _flush(self) -> None:
        """Make sure every subscriber got what was published before this node goes."""
        for publisher in self._outputs:
            publisher.wait_for_all_acked(Duration(seconds=5.0))

    def _run_realtime(self) -> None:
        """Paced by the wall clock; commands apply when they arrive (sim_node/pacing.py)."""
        self.lockstep.wait_for_participants()
        if not running():
            return
        odometry_ns = self.config.odometry_period_ns
        self._pacer = WallClockPacer(time.monotonic(), self.settings.real_time_factor,
                                     self.loop.physics_period_ns, max_lag_ns=odometry_ns)
        try:
            while running() and (self.steps is None or self.stats['steps'] < self.steps):
                instant = self.loop.stamp_ns
                self._hold_until_ns = instant + odometry_ns
                self._publish_odometry()
                if instant % self.period_ns == 0:
                    self.realtime.step_started(time.perf_counter_ns())
                    self._wait_for_realtime_command(instant, self._pacer.deadline_s(
                        instant + self.COMMAND_WAIT_FRACTION * odometry_ns))
                    self._publish_clock(instant)
                    self._publish_truth_and_wind()
                else:
                    self._publish_truth()
                self._wait_until_due(self._hold_until_ns)
                self.loop.advance_to(self._hold_until_ns)
                if self._hold_until_ns % self.period_ns == 0:
                    self.stats['steps'] += 1
                    if self._outside_limits():
                        break
        finally:
            self.stats['slipped_s'] = seconds(self._pacer.slipped_ns)
            self.stats['slips'] = self._pacer.slips
            self._pacer = None

    def _wait_for_realtime_command(self, stamp_ns: int, until_wall_s: float) -> None:
        """Real time: spin until the motor command of ``stamp_ns`` is in or the wall clock
        reaches ``until_wall_s``."""
        def done() -> bool:
            return ((self.command is not None and self.command.stamp_ns >= stamp_ns)
                    or time.monotonic() >= until_wall_s)
        self.spinner.spin_until(done, max(0.0, until_wall_s - time.monotonic()))

    def _wait_until_due(self, stamp_ns: int) -> None:
        """Spin (taking motor commands as they come) until the wall clock reaches
        ``stamp_ns``; if it already has, take what has arrived and go on at once,
        slipping the sim clock when it is more than one odometry period late."""
        now = time.monotonic()
        deadline = self._pacer.deadline_s(stamp_ns)
        if now >= deadline:
            self.stats['overruns'] += 1
            self._pacer.slip_if_late(stamp_ns, now)
            self.spinner.spin_ready(self.READY_CALLBACKS)
            return
        self.spinner.spin_until(lambda: time.monotonic() >= deadline, deadline - now)

    #: Real time: the clock, ground truth and wind of an instant go out when its motor
    #: command is in, or this far into the period at the latest (what is left is time to
    #: publish them before the next instant is due).
    COMMAND_WAIT_FRACTION = 0.75

    #: How many ready callbacks a late step takes before going on (the motor command,
    #: the recorder's metrics and a ready announcement can all be waiting).
    READY_CALLBACKS = 3


def main(args=None) -> int:
    return run_node(SimNode, args, spin=lambda node: node.run())
