# AscTec Pelican as RotorS models it. Sources (ethz-asl/rotors_simulator):
# rotors_description/urdf/pelican.xacro (mass, body height, rotor offset, rotor size and
# motor model) and rotors_gazebo/resource/pelican.yaml (the rotor configuration its
# controllers use). RotorS marks the xacro's values as not identified ("TODO(ff): Update
# these params when identifying the model"). "+" layout like the Hummingbird: rotors
# front (+x), left (+y), back (-x), right (-y); body frame FLU.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1.04                         # xacro: body 1.0 + 4 rotors x 0.01
      inertia_kg_m2: [0.01, 0.01, 0.02]     # xacro body_inertia = resource inertia
      rotor_height_m: 0.05                  # xacro rotor_offset_top
      rotors:                               # resource/pelican.yaml rotor_configuration
        angle_rad: [0.0, 1.57079632679, 3.14159265359, -1.57079632679]
        arm_length_m: [0.21, 0.21, 0.21, 0.21]
        thrust_coefficient_n_s2: [9.9865e-06, 9.9865e-06, 9.9865e-06, 9.9865e-06]
        moment_constant_m: [0.016, 0.016, 0.016, 0.016]
        direction: [-1, 1, -1, 1]
      # The xacro's cuboid (radius_rotor 0.128 x 0.015 x 0.003 m, 10 g) about its spin axis,
      # m (x^2 + y^2) / 12, without RotorS's slowdown factor (as for the Hummingbird).
      rotor_inertia_kg_m2: 1.3841e-05
      motor_time_constant_up_s: 0.0125      # xacro time_constant_up
      motor_time_constant_down_s: 0.025     # xacro time_constant_down
      max_rotor_speed_rad_s: 838.0          # xacro max_rot_velocity
      rotor_drag_coefficient_n_s2_m: 8.06428e-05     # xacro
      rolling_moment_coefficient_n_s2: 1.0e-06       # xacro
      # Not RotorS's: the Hummingbird's airframe drag (this project's choice), unscaled.
      body_drag_coefficient_n_s_m: [0.05, 0.05, 0.1]
      # Half the xacro's body_height (0.2 m): multirotor_base.xacro's collision box is
      # centred on the body frame.
      landing_gear_height_m: 0.1
# RotorS's Lee controller for this airframe (fmfc_ros/control/lee.py): the gains of
# rotors_simulator's rotors_gazebo/resource/lee_controller_pelican.yaml, per axis (x, y, z)
# Position and velocity gains are forces per error, divided by the mass in the law;
# the attitude and angular-rate gains are torques per error, divided by the inertia
# into angular accelerations as RotorS does (docs/control.md, "Lee").
/**/position_controller:
  ros__parameters:
    lee:
      position_gain: [4.0, 4.0, 4.0]        # N/m
      velocity_gain: [2.7, 2.7, 2.7]        # N s/m
/**/attitude_controller:
  ros__parameters:
    lee:
      attitude_gain: [1.0, 1.0, 0.035]      # N m/rad
      angular_rate_gain: [0.22, 0.22, 0.01]  # N m s/rad
    # The attitude PID (controller_type pid, config/controllers.yaml) for this airframe:
    # torques per error, N m/rad, N m/(rad s), N m s/rad (roll, pitch, yaw).
    # The Hummingbird's gains times this airframe's inertia over the Hummingbird's, per
    # axis (the same angular acceleration per error), to 4 digits.
    attitude:
      kp: [4.0, 4.0, 0.7167]
      ki: [0.7143, 0.7143, 0.1667]
      kd: [0.32, 0.32, 0.1917]
