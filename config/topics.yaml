# Topic names (relative: they live under the node's namespace, default /hummingbird) and
# the QoS of the loop. The names follow RotorS where RotorS has the topic, so that a
# bridge to mav_msgs only converts types. /clock is ROS's own and not configurable.
/**:
  ros__parameters:
    topics:
      odometry: odometry_sensor1/odometry        # nav_msgs/Odometry, noisy per sim.yaml
      ground_truth: ground_truth/odometry        # nav_msgs/Odometry, exact
      wind_speed: wind_speed                     # geometry_msgs/Vector3Stamped, m/s, world
      motor_speed: command/motor_speed           # sensor_msgs/JointState rotor_0..3 velocity rad/s
      trajectory: command/trajectory             # trajectory_msgs/MultiDOFJointTrajectory
      pose: command/pose                         # geometry_msgs/PoseStamped set point
      attitude_thrust: command/attitude_thrust   # sensor_msgs/JointState [roll, pitch, yaw, thrust]
      controller_state: position_controller/state  # sensor_msgs/JointState, named internals
      attitude_state: attitude_controller/state  # sensor_msgs/JointState, named internals
      metrics: metrics                           # diagnostic_msgs/DiagnosticArray
      lockstep_ready: lockstep/ready             # std_msgs/String, lockstep start handshake
    qos:
      # Reliable, keep-last. Publishers offer transient-local durability so that a
      # subscriber that matches late still gets the samples published before.
      depth: 100
      # Durability the loop's own inputs request: transient_local (no sample lost at start)
      # or volatile (to accept volatile publishers, e.g. a bridge or `ros2 topic pub`).
      input_durability: transient_local
