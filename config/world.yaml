# The world every node shares: gravity along -z of the ENU world frame, flat ground.
/**:
  ros__parameters:
    world:
      gravity_m_s2: 9.81
      ground_height_m: 0.0
