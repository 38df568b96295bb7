"""The plant's loop: the vehicle, its odometry sensor, when rotor commands take effect, and
the safety limits (sim_node and the engine call it).

- ``measure()`` is the odometry of the current instant (the sensor's noise draws advance
  once per call, so every instant that is published, or would be, is measured once);
  ``truth()`` the exact state, computed once per instant.
- ``command(speeds, from_ns)`` takes effect at ``from_ns`` (default: now) and is held until
  the next one, as a motor controller holds its set-point: lockstep applies each command at
  its own instant, real time when it arrives, the engine's ``command_delay_s`` that much
  after the odometry it was computed from.
- ``advance_period`` flies one control period; with odometry faster than the control rate
  (``odometry_rate_multiplier``) it stops at each instant in between for the caller to
  measure (and publish) odometry and ground truth there.
- ``violation()`` says why the state left the safety limits (sim_node/safety.py), with the
  time, or None.
"""
from __future__ import annotations

import collections
from typing import Callable

import numpy as np

from fmfc_ros.model.samples import OdometrySample, seconds
from sim_node.config import SimConfig


class PlantLoop:
    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.plant = config.build_plant()
        self.sensor = config.build_sensor()
        self.period_ns = config.control_period_ns
        self.odometry_period_ns = config.odometry_period_ns
        self.physics_period_ns = self.plant.physics_period_ns
        self._pending: collections.deque[tuple[int, tuple[float, ...]]] = collections.deque()
        self.held_speeds: tuple[float, ...] = (0.0,) * self.plant.rotor_count
        self._truth: OdometrySample | None = None
        self.measured_truth: OdometrySample | None = None

    @property
    def stamp_ns(self) -> int:
        return self.plant.stamp_ns

    def truth(self) -> OdometrySample:
        """The exact state at the current instant (computed once per instant)."""
        if self._truth is None or self._truth.stamp_ns != self.plant.stamp_ns:
            self._truth = self.plant.ground_truth()
        return self._truth

    def measure(self) -> OdometrySample:
        """The odometry sensor's reading of the current instant (``measured_truth`` keeps
        the exact state it was read from: real time publishes it after the plant moved on)."""
        self.measured_truth = self.truth()
        return self.sensor.measure(self.measured_truth)

    def air_velocity_m_s(self, stamp_ns: int | None = None) -> np.ndarray:
        return self.plant.air_velocity_m_s(stamp_ns)

    def command(self, speeds, from_ns: int | None = None) -> None:
        """Rotor speeds (rad/s) in effect from ``from_ns`` (default now) until the next."""
        start = self.plant.stamp_ns if from_ns is None else from_ns
        if start <= self.plant.stamp_ns and not self._pending:
            self.held_speeds = tuple(speeds)
        else:
            self._pending.append((start, tuple(speeds)))

    def advance_to(self, end_ns: int) -> None:
        """Integrate to ``end_ns`` (a whole physics step), each command from its time."""
        while self.plant.stamp_ns < end_ns:
            while self._pending and self._pending[0][0] <= self.plant.stamp_ns:
                self.held_speeds = self._pending.popleft()[1]
            until = min(end_ns, self._pending[0][0]) if self._pending else end_ns
            self.plant.advance(self.held_speeds, until - self.plant.stamp_ns)

    def advance_period(self, at_instant: Callable[[], None] | None = None) -> None:
        """One control period; ``at_instant()`` at each odometry instant strictly inside."""
        step = self.odometry_period_ns
        for j in range(self.period_ns // step):
            if j and at_instant is not None:
                at_instant()
            self.advance_to(self.plant.stamp_ns + step)

    def violation(self) -> str | None:
        """Why the current state is outside the safety limits (with the time), or None."""
        truth = self.truth()
        reason = self.config.safety.violation(truth.position_m, truth.orientation_wxyz)
        return None if reason is None else f'{reason} at t = {seconds(truth.stamp_ns):.3f} s'
