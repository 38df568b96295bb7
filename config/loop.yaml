# The loop rate every node shares: odometry, references, position and attitude control,
# motor commands and metrics all run once per control period.
/**:
  ros__parameters:
    loop:
      control_rate_hz: 100.0
