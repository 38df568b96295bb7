"""The in-process engine: the node graph's loop, closed in one process, fast.

Each control period k (t_k = k T, T from ``loop.control_rate_hz``), exactly as the
node graph does it over DDS:

1. the plant's true state at t_k gives ground truth and, through the sensor model, the
   odometry (sim_node publishes both);
2. the trajectory gives the reference for t_k (trajectory_generator), queued and
   selected as the position controller does;
3. the position controller turns odometry + reference into roll, pitch, yaw, thrust;
4. the attitude controller and the mixer turn that and the odometry into rotor speeds;
5. the metrics take ground truth, reference and thrust at t_k (metrics_recorder);
6. the plant holds the rotor speeds for T and integrates to t_{k+1}.

``RunSpec.command_delay_s`` delays step 6: each rotor-speed command takes effect that
much sim time after the odometry it was computed from, as over a real-time graph, where
the delay is the graph's latency (sim_node reports it as ``command_delay_ms_*``). It
measures how much latency the loop tolerates (``benchmarks/delay_margin.py``); at 0, the
default, the engine is the lockstep graph bit for bit.

The parameters come from the same graph file (``config/graph.yaml``) as ``fmfc launch``,
node by node, so the two give the same numbers.
"""
from __future__ import annotations

import collections
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from fmfc_ros.control.factory import make_attitude_controller, make_position_controller
from fmfc_ros.control.position import InvalidInputError
from fmfc_ros.graph import load_graph
from fmfc_ros.metrics import MetricsResult, TrackingMetrics
from fmfc_ros.reference_queue import ReferenceQueue
from fmfc_ros.rotation import euler_zyx
from fmfc_ros.samples import NS_PER_S, seconds
from fmfc_ros.trajectories import trajectory_from_params
from sim_node.config import SimConfig


class CommandDelayError(ValueError):
    """``RunSpec.command_delay_s`` is not a delay the engine can fly."""


@dataclass(frozen=True)
class RunSpec:
    """What to fly. ``overrides`` maps node names to parameter values set last."""

    controller: str = 'fipd'
    trajectory: str = 'square'
    scenario: str = 'nominal'
    duration_s: float | None = None          # default: the trajectory's duration
    graph_path: str | Path | None = None
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    record: bool = False                      # keep the time series
    switches: tuple[tuple[float, str], ...] = ()  # (time_s, controller): bumpless swaps
    command_delay_s: float = 0.0              # sim time from odometry to rotor command effect

    def graph_args(self) -> dict[str, str]:
        return {'controller': self.controller, 'trajectory': self.trajectory,
                'scenario': self.scenario}


@dataclass
class RunResult:
    spec: RunSpec
    metrics: MetricsResult
    wall_s: float
    sim_s: float
    rejected_inputs: int
    series: dict[str, np.ndarray] | None = None
    internal_names: tuple[str, ...] = ()
    #: Why the run ended before its duration (sim_node/safety.py), or None.
    end_reason: str | None = None

    def summary(self) -> dict[str, Any]:
        """The figures ``fmfc simulate --json`` prints."""
        m = self.metrics
        return {'controller': self.spec.controller, 'trajectory': self.spec.trajectory,
                'scenario': self.spec.scenario, 'ise': m.ise, 'isci': m.isci,
                'rms_error_m': list(m.rms_error_m), 'max_abs_error_m': list(m.max_abs_error_m),
                'samples': m.samples, 'sim_s': self.sim_s, 'wall_s': self.wall_s,
                'real_time_factor': self.sim_s / self.wall_s if self.wall_s > 0 else None,
                'rejected_inputs': self.rejected_inputs, 'end_reason': self.end_reason}


def node_parameters(spec: RunSpec) -> dict[str, dict[str, Any]]:
    """Parameters of every node of the graph for this run, overrides applied."""
    graph = load_graph(spec.graph_path, spec.graph_args())
    params = {node.executable: node.parameters() for node in graph.nodes}
    for name, values in spec.overrides.items():
        params.setdefault(name, {}).update(values)
    return params


