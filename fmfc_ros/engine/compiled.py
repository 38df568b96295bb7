"""The engine's closed loop as one compiled (numba) function: a whole run, no Python per step.

``Engine.run`` flies a run here when every part of it is one this loop knows (``plan``
says which are not, and why): the plant (``sim_node.dynamics.advance_plain``, the kernel
``Quadrotor.advance`` calls), still air or a packaged wind model, the odometry sensor with
or without noise (the sensor's own numpy ``Generator``, drawn from in the same order), a
built-in trajectory, the FiPD, iPD and Fuzzy PID position laws (low-pass, raw or
algebraic estimator), the attitude PID with the mixer or mav_pid, the metrics and the
safety limits. Anything else (a plugin controller, lee, timed swaps, odometry outages, a
command delay, faster odometry, a recorded series) takes the Python loop cores step by
step (``Engine.step``), and the run's summary says which path flew it (``engine_path``)
and why (``engine_path_reason``).

One implementation of each law: the arithmetic of every law is a numba kernel in its own
module, which the Python classes call step by step and this loop calls inline
(``tilt_command``, ``yaw_rate_command``, ``model_free_input``, ``raw_estimate``,
``lowpass_update``, ``window_update``, ``scaled_gains``, ``integral_step``,
``axis_acceleration``, ``collective_thrust``, ``bumpless_integral``, ``pid_law``,
``mixer_speeds``, ``mav_pid_law``, the rotations, the plant). What this module adds is the
glue the loop cores do in Python: input checks, ground idle, the refused input's safe and
hold commands, the sensor, the metrics' sums and the safety check, written in the cores'
operation order. ``test/test_compiled_engine.py`` checks both paths bit for bit (ISE,
ISCI, every metric, the final state, refused inputs, the end reason).

``fly`` releases the GIL, so ``engine.flight.simulate_many`` can fly a batch of runs on
threads side by side (and ``engine.batch.run_specs`` hands each worker process a batch);
each run's numbers are the same as alone: a run shares no state with another.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit, prange

from fmfc_ros.control.attitude import AttitudeController, pid_law
from fmfc_ros.control.estimators import (LowPassFilter, ParabolicWindowFilter, PassThrough,
                                         lowpass_update, raw_estimate, window_update)
from fmfc_ros.control.fuzzy import scaled_gains
from fmfc_ros.control.fuzzy_pid import (FuzzyPidController, axis_acceleration, bumpless_integral,
                                        collective_thrust, integral_step)
from fmfc_ros.control.mav_attitude import MavPidAttitudeController, mav_pid_law
from fmfc_ros.control.model_free import FipdController, IpdController, model_free_input
from fmfc_ros.control.position import tilt_command, yaw_rate_command
from fmfc_ros.model.rotation import euler_zyx, rotation_entries, yaw_of_quaternion
from fmfc_ros.model.scalar import clip
from fmfc_ros.model.metrics import add_sample
from fmfc_ros.model.samples import NS_PER_S
from sim_node.dynamics import advance_plain
from sim_node.plant import body_velocity
from sim_node.safety import outside
from sim_node.sensors import add_noise
from sim_node.wind import AirVelocityWind, RotorsForceWind, Wind

# Position law kinds and estimator kinds of the compiled loop.
FIPD, IPD, FUZZY_PID = 0, 1, 2
LOWPASS, RAW, ALGEBRAIC = 0, 1, 2
# Indices of the position loop's parameter vector.
(P_GRAVITY, P_CONTACT, P_MARGIN, P_MAX_TILT, P_MAX_THRUST, P_MIN_AIRBORNE, P_YAW_GAIN,
 P_YAW_MAX, P_MASS, P_GROUND_IDLE, P_KIND, P_ESTIMATOR) = range(12)
# Status of a run: flown to its end or to a safety limit, or stopped where the Python path
# raises (a NaN rotor command, a non-finite fuzzy input): the caller flies it in Python.
DONE, LIMIT, RAISES = 0, 1, 2


# -- what the loops check of their inputs -------------------------------------------------

@njit(cache=True)
def _finite(a, start, stop):
    for i in range(start, stop):
        if not math.isfinite(a[i]):
            return False
    return True


@njit(cache=True)
def _unit(qw, qx, qy, qz):
    """``check_unit_quaternion`` passes (tolerance 1e-3)."""
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return not abs(norm - 1.0) > 1e-3


# -- the position laws ------------------------------------------------------------------
# The position law's state (float vector ``ps``; stamps in the int vector ``pn``):
COMMANDED, APPLIED, KP, KD, INTEGRAL, VELOCITY_PREV, F_RAW, F_HAT, HAS_VELOCITY = \
    0, 3, 6, 9, 12, 15, 18, 21, 24
HELD, IDLE, HAS_COMMAND, LAST_YAW, LAST_THRUST = 27, 28, 29, 30, 31
POSITION_STATE_SIZE = 32
HAS_STAMP, LAST_STAMP = 0, 1


@njit(cache=True)
def _gains(axis, e, de, scaling, in_sets, out_sets, kp_rules, kd_rules, out_low, out_high):
    """The fuzzy scheduler of ``axis``; scaling rows (error, error rate, kp, kd scale)."""
    return scaled_gains(e, de, scaling[axis, 0], scaling[axis, 1], scaling[axis, 2],
                        scaling[axis, 3], in_sets, out_sets, kp_rules, kd_rules, out_low, out_high)


@njit(cache=True)
def _reset_position_state(p, ps, law, stages, history):
    """``_reset_state`` with the applied inputs in ``ps``: the model-free estimators restart
    steady (``UltraLocalEstimator.reset``), Fuzzy PID's integral is the bumpless one."""
    if p[P_KIND] == FUZZY_PID:
        for k in range(3):
            ps[INTEGRAL + k] = bumpless_integral(ps[APPLIED + k], k, p[P_GRAVITY], p[P_MASS],
                                                 law[2, k], law[3, k])
    else:
        for k in range(3):
            ps[HAS_VELOCITY + k] = 0.0
            ps[F_RAW + k] = 0.0 - law[0, k] * ps[APPLIED + k]
            ps[F_HAT + k] = ps[F_RAW + k]
            stages[k, :] = ps[F_RAW + k]
            history[k, :] = ps[F_RAW + k]   # a window of equal values: any slot is the oldest


