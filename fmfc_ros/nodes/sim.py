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
from fmfc_ros.graph.fleet import vehicle_sim_parameters
from fmfc_ros.params.files import ParameterError, params_for_node
from sim_node.config import SimConfig
from sim_node.separation import SeparationMonitor
from sim_node.pacing import WallClockPacer
from sim_node.stepping import FleetSettings, LockstepSettings, RunSettings
from sim_node.timing import PeriodJitter, StepTimes


class VehicleSlot:
    """One vehicle of the simulator's world: its plant loop (the engine's), its topics
    (``prefix`` + the ``topics.*`` names: the node's own namespace for one vehicle,
    ``/<name>/`` in a fleet), the motor command in force and its refusals."""

    def __init__(self, node: 'SimNode', name: str, config: SimConfig, prefix: str) -> None:
        self.node = node
        self.name = name
        self.config = config
        self.loop = PlantLoop(config)
        vehicle = config.plant_vehicle()
        self.max_speed = vehicle.max_rotor_speed_rad_s
        self.rotor_count = vehicle.rotor_count
        self.motor_topic = self._topic(node, prefix, 'motor_speed') if prefix else \
            node.topic('motor_speed')
        # The odometry topics carry odometry_rate_multiplier messages per control period:
        # their histories scale with it, so they cover the same time as the others (the
        # recorder's lockstep window is in time).
        fast = node.period_ns // config.odometry_period_ns
        self.odometry_publisher = node.latched_publisher(
            Odometry, self._topic(node, prefix, 'odometry'), fast)
        self.truth_publisher = node.latched_publisher(
            Odometry, self._topic(node, prefix, 'ground_truth'), fast)
        self.wind_publisher = node.latched_publisher(
            Vector3Stamped, self._topic(node, prefix, 'wind_speed'))
        # Outputs as CDR bytes (fmfc_ros.messages.cdr: the bytes publish(msg) sends, without
        # building the message), inputs decoded from raw bytes.
        frame = name or node.get_namespace().strip('/') or node.get_name()
        self.odometry_encoder = cdr.OdometryEncoder(f'{frame}/odometry_sensor1')
        self.truth_encoder = cdr.OdometryEncoder(f'{frame}/base_link')
        self.command: MotorSpeedCommand | None = None
        self.refused = 0
        self.odometry = b''
        node.create_subscription(JointState, self.motor_topic, self.on_motor_speed_cdr,
                                 node.input_qos(), raw=True)

    @staticmethod
    def _topic(node: 'SimNode', prefix: str, key: str) -> str:
        """Topic ``key``'s full name in a fleet; for one vehicle the key itself (the
        node's own topic, relative to its namespace)."""
        topic = node.topic(key)
        if not prefix:
            return key
        if topic.startswith('/'):
            raise ParameterError(f'{node.where}: topics.{key} = {topic!r} is absolute: a fleet '
                                 "needs each vehicle's topics under its namespace (a relative name)")
        return prefix + topic

    @property
    def outputs(self):
        return (self.odometry_publisher, self.truth_publisher, self.wind_publisher)

    # -- the motor command -----------------------------------------------------------------
    def on_motor_speed_cdr(self, data: bytes) -> None:
        try:
            command = cdr.decode_motor_speed(data, self.rotor_count)
        except MessageError as exc:
            return self._refuse(f'motor command on {self.motor_topic} refused: {exc} '
                                f'(vehicle {self.config.vehicle_name!r} has {self.rotor_count} '
                                'rotors: one entry per rotor)')
        if command == self.command:
            return   # a latched repeat of the command in force
        speeds = command.rotor_speed_rad_s
        if not all(math.isfinite(s) and 0.0 <= s <= self.max_speed for s in speeds):
            return self._refuse(f'motor command on {self.motor_topic} refused: speeds '
                                f'{list(speeds)} are not all in [0, {self.max_speed:g}] rad/s')
        if self.command is not None and command.stamp_ns <= self.command.stamp_ns:
            return self._refuse(f'motor command on {self.motor_topic} refused: stamp '
                                f'{command.stamp_ns} ns is not after {self.command.stamp_ns} ns')
        if command.stamp_ns > self.loop.stamp_ns:
            return self._refuse(f'motor command on {self.motor_topic} refused: stamp '
                                f'{command.stamp_ns} ns is in the future (sim time '
                                f'{self.loop.stamp_ns} ns)')
        node = self.node
        if node._pacer is not None:
            # Real time: the plant flies the held command up to now; this one applies
            # from here (never past the next instant still to be published).
            self.loop.advance_to(min(node._pacer.sim_now_ns(time.monotonic()), node._hold_until_ns))
            node.realtime.command_applied(self.loop.stamp_ns - command.stamp_ns)
        self.command = command
        self.loop.command(speeds)
        node.realtime.command_arrived(time.perf_counter_ns())

    def _refuse(self, message: str) -> None:
        self.refused += 1
        self.node.stats['commands_refused'] += 1
        self.node.rejections(f'motor {self.name}' if self.name else 'motor', message)

    def has_command_of(self, stamp_ns: int) -> bool:
        """The motor command of ``stamp_ns`` has arrived."""
        return self.command is not None and self.command.stamp_ns == stamp_ns

    # -- outputs -----------------------------------------------------------------------------
    def publish_odometry(self) -> None:
        self.odometry = self.odometry_encoder.encode(self.loop.measure())
        self.odometry_publisher.publish(self.odometry)

    def resend_odometry(self) -> None:
        self.odometry_publisher.publish(self.odometry)

    def publish_truth(self) -> None:
        """Ground truth of the instant of the last odometry."""
        self.truth_publisher.publish(self.truth_encoder.encode(self.loop.measured_truth))

    def publish_truth_and_wind(self) -> None:
        """Ground truth and wind of the instant of the last odometry."""
        self.publish_truth()
        stamp = self.loop.measured_truth.stamp_ns
        self.wind_publisher.publish(cdr.encode_wind(stamp, self.loop.air_velocity_m_s(stamp)))

    def at_sub_instant(self) -> None:
        """Lockstep, odometry faster than the control rate: an instant in between."""
        self.publish_odometry()
        self.publish_truth()


