"""A plant of someone else's, for the simulator-contract test (docs/simulator_contract.md).

It uses no code of this package and ROS's default QoS everywhere: its own rigid-body
model (explicit Euler at 1 kHz, rotors without lag, a flat floor), the published
constants of the AscTec Hummingbird ("+" quadrotor) or, with AIRFRAME hexa, of the
AscTec Firefly (six rotors, RotorS's firefly.xacro), and the contract's topics. In lockstep it publishes
/clock and odometry for t_k, waits for the command/motor_speed stamped t_k, applies it
for one 10 ms period, and repeats; at the end it prints one JSON line with what it flew. With LOSE_AT_S it drops the first
motor command stamped LOSE_AT_S as if the network had lost it, so that the command must
come again after the contract's resend.

    python test/foreign_plant.py NAMESPACE DURATION_S [LOSE_AT_S [AIRFRAME]]

AIRFRAME is quad (default) or hexa; LOSE_AT_S -1 loses nothing.
"""
import json
import math
import sys
import time

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

GRAVITY = 9.81
# Per airframe: mass (kg), inertia (kg m^2), arm angles from body x (deg), arm (m), spin
# directions (+1 counter-clockwise), C_f (N s^2), C_m (m), resting height of the CoG (m).
AIRFRAMES = {
    'quad': (0.716, [0.007, 0.007, 0.012], [0, 90, 180, 270], 0.17, [-1, 1, -1, 1],
             8.54858e-06, 0.016, 0.06),
    'hexa': (1.53, [0.0347563, 0.0458929, 0.0977], [30, 90, 150, 210, 270, 330], 0.215,
             [1, -1, 1, -1, 1, -1], 8.54858e-06, 0.016, 0.08),
}
PERIOD_NS, SUBSTEPS = 10_000_000, 10
RESEND_AFTER_S = 0.5                  # wall time without the step's command


def quat_to_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class Plant:
    def __init__(self, airframe):
        (self.mass, inertia, angles_deg, arm, directions, self.cf, self.cm,
         self.floor_z) = AIRFRAMES[airframe]
        self.inertia = np.array(inertia)
        angles = np.radians(angles_deg)
        self.hub_x, self.hub_y = arm * np.cos(angles), arm * np.sin(angles)
        self.directions = np.array(directions, dtype=float)
        self.p = np.array([0.0, 0.0, self.floor_z])
        self.v = np.zeros(3)
        self.q = np.array([1.0, 0.0, 0.0, 0.0])
        self.w = np.zeros(3)
        self.omega = np.zeros(len(angles))

    def step(self, dt):
        thrusts = self.cf * self.omega ** 2
        # Lever arms of the thrusts, and each rotor's drag torque against its spin.
        torque = np.array([self.hub_y @ thrusts, -self.hub_x @ thrusts,
                           -self.cm * (self.directions @ thrusts)])
        r = quat_to_matrix(self.q)
        accel = r @ np.array([0.0, 0.0, thrusts.sum() / self.mass]) - np.array([0.0, 0.0, GRAVITY])
        self.v += accel * dt
        self.p += self.v * dt
        if self.p[2] <= self.floor_z:                   # resting on the floor
            self.p[2], self.v[:] = self.floor_z, np.maximum(self.v, 0.0) * [0, 0, 1]
            if thrusts.sum() < self.mass * GRAVITY:
                self.w[:] = 0.0
        self.w += (torque - np.cross(self.w, self.inertia * self.w)) / self.inertia * dt
        w, x, y, z = self.q
        p, q_, r_ = self.w
        dq = 0.5 * np.array([-x * p - y * q_ - z * r_, w * p + y * r_ - z * q_,
                             w * q_ + z * p - x * r_, w * r_ + x * q_ - y * p])
        self.q = self.q + dq * dt
        self.q /= np.linalg.norm(self.q)


