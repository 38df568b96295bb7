# The plant simulator (sim_node): rates, start pose and the odometry sensor.
/**/sim_node:
  ros__parameters:
    mode: lockstep                 # lockstep | realtime
    real_time_factor: 1.0          # realtime mode: sim seconds per wall second
    duration_s: 0.0                # stop after this much sim time; 0 runs until stopped
    scenario: nominal              # a name from scenarios.yaml
    stats_path: ''                 # JSON timing statistics written at the end; '' for none
    lockstep:
      # Nodes (by name) that must announce themselves on lockstep/ready before t = 0;
      # `fmfc launch` sets it to every other node of the graph.
      participants: [trajectory_generator, position_controller, attitude_controller, metrics_recorder]
      start_timeout_s: 60.0        # wall time to wait for them
      command_timeout_s: 10.0      # wall time to wait for the motor command of a step
      resend_after_s: 0.5          # meanwhile, send the step's odometry again this often
      liveness_check_s: 0.5        # while it is late, check the participants are alive
      # ... and stop naming one missing from every check for this long: a live node
      # starved past its DDS lease (2 s, config/fastdds.xml) is back within an
      # announcement (0.5 s); a killed one stays away. A start that timed out names a
      # participant "not in the graph" by the same rule.
      absent_for_s: 3.0
      on_timeout: error            # error: stop the run; hold: keep the last command, warn
      # The recorder's metrics must not fall further behind than this (sim time), so that
      # no queue overflows; '' disables the check.
      recorder: metrics_recorder
      recorder_window_s: 0.5
    # The run ends, with the reason in the summary, when the true state leaves this box
    # (world ENU, m) or tilts further than this from the vertical (sim_node/safety.py).
    safety:
      geofence_min_m: [-30.0, -30.0, -1.0]
      geofence_max_m: [30.0, 30.0, 30.0]
      max_tilt_rad: 1.4
      # A fleet (docs/fleet.md): two vehicles closer than this, centre to centre, end the
      # run (no collision physics): rotor tips touching for the largest packaged airframe,
      # the Pelican (2 x (arm 0.21 m + rotor radius 0.128 m), config/vehicles/pelican.yaml).
      min_separation_m: 0.68
    # A fleet in one world (docs/fleet.md): the vehicles' namespaces, each with its own
    # topics (/<name>/odometry_sensor1/odometry, /<name>/command/motor_speed, ...), and per
    # vehicle a parameter file of sim_node's form holding what differs from this node's
    # own values (vehicle_name, initial_position_m, scenario, ...; '' for none), as
    # RotorS spawns each vehicle from its own description. Empty: one vehicle, this
    # node's, under this node's namespace.
    fleet:
      vehicles: []
      vehicle_files: []
    physics_rate_hz: 1000.0        # RK4 step rate; a whole number of ns per step and a
                                   # multiple of loop.control_rate_hz (loop.yaml)
    # Odometry and ground truth messages per control period (RotorS's sensors can run
    # faster than its controllers); the controllers use the one at each control instant.
    odometry_rate_multiplier: 1
    # Paper Sec. 5.1: at rest on the ground (a height at or below the landing gear's
    # contact height rests on it, for every airframe).
    initial_position_m: [0.0, 0.0, 0.0]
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