@njit(cache=True)
def _filter_update(p, law, stages, history, weights, heads, k, x, dt):
    """The estimator's filter (``LowPassFilter``, ``PassThrough``, ``ParabolicWindowFilter``)
    of axis ``k``; heads rows: the ring buffer's newest slot, its length."""
    kind = p[P_ESTIMATOR]
    if kind == LOWPASS:
        return lowpass_update(stages[k], x, dt, law[1, k])
    if kind == RAW:
        return x
    n = heads[1, k]
    head, value = window_update(weights[k, :n], history[k, :n], heads[0, k], x)
    heads[0, k] = head
    return value


@njit(cache=True)
def position_step(p, law, ps, pn, stages, history, weights, heads, scaling, in_sets, out_sets,
                  kp_rules, kd_rules, out_low, out_high, stamp, odom, ref, out):
    """``PositionController.update`` of FiPD, iPD and Fuzzy PID for odometry ``odom`` (p3,
    q4, body velocity 3, body rate 3) and reference ``ref`` (p3, q4, v3, a3, yaw rate):
    ``out`` gets (roll, pitch, yaw, thrust, yaw rate). False when the input is refused
    (the state untouched). ``law`` rows: lambda, estimator time constant, Fuzzy PID's ki
    and integral limit, iPD's kp and kd. The laws are the kernels the Python classes call."""
    if not (_finite(odom, 0, 13) and _unit(odom[3], odom[4], odom[5], odom[6])):
        return False
    if not (_finite(ref, 0, 13) and _unit(ref[3], ref[4], ref[5], ref[6])):
        return False
    if pn[HAS_STAMP] and stamp <= pn[LAST_STAMP]:
        return False
    # estimate_from_odometry
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation_entries(odom[3], odom[4], odom[5],
                                                                   odom[6])
    u, v, w = odom[7], odom[8], odom[9]
    vel = (r00 * u + r01 * v + r02 * w, r10 * u + r11 * v + r12 * w, r20 * u + r21 * v + r22 * w)
    roll_m, pitch_m, yaw_m = euler_zyx(odom[3], odom[4], odom[5], odom[6])
    dt = 0.0 if not pn[HAS_STAMP] else (stamp - pn[LAST_STAMP]) / NS_PER_S
    pn[HAS_STAMP] = 1
    pn[LAST_STAMP] = stamp
    yaw_ref = yaw_of_quaternion(ref[3], ref[4], ref[5], ref[6])
    contact = p[P_CONTACT]
    held = ref[2] < contact and odom[2] < contact + p[P_MARGIN]
    ps[HELD] = 1.0 if held else 0.0
    ps[HAS_COMMAND] = 1.0
    if p[P_GROUND_IDLE] != 0.0 and held:
        ps[IDLE] = 1.0
        for k in range(3):
            ps[COMMANDED + k] = 0.0
            ps[APPLIED + k] = 0.0
        _reset_position_state(p, ps, law, stages, history)
        out[0], out[1], out[2], out[3], out[4] = 0.0, 0.0, yaw_ref, 0.0, 0.0
        ps[LAST_YAW], ps[LAST_THRUST] = yaw_ref, 0.0
        return True
    ps[IDLE] = 0.0
    kind = p[P_KIND]
    u_x = u_y = u1 = 0.0
    for k in range(3):
        e = odom[k] - ref[k]
        de = vel[k] - ref[7 + k]
        if kind == FUZZY_PID:
            ps[INTEGRAL + k] = integral_step(ps[INTEGRAL + k], e, dt, held, ps[COMMANDED + k],
                                             ps[APPLIED + k], law[3, k])
            kp, kd = _gains(k, e, de, scaling, in_sets, out_sets, kp_rules, kd_rules, out_low,
                            out_high)
            value = axis_acceleration(ref[10 + k], e, de, ps[INTEGRAL + k], kp, kd, law[2, k])
        else:
            # UltraLocalEstimator.update with the input applied last period
            if ps[HAS_VELOCITY + k] == 0.0 or dt <= 0.0:
                ps[HAS_VELOCITY + k] = 1.0
                ps[VELOCITY_PREV + k] = vel[k]
            else:
                ps[F_RAW + k] = raw_estimate(vel[k], ps[VELOCITY_PREV + k], dt, law[0, k],
                                             ps[APPLIED + k])
                ps[VELOCITY_PREV + k] = vel[k]
                ps[F_HAT + k] = _filter_update(p, law, stages, history, weights, heads, k,
                                               ps[F_RAW + k], dt)
            if kind == FIPD:
                kp, kd = _gains(k, e, de, scaling, in_sets, out_sets, kp_rules, kd_rules,
                                out_low, out_high)
            else:
                kp, kd = law[4, k], law[5, k]
            value = model_free_input(ps[F_HAT + k], ref[10 + k], e, de, kp, kd, law[0, k])
        ps[KP + k], ps[KD + k] = kp, kd
        if k == 0:
            u_x = value
        elif k == 1:
            u_y = value
        else:
            u1 = value
    if kind == FUZZY_PID:
        u1 = collective_thrust(p[P_MASS], p[P_GRAVITY], u1, roll_m, pitch_m)
    ps[COMMANDED], ps[COMMANDED + 1], ps[COMMANDED + 2] = u_x, u_y, u1
    roll, pitch, ux_applied, uy_applied = tilt_command(u_x, u_y, yaw_m, p[P_GRAVITY],
                                                       p[P_MAX_TILT])
    airborne = odom[2] > contact + p[P_MARGIN]
    thrust = clip(u1, p[P_MIN_AIRBORNE] if airborne else 0.0, p[P_MAX_THRUST])
    ps[APPLIED], ps[APPLIED + 1], ps[APPLIED + 2] = ux_applied, uy_applied, thrust
    rate = yaw_rate_command(p[P_YAW_GAIN], yaw_ref, yaw_m, ref[13], p[P_YAW_MAX])
    out[0], out[1], out[2], out[3], out[4] = roll, pitch, yaw_ref, thrust, rate
    ps[LAST_YAW], ps[LAST_THRUST] = yaw_ref, thrust
    return True