def odometry(plant, stamp_ns, child):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.header.frame_id, msg.child_frame_id = 'world', child
    pos, ori = msg.pose.pose.position, msg.pose.pose.orientation
    pos.x, pos.y, pos.z = (float(v) for v in plant.p)
    ori.w, ori.x, ori.y, ori.z = (float(v) for v in plant.q)
    v_body = quat_to_matrix(plant.q).T @ plant.v       # twist in the body frame (REP-103)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = (float(v) for v in v_body)
    ang.x, ang.y, ang.z = (float(v) for v in plant.w)
    return msg


def publish_step(plant, stamp, namespace, clock_pub, odom_pub, truth_pub):
    clock_pub.publish(Clock(clock=odometry(plant, stamp, '').header.stamp))
    odom_pub.publish(odometry(plant, stamp, f'{namespace.strip("/")}/odometry_sensor1'))
    truth_pub.publish(odometry(plant, stamp, f'{namespace.strip("/")}/base_link'))


def main():
    namespace, duration_s = sys.argv[1], float(sys.argv[2])
    lose_ns = round(float(sys.argv[3]) * 1e9) if len(sys.argv) > 3 else None
    airframe = sys.argv[4] if len(sys.argv) > 4 else 'quad'
    plant = Plant(airframe)
    names = [f'rotor_{i}' for i in range(len(plant.omega))]
    lost, wrong = [], []
    rclpy.init()
    node = rclpy.create_node('my_plant', namespace=namespace)
    clock_pub = node.create_publisher(Clock, '/clock', 10)
    odom_pub = node.create_publisher(Odometry, 'odometry_sensor1/odometry', 10)
    truth_pub = node.create_publisher(Odometry, 'ground_truth/odometry', 10)
    commands = {}

    def on_command(msg):
        if list(msg.name) != names:
            wrong.append(list(msg.name))
        else:
            stamp_ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if stamp_ns == lose_ns and not lost:
                lost.append(stamp_ns)
                return
            commands[stamp_ns] = list(msg.velocity)
    node.create_subscription(JointState, 'command/motor_speed', on_command, 10)
    # Start order (the contract): t = 0 only once both controllers, the trajectory
    # generator and the recorder can hear us, and the attitude controller can be heard.
    deadline = time.monotonic() + 60.0
    while (odom_pub.get_subscription_count() < 2 or clock_pub.get_subscription_count() < 3
           or truth_pub.get_subscription_count() < 1
           or node.count_publishers(f'{namespace}/command/motor_speed') < 1):
        if time.monotonic() > deadline:
            raise SystemExit('the graph never matched the plant\'s topics')
        rclpy.spin_once(node, timeout_sec=0.05)
    # The counts above cannot say which node matched (the recorder subscribes to the
    # odometry too, a node may hold two /clock subscriptions): once, a subscriber that had
    # not matched yet missed t = 0 and the loop never started. So, as the contract says,
    # a step's clock, odometry and ground truth go out again until its command comes
    # (the package's nodes ignore exact repeats).
    heights, stamp, resent = [], 0, 0
    while stamp <= int(duration_s * 1e9):
        waited = sent = time.monotonic()
        publish_step(plant, stamp, namespace, clock_pub, odom_pub, truth_pub)
        while stamp not in commands:
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() - sent > RESEND_AFTER_S:
                publish_step(plant, stamp, namespace, clock_pub, odom_pub, truth_pub)
                sent, resent = time.monotonic(), resent + 1
            if time.monotonic() - waited > 120.0:
                raise SystemExit(f'no motor command for t = {stamp / 1e9:.2f} s')
        plant.omega = np.clip(np.array(commands.pop(stamp)), 0.0, 838.0)
        for _ in range(SUBSTEPS):
            plant.step(PERIOD_NS / SUBSTEPS / 1e9)
        heights.append((stamp / 1e9, float(plant.p[2]), float(math.hypot(plant.p[0], plant.p[1]))))
        stamp += PERIOD_NS
    print(json.dumps({'samples': len(heights), 'heights': heights[::10], 'resent': resent,
                      'lost': lost, 'wrong_names': wrong[:3]}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
