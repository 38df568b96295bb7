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

import time
from dataclasses import dataclass

import numpy as np

from fmfc_ros.graph.run_spec import RunSpec, check_rotor_counts, node_parameters, run_names
from fmfc_ros.loops.attitude import AttitudeLoop
from fmfc_ros.loops.plant import PlantLoop
from fmfc_ros.loops.position import PositionLoop
from fmfc_ros.loops.reference import reference_trajectory
from fmfc_ros.model.metrics import MetricsResult, TrackingMetrics
from fmfc_ros.model.rotation import euler_zyx
from fmfc_ros.model.samples import NS_PER_S, seconds
from fmfc_ros.model.summary import RunSummary
from fmfc_ros.engine import compiled
from fmfc_ros.engine.kernels import warm_up
from sim_node.config import SimConfig


class CommandDelayError(ValueError):
    """``RunSpec.command_delay_s`` is not a delay the engine can fly."""


class OutageError(ValueError):
    """``RunSpec.odometry_outages`` holds a window the engine cannot fly."""


@dataclass
class RunResult:
    """One run's outcome. ``wall_s`` is the wall time of the control loop alone: reading
    the parameter files, building the loop cores and compiling or loading the numba
    kernels (``fmfc_ros.engine.kernels``, in ``Engine.__init__``) happen before its clock starts."""

    spec: RunSpec
    names: dict[str, str]           # controller, trajectory, scenario, attitude_controller
    metrics: MetricsResult
    wall_s: float
    sim_s: float
    rejected_inputs: int
    series: dict[str, np.ndarray] | None = None
    internal_names: tuple[str, ...] = ()
    #: Why the run ended before its duration (sim_node/safety.py), or None.
    end_reason: str | None = None
    #: Which loop flew it: 'compiled' (``engine.compiled``) or 'python' (the loop cores
    #: step by step), and why not compiled.
    engine_path: str = 'python'
    engine_path_reason: str | None = None

    def summary(self) -> RunSummary:
        """What ``fmfc simulate --json`` prints (``.as_dict()``)."""
        m = self.metrics
        return RunSummary(ise=m.ise, isci=m.isci, rms_error_m=m.rms_error_m,
                          max_abs_error_m=m.max_abs_error_m, samples=m.samples,
                          sim_s=self.sim_s, wall_s=self.wall_s,
                          rejected_inputs=self.rejected_inputs, end_reason=self.end_reason,
                          engine_path=self.engine_path,
                          engine_path_reason=self.engine_path_reason, **self.names)


#: ``Engine(path=...)``: which loop ``run`` flies.
ENGINE_PATHS = ('auto', 'compiled', 'python')


