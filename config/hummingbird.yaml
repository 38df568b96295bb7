# AscTec Hummingbird as RotorS models it (rotors_description/urdf/hummingbird.xacro)
# with the paper's Table 3. The plant (sim_node) reads it as the true vehicle; the
# controllers and the mixer read it as their nominal model. Scenarios
# (scenarios.yaml) change the plant only. Rotors 0..3 are the paper's 1..4:
# front (+x), left (+y), back (-x), right (-y); body frame FLU, world ENU.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 0.716                        # RotorS body 0.68 + 4 rotors x 0.009; Table 3
      inertia_kg_m2: [0.007, 0.007, 0.012]  # diagonal Jx, Jy, Jz; Table 3
      arm_length_m: 0.17                    # centre of gravity to rotor axis; Table 3
      rotor_height_m: 0.01                  # rotor plane above the CoG (RotorS rotor_offset_top)
      thrust_coefficient_n_s2: 8.54858e-06  # C_f: thrust T = C_f * omega^2 (RotorS motor_constant)
      moment_constant_m: 0.016              # C_m: rotor drag torque = C_m * T (RotorS moment_constant)
      # Spin direction per rotor, +1 counter-clockwise seen from above (RotorS turning
      # direction); RotorS turns front and back clockwise, left and right counter-clockwise.
      rotor_directions: [-1, 1, -1, 1]
      # Spin-axis inertia of one rotor: RotorS's cuboid (0.1 x 0.015 x 0.003 m, 9 g);
      # RotorS scales it by its velocity slowdown factor, which leaves this momentum.
      rotor_inertia_kg_m2: 7.67e-06
      motor_time_constant_up_s: 0.0125      # first-order lag spinning up (RotorS)
      motor_time_constant_down_s: 0.025     # first-order lag spinning down (RotorS)
      max_rotor_speed_rad_s: 838.0          # RotorS max_rot_velocity
      rotor_drag_coefficient_n_s2_m: 8.06428e-05     # F = -|omega| c v_perp (RotorS)
      rolling_moment_coefficient_n_s2: 1.0e-06       # M = -|omega| c v_perp (RotorS)
      # Linear drag of the airframe per body axis, F_b = -c * v_air_b. RotorS has no body
      # drag; the value is this project's choice (about a third of the rotor drag in hover).
      body_drag_coefficient_n_s_m: [0.05, 0.05, 0.1]
      landing_gear_height_m: 0.06           # CoG height when resting on flat ground
# RotorS's Lee controller for this vehicle (fmfc_ros/control/lee.py): the gains of
# rotors_simulator's rotors_gazebo/resource/lee_controller_hummingbird.yaml, per axis
# (x, y, z). Position and velocity gains are forces per error, divided by the mass in the
# law; the attitude and angular-rate gains are torques per error, divided by the inertia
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
