"""Fly the vehicle to a point, then along waypoints: any rclpy node, default QoS."""
import rclpy
from rclpy.duration import Duration
from geometry_msgs.msg import PoseStamped, Transform
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

rclpy.init()
node = rclpy.create_node('my_reference', parameter_overrides=[
    rclpy.parameter.Parameter('use_sim_time', value=True)])     # follow the simulator's clock
pose = node.create_publisher(PoseStamped, '/hummingbird/command/pose', 10)
path = node.create_publisher(MultiDOFJointTrajectory, '/hummingbird/command/trajectory', 10)
goal = PoseStamped()                                            # stamp 0: in force at once
goal.header.frame_id, goal.pose.position.z, goal.pose.orientation.w = 'world', 1.0, 1.0
while node.get_clock().now().nanoseconds < 8e9:                 # for 8 s of sim time, send it
    pose.publish(goal)                                          # again and again: a subscriber
    rclpy.spin_once(node, timeout_sec=0.1)                      # that matches late still hears it
while path.get_subscription_count() < 2:                        # the controller and the recorder
    rclpy.spin_once(node, timeout_sec=0.1)

waypoints = MultiDOFJointTrajectory(joint_names=['base_link'])  # times from now, RotorS-style
for k, (x, y) in enumerate([(1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], start=1):
    point = MultiDOFJointTrajectoryPoint(transforms=[Transform()])
    point.transforms[0].translation.x, point.transforms[0].translation.y = x, y
    point.transforms[0].translation.z, point.transforms[0].rotation.w = 1.0, 1.0
    point.time_from_start.sec = 4 * k
    waypoints.points.append(point)
path.publish(waypoints)
if not path.wait_for_all_acked(Duration(seconds=10)):           # delivered before we leave
    raise SystemExit('my_reference: the waypoints were not acknowledged within 10 s')
node.destroy_node()
rclpy.shutdown()
