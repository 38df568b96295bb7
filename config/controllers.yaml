# Controller gains and limits. The controllers and the mixer use the nominal vehicle of
# config/vehicles/<vehicle_name>.yaml, which also holds the gains that are the airframe's
# (the attitude PID's, Lee's); docs/control.md explains each value and how it was chosen.
/**/position_controller:
  ros__parameters:
    controller_type: fipd            # fipd | ipd | fuzzy_pid | lee; settable at run time
    # A trajectory generator is part of the graph: wait for it at start and for the
    # reference of every odometry stamp (false: fly whatever reference is in force, e.g.
    # command/pose set points).
    reference_stream: true
    # t = 0 waits until a reference has been received (a set-point source that publishes
    # before the run, e.g. examples/send_reference.py; docs/external_reference.md).
    wait_for_reference: false
    # Wall time to wait for the reference of an odometry stamp before using the last one.
    # Long for lockstep, where waiting keeps a run deterministic and the simulator judges
    # a missing node; `fmfc launch --mode realtime` sets 1 ms (go on at the next message).
    input_timeout_s: 30.0
    # Failsafe (fmfc_ros/control/failsafe.py, README "Failure behaviour"): no odometry for
    # stale_after_s of sim time -> level, heading held, open-loop descent from the hover
    # thrust (a low-pass of the commands); the thrust is cut landed_margin_s after the
    # expected touch-down from the last known height. Odometry back -> bumpless resume.
    failsafe:
      stale_after_s: 0.5            # 50 periods: a loaded machine lags 0.1-0.3 s
      descent_rate_m_s: 0.5
      descent_accel_m_s2: 1.0
      velocity_gain_1_s: 2.0         # unused here (no velocity without odometry)
      hover_filter_s: 1.0
      landed_margin_s: 2.0
    limits:
      max_tilt_rad: 0.6              # desired roll and pitch are clipped to +-this
      thrust_fraction: 1.0           # of the nominal sum C_f omega_max^2 (Hummingbird: 24.0 N)
      # In the air never less than this (1.2 N): with no thrust no rotor gives a torque and
      # the attitude is lost (a hard climb's overshoot commanded 0 N and flipped FiPD). The
      # protocol runs never ask for less in the air (2.2 N at the least, parameter
      # uncertainty), so they are unchanged.
      min_airborne_thrust_fraction: 0.05
    ground_idle_margin_m: 0.03       # "on the ground" = below contact height + this
    # The yaw rate sent beside the yaw angle, for an inner loop that follows a yaw rate
    # (mav_pid): reference rate + gain x heading error, limited; Kamel et al.'s linear MPC
    # for the Hummingbird (mav_control_rw, linear_mpc_hummingbird.yaml: K_yaw 1.8,
    # yaw_rate_max 90 deg/s).
    yaw_rate:
      gain_1_s: 1.8
      max_rad_s: 1.5707963267948966
    model_free:                      # the ultra-local model, shared by ipd and fipd
      lambda: [1.0, 1.0, 5.0]        # Table 4
      # lambda_z stands for 1/m: on another airframe it is scaled by this over the
      # airframe's mass (the Hummingbird's, Table 3, for which Table 4 chose it); 0 flies
      # Table 4's value on every airframe (docs/results.md, "Other airframes").
      lambda_mass_kg: 0.716
      estimator: lowpass             # lowpass | algebraic | raw
      lowpass_time_constant_s: [0.1, 0.1, 0.02]
      lowpass_order: 1
      algebraic_window_s: [0.3, 0.3, 0.06]
    ipd:
      kp: [0.65, 0.65, 8.3]          # Table 4
      kd: [1.3, 1.3, 4.6]            # Table 4
      ground_idle: true
    fipd:
      # Chosen by `fmfc tune` (docs/results.md, "The fuzzy scaling factors"): the inputs
      # saturate at 0.5 m and 0.25 m/s horizontally, 1 m and 2 m/s vertically; the outputs
      # are anchored to Table 4, i.e. at zero error FiPD has iPD's gains: kp_scale =
      # kp_ipd / 0.9167 (PS), kd_scale = kd_ipd / 4.1833 (PL), the centroids of Table 1's
      # and Table 2's ZE/ZE cells.
      error_scale_m: [0.5, 0.5, 1.0]
      error_rate_scale_m_s: [0.25, 0.25, 2.0]
      kp_scale: [0.7091, 0.7091, 9.0545]
      kd_scale: [0.3108, 0.3108, 1.0996]
      ground_idle: true
    fuzzy_pid:
      # The same scheduler scaling as FiPD (the same kind of scheduler, Sec. 5).
      error_scale_m: [0.5, 0.5, 1.0]
      error_rate_scale_m_s: [0.25, 0.25, 2.0]
      kp_scale: [0.7091, 0.7091, 9.0545]
      kd_scale: [0.3108, 0.3108, 1.0996]
      ki: [0.3, 0.3, 4.0]
      integral_limit_m_s: [5.0, 5.0, 5.0]
      ground_idle: false             # the paper's Fuzzy PID thrusts on the ground (Sec. 5.2)
    # RotorS's Lee controller (fmfc_ros/control/lee.py); its gains are the airframe's, in
    # config/vehicles/<name>.yaml. RotorS's node has no ground idle: it thrusts from the first
    # reference on; here, as iPD and FiPD, it waits on the ground with no thrust.
    lee:
      ground_idle: true
      # Not in RotorS (a node of its own never swaps): after a swap to lee, or the end of
      # a failsafe, the gap between the last command and the law's fades out with this
      # time constant (a 0.9 N gap: under 0.02 N per step).
      transfer_time_constant_s: 0.5