class Engine:
    """The graph's five nodes as one loop; the per-step behaviour is the loop cores'."""

    def __init__(self, spec: RunSpec, warm: bool = True, path: str = 'auto') -> None:
        """Every node's core built from ``spec`` (a bad parameter raises here); ``warm``:
        load the kernels now (else at the start of ``run``, before its clock starts).
        ``path``: 'auto' flies ``run`` on the compiled loop when it can fly the run
        (``engine.compiled.plan``), else on the Python loop; 'python' always on the
        latter; 'compiled' raises ValueError when the compiled loop cannot fly it.
        ``step`` is always the Python loop."""
        if path not in ENGINE_PATHS:
            raise ValueError(f'engine path {path!r}: one of {", ".join(ENGINE_PATHS)}')
        self.spec = spec
        self._warm = warm
        if spec.external_reference:
            raise ValueError('the engine flies a trajectory of config/trajectories.yaml; '
                             '--trajectory external needs the node graph (fmfc launch)')
        params = node_parameters(spec)
        check_rotor_counts(params)
        self.names = run_names(params)
        where = str(spec.graph_path or 'config/graph.yaml')
        self.sim_config = SimConfig.from_params(params['sim_node'], f'{where} (sim_node)')
        self.plant = PlantLoop(self.sim_config)
        traj_params = params['trajectory_generator']
        self.trajectory = reference_trajectory(traj_params, f'{where} (trajectory_generator)')
        self._position_params = params['position_controller']
        self.position = PositionLoop(self._position_params, f'{where} (position_controller)')
        self.attitude = AttitudeLoop(params['attitude_controller'], f'{where} (attitude_controller)')
        self._internal_names = self.position.state_names
        self._switches = {int(round(t * NS_PER_S)): name for t, name in spec.switches}
        self.period_ns = self.sim_config.control_period_ns
        duration = spec.duration_s if spec.duration_s is not None else self.trajectory.duration_s
        self.steps = int(round(duration * NS_PER_S / self.period_ns))
        self.metrics = TrackingMetrics(seconds(self.period_ns))
        self.command_delay_ns = self._delay_ns(spec.command_delay_s)
        self._outages = self._outage_windows(spec.odometry_outages)
        self.compiled_refused = 0
        self.path_reason = compiled.plan(self) if path != 'python' else 'asked for (path python)'
        if path == 'compiled' and self.path_reason is not None:
            raise ValueError(f'the compiled loop cannot fly this run: {self.path_reason}')
        self.engine_path = 'compiled' if self.path_reason is None else 'python'
        if warm:
            self._warm_up()   # compile or load the kernels now, not inside wall_s

    def _warm_up(self) -> None:
        warm_up(self.sim_config)
        if self.engine_path == 'compiled':
            compiled.warm_up(self)

    def _delay_ns(self, delay_s: float) -> int:
        physics_ns = self.plant.physics_period_ns
        delay_ns = round(delay_s * NS_PER_S) if np.isfinite(delay_s) and abs(delay_s) <= 1e6 else -1
        if not 0 <= delay_ns <= 10 * NS_PER_S or delay_ns % physics_ns:
            raise CommandDelayError(f'command_delay_s = {delay_s!r}: must be in [0, 10] s and a '
                                    f'whole number of physics periods ({physics_ns / 1e6:g} ms)')
        return delay_ns

    @staticmethod
    def _outage_windows(windows) -> tuple[tuple[int, int], ...]:
        out = []
        for window in windows:
            start_s, end_s = window
            if not (np.isfinite(start_s) and np.isfinite(end_s) and 0.0 <= start_s < end_s):
                raise OutageError(f'odometry outage {start_s!r}:{end_s!r}: needs 0 <= START < END '
                                  '(seconds of sim time)')
            # A window past any run's end (however far) cuts to the end.
            out.append(tuple(int(round(min(t * NS_PER_S, 2.0 ** 62))) for t in (start_s, end_s)))
        return tuple(out)

    def _odometry_cut(self, stamp_ns: int) -> bool:
        """The position controller's odometry is lost at ``stamp_ns`` (``odometry_outages``)."""
        return bool(self._outages) and any(start <= stamp_ns < end for start, end in self._outages)

    def start(self) -> None:
        """Before the first ``step``: the kernels loaded, the series begun."""
        self._rows: list[list[float]] | None = [] if self.spec.record else None
        self._thrust_n = 0.0   # the thrust in force: a controller that sent nothing holds it
        self.end_reason: str | None = None
        self.steps_flown = 0
        if not self._warm:
            self._warm_up()
            self._warm = True

    def step(self, k: int) -> bool:
        """Fly control period ``k`` (t_k = k T) and the plant to t_{k+1}; False when the
        state after it left the safety limits (``end_reason`` says why). A fleet
        (``engine.fleet``) steps its vehicles' engines side by side through this."""
        stamp = k * self.period_ns
        truth = self.plant.truth()
        odom = self.plant.measure()
        self.position.references([self.trajectory.sample(stamp)])
        if stamp in self._switches:
            self.position.swap_to(self._position_params, self._switches[stamp])
        if self._odometry_cut(stamp):
            command = self.position.tick(stamp)
        else:
            command = self.position.step(odom)
        if command is not None:
            self.attitude.take_command(command)
            self._thrust_n = command.thrust_n
        motors = self.attitude.step(odom)
        ref = self.position.queue.at(stamp)
        self.metrics.add(stamp, truth.position_m, ref.position_m, self._thrust_n)
        if self._rows is not None:
            self._rows.append(self._row(truth, ref, self.attitude.command, motors))
        if motors is not None:
            self.plant.command(motors.rotor_speed_rad_s, self.plant.stamp_ns + self.command_delay_ns)
        self.plant.advance_period(self.plant.measure)
        self.steps_flown = k + 1
        # The state after the step, checked against the safety limits as sim_node does.
        self.end_reason = self.plant.violation()
        return self.end_reason is None

    def result(self, wall_s: float) -> RunResult:
        """The run so far (``steps_flown`` periods) as a RunResult."""
        series = None
        if self._rows is not None:
            series = dict(zip(self.series_columns(), np.array(self._rows, dtype=np.float64).T))
        rejected = (self.position.events.refused + self.attitude.events.refused
                    + self.compiled_refused)
        return RunResult(self.spec, self.names, self.metrics.result(), wall_s,
                         self.steps_flown * seconds(self.period_ns), rejected, series,
                         self._internal_names, self.end_reason, self.engine_path,
                         self.path_reason)

    def run(self) -> RunResult:
        """The whole run: on the compiled loop (``engine_path`` 'compiled') or step by
        step; the same numbers either way (test/test_compiled_engine.py)."""
        self.start()
        if self.engine_path == 'compiled':
            return self._run_compiled()
        start = time.perf_counter()
        for k in range(self.steps):
            if not self.step(k):
                break
        return self.result(time.perf_counter() - start)

    def _run_compiled(self) -> RunResult:
        start = time.perf_counter()
        prepared = compiled.prepare(self)
        status, flown, landed = compiled.fly_prepared(prepared)
        if status == compiled.RAISES:
            # Where the Python loop raises (a NaN rotor command): fly it there, to raise
            # the same error with its message.
            engine = Engine(self.spec, path='python')
            engine.path_reason = 'the compiled loop met what the Python loop raises on'
            return engine.run()
        compiled.finish(self, prepared, status, flown, landed)
        return self.result(time.perf_counter() - start)

    def series_columns(self) -> tuple[str, ...]:
        return (('t_s', 'x_m', 'y_m', 'z_m', 'x_ref_m', 'y_ref_m', 'z_ref_m',
                 'vx_m_s', 'vy_m_s', 'vz_m_s', 'roll_rad', 'pitch_rad', 'yaw_rad',
                 'roll_des_rad', 'pitch_des_rad', 'yaw_des_rad', 'thrust_n',
                 *(f'rotor_{i}_rad_s' for i in range(self.plant.plant.rotor_count)),
                 'wind_x_m_s', 'wind_y_m_s', 'wind_z_m_s')
                + self._internal_names)

    def _row(self, truth, ref, command, motors) -> list[float]:
        state = self.plant.plant.state()
        roll, pitch, yaw = euler_zyx(*truth.orientation_wxyz)
        air = self.plant.air_velocity_m_s()
        internals = self.position.state_values()
        speeds = motors.rotor_speed_rad_s if motors is not None else self.plant.held_speeds
        return [seconds(state.stamp_ns), *truth.position_m, *ref.position_m,
                *state.velocity_world_m_s, roll, pitch, yaw,
                command.roll_rad, command.pitch_rad, command.yaw_rad, command.thrust_n,
                *speeds, *air,
                *(internals.get(name, np.nan) for name in self._internal_names)]


def simulate(spec: RunSpec) -> RunResult:
    return Engine(spec).run()


def simulate_many(specs, threads: int = 1) -> list[RunResult]:
    """Every spec flown, results in order: the compiled runs on ``threads`` threads side by
    side (the compiled loop releases the GIL), the others on the Python loop. The same
    numbers as ``simulate`` one by one: runs share nothing."""
    engines = [Engine(spec) for spec in specs]
    results: list[RunResult | None] = [None] * len(engines)
    if threads > 1:
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(max_workers=threads) as pool:
            futures = {i: pool.submit(engine.run) for i, engine in enumerate(engines)
                       if engine.engine_path == 'compiled'}
            for i, engine in enumerate(engines):
                if i not in futures:
                    results[i] = engine.run()
            for i, future in futures.items():
                results[i] = future.result()
    else:
        results = [engine.run() for engine in engines]
    return results  # type: ignore[return-value]