class SimNode(FmfcNode):
    executable = 'sim_node'

    def __init__(self) -> None:
        super().__init__()
        params = self.parameter_values()
        self.settings = RunSettings.from_params(params, self.where)
        self.lockstep_settings = LockstepSettings.from_params(params, self.where)
        self.separation = SeparationMonitor.from_params(params, self.where)
        self.fleet = FleetSettings.from_params(params, self.where)
        configs = self._vehicle_configs(params)
        self.config = configs[0][1]
        self.period_ns = self.config.control_period_ns
        self.steps = self.settings.steps(self.period_ns)
        self.clock_publisher = self.latched_publisher(Clock, '/clock')
        self.stats = {'steps': 0, 'commands_refused': 0, 'command_timeouts': 0, 'overruns': 0,
                      'odometry_resent': 0, 'end_reason': None, 'stopped_by': None}
        self.realtime = PeriodJitter(round(self.period_ns / self.settings.real_time_factor))
        self._pacer: WallClockPacer | None = None   # real-time mode only
        self._hold_until_ns = 0
        fleet = bool(self.fleet.vehicles)
        self.slots = [VehicleSlot(self, name, config, f'/{name}/' if fleet else '')
                      for name, config in configs]
        self._names = [slot.name for slot in self.slots]
        self._outputs = (self.clock_publisher,) + tuple(p for s in self.slots for p in s.outputs)
        self.spinner = Spinner(self)
        self.lockstep = LockstepCoordinator(self, self.lockstep_settings, self.spinner, self.stats)
        self.round_trips = StepTimes()
        duration = self.settings.duration_s
        vehicles = f'{len(self.slots)} vehicles ({", ".join(self._names)}), ' if fleet else ''
        self.get_logger().info(
            f'{vehicles}scenario {self.config.scenario.name!r}, mode {self.settings.mode}, '
            f'{"until stopped" if self.steps is None else f"{duration:g} s"}')

    def _vehicle_configs(self, params) -> list[tuple[str, SimConfig]]:
        """Each vehicle's plant configuration: this node's for one vehicle; in a fleet
        (``fleet.vehicles``), this node's values with each vehicle file over them
        (``fmfc_ros.graph.fleet.vehicle_sim_parameters``). One world has one clock: every
        vehicle's control and odometry periods must be this node's."""
        fleet = self.fleet
        if not fleet.vehicles:
            config = SimConfig.from_params(params, self.where)
            config.warm_up()
            return [('', config)]
        world = SimConfig.from_params(params, self.where)
        out = []
        for name, path in zip(fleet.vehicles, fleet.vehicle_files):
            where = f"{self.where}: fleet vehicle {name!r}" + (f' ({path})' if path else '')
            own = params_for_node([path], self.get_fully_qualified_name()) if path else {}
            config = SimConfig.from_params(vehicle_sim_parameters(params, own, where), where)
            if (config.control_period_ns, config.odometry_period_ns) != (
                    world.control_period_ns, world.odometry_period_ns):
                raise ParameterError(f'{where}: its control or odometry rate differs from the '
                                     "simulator's: one world has one clock")
            config.warm_up()
            out.append((name, config))
        return out

    # -- the single vehicle's view (one vehicle: the node's own topics) ---------------------
    @property
    def loop(self) -> PlantLoop:
        return self.slots[0].loop

    @property
    def command(self) -> MotorSpeedCommand | None:
        return self.slots[0].command

    @property
    def odometry_publisher(self):
        return self.slots[0].odometry_publisher

    def _on_motor_speed_cdr(self, data: bytes) -> None:
        self.slots[0].on_motor_speed_cdr(data)

    @property
    def published(self) -> dict[str, int]:
        return {p.topic_name: p.count for p in self._outputs}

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
        """Every vehicle's odometry of the instant."""
        for slot in self.slots:
            slot.publish_odometry()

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
            by_vehicle = ({'commands_refused_by_vehicle': {s.name: s.refused for s in self.slots}}
                          if self.slots[0].name else {})
            stats = {**self.stats, **by_vehicle, 'sim_s': seconds(self.loop.stamp_ns),
                     'mode': self.settings.mode,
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
                self.lockstep.command_missing(stamp, self.rejections, self._late(stamp))
            for slot in self.slots:
                slot.publish_truth_and_wind()
            self.lockstep.keep_recorder_within_window(stamp)
            if not running():
                return
            for slot in self.slots:
                slot.loop.advance_period(slot.at_sub_instant)
            self.stats['steps'] += 1
            if self._outside_limits():
                break
            self._publish_clock()
        self.lockstep.wait_for_recorder_to_catch_up(self.loop.stamp_ns - self.period_ns)

    def _command_of(self, stamp_ns: int) -> bool:
        """The motor command of ``stamp_ns`` has arrived for every vehicle."""
        return all(slot.has_command_of(stamp_ns) for slot in self.slots)

    def _late(self, stamp_ns: int) -> list[str]:
        """The vehicles (a fleet's names) whose command of ``stamp_ns`` is missing."""
        return [slot.name for slot in self.slots if slot.name and not slot.has_command_of(stamp_ns)]

    def _resend_odometry(self) -> None:
        """The instant's odometry again to every vehicle whose command is late (a message
        may be lost)."""
        stamp = self.loop.stamp_ns
        for slot in self.slots:
            if not slot.has_command_of(stamp):
                slot.resend_odometry()

    def _violation(self) -> str | None:
        """Why the run must end after this period: a vehicle out of its safety limits, two
        vehicles too close (``sim_node.separation``), or None."""
        for slot in self.slots:
            reason = slot.loop.violation()
            if reason is not None:
                return f'{slot.name}: {reason}' if slot.name else reason
        if len(self.slots) < 2:
            return None
        return self.separation.violation(
            self._names, [slot.loop.truth().position_m for slot in self.slots], self.loop.stamp_ns)

    def _outside_limits(self) -> bool:
        """End the run if the true state left the safety limits (one error line)."""
        reason = self._violation()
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
                self.lockstep.watch_clock()
                self._publish_odometry()
                if instant % self.period_ns == 0:
                    self.realtime.step_started(time.perf_counter_ns())
                    self._wait_for_realtime_command(instant, self._pacer.deadline_s(
                        instant + self.COMMAND_WAIT_FRACTION * odometry_ns))
                    self._publish_clock(instant)
                    for slot in self.slots:
                        slot.publish_truth_and_wind()
                else:
                    for slot in self.slots:
                        slot.publish_truth()
                self._wait_until_due(self._hold_until_ns)
                for slot in self.slots:
                    slot.loop.advance_to(self._hold_until_ns)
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
            return (all(slot.command is not None and slot.command.stamp_ns >= stamp_ns
                        for slot in self.slots) or time.monotonic() >= until_wall_s)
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
            self.spinner.spin_ready(self._ready_callbacks())
            return
        self.spinner.spin_until(lambda: time.monotonic() >= deadline, deadline - now)

    #: Real time: the clock, ground truth and wind of an instant go out when its motor
    #: command is in, or this far into the period at the latest (what is left is time to
    #: publish them before the next instant is due).
    COMMAND_WAIT_FRACTION = 0.75

    #: How many ready callbacks a late step takes before going on (the motor command,
    #: the recorder's metrics and a ready announcement can all be waiting), per vehicle.
    READY_CALLBACKS = 3

    def _ready_callbacks(self) -> int:
        return self.READY_CALLBACKS * len(self.slots)


def main(args=None) -> int:
    return run_node(SimNode, args, spin=lambda node: node.run())