# -- the inner loops ---------------------------------------------------------------------

PID, MAV_PID = 0, 1


@njit(cache=True)
def attitude_step(akind, gains, integral, an, stamp, odom, command, inverse, cf, top, boost_n,
                  mav, rows, inertia, max_speed, speeds):
    """``check_attitude_inputs`` and the attitude law's ``update`` (the PID and the mixer,
    or mav_pid): rotor speeds into ``speeds``; False when the input is refused (the state
    untouched). ``gains`` rows: kp, ki, kd, integral limit."""
    if not (_finite(odom, 3, 7) and _finite(odom, 10, 13)
            and _unit(odom[3], odom[4], odom[5], odom[6])):
        return False
    if akind == MAV_PID:
        if not (math.isfinite(command[0]) and math.isfinite(command[1])
                and math.isfinite(command[4]) and math.isfinite(command[3])):
            return False
    elif not _finite(command, 0, 4):
        return False
    if an[HAS_STAMP] and stamp <= an[LAST_STAMP]:
        return False
    dt = 0.0 if not an[HAS_STAMP] else (stamp - an[LAST_STAMP]) / NS_PER_S
    an[HAS_STAMP] = 1
    an[LAST_STAMP] = stamp
    if akind == MAV_PID:
        mav_pid_law(mav, rows, inertia, max_speed, integral, odom[3], odom[4], odom[5], odom[6],
                    odom[10], odom[11], odom[12], command[0], command[1], command[4], command[3],
                    speeds)
    else:
        pid_law(gains, integral, dt, odom[3], odom[4], odom[5], odom[6], odom[10], odom[11],
                odom[12], command[0], command[1], command[2], command[3], inverse, cf, top,
                boost_n, speeds)
    return True


