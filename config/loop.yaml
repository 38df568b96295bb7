# The loop rate every node shares: odometry, references, position and attitude control,
# motor commands and metrics all run once per control period.
/**:
  ros__parameters:
    loop:
      control_rate_hz: 100.0
      # Odometry and commands stamped further ahead of the node's clock than this are
      # refused: one bogus far-future stamp would otherwise make every later sample "old".
      max_stamp_lead_s: 1.0
