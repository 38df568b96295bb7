# The node graph, in ROS 2 launch YAML form: `fmfc launch` starts it as separate
# processes over DDS, the in-process engine reads the same parameters from it, and on a
# full ROS 2 install `ros2 launch fmfc_ros graph.yaml` should work too.
launch:
- arg: {name: namespace, default: hummingbird}
- arg: {name: controller, default: fipd}
- arg: {name: trajectory, default: square}
- arg: {name: scenario, default: nominal}
- arg: {name: mode, default: lockstep}
- arg: {name: duration, default: '0.0'}
- arg: {name: summary, default: ''}
- arg: {name: stats, default: ''}
- arg: {name: bag, default: ''}
- arg: {name: run_config, default: ''}
# Wall time a controller waits for a late input before holding the last one: long in
# lockstep (determinism; the simulator names a missing node), short in real time.
- arg: {name: input_timeout, default: '30.0'}
- arg: {name: config, default: $(find-pkg-share fmfc_ros)/config}
# The command the control loop's nodes (simulator, position and attitude controllers) run
# under: `fmfc launch --mode realtime` sets `chrt --fifo 20` where permitted, so that the
# loop pre-empts everything else (docs/graph.md, "Time").
- arg: {name: loop_prefix, default: ''}
# The same for the trajectory generator and the recorder, 10 below the loop: above every
# other process, so that the bag keeps up, but never in the loop's way.
- arg: {name: support_prefix, default: ''}

- node:
    pkg: fmfc_ros
    exec: sim_node
    name: sim_node
    namespace: $(var namespace)
    launch-prefix: $(var loop_prefix)
    param:
    - from: $(var config)/topics.yaml
    - from: $(var config)/hummingbird.yaml
    - from: $(var config)/world.yaml
    - from: $(var config)/loop.yaml
    - from: $(var config)/scenarios.yaml
    - from: $(var config)/sim.yaml
    - {name: scenario, value: $(var scenario)}
    - {name: mode, value: $(var mode)}
    - {name: duration_s, value: $(var duration)}
    - {name: stats_path, value: $(var stats)}

- node:
    pkg: fmfc_ros
    exec: trajectory_generator
    name: trajectory_generator
    namespace: $(var namespace)
    launch-prefix: $(var support_prefix)
    param:
    - from: $(var config)/topics.yaml
    - from: $(var config)/loop.yaml
    - from: $(var config)/trajectories.yaml
    - {name: trajectory, value: $(var trajectory)}
    - {name: use_sim_time, value: true}

- node:
    pkg: fmfc_ros
    exec: position_controller
    name: position_controller
    namespace: $(var namespace)
    launch-prefix: $(var loop_prefix)
    param:
    - from: $(var config)/topics.yaml
    - from: $(var config)/hummingbird.yaml
    - from: $(var config)/world.yaml
    - from: $(var config)/loop.yaml
    - from: $(var config)/controllers.yaml
    - {name: controller_type, value: $(var controller)}
    - {name: input_timeout_s, value: $(var input_timeout)}
    - {name: use_sim_time, value: true}

- node:
    pkg: fmfc_ros
    exec: attitude_controller
    name: attitude_controller
    namespace: $(var namespace)
    launch-prefix: $(var loop_prefix)
    param:
    - from: $(var config)/topics.yaml
    - from: $(var config)/hummingbird.yaml
    - from: $(var config)/world.yaml
    - from: $(var config)/loop.yaml
    - from: $(var config)/controllers.yaml
    - {name: input_timeout_s, value: $(var input_timeout)}
    - {name: use_sim_time, value: true}

- node:
    pkg: fmfc_ros
    exec: metrics_recorder
    name: metrics_recorder
    namespace: $(var namespace)
    launch-prefix: $(var support_prefix)
    param:
    - from: $(var config)/topics.yaml
    - from: $(var config)/loop.yaml
    - from: $(var config)/recorder.yaml
    - {name: summary_path, value: $(var summary)}
    - {name: bag_path, value: $(var bag)}
    - {name: run_config_path, value: $(var run_config)}
    - {name: use_sim_time, value: true}
