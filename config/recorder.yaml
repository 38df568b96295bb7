# The metrics recorder: online ISE / ISCI on `metrics`, a JSON summary and the MCAP bag.
/**/metrics_recorder:
  ros__parameters:
    summary_path: ''               # JSON summary written at shutdown; '' writes none
    publish_period_s: 0.1          # sim time between `metrics` messages
    reference_stream: true         # wait for the trajectory generator's reference of each stamp
    bag_path: ''                   # rosbag2 directory (storage mcap); '' records nothing
    bag_overwrite: false           # an existing bag is never replaced unless this is true
    bag_compression: zstd          # zstd | lz4 | none, per chunk
    bag_chunk_size_bytes: 1048576
    bag_flush_interval_s: 1.0      # wall time; a SIGKILL loses at most this much
    # Full topic names (regular expressions). The default records the whole graph,
    # /clock included, but not ROS's own log and parameter events.
    record_include: ['.*']
    record_exclude: ['/rosout', '/parameter_events', '.*/_action/.*']
    # Graph topics that must be subscribed before the recorder reports ready (lockstep).
    record_wait_for: [odometry, ground_truth, wind_speed, motor_speed, trajectory, attitude_state,
                      attitude_thrust, controller_state, metrics, /clock]
    # History of the recording subscriptions: ample for a lagging recorder (lockstep keeps
    # it within lockstep.recorder_window_s; real time has no such brake).
    record_depth: 10000
    run_config_path: ''            # JSON written by fmfc launch: how the run was made
    # A fleet (docs/fleet.md): the vehicles whose metrics are computed, each from its own
    # topics (/<name>/ground_truth/odometry, ...), one status per vehicle on `metrics`;
    # empty: the one vehicle under this node's namespace. Recording is of every topic
    # either way (record_include).
    fleet:
      vehicles: []
