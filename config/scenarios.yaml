# The scenarios of Sec. 5.2. Each changes the plant only: the controllers and the mixer
# always use the nominal vehicle (config/vehicles/<name>.yaml). Fields a scenario leaves out take
# the values of `defaults` (neutral: no payload, scales 1, still air; a wind model's
# fields by model). Add a scenario by adding a block and its name.
/**:
  ros__parameters:
    scenarios:
      names: [nominal, parameter_uncertainty, payload, wind]
      defaults:
        description: ''
        payload_kg: 0.0
        thrust_coefficient_scale: 1.0
        moment_constant_scale: 1.0
        inertia_scale: [1.0, 1.0, 1.0]
        wind:
          model: none
          air_velocity:
            oscillation_amplitude_m_s: [0.0, 0.0, 0.0]
            oscillation_period_s: 20.0
            gust_peak_m_s: [0.0, 0.0, 0.0]
            gust_duration_s: 4.0
            gust_count: 0
            gust_window_s: [0.0, 50.0]
            seed: 0
          rotors_force:
            gust_force_mean_n: 0.0
            gust_direction: [1.0, 0.0, 0.0]
            gust_start_s: 0.0
            gust_duration_s: 0.0
            wind_speed_m_s: [0.0, 0.0, 0.0]
      nominal:
        description: ideal conditions, plant equals the controllers' model
      parameter_uncertainty:
        # docs/paper.md: the controllers' C_f, C_m and J are 50% of the real ones, i.e. the
        # plant's are twice the nominal values.
        description: true C_f, C_m, Jx, Jy, Jz twice the controllers' nominal values
        thrust_coefficient_scale: 2.0
        moment_constant_scale: 2.0
        inertia_scale: [2.0, 2.0, 2.0]
      payload:
        description: 0.3 kg extra mass at the centre of gravity
        payload_kg: 0.3
      wind:
        # The paper's Figure 8 is missing. This profile follows its text: time-varying
        # along x (mean 2 m/s, +-1 m/s with a 20 s period, two seeded 1-cos gusts of
        # 2 m/s lasting 4 s), constant along y (1 m/s). It acts through the rotor drag,
        # rolling moment and airframe drag.
        description: air velocity time-varying along x (gusts), constant along y
        wind:
          model: air_velocity
          mean_m_s: [2.0, 1.0, 0.0]
          oscillation_amplitude_m_s: [1.0, 0.0, 0.0]
          oscillation_period_s: 20.0
          gust_peak_m_s: [2.0, 0.0, 0.0]
          gust_duration_s: 4.0
          gust_count: 2
          gust_window_s: [10.0, 45.0]
          seed: 7
