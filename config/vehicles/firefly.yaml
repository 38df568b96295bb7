# AscTec Firefly hexacopter as RotorS models it. Sources (ethz-asl/rotors_simulator):
# rotors_description/urdf/firefly.xacro (mass, body height, rotor offset, rotor size and
# motor model) and rotors_gazebo/resource/firefly.yaml (the rotor configuration its
# controllers use). Six rotors 60 degrees apart from 30 degrees (front left), alternating
# counter-clockwise and clockwise; body frame FLU.
/**:
  ros__parameters:
    vehicle:
      # xacro: body 1.5 + 6 rotors x 0.005 (resource/firefly.yaml gives its controllers
      # 1.56779 kg, the airframe with a sensor: the plant here is the bare xacro model).
      mass_kg: 1.53
      inertia_kg_m2: [0.0347563, 0.0458929, 0.0977]  # xacro body_inertia = resource inertia
      rotor_height_m: 0.037                 # xacro rotor_offset_top
      rotors:                               # resource/firefly.yaml rotor_configuration
        angle_rad: [0.52359877559, 1.57079632679, 2.61799387799, -2.61799387799,
                    -1.57079632679, -0.52359877559]
        arm_length_m: [0.215, 0.215, 0.215, 0.215, 0.215, 0.215]
        thrust_coefficient_n_s2: [8.54858e-06, 8.54858e-06, 8.54858e-06, 8.54858e-06,
                                  8.54858e-06, 8.54858e-06]
        moment_constant_m: [0.016, 0.016, 0.016, 0.016, 0.016, 0.016]
        direction: [1, -1, 1, -1, 1, -1]
      # The xacro's rotor inertia izz = m (4 r^2 + 0.015^2) / 12 with m = 5 g, r = 0.1 m,
      # without RotorS's slowdown factor (as for the Hummingbird).
      rotor_inertia_kg_m2: 1.676e-05
      motor_time_constant_up_s: 0.0125      # xacro time_constant_up
      motor_time_constant_down_s: 0.025     # xacro time_constant_down
      max_rotor_speed_rad_s: 838.0          # xacro max_rot_velocity
      rotor_drag_coefficient_n_s2_m: 8.06428e-05     # xacro
      rolling_moment_coefficient_n_s2: 1.0e-06       # xacro
      # Not RotorS's: the Hummingbird's airframe drag (this project's choice), unscaled.
      body_drag_coefficient_n_s_m: [0.05, 0.05, 0.1]
      # Half the xacro's body_height (0.16 m): multirotor_base.xacro's collision box is
      # centred on the body frame.
      landing_gear_height_m: 0.08
# RotorS's Lee controller for this airframe (fmfc_ros/control/lee.py): the gains of
# rotors_simulator's rotors_gazebo/resource/lee_controller_firefly.yaml, per axis (x, y, z)
# (the version of commit 5f7e52f0, the one RotorS's issues #358 and #621 print; a later
# version has a position gain of 12 on z).
# Position and velocity gains are forces per error, divided by the mass in the law;
# the attitude and angular-rate gains are torques per error, divided by the inertia
# into angular accelerations as RotorS does (docs/control.md, "Lee").
/**/position_controller:
  ros__parameters:
    lee:
      position_gain: [6.0, 6.0, 6.0]        # N/m
      velocity_gain: [4.7, 4.7, 4.7]        # N s/m
/**/attitude_controller:
  ros__parameters:
    lee:
      attitude_gain: [3.0, 3.0, 0.15]      # N m/rad
      angular_rate_gain: [0.52, 0.52, 0.18]  # N m s/rad
    # The attitude PID (controller_type pid, config/controllers.yaml) for this airframe:
    # torques per error, N m/rad, N m/(rad s), N m s/rad (roll, pitch, yaw).
    # The Hummingbird's gains times this airframe's inertia over the Hummingbird's, per
    # axis (the same angular acceleration per error), to 4 digits.
    attitude:
      kp: [13.9, 18.36, 3.501]
      ki: [2.483, 3.278, 0.8142]
      kd: [1.112, 1.469, 0.9363]