# -- the whole run ----------------------------------------------------------------------

@njit(cache=True)
def measure(x, noisy, rng, sigma, half_width, odom):
    """Ground truth of the plant state ``x`` (``Quadrotor.ground_truth``) and, with noise,
    the sensor's reading of it (``OdometrySensor.measure``) into ``odom``."""
    for k in range(3):
        odom[k] = x[k]
        odom[10 + k] = x[10 + k]
    for k in range(4):
        odom[3 + k] = x[6 + k]
    odom[7], odom[8], odom[9] = body_velocity(x[6], x[7], x[8], x[9], x[3], x[4], x[5])
    if noisy:
        add_noise(odom, rng, sigma, half_width)


@njit(cache=True, nogil=True)
def fly(steps, period_ns, x, rotor_speed, landed, dt, lag, constants, max_speed, air, force,
        still_air, sub_steps, noisy, rng, sigma, half_width, refs,
        p, law, ps, pn, stages, history, weights, heads, scaling, in_sets, out_sets, kp_rules,
        kd_rules, out_low, out_high,
        akind, gains, integral, an, inverse, cf, top, boost_n, mav, rows, inertia, mav_max_speed,
        fence_min, fence_max, max_tilt, sums):
    """Fly ``steps`` control periods from plant state (``x``, ``rotor_speed``, ``landed``),
    everything updated in place. ``sums``: squared error per axis, largest error per axis,
    squared thrust, samples, refused inputs (the metrics' accumulators). Returns (status,
    periods flown, landed)."""
    n_rotors = rotor_speed.shape[0]
    odom = np.empty(13)
    command = np.zeros(5)
    held = np.zeros(n_rotors)     # the rotor speeds in force (the plant's held_speeds)
    speeds = np.zeros(n_rotors)
    last_speeds = np.zeros(n_rotors)   # the attitude law's, for a refused input
    clipped = np.empty(n_rotors)
    zeros = np.zeros((sub_steps, 3, 3))
    for k in range(steps):
        stamp = k * period_ns
        measure(x, noisy, rng, sigma, half_width, odom)
        truth0, truth1, truth2 = x[0], x[1], x[2]
        ref = refs[k]
        if not position_step(p, law, ps, pn, stages, history, weights, heads, scaling, in_sets,
                             out_sets, kp_rules, kd_rules, out_low, out_high, stamp, odom, ref,
                             command):
            # PositionController.safe_command: level, heading and thrust held
            sums[10] += 1.0
            command[0] = 0.0
            command[1] = 0.0
            command[2] = ps[LAST_YAW] if ps[HAS_COMMAND] != 0.0 else 0.0
            command[3] = ps[LAST_THRUST] if ps[HAS_COMMAND] != 0.0 else 0.0
            command[4] = 0.0
        thrust = command[3]
        if attitude_step(akind, gains, integral, an, stamp, odom, command, inverse, cf, top,
                         boost_n, mav, rows, inertia, mav_max_speed, speeds):
            last_speeds[:] = speeds
        else:
            sums[10] += 1.0
            speeds[:] = last_speeds
        add_sample(sums, truth0, truth1, truth2, ref[0], ref[1], ref[2], thrust)   # TrackingMetrics.add
        sums[7] += 1.0
        # Quadrotor._clipped_command, then the plant held on it for the period
        total = 0.0
        for i in range(n_rotors):
            s = speeds[i]
            clipped[i] = 0.0 if s < 0.0 else (max_speed if s > max_speed else s)
            total += clipped[i]
        if not total <= n_rotors * max_speed:
            return RAISES, k, landed
        held[:] = clipped
        if still_air:
            landed = advance_plain(x, rotor_speed, landed, held, zeros, zeros, dt, lag, constants)
        else:
            start = k * sub_steps
            landed = advance_plain(x, rotor_speed, landed, held, air[start:start + sub_steps],
                                   force[start:start + sub_steps], dt, lag, constants)
        if outside(x[0], x[1], x[2], x[6], x[7], x[8], x[9], fence_min, fence_max, max_tilt):
            return LIMIT, k + 1, landed
    return DONE, steps, landed


