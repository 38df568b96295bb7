# Reference trajectories (trajectory_generator and the engine). docs/paper.md gives the
# reading of the paper's square and aggressive trajectories; circle and helix are
# held-out checks.
/**:
  ros__parameters:
    trajectories:
      names: [square, aggressive, hover, circle, helix, soak]
      # What a trajectory's block leaves out, by its type (no trajectory may be named
      # "defaults").
      defaults:
        waypoints:
          start_yaw_rad: 0.0
          repeat_from_s: 0.0         # with repeat_period_s 0: no repeat
          repeat_period_s: 0.0
        aggressive:
          yaw_rad: 0.0
        hover:
          yaw_rad: 0.0
        circle:
          climb_rate_m_s: 0.0        # a circle; a helix climbs
      square:
        # 2 m x 2 m at 2 m: z_d = 2 s5(t-5) - 2 s5(t-40), x_d = 2 s5(t-10) - 2 s5(t-25),
        # y_d = 2 s5(t-15) - 2 s5(t-30); each leg a 5 s smooth step.
        type: waypoints
        start_position_m: [0.0, 0.0, 0.0]
        times_s: [5.0, 10.0, 15.0, 25.0, 30.0, 40.0]
        positions_m: [0.0, 0.0, 2.0,
                      2.0, 0.0, 2.0,
                      2.0, 2.0, 2.0,
                      0.0, 2.0, 2.0,
                      0.0, 0.0, 2.0,
                      0.0, 0.0, 0.0]
        yaws_rad: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        transition_s: 5.0
        duration_s: 50.0
      aggressive:
        # Sec. 5.3: z = 5 sin(2 pi t / 60) until 15 s, hold until 20 s, then
        # x = 1 - cos(0.25 (t - 20)), y = sin(0.5 (t - 20)) at 5 m until 20 + 8 pi s.
        type: aggressive
        altitude_m: 5.0
        climb_period_s: 60.0
        hold_start_s: 15.0
        eight_start_s: 20.0
        x_amplitude_m: 1.0
        y_amplitude_m: 1.0
        x_rate_rad_s: 0.25
        y_rate_rad_s: 0.5
        duration_s: 45.132741228718345
      hover:
        type: hover
        position_m: [0.0, 0.0, 1.0]
        duration_s: 20.0
      circle:
        type: circle
        start_m: [0.0, 0.0, 2.0]
        radius_m: 1.0
        period_s: 12.0
        takeoff_s: 5.0
        ramp_s: 4.0
        circle_start_s: 8.0
        duration_s: 44.0
      helix:
        type: circle
        start_m: [0.0, 0.0, 1.5]
        radius_m: 1.0
        period_s: 12.0
        climb_rate_m_s: 0.05
        takeoff_s: 5.0
        ramp_s: 4.0
        circle_start_s: 8.0
        duration_s: 44.0
      soak:
        # The soak run (benchmarks/soak.py): take off to 1 m, hover until 20 s, then a 2 m
        # square at 1 m, one 5 s leg after the other, lap after lap until duration_s.
        type: waypoints
        start_position_m: [0.0, 0.0, 0.0]
        times_s: [2.0, 20.0, 25.0, 30.0, 35.0]
        positions_m: [0.0, 0.0, 1.0,
                      2.0, 0.0, 1.0,
                      2.0, 2.0, 1.0,
                      0.0, 2.0, 1.0,
                      0.0, 0.0, 1.0]
        yaws_rad: [0.0, 0.0, 0.0, 0.0, 0.0]
        transition_s: 5.0
        repeat_from_s: 20.0
        repeat_period_s: 20.0
        duration_s: 600.0
/**/trajectory_generator:
  ros__parameters:
    trajectory: square             # a name from trajectories.names
    # Each /clock tick at t publishes the points up to t + lookahead (each once), so the
    # reference is there before the odometry it goes with. In real time the simulator
    # ticks the clock after the instant's motor command (fmfc_ros/nodes/sim.py), up to a period
    # late: five periods ahead leave room for a late tick.
    lookahead_periods: 5
    # Added to every point (world ENU): a fleet's formation offset (docs/fleet.md), the
    # vehicle's start shifted by as much.
    trajectory_offset_m: [0.0, 0.0, 0.0]
