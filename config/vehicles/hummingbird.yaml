# AscTec Hummingbird as RotorS models it, with the paper's Table 3 where the two differ.
# Sources (ethz-asl/rotors_simulator): rotors_description/urdf/hummingbird.xacro (the
# Gazebo model: mass, rotor offset, motor model) and rotors_gazebo/resource/hummingbird.yaml
# (the rotor configuration its controllers use). The plant (sim_node) reads this file as
# the true vehicle; the controllers and the mixer read it as their nominal model.
# Scenarios (scenarios.yaml) change the plant only. Rotors 0..3 are the paper's 1..4:
# front (+x), left (+y), back (-x), right (-y); body frame FLU, world ENU.
/**:
  ros__parameters:
    vehicle:
      # Table 3; RotorS: body 0.68 (resource/hummingbird.yaml's mass) + 4 rotors x 0.009.
      mass_kg: 0.716
      inertia_kg_m2: [0.007, 0.007, 0.012]  # diagonal Jx, Jy, Jz; Table 3 = RotorS
      rotor_height_m: 0.01                  # rotor plane above the CoG (xacro rotor_offset_top)
      # resource/hummingbird.yaml rotor_configuration; the arm 0.17 m is also Table 3's.
      rotors:
        angle_rad: [0.0, 1.57079632679, 3.14159265359, -1.57079632679]
        arm_length_m: [0.17, 0.17, 0.17, 0.17]
        thrust_coefficient_n_s2: [8.54858e-06, 8.54858e-06, 8.54858e-06, 8.54858e-06]
        moment_constant_m: [0.016, 0.016, 0.016, 0.016]
        # +1 counter-clockwise seen from above: front and back clockwise.
        direction: [-1, 1, -1, 1]
      # Spin-axis inertia of one rotor: the xacro's cuboid (0.1 x 0.015 x 0.003 m, 9 g);
      # RotorS scales it by its velocity slowdown factor and divides the speed by it, which
      # leaves this momentum.
      rotor_inertia_kg_m2: 7.67e-06
      motor_time_constant_up_s: 0.0125      # xacro time_constant_up
      motor_time_constant_down_s: 0.025     # xacro time_constant_down
      max_rotor_speed_rad_s: 838.0          # xacro max_rot_velocity
      rotor_drag_coefficient_n_s2_m: 8.06428e-05     # F = -|omega| c v_perp (xacro)
      rolling_moment_coefficient_n_s2: 1.0e-06       # M = -|omega| c v_perp (xacro)
      # Linear drag of the airframe per body axis, F_b = -c * v_air_b. RotorS has no body
      # drag; the value is this project's choice (about a third of the rotor drag in hover).
      body_drag_coefficient_n_s_m: [0.05, 0.05, 0.1]
      landing_gear_height_m: 0.06           # CoG height at rest: the paper's initial altitude
# RotorS's Lee controller for this airframe (fmfc_ros/control/lee.py): the gains of
# rotors_simulator's rotors_gazebo/resource/lee_controller_hummingbird.yaml, per axis (x, y, z)
# Position and velocity gains are forces per error, divided by the mass in the law;
# the attitude and angular-rate gains are torques per error, divided by the inertia
# into angular accelerations as RotorS does (docs/control.md, "Lee").
/**/position_controller:
  ros__parameters:
    lee:
      position_gain: [4.0, 4.0, 4.0]        # N/m
      velocity_gain: [2.2, 2.2, 2.2]        # N s/m
/**/attitude_controller:
  ros__parameters:
    lee:
      attitude_gain: [0.7, 0.7, 0.035]      # N m/rad
      angular_rate_gain: [0.1, 0.1, 0.025]  # N m s/rad
    # The attitude PID (controller_type pid, config/controllers.yaml) for this airframe:
    # torques per error, N m/rad, N m/(rad s), N m s/rad (roll, pitch, yaw).
    # This project's tuning for the Hummingbird (docs/control.md).
    attitude:
      kp: [2.8, 2.8, 0.43]
      ki: [0.5, 0.5, 0.1]
      kd: [0.224, 0.224, 0.115]