# -- what the compiled loop flies, and its arguments -----------------------------------------

_POSITION_KINDS = {FipdController: FIPD, IpdController: IPD, FuzzyPidController: FUZZY_PID}
_ESTIMATOR_KINDS = {LowPassFilter: LOWPASS, PassThrough: RAW, ParabolicWindowFilter: ALGEBRAIC}
_WIND_MODELS = (Wind, AirVelocityWind, RotorsForceWind)


def plan(engine) -> str | None:
    """Why ``engine`` (fresh, built from its RunSpec) cannot fly on the compiled loop, or
    None when it can."""
    spec = engine.spec
    if spec.record:
        return 'a recorded time series (record) is flown by the Python loop'
    if engine._switches:
        return 'timed controller swaps are flown by the Python loop'
    if engine._outages:
        return 'odometry outages (the failsafes) are flown by the Python loop'
    if engine.command_delay_ns:
        return 'a command delay is flown by the Python loop'
    plant_loop = engine.plant
    if plant_loop.odometry_period_ns != plant_loop.period_ns:
        return 'odometry faster than the control rate is flown by the Python loop'
    controller = engine.position.controller
    kind = _POSITION_KINDS.get(type(controller))
    if kind is None:
        return f'position controller {controller.name!r} is not compiled'
    if kind != FUZZY_PID:
        filters = [e._filter for e in controller._estimators]
        kinds = {type(f) for f in filters}
        if len(kinds) != 1 or next(iter(kinds)) not in _ESTIMATOR_KINDS:
            return 'this estimator is not compiled'
    attitude = engine.attitude.controller
    if type(attitude) not in (AttitudeController, MavPidAttitudeController):
        return f'attitude controller {getattr(attitude, "name", type(attitude).__name__)!r} is not compiled'
    if type(plant_loop.plant.wind) not in _WIND_MODELS:
        return f'wind model {plant_loop.plant.wind.name!r} is not compiled'
    given = attitude.mixer.rotor_count if type(attitude) is AttitudeController else 4
    if plant_loop.plant._rotor_speed.shape[0] != given:
        return 'the plant and the attitude law have different rotor counts'
    return None


_reference_tables: dict = {}