class Engine:
    def __init__(self, spec: RunSpec) -> None:
        self.spec = spec
        params = node_parameters(spec)
        where = str(spec.graph_path or 'config/graph.yaml')
        sim = SimConfig.from_params(params['sim_node'], f'{where} (sim_node)')
        self.sim_config = sim
        self.plant = sim.build_plant()
        self.sensor = sim.build_sensor()
        traj_params = params['trajectory_generator']
        self.trajectory = trajectory_from_params(traj_params['trajectory'], traj_params,
                                                 f'{where} (trajectory_generator)')
        self._position_params = params['position_controller']
        self._where = where
        self.position = make_position_controller(self._position_params,
                                                 f'{where} (position_controller)')
        self._internal_names = self.position.internal_names
        self._switches = {int(round(t * NS_PER_S)): name for t, name in spec.switches}
        self.attitude = make_attitude_controller(params['attitude_controller'],
                                                 f'{where} (attitude_controller)')
        self.period_ns = sim.control_period_ns
        duration = spec.duration_s if spec.duration_s is not None else self.trajectory.duration_s
        self.steps = int(round(duration * NS_PER_S / self.period_ns))
        self.metrics = TrackingMetrics(seconds(self.period_ns))
        self.queue = ReferenceQueue()
        self.command_delay_ns = self._delay_ns(spec.command_delay_s)
        # Rotor commands not yet in effect, (from_ns, speeds), and the one held now.
        self._commands: collections.deque = collections.deque()
        self._held_speeds: tuple[float, ...] = (0.0,) * 4

    def _delay_ns(self, delay_s: float) -> int:
        physics_ns = self.plant.physics_period_ns
        delay_ns = round(delay_s * NS_PER_S) if np.isfinite(delay_s) else -1
        if not 0 <= delay_ns <= 10 * NS_PER_S or delay_ns % physics_ns:
            raise CommandDelayError(f'command_delay_s = {delay_s!r}: must be in [0, 10] s and a '
                                    f'whole number of physics periods ({physics_ns / 1e6:g} ms)')
        return delay_ns

    def run(self) -> RunResult:
        rows: list[list[float]] | None = [] if self.spec.record else None
        rejected = 0
        end_reason, steps = None, self.steps
        start = time.perf_counter()
        state = self.plant.state()
        truth = state.ground_truth()
        for k in range(self.steps):
            stamp = k * self.period_ns
            odom = self.sensor.measure(truth)
            self.queue.push([self.trajectory.sample(stamp)])
            ref = self.queue.at(stamp)
            if stamp in self._switches:
                self.switch_controller(self._switches[stamp])
            try:
                command = self.position.update(odom, ref)
            except InvalidInputError:
                rejected += 1
                command = self.position.safe_command(stamp)
            try:
                motors = self.attitude.update(odom, command)
            except InvalidInputError:
                rejected += 1
                motors = self.attitude.hold_command(stamp)
            self.metrics.add(stamp, truth.position_m, ref.position_m, command.thrust_n)
            if rows is not None:
                rows.append(self._row(state, truth, ref, command, motors))
            self._advance(motors.rotor_speed_rad_s)
            # The state after the step: checked against the safety limits, as sim_node does,
            # and the next step's state.
            state = self.plant.state()
            truth = state.ground_truth()
            end_reason = self.sim_config.safety.violation(truth.position_m, truth.orientation_wxyz)
            if end_reason:
                end_reason = f'{end_reason} at t = {seconds(truth.stamp_ns):.3f} s'
                steps = k + 1
                break
        wall = time.perf_counter() - start
        series = None
        if rows is not None:
            series = dict(zip(self.series_columns(), np.array(rows, dtype=np.float64).T))
        return RunResult(self.spec, self.metrics.result(), wall, steps * seconds(self.period_ns),
                         rejected, series, self._internal_names, end_reason)

    def _advance(self, rotor_speeds) -> None:
        """One control period; with a faster odometry the sensor is read at every instant
        in between, as sim_node publishes it, so the noise draws stay in step."""
        self._commands.append((self.plant.stamp_ns + self.command_delay_ns, tuple(rotor_speeds)))
        step = self.sim_config.odometry_period_ns
        for j in range(self.period_ns // step):
            if j:
                self.sensor.measure(self.plant.state().ground_truth())
            self._fly_to(self.plant.stamp_ns + step)

    def _fly_to(self, end_ns: int) -> None:
        """Integrate to ``end_ns``, each command taking over at its ``from_ns``."""
        while self.plant.stamp_ns < end_ns:
            while self._commands and self._commands[0][0] <= self.plant.stamp_ns:
                self._held_speeds = self._commands.popleft()[1]
            until = min(end_ns, self._commands[0][0]) if self._commands else end_ns
            self.plant.advance(self._held_speeds, until - self.plant.stamp_ns)

    def switch_controller(self, name: str) -> None:
        """Swap the position controller, continuing from the old one's applied inputs."""
        new = make_position_controller(self._position_params, f'{self._where} (position_controller)',
                                       controller_type=name)
        new.start_from(self.position)
        self.position = new

    def series_columns(self) -> tuple[str, ...]:
        return (('t_s', 'x_m', 'y_m', 'z_m', 'x_ref_m', 'y_ref_m', 'z_ref_m',
                 'vx_m_s', 'vy_m_s', 'vz_m_s', 'roll_rad', 'pitch_rad', 'yaw_rad',
                 'roll_des_rad', 'pitch_des_rad', 'yaw_des_rad', 'thrust_n',
                 'rotor_0_rad_s', 'rotor_1_rad_s', 'rotor_2_rad_s', 'rotor_3_rad_s',
                 'wind_x_m_s', 'wind_y_m_s', 'wind_z_m_s')
                + self._internal_names)

    def _row(self, state, truth, ref, command, motors) -> list[float]:
        roll, pitch, yaw = euler_zyx(*truth.orientation_wxyz)
        air = self.plant.air_velocity_m_s()
        internals = self.position.internals()
        return [seconds(state.stamp_ns), *truth.position_m, *ref.position_m,
                *state.velocity_world_m_s, roll, pitch, yaw,
                command.roll_rad, command.pitch_rad, command.yaw_rad, command.thrust_n,
                *motors.rotor_speed_rad_s, *air,
                *(internals.get(name, np.nan) for name in self._internal_names)]


def simulate(spec: RunSpec) -> RunResult:
    return Engine(spec).run()
