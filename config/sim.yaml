# The plant simulator (sim_node): rates, start pose and the odometry sensor.
/**/sim_node:
  ros__parameters:
    physics_rate_hz: 1000.0        # RK4 step rate; a whole number of ns per step and a
                                   # multiple of loop.control_rate_hz (loop.yaml)
    initial_position_m: [0.0, 0.0, 0.06]   # paper Sec. 5.1: at rest on the ground
    initial_yaw_rad: 0.0
    # RotorS's odometry_sensor1 noise; the levels are RotorS's mav_generic_odometry_sensor
    # ("odometry_noise" variant): off by default, as in the paper's runs.
    odometry_noise:
      enabled: false
      seed: 0
      position_stddev_m: [0.01, 0.01, 0.01]
      orientation_stddev_rad: [0.017, 0.017, 0.017]
      linear_velocity_stddev_m_s: [0.01, 0.01, 0.01]
      angular_velocity_stddev_rad_s: [0.0, 0.0, 0.0]
      position_uniform_m: [0.0, 0.0, 0.0]
      orientation_uniform_rad: [0.0, 0.0, 0.0]
      linear_velocity_uniform_m_s: [0.0, 0.0, 0.0]
      angular_velocity_uniform_rad_s: [0.0, 0.0, 0.0]