def reference_table(trajectory, period_ns: int, steps: int) -> np.ndarray:
    """The trajectory's reference at every control instant, as the engine samples it:
    (steps, 14) of position, orientation, velocity, acceleration, yaw rate. Kept per
    trajectory for the process (a grid flies the same one many times)."""
    try:
        key = (trajectory, period_ns, steps)
        hash(key)
    except TypeError:
        key = None
    table = _reference_tables.get(key) if key is not None else None
    if table is None:
        table = np.empty((steps, 14))
        for k in range(steps):
            r = trajectory.sample(k * period_ns)
            table[k, 0:3] = r.position_m
            table[k, 3:7] = r.orientation_wxyz
            table[k, 7:10] = r.velocity_m_s
            table[k, 10:13] = r.acceleration_m_s2
            table[k, 13] = r.angular_velocity_rad_s[2]
        table.setflags(write=False)
        if key is not None:
            if len(_reference_tables) > 64:
                _reference_tables.clear()
            _reference_tables[key] = table
    return table


def wind_samples(plant, steps: int, sub_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Air velocity and external force at every RK4 stage of the run, as
    ``Quadrotor.advance`` samples them period by period (one call here)."""
    starts = plant.physics_period_ns * np.arange(steps * sub_steps)
    times_s = (starts[:, None] + plant._stage_offsets_ns[None, :]) / NS_PER_S
    air, force = plant.wind.sample(times_s)
    return np.ascontiguousarray(air), np.ascontiguousarray(force)


@dataclass
class Prepared:
    """One run's arguments to ``fly`` (everything but the per-run scratch)."""

    args: tuple
    sums: np.ndarray


def prepare(engine) -> Prepared:
    """``fly``'s arguments from the engine's own loop cores (their parameters and
    initial states) and its plant, whose state the run updates in place."""
    plant_loop = engine.plant
    quad = plant_loop.plant
    sub_steps = plant_loop.period_ns // quad.physics_period_ns
    still_air = type(quad.wind) is Wind
    if still_air:
        air = force = np.zeros((1, 3, 3))
    else:
        air, force = wind_samples(quad, engine.steps, sub_steps)
    sensor = plant_loop.sensor
    noisy = sensor._noise is not None
    sigma = sensor._sigma if noisy else np.zeros((4, 3))
    half_width = sensor._half_width if noisy else np.zeros((4, 3))
    refs = reference_table(engine.trajectory, engine.period_ns, engine.steps)

    controller = engine.position.controller
    loop = controller.loop
    kind = _POSITION_KINDS[type(controller)]
    law = np.zeros((6, 3))
    stages = np.zeros((3, 1))
    history = np.zeros((3, 1))
    weights = np.zeros((3, 1))
    estimator = LOWPASS
    if kind == FUZZY_PID:
        law[2] = controller._ki
        law[3] = controller._limit
        schedulers = controller._schedulers
    else:
        law[0] = controller.gain_lambda
        filters = [e._filter for e in controller._estimators]
        estimator = _ESTIMATOR_KINDS[type(filters[0])]
        if estimator == LOWPASS:
            law[1] = [f.time_constant_s for f in filters]
            stages = np.array([f._stages for f in filters], dtype=np.float64)
        elif estimator == ALGEBRAIC:
            lengths = [len(f._weights) for f in filters]
            weights = np.zeros((3, max(lengths)))
            history = np.zeros((3, max(lengths)))
            for k, f in enumerate(filters):
                weights[k, :lengths[k]] = f._weights
                history[k, :lengths[k]] = f._history
        if kind == IPD:
            law[4] = controller._kp_fixed
            law[5] = controller._kd_fixed
            schedulers = None
        else:
            schedulers = controller._schedulers
    # FiPD and Fuzzy PID: the schedulers' own tables (iPD: the shapes alone).
    from fmfc_ros.control.fuzzy import UNIT_SCALING, FuzzyGainScheduler
    tables = schedulers[0] if schedulers else FuzzyGainScheduler(UNIT_SCALING)
    scaling = np.array([[s.scaling.error_scale, s.scaling.error_rate_scale, s.scaling.kp_scale,
                         s.scaling.kd_scale] for s in schedulers] if schedulers else np.ones((3, 4)),
                       dtype=np.float64)
    p = np.zeros(12)
    p[P_GRAVITY] = loop.gravity_m_s2
    p[P_CONTACT] = loop.contact_height_m
    p[P_MARGIN] = loop.ground_idle_margin_m
    p[P_MAX_TILT] = loop.max_tilt_rad
    p[P_MAX_THRUST] = loop.max_thrust_n
    p[P_MIN_AIRBORNE] = loop.min_airborne_thrust_n
    p[P_YAW_GAIN] = loop.yaw_rate_gain_1_s
    p[P_YAW_MAX] = loop.max_yaw_rate_rad_s
    p[P_MASS] = loop.nominal_mass_kg
    p[P_GROUND_IDLE] = 1.0 if controller.ground_idle else 0.0
    p[P_KIND] = kind
    p[P_ESTIMATOR] = estimator
    ps = np.zeros(POSITION_STATE_SIZE)
    pn = np.zeros(2, dtype=np.int64)
    # The ring buffers' last written slot and length per axis (the algebraic estimator).
    heads = np.ones((2, 3), dtype=np.int64)
    if estimator == ALGEBRAIC:
        heads[1] = lengths
        heads[0] = [f._head for f in filters]

    attitude = engine.attitude.controller
    an = np.zeros(2, dtype=np.int64)
    integral = np.zeros(3)
    integral[:len(attitude.integral)] = attitude.integral
    if type(attitude) is MavPidAttitudeController:
        akind = MAV_PID
        mav, rows, inertia = attitude._gain_vector, attitude._rows_array, attitude._inertia_array
        mav_max_speed = attitude._max_speed
        gains, inverse, cf, top, boost = np.zeros((4, 3)), np.zeros((4, 4)), np.ones(4), 0.0, 0.0
    else:
        akind = PID
        gains = attitude._gain_rows
        mixer = attitude.mixer
        inverse, cf = mixer._inverse_rows, mixer._cf
        top, boost = float(mixer._max_thrust), float(mixer.max_collective_boost_n)
        mav, rows, inertia, mav_max_speed = np.zeros(8), np.zeros((4, 4)), np.ones(3), 0.0
    safety = plant_loop.config.safety
    sums = np.zeros(11)
    args = (engine.steps, engine.period_ns, quad._x, quad._rotor_speed, quad._landed, quad._dt_s,
            quad._lag_plain, quad._constants_plain, float(quad._max_speed), air, force,
            still_air, sub_steps, noisy, sensor._rng, sigma, half_width, refs,
            p, law, ps, pn, stages, history, weights, heads, scaling, tables._in_sets,
            tables._out_sets, tables._kp_rules, tables._kd_rules, float(tables._out_low),
            float(tables._out_high),
            akind, gains, integral, an, inverse, cf, top, boost, mav, rows, inertia, mav_max_speed,
            np.array(safety.geofence_min_m, dtype=np.float64),
            np.array(safety.geofence_max_m, dtype=np.float64), float(safety.max_tilt_rad), sums)
    return Prepared(args, sums)


def finish(engine, prepared: Prepared, status: int, flown: int, landed: bool) -> None:
    """The run's outcome into the engine, as if ``Engine.step`` had flown it: the plant's
    time and landed flag (its state arrays were flown in place), the metrics, the
    refused inputs and why it ended."""
    quad = engine.plant.plant
    quad._landed = bool(landed)
    quad.stamp_ns = flown * engine.period_ns
    sums = prepared.sums
    metrics = engine.metrics
    metrics.sums[:] = sums[0:7]
    metrics._n = int(sums[7])
    metrics._last_stamp_ns = (metrics._n - 1) * engine.period_ns if metrics._n else None
    engine.compiled_refused = int(sums[10])
    engine.steps_flown = flown
    engine.end_reason = engine.plant.violation() if status == LIMIT else None


def warm_up(engine) -> None:
    """Compile ``fly`` for the argument types of ``engine``'s run, or load it from numba's
    cache (``make install`` fills it: ``engine.precompile``), before a run's clock starts.
    Every run the loop flies has the same types, so this happens once per process."""
    if not fly.signatures:
        import numba
        fly.compile(tuple(numba.typeof(a) for a in prepare(engine).args))


def fly_prepared(prepared: Prepared) -> tuple[int, int, bool]:
    """One prepared run (``fly`` releases the GIL: threads fly runs side by side)."""
    status, flown, landed = fly(*prepared.args)
    return int(status), int(flown), bool(landed)