/**/attitude_controller:
  ros__parameters:
    controller_type: pid             # pid | mav_pid (Kamel et al.) | lee; settable at run time
    # Wall time to wait for the attitude/thrust command of an odometry stamp before
    # holding the last one (as for the position controller).
    input_timeout_s: 30.0
    # Failsafe: a command older than stale_after_s of sim time -> level, heading held,
    # closed-loop descent on the measured vertical velocity, rotors stopped once landed;
    # no odometry for stale_after_s -> equal rotor speeds for the open-loop descent.
    failsafe:
      stale_after_s: 0.5            # 50 periods: a loaded machine lags 0.1-0.3 s
      descent_rate_m_s: 0.5
      descent_accel_m_s2: 1.0
      velocity_gain_1_s: 4.0
      hover_filter_s: 1.0
      landed_margin_s: 2.0
    attitude:
      # kp, ki, kd (torques per error) are the airframe's: config/vehicles/<name>.yaml.
      integral_limit_rad_s: [0.2, 0.2, 0.5]
      # The loop's bandwidth times this (kp b^2, kd b, ki b^3): one number from this inner
      # loop towards the paper's slower one (docs/results.md, "Where the paper's numbers
      # come from").
      bandwidth_scale: 1.0
    # When a rotor would go below zero the mixer raises the collective to keep the torques,
    # the total thrust by at most this fraction of the rotors' maximum (4.8 N; the torques
    # give way beyond). An unbounded rise flew Fuzzy PID out of the geofence with 18 ms of
    # command delay; 0.05 (1.2 N) flipped FiPD's take-off towards a far set point
    # (test_control_loop); 0.2 keeps both (docs/graph.md).
    mixer:
      max_collective_boost_fraction: 0.2
    # The PID attitude controller of mav_control_rw (fmfc_ros/control/mav_attitude.py):
    # the AscTec Hummingbird gains of mav_lowlevel_attitude_controller's
    # PID_attitude_hummingbird.yaml. Angular accelerations per error; the integrators sum
    # the error once per call (no dt), so the integral gains assume that loop's rate.
    mav_pid:
      roll_gain: 60.0                # rad/s^2 per rad of roll error
      pitch_gain: 60.0
      roll_int_gain: 1.0             # rad/s^2 per rad of summed roll error
      pitch_int_gain: 1.0
      p_gain: 25.0                   # rad/s^2 per rad/s of body rate
      q_gain: 22.0
      r_gain: 1.0                    # rad/s^2 per rad/s of yaw-rate error
      max_integrator_error: 0.6      # rad, bound on each summed error
      bandwidth_scale: 1.0           # the gains above as published (b^2 angle, b rate, b^3 integral)
