"""The failsafe both controllers fall back on when an input goes stale: level attitude,
the heading held, and a controlled descent at ``failsafe.descent_rate_m_s``.

The thrust that held the vehicle up before the input went stale is the best estimate of
the hover thrust (it carries a payload the controller had adapted to), so the failsafe
keeps a low-pass of the vertical component of every normal command, ``T cos(roll)
cos(pitch)``, and descends from it:

- with a measured vertical velocity (the attitude controller, whose odometry still
  arrives when the position controller is gone), closed loop:
  ``T = T_hover (1 + (a_ff + k_v (v_d - v_z) + k_i int(v_d - v_z)) / g) / (cos(roll)
  cos(pitch))``, with the descent velocity ``v_d`` ramping to ``-descent_rate`` at
  ``descent_accel``, ``a_ff`` its slope and ``k_i = k_v^2 / 4`` (critical damping of the
  velocity loop), so an error in the hover estimate costs no descent rate; on the ground (below the contact height plus a margin, not climbing) the
  thrust goes to zero;
- without one (the position controller, whose odometry is what went stale), open loop:
  ``T = T_hover (1 + a_ff / g)``, i.e. the same ramp with no feedback; once the descent
  from the last known height should have ended (plus ``failsafe.landed_margin_s``) the
  thrust goes to zero.

No rclpy here: the nodes and the tests drive it with samples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from fmfc_ros.model.samples import AttitudeThrustCommand, nanoseconds, seconds
from fmfc_ros.params.spec import Spec, read_params

FAILSAFE_SPECS = (
    Spec('failsafe.stale_after_s', 'float', 'sim time without a fresh input after which the '
         'failsafe takes over', 's', low=0.0, low_open=True, high=60.0),
    Spec('failsafe.descent_rate_m_s', 'float', 'vertical speed of the controlled descent', 'm/s',
         low=0.0, low_open=True, high=5.0),
    Spec('failsafe.descent_accel_m_s2', 'float', 'how fast the descent speed is reached', 'm/s^2',
         low=0.0, low_open=True, high=5.0),
    Spec('failsafe.velocity_gain_1_s', 'float', 'closed-loop descent: vertical velocity gain',
         '1/s', low=0.0, high=20.0),
    Spec('failsafe.hover_filter_s', 'float', 'time constant of the hover-thrust estimate', 's',
         low=0.0, low_open=True, high=60.0),
    Spec('failsafe.landed_margin_s', 'float', 'open-loop descent: time past the expected '
         'touch-down before the thrust is cut', 's', low=0.0, high=600.0),
)


@dataclass(frozen=True)
class FailsafeConfig:
    stale_after_ns: int
    descent_rate_m_s: float
    descent_accel_m_s2: float
    velocity_gain_1_s: float
    hover_filter_s: float
    landed_margin_s: float
    gravity_m_s2: float
    max_thrust_n: float
    contact_height_m: float
    ground_margin_m: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str, gravity_m_s2: float,
                    max_thrust_n: float, contact_height_m: float,
                    ground_margin_m: float = 0.03) -> 'FailsafeConfig':
        v = read_params(FAILSAFE_SPECS, params, where, allow_unknown=True)
        return cls(nanoseconds(v['failsafe.stale_after_s']), v['failsafe.descent_rate_m_s'],
                   v['failsafe.descent_accel_m_s2'], v['failsafe.velocity_gain_1_s'],
                   v['failsafe.hover_filter_s'], v['failsafe.landed_margin_s'], gravity_m_s2,
                   max_thrust_n, contact_height_m, ground_margin_m)


class DescentFailsafe:
    """Hover-thrust estimate in normal flight; level descent once engaged."""

    def __init__(self, config: FailsafeConfig) -> None:
        self.config = config
        self.hover_thrust_n = 0.0
        self._last_observed_ns: int | None = None
        self.last_yaw_rad = 0.0
        self.engaged_at_ns: int | None = None
        self.engagements = 0
        self._height_m: float | None = None
        self.landed = False
        self._velocity_integral = 0.0
        self._last_command_ns: int | None = None

    @property
    def engaged(self) -> bool:
        return self.engaged_at_ns is not None

    def is_stale(self, last_input_ns: int | None, now_ns: int) -> bool:
        """An input last seen at ``last_input_ns`` is stale at ``now_ns`` (never before the
        first one: a vehicle that never had it is not flying on it)."""
        return last_input_ns is not None and now_ns - last_input_ns > self.config.stale_after_ns

    def observe(self, command: AttitudeThrustCommand) -> None:
        """Track the hover thrust and heading from a normal command."""
        values = (command.thrust_n, command.roll_rad, command.pitch_rad, command.yaw_rad)
        # A finite sum has finite terms; only a non-finite one needs the terms one by one.
        if not math.isfinite(sum(values)) and not all(math.isfinite(v) for v in values):
            return
        vertical = command.thrust_n * math.cos(command.roll_rad) * math.cos(command.pitch_rad)
        # What the rotors can give bounds what can have held the vehicle up.
        vertical = min(max(vertical, 0.0), self.config.max_thrust_n)
        if self._last_observed_ns is None:
            self.hover_thrust_n = vertical
        else:
            dt = max(0.0, seconds(command.stamp_ns - self._last_observed_ns))
            alpha = 1.0 - math.exp(-dt / self.config.hover_filter_s)
            self.hover_thrust_n += alpha * (vertical - self.hover_thrust_n)
        self._last_observed_ns = command.stamp_ns
        self.last_yaw_rad = command.yaw_rad

    def engage(self, now_ns: int, height_m: float | None = None) -> None:
        """Start the descent at ``now_ns`` (from ``height_m`` if known, for the open loop)."""
        if self.engaged:
            return
        self.engaged_at_ns = now_ns
        self.engagements += 1
        self._height_m = height_m
        self.landed = self.hover_thrust_n <= 0.0
        self._velocity_integral = 0.0
        self._last_command_ns = now_ns

    def release(self) -> None:
        self.engaged_at_ns = None
        self.landed = False

    def _profile(self, now_ns: int) -> tuple[float, float]:
        """(desired vertical velocity, its slope) t seconds into the descent."""
        c = self.config
        t = max(0.0, seconds(now_ns - (self.engaged_at_ns or now_ns)))
        ramp_s = c.descent_rate_m_s / c.descent_accel_m_s2
        if t < ramp_s:
            return -c.descent_accel_m_s2 * t, -c.descent_accel_m_s2
        return -c.descent_rate_m_s, 0.0

    def expected_landing_s(self) -> float | None:
        """Open loop: seconds from engagement to touch-down, from the last known height."""
        if self._height_m is None:
            return None
        c = self.config
        drop = max(0.0, self._height_m - c.contact_height_m)
        ramp_s = c.descent_rate_m_s / c.descent_accel_m_s2
        ramp_drop = 0.5 * c.descent_rate_m_s * ramp_s
        if drop <= ramp_drop:
            return math.sqrt(2.0 * drop / c.descent_accel_m_s2)
        return ramp_s + (drop - ramp_drop) / c.descent_rate_m_s

    def command(self, now_ns: int, vertical_velocity_m_s: float | None = None,
                height_m: float | None = None, tilt_cos: float = 1.0) -> AttitudeThrustCommand:
        """The failsafe command at ``now_ns``; closed loop when the vertical velocity (and
        height, for touch-down) are measured, open loop otherwise."""
        if not self.engaged:
            self.engage(now_ns)
        c = self.config
        v_d, a_ff = self._profile(now_ns)
        if vertical_velocity_m_s is not None and math.isfinite(vertical_velocity_m_s):
            if (height_m is not None and math.isfinite(height_m)
                    and height_m < c.contact_height_m + c.ground_margin_m
                    and vertical_velocity_m_s <= 0.05):
                self.landed = True
            # Beyond 5 m/s the thrust saturates anyway (k_v 4 /s: 2 g); the clamp also keeps
            # absurd odometry from overflowing the arithmetic.
            error = max(-5.0, min(5.0, v_d - vertical_velocity_m_s))
            dt = max(0.0, seconds(now_ns - self._last_command_ns))
            k_i = 0.25 * c.velocity_gain_1_s ** 2
            if k_i > 0.0:
                # Anti-windup: the integral alone never asks for more than +-0.5 g.
                limit = 0.5 * c.gravity_m_s2 / k_i
                self._velocity_integral = max(-limit, min(limit, self._velocity_integral + error * dt))
            accel = a_ff + c.velocity_gain_1_s * error + k_i * self._velocity_integral
            tilt = max(0.5, min(1.0, tilt_cos)) if math.isfinite(tilt_cos) else 1.0
            thrust = self.hover_thrust_n * (1.0 + accel / c.gravity_m_s2) / tilt
        else:
            landing = self.expected_landing_s()
            elapsed = seconds(now_ns - self.engaged_at_ns)
            if landing is not None and elapsed > landing + c.landed_margin_s:
                self.landed = True
            thrust = self.hover_thrust_n * (1.0 + a_ff / c.gravity_m_s2)
        self._last_command_ns = now_ns
        if self.landed:
            thrust = 0.0
        thrust = min(max(thrust, 0.0), c.max_thrust_n) if math.isfinite(thrust) else 0.0
        return AttitudeThrustCommand(now_ns, 0.0, 0.0, self.last_yaw_rad, thrust)

    def internals(self) -> dict[str, float]:
        return {'failsafe': float(self.engaged), 'failsafe_landed': float(self.landed),
                'hover_thrust': self.hover_thrust_n}


FAILSAFE_INTERNALS = ('failsafe', 'failsafe_landed', 'hover_thrust')
