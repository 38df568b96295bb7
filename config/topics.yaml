# Topic names (relative: they live under the node's namespace, default /hummingbird) and
# the QoS of the loop. The names follow RotorS where RotorS has the topic, so that a
# bridge to mav_msgs only converts types. /clock is ROS's own and not configurable.
/**:
  ros__parameters:
    topics:
      odometry: odometry_sensor1/odometry        # nav_msgs/Odometry, noisy per sim.yaml
      ground_truth: ground_truth/odometry        # nav_msgs/Odometry, exact
      wind_speed: wind_speed                     # geometry_msgs/Vector3Stamped, m/s, world
      motor_speed: command/motor_speed           # sensor_msgs/JointState rotor_0..rotor_{N-1} velocity rad/s
      trajectory: command/trajectory             # trajectory_msgs/MultiDOFJointTrajectory
      pose: command/pose                         # geometry_msgs/PoseStamped set point
      attitude_thrust: command/attitude_thrust   # sensor_msgs/JointState [roll, pitch, yaw, thrust]
      controller_state: position_controller/state  # sensor_msgs/JointState, named internals
      attitude_state: attitude_controller/state  # sensor_msgs/JointState, named internals
      metrics: metrics                           # diagnostic_msgs/DiagnosticArray
      lockstep_ready: lockstep/ready             # std_msgs/String, lockstep start handshake
    qos:
      # Keep-last depth of every publisher and subscription. Subscriptions are reliable
      # and volatile, so any publisher matches them (ROS's default QoS included);
      # publishers offer reliable and transient-local, and send their last sample again
      # when a subscriber matches (docs/graph.md, "QoS").
      depth: 100
      # reliable | best_effort: best_effort also accepts sensor-data (best-effort)
      # odometry publishers, as real drivers and many bridges offer; a lost sample is
      # skipped (in lockstep sim_node sends it again, lockstep.resend_after_s).
      odometry_reliability: reliable
