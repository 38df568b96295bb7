"""Plain data carried between the parts of the loop, mirroring the ROS messages.

Each class holds exactly what its message carries (float64 fields, integer nanosecond
stamps), so passing a sample in-process and sending it over DDS give the same numbers:
``fmfc_ros.messages.wire`` converts samples to messages and back without loss.
Quaternions are (w, x, y, z) here and reordered to ROS's (x, y, z, w) at the boundary.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NS_PER_S = 1_000_000_000


def seconds(t_ns: int) -> float:
    return t_ns / NS_PER_S


def nanoseconds(t_s: float) -> int:
    return int(round(t_s * NS_PER_S))


@dataclass(frozen=True)
class OdometrySample:
    """nav_msgs/Odometry: pose in the world frame, twist in the body frame (RotorS)."""

    stamp_ns: int
    position_m: tuple[float, float, float]
    orientation_wxyz: tuple[float, float, float, float]
    linear_velocity_body_m_s: tuple[float, float, float]
    angular_velocity_body_rad_s: tuple[float, float, float]


@dataclass(frozen=True)
class ReferenceSample:
    """One trajectory_msgs/MultiDOFJointTrajectoryPoint for time ``stamp_ns``."""

    stamp_ns: int
    position_m: tuple[float, float, float]
    orientation_wxyz: tuple[float, float, float, float]
    velocity_m_s: tuple[float, float, float]
    angular_velocity_rad_s: tuple[float, float, float]
    acceleration_m_s2: tuple[float, float, float]
    angular_acceleration_rad_s2: tuple[float, float, float]


@dataclass(frozen=True)
class AttitudeThrustCommand:
    """sensor_msgs/JointState [roll, pitch, yaw, thrust] in ``position`` (rad, rad, rad, N)."""

    stamp_ns: int
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    thrust_n: float
    yaw_rate_rad_s: float = 0.0  # desired yaw rate (mav_pid's input); today's PID ignores it


@dataclass(frozen=True)
class MotorSpeedCommand:
    """sensor_msgs/JointState rotor_0..rotor_{N-1} with ``velocity`` in rad/s (one per rotor)."""

    stamp_ns: int
    rotor_speed_rad_s: tuple[float, float, float, float]

    def as_array(self) -> np.ndarray:
        return np.array(self.rotor_speed_rad_s, dtype=np.float64)
