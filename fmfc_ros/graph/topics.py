"""The graph's topics and the QoS every node asks for, as parameters (``topics.*``,
``qos.*`` in config/topics.yaml): one home for each name, so that a bridge to RotorS's
mav_msgs graph only has to map types.

Topic names are relative to the node's namespace (``/hummingbird/...`` by default), as
RotorS's are under ``mav_name``; ``/clock`` is global. The QoS settings say what the
subscriptions request (``fmfc_ros.runtime.qos`` turns them into rclpy profiles). No ROS
here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from fmfc_ros.params.spec import Spec, read_params

QOS_DEPTH_SPEC = Spec('qos.depth', 'int', 'history depth of every publisher and subscription',
                      '', low=1, high=100_000)
ODOMETRY_RELIABILITY_SPEC = Spec(
    'qos.odometry_reliability', 'str', 'reliability the odometry subscriptions request: '
    'best_effort also accepts sensor-data publishers (a lost sample is skipped: in lockstep the '
    'simulator sends it again, lockstep.resend_after_s)', choices=('reliable', 'best_effort'))

TOPIC_DESCRIPTIONS = {
    'odometry': 'noisy odometry (nav_msgs/Odometry)',
    'ground_truth': 'exact odometry (nav_msgs/Odometry)',
    'wind_speed': 'air velocity, world frame (geometry_msgs/Vector3Stamped)',
    'motor_speed': 'rotor speed command (sensor_msgs/JointState)',
    'trajectory': 'reference trajectory (trajectory_msgs/MultiDOFJointTrajectory)',
    'pose': 'set point (geometry_msgs/PoseStamped)',
    'attitude_thrust': 'roll, pitch, yaw, thrust command (sensor_msgs/JointState)',
    'controller_state': 'position controller internals (sensor_msgs/JointState)',
    'attitude_state': 'attitude controller internals (sensor_msgs/JointState)',
    'metrics': 'online ISE / ISCI (diagnostic_msgs/DiagnosticArray)',
    'lockstep_ready': 'lockstep start handshake (std_msgs/String)',
}
TOPIC_SPECS = tuple(Spec(f'topics.{key}', 'str', f'topic name of the {text}, relative to the '
                         'namespace') for key, text in TOPIC_DESCRIPTIONS.items())


def topic_names(params: Mapping[str, Any], where: str) -> dict[str, str]:
    """Every topic key's name (``topics.<key>``), by key."""
    values = read_params(TOPIC_SPECS, params, where, allow_unknown=True)
    return {name.removeprefix('topics.'): value for name, value in values.items()}


@dataclass(frozen=True)
class QosSettings:
    """What a node's publishers and subscriptions ask for (``qos.*``)."""

    depth: int
    #: Whether the odometry subscriptions accept best-effort publishers.
    odometry_best_effort: bool

    @classmethod
    def from_params(cls, params: Mapping[str, Any], where: str,
                    odometry: bool = False) -> 'QosSettings':
        """``odometry``: the node reads odometry (and so declares its reliability)."""
        values = read_params(qos_specs(odometry), params, where, allow_unknown=True)
        return cls(values['qos.depth'],
                   values.get('qos.odometry_reliability') == 'best_effort')


def qos_specs(odometry: bool = False) -> tuple[Spec, ...]:
    """The QoS settings a node declares (the odometry's reliability if it reads odometry)."""
    return (QOS_DEPTH_SPEC,) + ((ODOMETRY_RELIABILITY_SPEC,) if odometry else ())


def topic_and_qos_specs(odometry: bool = False) -> tuple[Spec, ...]:
    """What every node declares: the QoS settings and the topic names."""
    return qos_specs(odometry) + TOPIC_SPECS
