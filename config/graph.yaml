# The node graph, in ROS 2 launch YAML form: `fmfc launch` starts it as separate processes
# over DDS and the in-process engine flies the same nodes in one loop. Each node declares
# its own parameters, with their defaults from the package's parameter files
# (fmfc_ros/graph/node_types.py: which files each node reads); this file only says which nodes
# run, under which names, and what they change. `fmfc launch` adds the run's own values
# (controller, trajectory, scenario, mode, duration, output files, --set) as each node's
# last params file. The file keeps to the ROS 2 launch YAML format so that `ros2 launch
# fmfc_ros graph.yaml` on a full ROS 2 install could read it too, but that is untested
# here: these machines have no `ros2` CLI and no `launch` package (ROS 2 comes from PyPI
# wheels), and the tests read this file only with the package's own parser
# (fmfc_ros/graph/file.py: fmfc launch and the engine).
launch:
- arg: {name: namespace, default: hummingbird}
# The command the control loop's nodes (simulator, position and attitude controllers) run
# under: `fmfc launch --mode realtime` sets `chrt --fifo 20` where permitted, so that the
# loop pre-empts everything else (docs/graph.md, "Time").
- arg: {name: loop_prefix, default: ''}
# The same for the trajectory generator and the recorder, 10 below the loop: above every
# other process, so that the bag keeps up, but never in the loop's way.
- arg: {name: support_prefix, default: ''}
# `fmfc launch --trajectory external`: no trajectory generator; the references come from
# your own nodes on command/trajectory or command/pose (docs/external_reference.md).
- arg: {name: trajectory_generator, default: 'true'}
# `fmfc launch --foxglove [HOST:]PORT`: the Foxglove bridge serves the flight live
# (docs/foxglove.md); it watches, below the loop's priority, and takes no part in lockstep
# (it reads the sim time from /clock itself, so it needs no use_sim_time).
- arg: {name: foxglove, default: 'false'}

- node:
    pkg: fmfc_ros
    exec: sim_node
    name: sim_node
    namespace: $(var namespace)
    launch-prefix: $(var loop_prefix)

- node:
    pkg: fmfc_ros
    exec: trajectory_generator
    name: trajectory_generator
    namespace: $(var namespace)
    launch-prefix: $(var support_prefix)
    if: $(var trajectory_generator)
    param:
    - {name: use_sim_time, value: true}

- node:
    pkg: fmfc_ros
    exec: position_controller
    name: position_controller
    namespace: $(var namespace)
    launch-prefix: $(var loop_prefix)
    param:
    - {name: reference_stream, value: $(var trajectory_generator)}
    - {name: use_sim_time, value: true}

- node:
    pkg: fmfc_ros
    exec: attitude_controller
    name: attitude_controller
    namespace: $(var namespace)
    launch-prefix: $(var loop_prefix)
    param:
    - {name: use_sim_time, value: true}

- node:
    pkg: fmfc_ros
    exec: metrics_recorder
    name: metrics_recorder
    namespace: $(var namespace)
    launch-prefix: $(var support_prefix)
    param:
    - {name: reference_stream, value: $(var trajectory_generator)}
    - {name: use_sim_time, value: true}

- node:
    pkg: fmfc_ros
    exec: foxglove_bridge
    name: foxglove_bridge
    namespace: $(var namespace)
    launch-prefix: $(var support_prefix)
    if: $(var foxglove)
